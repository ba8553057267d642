"""URDF → :class:`~liescrew.model.Robot`. The only module that imports yourdfpy.

The file is first read strictly with the standard library's XML parser (yourdfpy's parser silently recovers
from malformed XML and fills a missing ``ixx``/``iyy``/``izz`` with 1.0): the raw attributes are checked here,
then yourdfpy parses the same text for the joint and inertial data. Meshes are never loaded.
"""

from __future__ import annotations

import io
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import yourdfpy

from . import inertia as spatial_inertia
from . import se3
from .errors import URDFError

SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")
_INERTIA_ATTRS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class ParsedURDF:
    """What the loader hands to :class:`~liescrew.model.Robot` (plain arrays, depth-first joint order)."""

    name: str
    path: str | None
    root: str
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    body_names: tuple[str, ...]  # child link of each moving joint
    parent: np.ndarray  # (n,) parent body index, -1 = fixed base
    screw: np.ndarray  # (n, 6) joint screw (ω, v) in the joint's (child) frame, unit axis
    origin: np.ndarray  # (n, 4, 4) H_child^parent(0): joint frame seen from the parent body frame
    inertia: np.ndarray  # (n, 6, 6) body inertia in its own frame, fixed children merged
    lower: np.ndarray  # (n,) position limits (nan if none)
    upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    damping: np.ndarray  # (n,) viscous coefficient from <dynamics damping>, 0 if absent
    friction: np.ndarray  # (n,) Coulomb coefficient from <dynamics friction>, 0 if absent
    frames: dict[str, tuple[int, np.ndarray]]  # every link: (body index or -1, H_link^body)
    mimic_joints: tuple[str, ...]  # joints with <mimic>, treated as independent coordinates
    link_inertias: dict[str, tuple[float, np.ndarray, np.ndarray]]  # link: (mass, com, rot. inertia at com)
    joints: tuple[dict, ...]  # every URDF joint (fixed ones too), depth-first: name, type, parent, child, …
    floating_joint: str | None = None  # a root `floating` joint from a `world` link, loaded as the free base


def _fail(path: str, what: str) -> URDFError:
    return URDFError(f"{path}: {what}")


def _float(path: str, el: ET.Element, attr: str, where: str) -> float:
    text = el.get(attr)
    if text is None:
        raise _fail(path, f"{where} is missing its '{attr}' attribute")
    try:
        return float(text)
    except ValueError:
        raise _fail(path, f"{where} has a non-numeric {attr}={text!r}") from None


def _check_raw(path: str, root: ET.Element) -> None:
    """Checks the raw XML that yourdfpy would silently default."""
    seen: set[str] = set()
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise _fail(path, "a <link> has no name")
        if name in seen:
            raise _fail(path, f"link '{name}' is defined twice")
        seen.add(name)
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        if mass is None:
            raise _fail(path, f"link '{name}': <inertial> has no <mass>")
        m = _float(path, mass, "value", f"link '{name}': <mass>")
        if not np.isfinite(m) or m < 0.0:
            raise _fail(path, f"link '{name}' has a negative or non-finite mass {m}")
        tensor = inertial.find("inertia")
        if tensor is None:
            raise _fail(path, f"link '{name}': <inertial> has no <inertia>")
        for attr in _INERTIA_ATTRS:
            _float(path, tensor, attr, f"link '{name}': <inertia>")
    joints: set[str] = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        if not name:
            raise _fail(path, "a <joint> has no name")
        if name in joints:
            raise _fail(path, f"joint '{name}' is defined twice")
        joints.add(name)
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is None or not el.get("link"):
                raise _fail(path, f"joint '{name}' has no <{tag} link=...>")
        if joint.get("type") is None:
            raise _fail(path, f"joint '{name}' has no type")


def _read(path: str) -> tuple[yourdfpy.URDF, str]:
    if not os.path.isfile(path):
        raise FileNotFoundError(f"URDF file not found: {path}")
    try:
        tree = ET.parse(path)
    except ET.ParseError as e:
        raise _fail(path, f"malformed XML: {e}") from None
    root = tree.getroot()
    if root.tag != "robot":
        raise _fail(path, f"the root element is <{root.tag}>, expected <robot>")
    _check_raw(path, root)
    name = root.get("name") or os.path.splitext(os.path.basename(path))[0]
    root.set("name", name)  # a nameless <robot> is named after its file
    data = ET.tostring(root)
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(data), load_meshes=False, build_scene_graph=False, load_collision_meshes=False
        )
    except Exception as e:  # yourdfpy raises many kinds; name the file instead of a deep traceback
        raise _fail(path, f"could not be parsed ({type(e).__name__}: {e})") from None
    return urdf, name


def _link_inertia(path: str, link) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass, com, rotational inertia at com in link axes, 6x6 inertia in the link frame)."""
    inert = link.inertial
    if inert is None:
        return 0.0, np.zeros(3), np.zeros((3, 3)), np.zeros((6, 6))
    H = np.eye(4) if inert.origin is None else np.asarray(inert.origin, dtype=float)
    J = np.asarray(inert.inertia, dtype=float)
    m = float(inert.mass)
    scale = max(1.0, float(np.abs(J).max()))
    if np.linalg.eigvalsh(0.5 * (J + J.T)).min() < -1e-12 * scale:
        raise _fail(path, f"link '{link.name}' has a rotational inertia that is not positive semidefinite")
    R, c = H[:3, :3], H[:3, 3]
    J_link = R @ J @ R.T
    return m, c.copy(), J_link, spatial_inertia.spatial(m, c, J_link)


def _free_root(path: str, links: dict, joints: list, floating: bool) -> tuple[list, str | None]:
    """A `floating` joint whose parent is the root link (e.g. `world`) is the free base of a floating robot:
    with ``floating=True`` the joint and that root link are dropped (the joint's child becomes the root and
    :class:`~liescrew.model.Robot` makes it the free body); without it, a clear error."""
    free = [j for j in joints if j.type == "floating"]
    if not free:
        return joints, None
    children = {j.child for j in joints}
    j = free[0]
    at_root = len(free) == 1 and j.parent not in children and sum(k.parent == j.parent for k in joints) == 1
    if not at_root:
        raise _fail(path, f"joint '{j.name}' is a floating joint inside the tree (only a floating joint from "
                          f"the root link, e.g. 'world', is supported, and it becomes the free base)")
    if not floating:
        raise _fail(path, f"joint '{j.name}' is a floating joint from the root link '{j.parent}': load the robot "
                          f"with floating=True (CLI: --floating) to make '{j.child}' its free base")
    del links[j.parent]
    return [k for k in joints if k is not j], j.name


def load(path: str | os.PathLike, floating: bool = False) -> ParsedURDF:
    """Parses and checks a URDF file. Raises ``FileNotFoundError`` or :class:`URDFError`.

    ``floating``: the caller makes the root link a free body; a root ``floating`` joint from a ``world`` link is
    then accepted and dropped (its child is the root), see :func:`_free_root`."""
    path = os.fspath(path)
    urdf, name = _read(path)
    robot = urdf.robot
    links = {l.name: l for l in robot.links}
    joints, floating_joint = _free_root(path, links, list(robot.joints), floating)
    # --- the tree: every joint's links exist, one parent per link, one root, no loop
    parent_joint: dict[str, object] = {}
    children: dict[str, list] = {l: [] for l in links}
    for j in joints:
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                raise _fail(path, f"joint '{j.name}' names {role} link '{link}', which does not exist")
        if j.child in parent_joint:
            other = parent_joint[j.child].name
            raise _fail(path, f"link '{j.child}' is the child of joints '{other}' and '{j.name}' (a loop)")
        if j.type not in SUPPORTED:
            raise _fail(
                path, f"joint '{j.name}' has unsupported type '{j.type}' (supported: {', '.join(SUPPORTED)})"
            )
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [l for l in links if l not in parent_joint]
    if not links:
        raise _fail(path, "the robot has no links")
    if len(roots) > 1:
        raise _fail(path, f"more than one root link: {', '.join(roots)}")
    if not roots:
        raise _fail(path, f"no root link: the joints form a loop through '{joints[0].child}'")
    root = roots[0]
    # --- depth-first walk; fixed joints fold their child into the body it is welded to
    names, types, bodies, parents, screws, origins, inertias = [], [], [], [], [], [], []
    lower, upper, vel, eff, damp, fric = [], [], [], [], [], []
    frames: dict[str, tuple[int, np.ndarray]] = {root: (-1, np.eye(4))}
    link_inertias = {}
    mimic = []

    def add_inertia(link_name: str) -> None:
        m, c, J, I_link = _link_inertia(path, links[link_name])
        link_inertias[link_name] = (m, c, J)
        body, H = frames[link_name]
        if body >= 0:  # I^body = Ad_{H_body^link}ᵀ I^link Ad_{H_body^link}
            inertias[body] = inertias[body] + spatial_inertia.transform(I_link, se3.inv(H))

    add_inertia(root)
    # depth-first order of the joints, a link's children in the order of their joint names: urdfdom keeps
    # joints in a name-sorted map, so this is Pinocchio's order too (no recursion: deep chains are fine)
    for kids in children.values():
        kids.sort(key=lambda j: j.name)
    order: list = []
    stack = list(reversed(children[root]))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j.child]))
    if len(order) != len(joints):
        loose = sorted(set(links) - {root} - {j.child for j in order})
        raise _fail(path, f"links {', '.join(loose)} are not connected to the root '{root}' (a loop)")
    records = []
    for j in order:
        lim, dyn = j.limit, j.dynamics
        axis = None if j.type == "fixed" else (np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, float))
        records.append({
            "name": j.name, "type": j.type, "parent": j.parent, "child": j.child,
            "axis": None if axis is None else (axis / max(float(np.linalg.norm(axis)), 1e-300)).tolist(),
            "lower": None if lim is None or lim.lower is None or j.type == "continuous" else float(lim.lower),
            "upper": None if lim is None or lim.upper is None or j.type == "continuous" else float(lim.upper),
            "velocity": None if lim is None or lim.velocity is None else float(lim.velocity),
            "effort": None if lim is None or lim.effort is None else float(lim.effort),
            "damping": float(dyn.damping) if dyn is not None and dyn.damping is not None else 0.0,
            "friction": float(dyn.friction) if dyn is not None and dyn.friction is not None else 0.0,
            "mimic": j.mimic is not None,
        })
        body, H_parent = frames[j.parent]
        X = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        H = H_parent @ X  # joint frame seen from the parent body frame
        if j.type == "fixed":
            frames[j.child] = (body, H)
        else:
            axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
            norm = float(np.linalg.norm(axis))
            if not np.isfinite(norm) or norm < 1e-12:
                raise _fail(path, f"joint '{j.name}' has a zero axis")
            a = axis / norm
            s = np.concatenate([a, np.zeros(3)]) if j.type != "prismatic" else np.concatenate([np.zeros(3), a])
            names.append(j.name)
            types.append(j.type)
            bodies.append(j.child)
            parents.append(body)
            screws.append(s)
            origins.append(H)
            inertias.append(np.zeros((6, 6)))
            lim = j.limit
            bounded = j.type != "continuous" and lim is not None
            lower.append(float(lim.lower) if bounded and lim.lower is not None else np.nan)
            upper.append(float(lim.upper) if bounded and lim.upper is not None else np.nan)
            vel.append(float(lim.velocity) if lim is not None and lim.velocity is not None else np.nan)
            eff.append(float(lim.effort) if lim is not None and lim.effort is not None else np.nan)
            dyn = j.dynamics
            damp.append(float(dyn.damping) if dyn is not None and dyn.damping is not None else 0.0)
            fric.append(float(dyn.friction) if dyn is not None and dyn.friction is not None else 0.0)
            if j.mimic is not None:
                mimic.append(j.name)
            frames[j.child] = (len(names) - 1, np.eye(4))
        add_inertia(j.child)
    n = len(names)

    def arr(x, shape):
        a = np.array(x, dtype=float).reshape(shape)
        a.setflags(write=False)
        return a

    par = np.array(parents, dtype=np.int64).reshape(n)
    par.setflags(write=False)
    return ParsedURDF(
        name=name,
        path=os.path.abspath(path),
        root=root,
        joint_names=tuple(names),
        joint_types=tuple(types),
        body_names=tuple(bodies),
        parent=par,
        screw=arr(screws, (n, 6)),
        origin=arr(origins, (n, 4, 4)),
        inertia=arr(inertias, (n, 6, 6)),
        lower=arr(lower, (n,)),
        upper=arr(upper, (n,)),
        velocity_limit=arr(vel, (n,)),
        effort_limit=arr(eff, (n,)),
        damping=arr(damp, (n,)),
        friction=arr(fric, (n,)),
        frames=frames,
        mimic_joints=tuple(mimic),
        link_inertias=link_inertias,
        joints=tuple(records),
        floating_joint=floating_joint,
    )
