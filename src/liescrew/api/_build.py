"""How a :class:`~liescrew.api.robot.Robot` is made: from a parsed URDF (:func:`from_parsed`), the fields its
constructor derives and freezes (:func:`derive`), the check of a body whose inertia is not physical
(:func:`check_indefinite`), a free base's inertia (:func:`base_inertia`), and the constructor's arguments for
pickling (:func:`arguments`). The Robot's constructor, ``from_urdf`` and ``from_urdf_string`` call these; nothing
here imports the Robot class (it is handed in as ``cls``).
"""

from __future__ import annotations

import warnings
from dataclasses import fields
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.codegen import compiled
from liescrew.multibody.checks import vector
from liescrew.multibody.space import FixedSpace, FloatingSpace

Array = NDArray[np.float64]


def frozen(a: ArrayLike, dtype=float) -> np.ndarray:
    """``a`` as a new read-only array."""
    x = np.array(a, dtype=dtype)
    x.setflags(write=False)
    return x


def refuse_mimic_floating(mimic: bool, floating: bool) -> None:
    if mimic and floating:
        raise ValueError("mimic=True and floating=True together are not supported yet")


def derive(robot) -> None:
    """The constructor's work (``Robot.__post_init__``): checks the arrays' shapes and the joints' order, freezes
    every array and mapping, and sets the derived fields (the ancestor topology, the joint constants, the
    coordinate space, the backend, the kernels' cache)."""
    from liescrew.multibody.kinematics import joint_constants

    n = len(robot.joint_names)
    for name, shape in (("parent", (n,)), ("screw", (n, 6)), ("origin", (n, 4, 4)), ("inertia", (n, 6, 6))):
        if np.shape(getattr(robot, name)) != shape:
            raise ValueError(f"Robot.{name} must have shape {shape}, got {np.shape(getattr(robot, name))}")
    par = np.asarray(robot.parent)
    if np.any(par >= np.arange(n)) or np.any(par < -1):
        raise ValueError("Robot.parent must list each joint after its parent (parent[i] < i, -1 = base)")
    anc = np.zeros((n, n), dtype=bool)
    chains: list[list[int]] = []
    for i in range(n):
        p = int(par[i])
        chain = (chains[p] if p >= 0 else []) + [i]
        chains.append(chain)
        anc[chain, i] = True
    deep = np.where(anc, np.arange(n)[None, :], np.where(anc.T, np.arange(n)[:, None], -1))
    g = np.asarray(robot.gravity, dtype=float)
    if g.shape != (3,):
        raise ValueError(f"gravity must have shape (3,), got {g.shape}")
    set_ = object.__setattr__
    set_(robot, "parent", frozen(par, np.int64))
    for name in (
        "screw",
        "origin",
        "inertia",
        "lower",
        "upper",
        "velocity_limit",
        "effort_limit",
        "damping",
        "friction",
    ):
        set_(robot, name, frozen(getattr(robot, name)))
    set_(robot, "gravity", frozen(g))
    if robot.floating:
        Ib = np.zeros((6, 6)) if robot.base_inertia is None else np.asarray(robot.base_inertia, dtype=float)
        if Ib.shape != (6, 6):
            raise ValueError(f"Robot.base_inertia must have shape (6, 6), got {Ib.shape}")
        set_(robot, "base_inertia", frozen(Ib))
    arm = np.zeros(n) if robot.armature is None else np.asarray(robot.armature, dtype=float)
    if arm.shape != (n,):
        raise ValueError(f"Robot.armature must have shape ({n},), got {arm.shape}")
    set_(robot, "armature", frozen(arm))
    set_(robot, "_has_armature", bool(np.any(arm)))
    set_(robot, "ancestor", frozen(anc, bool))
    set_(robot, "ancestors", tuple(frozen(c, np.int64) for c in chains))
    set_(robot, "deeper", frozen(deep, np.int64))
    # every array reachable from a Robot is read-only, and its mappings cannot be changed
    set_(robot, "frames", MappingProxyType({k: (int(b), frozen(H)) for k, (b, H) in dict(robot.frames).items()}))
    set_(
        robot,
        "link_inertias",
        MappingProxyType({k: (float(m), frozen(c), frozen(J)) for k, (m, c, J) in dict(robot.link_inertias).items()}),
    )
    set_(
        robot,
        "urdf_joints",
        tuple(
            MappingProxyType({k: tuple(v) if isinstance(v, list) else v for k, v in dict(j).items()})
            for j in robot.urdf_joints
        ),
    )
    set_(robot, "space", (FloatingSpace if robot.floating else FixedSpace)(robot.joint_names, robot.lower, robot.upper))
    constants = joint_constants(robot)
    for a in constants:
        if isinstance(a, np.ndarray):
            a.setflags(write=False)
    set_(robot, "constants", constants)
    set_(robot, "backend", compiled.check_backend(robot.backend) if robot.backend else compiled.default_backend())
    set_(robot, "_compiled", compiled.Compiled())


def arguments(robot) -> dict:
    """The constructor's arguments of ``robot`` (its read-only mappings as plain ones), for pickling."""
    kw = {f.name: getattr(robot, f.name) for f in fields(robot) if f.init}
    kw["frames"], kw["link_inertias"] = dict(kw["frames"]), dict(kw["link_inertias"])
    kw["urdf_joints"] = tuple(dict(j) for j in kw["urdf_joints"])
    return kw


def from_parsed(cls, p, gravity: ArrayLike, floating: bool, backend: str, mimic: bool):
    """A ``cls`` from the loader's :class:`liescrew.multibody.urdf.Parsed` ``p`` (its mimic robot with
    ``mimic``); a body with a non-physical inertia is judged by :func:`check_indefinite`."""
    extra = {}
    if floating:
        extra = dict(floating=True, base_inertia=base_inertia(p.frames, p.link_inertias), base_joint=p.floating_joint)
    robot = cls(
        **extra,
        name=p.name,
        joint_names=p.joint_names,
        joint_types=p.joint_types,
        body_names=p.body_names,
        parent=p.parent,
        screw=p.screw,
        origin=p.origin,
        inertia=p.inertia,
        gravity=vector(gravity, (3,), "gravity"),
        lower=p.lower,
        upper=p.upper,
        velocity_limit=p.velocity_limit,
        effort_limit=p.effort_limit,
        damping=p.damping,
        friction=p.friction,
        root=p.root,
        urdf_path=p.path,
        mimic_joints=p.mimic_joints,
        frames=p.frames,
        link_inertias=p.link_inertias,
        urdf_joints=p.joints,
        backend=backend,
    )
    if p.indefinite:
        check_indefinite(robot, p.indefinite, p.path or p.name)
    return mimicking(robot) if mimic else robot


def mimicking(robot):
    """``robot`` in its independent coordinates when it has ``<mimic>`` joints: ``Robot._mimic_robot``, which
    :mod:`liescrew.api.mimic` registers (it builds on Robot, so Robot does not import it)."""
    if not robot.mimic_joints:
        return robot
    if type(robot)._mimic_robot is None:
        raise RuntimeError("liescrew.api.mimic is not imported")  # `import liescrew` imports it
    return type(robot)._mimic_robot(robot)


def check_indefinite(robot, bodies, where: str) -> None:
    """A moving body with a non-PSD inertia is refused if ``M(q)`` has a negative eigenvalue (beyond 1e-9 of
    ``max|M|``) at ``q = 0`` or at 32 random in-limit configurations (seed 0); else it loads with a
    :class:`URDFWarning` (pointing at the caller of ``Robot.from_urdf``)."""
    from liescrew.errors import URDFError, URDFWarning

    rng = np.random.default_rng(0)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = np.concatenate([np.zeros((1, robot.dof)), rng.uniform(lo, hi, size=(32, robot.dof))])
    M = robot.mass_matrix(q)
    # negative beyond rounding (a zero eigenvalue is a joint that moves no mass: forward dynamics names it)
    low = np.linalg.eigvalsh(M)[:, 0] / np.maximum(np.abs(M).max(axis=(1, 2)), 1e-300)
    msgs = "; ".join(m for _, m in bodies)
    if np.any(low < -1e-9):
        k = int(np.argmin(low))
        raise URDFError(f"{where}: {msgs}, and M(q) is indefinite at q = {np.round(q[k], 4).tolist()}")
    warnings.warn(
        f"{where}: {msgs}; M(q) has no negative eigenvalue at q = 0 and 32 random configurations, "
        "so the robot loads (strict=True refuses it)",
        URDFWarning,
        stacklevel=4,
    )


def base_inertia(frames: dict, link_inertias: dict) -> Array:
    """The free base's 6x6 inertia in the root link's frame: every link welded to it (``frames[link]`` of body
    ``-1``), moved there as ``Ad_{H_root^link}ᵀ I^link Ad_{H_root^link}``."""
    from liescrew.lie import inertia as spatial_inertia
    from liescrew.lie import se3

    I = np.zeros((6, 6))
    for link, (body, H) in frames.items():
        if body < 0 and link in link_inertias:
            m, c, J = link_inertias[link]
            I = I + spatial_inertia.transform(spatial_inertia.spatial(m, c, J), se3.inv(H))
    return I
