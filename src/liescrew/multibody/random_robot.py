"""Random robots, written as URDF text: chains and trees with random axes, rpy origins, full inertias,
and every joint kind (revolute, continuous, prismatic, fixed), massless links included.

Used by the tests and the benchmarks; a random robot goes through the same URDF loader as a real one.
"""

from __future__ import annotations

import numpy as np


def _inertia(rng: np.random.Generator) -> tuple[float, np.ndarray]:
    """A random mass and a full, physically valid rotational inertia (triangle inequality holds)."""
    m = float(rng.uniform(0.2, 3.0))
    d = rng.uniform(0.2, 1.0, 3)
    # principal moments of a box-like body, then a random rotation: J = R diag R^T
    p = m * np.array([d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2, d[0] ** 2 + d[1] ** 2]) / 12.0
    A = rng.normal(size=(3, 3))
    Q, _ = np.linalg.qr(A)
    return m, Q @ np.diag(p) @ Q.T


def random_urdf(
    n: int,
    seed: int = 0,
    tree: bool = False,
    fixed_fraction: float = 0.15,
    massless_fraction: float = 0.1,
    kinds: tuple[str, ...] = ("revolute", "continuous", "prismatic"),
    aligned: bool = False,
    name: str | None = None,
    base_inertial: bool = False,
) -> str:
    """A URDF string with ``n`` moving joints (plus some fixed ones).

    Args:
        n: number of moving joints.
        seed: random seed.
        tree: attach each new link to a random earlier link (a branching tree) instead of the last one.
        fixed_fraction: share of extra fixed joints (their links are merged into the parent body).
        massless_fraction: share of links without ``<inertial>`` (never a leaf, so ``M`` stays regular).
        kinds: joint types to draw moving joints from.
        aligned: axes along x, y or z (as most real robots) instead of random directions.
        base_inertial: give the root link a random inertia too (it matters once the root is a free body:
            a massless free base under a single joint would make ``M`` singular).
    """
    rng = np.random.default_rng(seed)
    label = name or f"random_{'tree' if tree else 'chain'}_{n}_{seed}"
    lines = [f'<robot name="{label}">', '  <link name="base"/>']
    if base_inertial:
        m, J = _inertia(np.random.default_rng([seed, 1]))
        lines[-1] = (
            '  <link name="base"><inertial><origin xyz="0.01 -0.02 0.03" rpy="0.1 0.2 0.3"/>'
            f'<mass value="{m:.17g}"/><inertia ixx="{J[0, 0]:.17g}" ixy="{J[0, 1]:.17g}" ixz="{J[0, 2]:.17g}" '
            f'iyy="{J[1, 1]:.17g}" iyz="{J[1, 2]:.17g}" izz="{J[2, 2]:.17g}"/></inertial></link>'
        )
    links = ["base"]
    moving = 0
    k = 0
    children: dict[str, int] = {"base": 0}
    specs = []
    while moving < n:
        k += 1
        parent = links[int(rng.integers(len(links)))] if tree else links[-1]
        jtype = "fixed" if rng.random() < fixed_fraction else str(rng.choice(kinds))
        child = f"link{k}"
        xyz = rng.uniform(-0.4, 0.4, 3)
        rpy = rng.uniform(-np.pi, np.pi, 3)
        if aligned:
            axis = np.eye(3)[int(rng.integers(3))] * rng.choice([-1.0, 1.0])
        else:
            axis = rng.normal(size=3)
            axis *= rng.uniform(0.5, 2.0) / np.linalg.norm(axis)  # not unit: the loader normalises
        specs.append((child, parent, jtype, xyz, rpy, axis))
        links.append(child)
        children[parent] = children.get(parent, 0) + 1
        children[child] = 0
        if jtype != "fixed":
            moving += 1
    leaves = {c for c, v in children.items() if v == 0}
    # joint names in a random order, unrelated to the links' (so name-sorted and file order differ)
    tags = rng.permutation(len(specs))
    for (child, parent, jtype, xyz, rpy, axis), tag in zip(specs, tags):
        massless = child not in leaves and rng.random() < massless_fraction
        lines.append(f'  <link name="{child}">')
        if not massless:
            m, J = _inertia(rng)
            c = rng.uniform(-0.2, 0.2, 3)
            r = rng.uniform(-np.pi, np.pi, 3)
            lines += [
                "    <inertial>",
                f'      <origin xyz="{c[0]:.17g} {c[1]:.17g} {c[2]:.17g}" rpy="{r[0]:.17g} {r[1]:.17g} {r[2]:.17g}"/>',
                f'      <mass value="{m:.17g}"/>',
                f'      <inertia ixx="{J[0, 0]:.17g}" ixy="{J[0, 1]:.17g}" ixz="{J[0, 2]:.17g}" iyy="{J[1, 1]:.17g}" '
                f'iyz="{J[1, 2]:.17g}" izz="{J[2, 2]:.17g}"/>',
                "    </inertial>",
            ]
        lines.append("  </link>")
        lines += [
            f'  <joint name="j{tag}_{child}" type="{jtype}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <origin xyz="{xyz[0]:.17g} {xyz[1]:.17g} {xyz[2]:.17g}" rpy="{rpy[0]:.17g} {rpy[1]:.17g} {rpy[2]:.17g}"/>',
        ]
        if jtype != "fixed":
            lines.append(f'    <axis xyz="{axis[0]:.17g} {axis[1]:.17g} {axis[2]:.17g}"/>')
        if jtype in ("revolute", "prismatic"):
            lines.append('    <limit lower="-3.0" upper="3.0" effort="100" velocity="10"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
