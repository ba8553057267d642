"""URDF → :class:`~liescrew.api.robot.Robot`. The only module that imports yourdfpy.

The file is first read strictly with the standard library's XML parser (yourdfpy's parser silently recovers
from malformed XML and fills a missing ``ixx``/``iyy``/``izz`` with 1.0): the raw attributes are checked here,
then the incomplete forms liescrew accepts are completed in the tree (:func:`_xml`, :func:`_complete`: what they
mean is decided there, once), and yourdfpy parses the same tree for the joint and inertial data. Meshes are never
loaded.
"""

from __future__ import annotations

import io
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from liescrew.errors import URDFError, URDFWarning
from liescrew.lie import consistency, se3
from liescrew.lie import inertia as spatial_inertia


def _import_yourdfpy():
    """yourdfpy, without paying for trimesh's import where nothing has imported it yet.

    ``yourdfpy.urdf`` imports trimesh at its top (a slow import, most of it scipy.optimize and networkx; the
    figures are in benchmarks/FIRST_USE.md) for meshes and scene graphs, which liescrew never builds. While
    yourdfpy is imported, ``trimesh`` is a stand-in (:class:`_TrimeshOnDemand`) whose submodules are trimesh's
    own (``trimesh.transformations`` is loaded for real); afterwards yourdfpy's name ``trimesh`` imports the real
    package at its first use, and ``import trimesh`` anywhere gets the real one. Should the stand-in not do,
    yourdfpy is imported plainly."""
    import importlib.util
    import sys

    if "yourdfpy" in sys.modules or "trimesh" in sys.modules:
        import yourdfpy

        return yourdfpy
    spec = importlib.util.find_spec("trimesh")
    if spec is None or not spec.submodule_search_locations:
        import yourdfpy

        return yourdfpy
    stand_in = _TrimeshOnDemand(spec)
    sys.modules["trimesh"] = stand_in
    try:
        import yourdfpy
    except Exception:  # noqa: BLE001  (a yourdfpy that needs more of trimesh at import: the plain way)
        for m in [m for m in sys.modules if m.split(".")[0] in ("yourdfpy", "trimesh")]:
            del sys.modules[m]
        import yourdfpy
    finally:
        stand_in._importing = False
        if sys.modules.get("trimesh") is stand_in:
            del sys.modules["trimesh"]  # trimesh's submodules stay, as the real package would load them
    return yourdfpy


class _TrimeshOnDemand(type(np)):
    """``trimesh`` while yourdfpy is imported: a package with trimesh's path (its submodules load as
    themselves), whose other names are the real trimesh's, imported at their first use. While yourdfpy's
    module runs, a capitalised name (a class in an annotation, ``geom: trimesh.Trimesh``) is a placeholder."""

    def __init__(self, spec) -> None:
        super().__init__("trimesh")
        self.__path__ = list(spec.submodule_search_locations)
        self._importing = True

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        if self.__dict__.get("_importing") and name[:1].isupper():
            return type(name, (), {"__module__": "trimesh"})
        import importlib

        return getattr(importlib.import_module("trimesh"), name)


yourdfpy = _import_yourdfpy()

SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")
_INERTIA_ATTRS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class ParsedURDF:
    """What the loader hands to :class:`~liescrew.api.robot.Robot` (plain arrays, depth-first joint order)."""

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
    indefinite: tuple[tuple[str, str], ...] = ()  # moving bodies whose merged inertia is not PSD: (body, message)


def _fail(path: str, what: str) -> URDFError:
    return URDFError(f"{path}: {what}")


def _numbers(
    path: str, el: ET.Element, attr: str, where: str, count: int = 1, required: bool = True
) -> np.ndarray | None:
    """The ``count`` finite numbers of an attribute, or a :class:`URDFError` naming file, element and attribute."""
    text = el.get(attr)
    if text is None:
        if required:
            raise _fail(path, f"{where} is missing its '{attr}' attribute")
        return None
    parts = text.split()
    try:
        values = np.array([float(x) for x in parts], dtype=float)
    except ValueError:
        raise _fail(path, f"{where} has a non-numeric {attr}={text!r}") from None
    if values.size != count:
        want = "one number" if count == 1 else f"{count} numbers"
        raise _fail(path, f"{where} has {attr}={text!r}: expected {want}, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise _fail(path, f"{where} has a non-finite {attr}={text!r}")
    return values


def _float(path: str, el: ET.Element, attr: str, where: str) -> float:
    return float(_numbers(path, el, attr, where)[0])


def _check_origin(path: str, parent: ET.Element, where: str) -> None:
    origin = parent.find("origin")
    if origin is not None:
        for attr in ("xyz", "rpy"):
            _numbers(path, origin, attr, f"{where} <origin>", 3, required=False)


def _check_raw(path: str, root: ET.Element) -> None:
    """Checks the raw XML that yourdfpy would silently default or parse into NaN: names, and every number that
    enters the dynamics (origins, axes, masses, inertias, limits, damping, friction, mimic)."""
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
        _check_origin(path, inertial, f"link '{name}': <inertial>")
        mass = inertial.find("mass")
        if mass is not None:  # an <inertial> without <mass> or <inertia>: see _complete
            m = _float(path, mass, "value", f"link '{name}': <mass>")
            if m < 0.0:
                raise _fail(path, f"link '{name}' has a negative mass {m}")
        tensor = inertial.find("inertia")
        if tensor is not None:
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
        kind = joint.get("type")
        if kind is None:
            raise _fail(path, f"joint '{name}' has no type")
        where = f"joint '{name}'"
        _check_origin(path, joint, where)
        axis = joint.find("axis")
        if axis is not None:
            _numbers(path, axis, "xyz", f"{where} <axis>", 3, required=False)
        limit = joint.find("limit")
        if limit is not None:
            lo, hi = (_numbers(path, limit, a, f"{where} <limit>", required=False) for a in ("lower", "upper"))
            for attr in ("effort", "velocity"):
                _numbers(path, limit, attr, f"{where} <limit>", required=False)
            if kind in ("revolute", "prismatic") and lo is not None and hi is not None and lo[0] > hi[0]:
                raise _fail(path, f"{where} <limit> has lower={lo[0]:g} above upper={hi[0]:g}")
        dynamics = joint.find("dynamics")
        if dynamics is not None:
            for attr in ("damping", "friction"):
                x = _numbers(path, dynamics, attr, f"{where} <dynamics>", required=False)
                if x is not None and x[0] < 0.0:
                    raise _fail(
                        path,
                        f"{where} <dynamics> has a negative {attr}={x[0]:g} (a coefficient "
                        "that adds energy; it must be ≥ 0)",
                    )
        mimic = joint.find("mimic")
        if mimic is not None:
            if not mimic.get("joint"):
                raise _fail(path, f"{where} <mimic> has no joint=... attribute")
            for attr in ("multiplier", "offset"):
                _numbers(path, mimic, attr, f"{where} <mimic>", required=False)


_XACRO_HOWTO = (
    'expand it to a URDF first: `pip install xacro` (or liescrew\'s extra, from its checkout: pip install -e ".[xacro]"), '
    "then `xacro {f} > {stem}.urdf`, or load it directly with xacro installed"
)


def _is_xacro(root: ET.Element) -> bool:
    return any(el.tag.startswith("{") and "xacro" in el.tag.split("}")[0] for el in root.iter())


def _expand_xacro(path: str) -> str:
    try:
        import xacro
    except ImportError:
        stem = os.path.splitext(os.path.basename(path))[0]
        raise _fail(path, "is a xacro file (macros, not a URDF): " + _XACRO_HOWTO.format(f=path, stem=stem)) from None
    try:
        return xacro.process_file(path).toxml()
    except Exception as e:  # xacro raises its own kinds: name the file
        raise _fail(path, f"xacro could not expand it ({type(e).__name__}: {e})") from None


def _read(path: str, strict: bool = False) -> tuple[yourdfpy.URDF, str, list[str]]:
    if not os.path.isfile(path):
        if os.path.isdir(path):
            raise URDFError(f"{path}: is a folder, not a URDF file")
        if isinstance(path, str) and path.lstrip().startswith("<"):
            raise URDFError(
                f"this looks like URDF text, not a file path ({path.lstrip()[:40]!r}…): use Robot.from_urdf_string(xml)"
            )
        raise FileNotFoundError(f"URDF file not found: {path}")
    stem = os.path.splitext(os.path.basename(path))[0]
    if path.endswith(".xacro"):
        return _parse(_expand_xacro(path), path, stem, path, strict=strict)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise _fail(path, f"cannot be read ({e.strerror})") from None
    return _parse(data, path, stem, path, strict=strict)


def _parse(
    data: str | bytes, label: str, default_name: str, xacro_path: str | None = None, strict: bool = False
) -> tuple[yourdfpy.URDF, str, list[str]]:
    """Strict XML parse, raw checks, the accepted incomplete forms completed (:func:`_complete`), then yourdfpy
    on the same text. ``label`` names the source in errors. Returns ``(urdf, name, warnings)``: the messages of
    the :class:`URDFWarning` s that the caller gives once the robot is built (a refused file does not warn)."""
    root, notes = _xml(data, label, strict)
    if _is_xacro(root):
        if xacro_path is None:
            raise _fail(label, "uses xacro macros (not a URDF): " + _XACRO_HOWTO.format(f="file.xacro", stem="file"))
        return _parse(_expand_xacro(xacro_path), label, default_name, strict=strict)
    if root.tag != "robot":
        raise _fail(label, f"the root element is <{root.tag}>, expected <robot>")
    _check_raw(label, root)
    notes += _complete(label, root, strict)
    name = root.get("name") or default_name
    root.set("name", name)  # a nameless <robot> is named after its file
    data = ET.tostring(root)
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(data), load_meshes=False, build_scene_graph=False, load_collision_meshes=False
        )
    except Exception as e:  # yourdfpy raises many kinds; name the file instead of a deep traceback
        raise _fail(label, f"could not be parsed ({type(e).__name__}: {e})") from None
    return urdf, name, notes


# ------------------------------------------------------------------ XML namespace prefixes nobody declared
# Drake's URDFs write `drake:` elements and attributes (<drake:collision_filter_group>, drake:declare_convex, …),
# often without declaring the prefix; urdfdom (Pinocchio's parser) does not process namespaces and ignores them.
# Such a prefix is bound to UNDECLARED + prefix; like every element of another namespace, they are then ignored.
UNDECLARED = "urn:liescrew:undeclared-prefix:"
KNOWN_NAMESPACES = {"drake": "http://drake.mit.edu", "xacro": "http://www.ros.org/wiki/xacro"}


@dataclass
class _Prefix:
    """A namespace prefix used where no ``xmlns:prefix`` is in scope: where first, and how often."""

    name: str
    first: str  # the first element or attribute using it, as written
    line: int
    elements: int = 0
    attributes: int = 0

    def declaration(self) -> str:
        return f'xmlns:{self.name}="{KNOWN_NAMESPACES.get(self.name, "<any URI>")}"'

    def where(self) -> str:
        counts = [
            f"{k} {w}{'s' if k != 1 else ''}"
            for k, w in ((self.elements, "element"), (self.attributes, "attribute"))
            if k
        ]
        return f"{' and '.join(counts)}, first {self.first} at line {self.line}"


def _undeclared(data: bytes) -> tuple[list[_Prefix], int] | str:
    """The prefixes ``data`` uses without declaring them (a scan without namespace processing, each element's
    declarations in scope for it and its descendants) and the byte offset just after the root element's name;
    or, if the text is malformed in another way too, the parser's message for that (line and column)."""
    from xml.parsers import expat

    parser = expat.ParserCreate()
    scopes: list[frozenset[str]] = [frozenset({"xml", "xmlns"})]
    found: dict[str, _Prefix] = {}
    root_end: list[int] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        declared = scopes[-1] | {a[6:] for a in attrs if a.startswith("xmlns:")}
        scopes.append(declared)
        if not root_end:
            at = parser.CurrentByteIndex + 1
            name = tag.encode()
            root_end.append(at + len(name) if data[at : at + len(name)] == name else -1)
        for written, is_element in [(tag, True)] + [(a, False) for a in attrs]:
            prefix, colon, _ = written.partition(":")
            if colon and prefix not in declared:
                first = f"<{written}>" if is_element else f"{written}=... on <{tag}>"
                p = found.setdefault(prefix, _Prefix(prefix, first, parser.CurrentLineNumber))
                p.elements += is_element
                p.attributes += not is_element

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: scopes.pop()
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        return str(e)
    if not found or not root_end:
        return "unbound prefix"
    return list(found.values()), root_end[0]  # -1: the root's name is not where UTF-8 puts it (UTF-16 text)


def _xml(data: str | bytes, label: str, strict: bool) -> tuple[ET.Element, list[str]]:
    """The XML tree of ``data`` and the warnings of reading it. A namespace prefix used without its ``xmlns:``
    declaration is bound to a placeholder namespace (:data:`UNDECLARED`), so its elements and attributes are
    ignored, with one warning naming the prefixes; ``strict=True`` refuses the file naming the declaration to add.
    Anything else malformed is refused with the parser's message (line and column)."""
    try:
        return ET.fromstring(data), []
    except ET.ParseError as e:
        error = e
    from xml.parsers import expat

    raw = data.encode() if isinstance(data, str) else data
    unbound = error.code == expat.errors.codes[expat.errors.XML_ERROR_UNBOUND_PREFIX]
    scan = _undeclared(raw) if unbound else str(error)
    if isinstance(scan, str):
        raise _fail(label, f"malformed XML: {scan}") from None
    prefixes, at = scan
    plural = len(prefixes) > 1
    named = f"prefix{'es' if plural else ''} " + ", ".join(f"'{p.name}:' (on {p.where()})" for p in prefixes)
    declare = " ".join(p.declaration() for p in prefixes)
    if strict or at < 0:
        them = "them" if plural else "it"
        why = (
            "strict=True refuses an undeclared prefix; without it, the prefixed elements and attributes are ignored "
            "with a warning"
            if strict
            else "this text's encoding is not one liescrew can add the declaration to"
        )
        raise _fail(
            label,
            f"uses the XML namespace {named} without declaring {them}: declare {them} on the root element, "
            f"<robot {declare} ...> ({why})",
        )
    binding = "".join(f' xmlns:{p.name}="{UNDECLARED}{p.name}"' for p in prefixes).encode()
    fixed = raw[:at] + binding + raw[at:]
    try:
        root = ET.fromstring(fixed.decode() if isinstance(data, str) else fixed)
    except ET.ParseError as e:
        raise _fail(label, f"malformed XML: {e}") from None
    return root, [
        f"{label}: undeclared XML namespace {named}: bound to a placeholder namespace, so these elements and "
        f"attributes are ignored (as Pinocchio's parser ignores them); declare {declare} on <robot> to silence "
        "this (strict=True refuses the file)"
    ]


# ------------------------------------------------------------------ what incomplete URDFs mean
def _named(kind: str, names: list[str]) -> str:
    """``link 'a'`` or ``links 'a', 'b'``."""
    return f"{kind}{'s' if len(names) > 1 else ''} " + ", ".join(f"'{n}'" for n in names)


# each form _complete accepts: (what has it, what it is, what it is read as, what strict=True asks to write)
_FORMS = {
    "point mass": (
        "link",
        "an <inertial> without <inertia>",
        "loaded as a point mass (its <mass> at the <inertial> origin, zero rotational inertia), as Pinocchio reads it",
        "write the <inertia> (six zeros for a point mass)",
    ),
    "no mass": (
        "link",
        "an <inertial> without <mass>",
        "loaded as massless (its <inertia> and <origin> ignored), as Pinocchio reads it",
        'write the <mass value="...">, or remove the <inertial> of a massless link',
    ),
    "placeholder limits": (
        "joint",
        'the placeholder limits <limit lower="0" upper="0">',
        "read as no position limit, as if lower and upper were not written (see docs/urdf.md)",
        'write the real limits (a revolute joint that turns freely is type="continuous", one that never moves "fixed")',
    ),
}


def _complete(label: str, root: ET.Element, strict: bool) -> list[str]:
    """Rewrites, in place, the incomplete forms liescrew accepts into what they mean, and returns one warning per
    form naming every link or joint that has it (``strict=True`` refuses the first form found instead):

    - an ``<inertial>`` with a ``<mass>`` but no ``<inertia>``: a point mass at the ``<inertial>`` origin (zero
      rotational inertia), as Pinocchio (urdfdom) reads it — a zero ``<inertia>`` is added;
    - an ``<inertial>`` without ``<mass>``: a massless link (its ``<inertia>`` and ``<origin>`` ignored), as
      Pinocchio reads it — the ``<inertial>`` is removed;
    - ``<limit lower="0" upper="0">`` on a revolute or prismatic joint: the placeholder the URDF's required
      ``<limit>`` leaves when the joint has no position limit (the values are the spec's defaults) — read as no
      position limit (``lower``/``upper`` removed, as when neither is written), so every consumer of the model
      (simulation, sampling, ``info``) sees a joint without limits.

    The raw numbers were checked by :func:`_check_raw` first."""
    point, massless, placeholder = [], [], []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        if inertial.find("mass") is None:
            massless.append(link.get("name"))
            link.remove(inertial)
        elif inertial.find("inertia") is None:
            point.append(link.get("name"))
            ET.SubElement(inertial, "inertia", {a: "0" for a in _INERTIA_ATTRS})
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            lo, hi = limit.get("lower"), limit.get("upper")
            if lo is not None and hi is not None and float(lo) == 0.0 == float(hi):
                placeholder.append(joint.get("name"))
                del limit.attrib["lower"], limit.attrib["upper"]
    found = {"point mass": point, "no mass": massless, "placeholder limits": placeholder}
    notes = []
    for form, names in found.items():
        if not names:
            continue
        kind, what, meaning, fix = _FORMS[form]
        has = f"{_named(kind, names)} {'have' if len(names) > 1 else 'has'} {what}"
        if strict:
            raise _fail(label, f"{has}: {fix} (strict=True refuses it)")
        notes.append(f"{label}: {has}: {meaning}; strict=True refuses it")
    return notes


# A rotation entry this close to 0 or ±1 is taken as exactly that: rpy="1.5707963267948966 0 0" (π/2 to double
# precision) has cos = 6.1e-17, a rounding of 0, and exact zeros remove whole terms from the generated code.
SNAP = 4 * np.finfo(float).eps


def _pose(origin) -> np.ndarray:
    """A URDF ``<origin>`` as a 4x4 pose (identity if absent), rotation entries within :data:`SNAP` of 0 or ±1
    made exact (changes of at most 9e-16, the rounding of the angles themselves)."""
    H = np.eye(4) if origin is None else np.array(origin, dtype=float)
    R = H[:3, :3]
    R[np.abs(R) < SNAP] = 0.0
    one = np.abs(np.abs(R) - 1.0) < SNAP
    R[one] = np.sign(R[one])
    return H


def _link_inertia(path: str, link) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass, com, rotational inertia at com in link axes, 6x6 inertia in the link frame)."""
    inert = link.inertial
    if inert is None:
        return 0.0, np.zeros(3), np.zeros((3, 3)), np.zeros((6, 6))
    H = _pose(inert.origin)
    J = np.asarray(inert.inertia, dtype=float)
    m = float(inert.mass)
    R, c = H[:3, :3], H[:3, 3]
    J_link = R @ J @ R.T
    return m, c.copy(), J_link, spatial_inertia.spatial(m, c, J_link)


def _free_root(path: str, links: dict, joints: list, floating: bool) -> tuple[list, str | None]:
    """A `floating` joint whose parent is the root link (e.g. `world`) is the free base of a floating robot:
    with ``floating=True`` the joint and that root link are dropped (the joint's child becomes the root and
    :class:`~liescrew.api.robot.Robot` makes it the free body); without it, a clear error."""
    free = [j for j in joints if j.type == "floating"]
    if not free:
        return joints, None
    children = {j.child for j in joints}
    j = free[0]
    at_root = len(free) == 1 and j.parent not in children and sum(k.parent == j.parent for k in joints) == 1
    if not at_root:
        raise _fail(
            path,
            f"joint '{j.name}' is a floating joint inside the tree (only a floating joint from "
            f"the root link, e.g. 'world', is supported, and it becomes the free base)",
        )
    if not floating:
        raise _fail(
            path,
            f"joint '{j.name}' is a floating joint from the root link '{j.parent}': load the robot "
            f"with floating=True (CLI: --floating) to make '{j.child}' its free base",
        )
    del links[j.parent]
    return [k for k in joints if k is not j], j.name


def inertia_defects(mass: float, J: np.ndarray) -> tuple[list[str], bool]:
    """What is physically impossible about a body's mass and rotational inertia ``J`` (at the centre of mass):
    ``(messages, not_psd)``, by the one test of :mod:`liescrew.lie.consistency`."""
    found = consistency.defects(mass, J)
    return [msg for _, msg in found], any(kind == "psd" for kind, _ in found)


def load(path: str | os.PathLike, strict: bool = False, floating: bool = False) -> ParsedURDF:
    """Parses and checks a URDF file (a ``.xacro`` file is expanded when the ``xacro`` package is installed).

    Raises ``FileNotFoundError`` or :class:`URDFError`. Physically impossible inertias (see
    :func:`inertia_defects`) give a :class:`URDFWarning` naming the link and its numbers and are used as
    written — except a non-PSD inertia on a body that moves, which is an error. The incomplete forms other
    tools write and Pinocchio reads — XML namespace prefixes without their declaration (:func:`_xml`), an
    ``<inertial>`` without ``<inertia>`` or ``<mass>``, placeholder limits ``[0, 0]`` (:func:`_complete`) — load
    with one :class:`URDFWarning` per form, given once the robot is built. ``strict=True`` makes every such
    warning an error that names what to write instead.

    ``floating``: the caller makes the root link a free body; a root ``floating`` joint from a ``world`` link is
    then accepted and dropped (its child is the root), see :func:`_free_root`.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = os.fspath(path)
    urdf, name, notes = _read(path, strict)
    parsed = _build(urdf, name, label=path, source=os.path.abspath(path), strict=strict, floating=floating)
    _warn(notes)
    return parsed


def load_string(xml: str | bytes, name: str | None = None, strict: bool = False, floating: bool = False) -> ParsedURDF:
    """:func:`load` for URDF text. ``name`` (default: the ``<robot name>``, else ``"robot"``) also labels errors."""
    if not isinstance(xml, (str, bytes)):
        raise TypeError(f"xml must be URDF text (str or bytes), got {type(xml).__name__}")
    label = f"<URDF string{'' if name is None else ' ' + repr(name)}>"
    data = xml.encode() if isinstance(xml, str) else xml
    if not data.strip():
        raise URDFError(f"{label}: the text is empty")
    if len(data) < 4096 and b"<" not in data and os.path.exists(data.decode(errors="replace").strip()):
        raise URDFError(f"{label}: this is a file path, not URDF text: use Robot.from_urdf(path)")
    urdf, parsed_name, notes = _parse(data, label, name or "robot", strict=strict)
    if name is not None:
        parsed_name = name
    parsed = _build(urdf, parsed_name, label=label, source=None, strict=strict, floating=floating)
    _warn(notes)
    return parsed


def _warn(notes: list[str]) -> None:
    """The reading's warnings (:func:`_xml`, :func:`_complete`), pointing at the caller of ``Robot.from_urdf``."""
    for note in notes:
        warnings.warn(note, URDFWarning, stacklevel=4)


def _build(
    urdf: yourdfpy.URDF, name: str, label: str, source: str | None, *, strict: bool, floating: bool = False
) -> ParsedURDF:
    """The checked tree of a parsed URDF as a :class:`ParsedURDF`: the joints in depth-first order, each moving
    joint a body, fixed joints folding their child link into the body it is welded to. ``label`` names the file
    in errors; ``source`` is the absolute path (``None`` for text). Raises :class:`URDFError`."""
    links = {l.name: l for l in urdf.robot.links}
    joints, floating_joint = _free_root(label, links, list(urdf.robot.joints), floating)
    root, children = _tree(label, links, joints)
    walk = _Walk(label, links, strict, floating, frames={root: (-1, np.eye(4))})
    walk.add_inertia(root)
    order = _depth_first(label, links, joints, root, children)
    records = []
    for j in order:
        records.append(_joint_record(j))
        walk.add_joint(j)
        walk.add_inertia(j.child)
    return walk.parsed(name, source, root, tuple(records), floating_joint, walk.indefinite())


def _tree(path: str, links: dict, joints: list) -> tuple[str, dict[str, list]]:
    """``(root link, each link's child joints)``, once every joint's links exist, each link has one parent joint,
    every joint's type is supported and exactly one link is the root; else a :class:`URDFError` naming them."""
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
            raise _fail(path, f"joint '{j.name}' has unsupported type '{j.type}' (supported: {', '.join(SUPPORTED)})")
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [l for l in links if l not in parent_joint]
    if not links:
        raise _fail(path, "the robot has no links")
    if len(roots) > 1:
        raise _fail(path, f"more than one root link: {', '.join(roots)}")
    if not roots:
        raise _fail(path, f"no root link: the joints form a loop through '{joints[0].child}'")
    return roots[0], children


def _depth_first(path: str, links: dict, joints: list, root: str, children: dict[str, list]) -> list:
    """The joints in depth-first order from ``root``, a link's children in the order of their joint names
    (urdfdom keeps joints in a name-sorted map, so this is Pinocchio's order too). Iterative, so deep chains are
    fine; a joint not reached means links cut off from the root (a loop), a :class:`URDFError`."""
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
    return order


def _joint_record(j) -> dict:
    """One URDF joint (fixed ones too) as :attr:`ParsedURDF.joints` lists it: plain values, ``None`` where the
    file gives none (position limits of a continuous joint, a fixed joint's axis), the axis made unit."""
    lim, dyn = j.limit, j.dynamics
    axis = None if j.type == "fixed" else (np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, float))
    return {
        "name": j.name,
        "type": j.type,
        "parent": j.parent,
        "child": j.child,
        "axis": None if axis is None else (axis / max(float(np.linalg.norm(axis)), 1e-300)).tolist(),
        "lower": None if lim is None or lim.lower is None or j.type == "continuous" else float(lim.lower),
        "upper": None if lim is None or lim.upper is None or j.type == "continuous" else float(lim.upper),
        "velocity": None if lim is None or lim.velocity is None else float(lim.velocity),
        "effort": None if lim is None or lim.effort is None else float(lim.effort),
        "damping": float(dyn.damping) if dyn is not None and dyn.damping is not None else 0.0,
        "friction": float(dyn.friction) if dyn is not None and dyn.friction is not None else 0.0,
        "mimic": j.mimic is not None,
        "mimic_joint": None if j.mimic is None else j.mimic.joint,
        "mimic_multiplier": None
        if j.mimic is None
        else float(1.0 if j.mimic.multiplier is None else j.mimic.multiplier),
        "mimic_offset": None if j.mimic is None else float(0.0 if j.mimic.offset is None else j.mimic.offset),
    }


class _Moving(NamedTuple):
    """One moving joint and the body it moves, as :func:`_build`'s walk finds them (limits ``nan`` if none)."""

    name: str
    type: str
    body: str  # the joint's child link
    parent: int  # parent body index, -1 = fixed base
    screw: np.ndarray  # (6,) unit screw in the joint frame
    origin: np.ndarray  # (4, 4) joint frame seen from the parent body frame
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float
    friction: float
    mimic: bool


def _moving(path: str, j, parent: int, H: np.ndarray) -> _Moving:
    """The body that the moving joint ``j`` adds, its frame ``H`` seen from body ``parent``; a zero or non-finite
    axis is a :class:`URDFError`."""
    axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if not np.isfinite(norm) or norm < 1e-12:
        raise _fail(path, f"joint '{j.name}' has a zero axis")
    a = axis / norm
    s = np.concatenate([a, np.zeros(3)]) if j.type != "prismatic" else np.concatenate([np.zeros(3), a])
    lim, dyn = j.limit, j.dynamics
    bounded = j.type != "continuous" and lim is not None
    return _Moving(
        name=j.name,
        type=j.type,
        body=j.child,
        parent=parent,
        screw=s,
        origin=H,
        lower=float(lim.lower) if bounded and lim.lower is not None else np.nan,
        upper=float(lim.upper) if bounded and lim.upper is not None else np.nan,
        velocity=float(lim.velocity) if lim is not None and lim.velocity is not None else np.nan,
        effort=float(lim.effort) if lim is not None and lim.effort is not None else np.nan,
        damping=float(dyn.damping) if dyn is not None and dyn.damping is not None else 0.0,
        friction=float(dyn.friction) if dyn is not None and dyn.friction is not None else 0.0,
        mimic=j.mimic is not None,
    )


def _frozen(x, shape: tuple[int, ...]) -> np.ndarray:
    """``x`` as a read-only float array of ``shape``."""
    a = np.array(x, dtype=float).reshape(shape)
    a.setflags(write=False)
    return a


@dataclass
class _Walk:
    """What :func:`_build`'s depth-first walk has found so far: the moving bodies, their inertias (welded links
    merged in) and every link's frame ``(body index or -1, H_link^body)``."""

    path: str
    links: dict
    strict: bool
    floating: bool
    frames: dict[str, tuple[int, np.ndarray]]
    bodies: list[_Moving] = field(default_factory=list)
    inertias: list[np.ndarray] = field(default_factory=list)  # (6, 6) each, in the body frame
    link_inertias: dict[str, tuple[float, np.ndarray, np.ndarray]] = field(default_factory=dict)

    def add_joint(self, j) -> None:
        """Places joint ``j``'s child link: a fixed joint welds it to its parent's body, a moving one adds a body."""
        body, H_parent = self.frames[j.parent]
        H = H_parent @ _pose(j.origin)  # joint frame seen from the parent body frame
        if j.type == "fixed":
            self.frames[j.child] = (body, H)
            return
        self.bodies.append(_moving(self.path, j, body, H))
        self.inertias.append(np.zeros((6, 6)))
        self.frames[j.child] = (len(self.bodies) - 1, np.eye(4))

    def add_inertia(self, link_name: str) -> None:
        """Adds a placed link's inertia to its body's. Physically impossible numbers are an error with ``strict``,
        else a :class:`URDFWarning` at the caller of ``Robot.from_urdf`` saying where they end up (called from
        :func:`_build` itself, so that the warning's ``stacklevel`` holds)."""
        m, c, J, I_link = _link_inertia(self.path, self.links[link_name])
        self.link_inertias[link_name] = (m, c, J)
        body, H = self.frames[link_name]
        defects, not_psd = inertia_defects(m, J)
        for what in defects:
            msg = f"link '{link_name}' (mass {m:.6g} kg) has {what}"
            if self.strict:
                raise _fail(self.path, msg)
            where = (
                "part of the free base; "
                if body < 0 and self.floating
                else "welded to the fixed base, it never enters M, C or N; "
                if body < 0
                else f"merged into body '{self.bodies[body].body}'; "
                if self.links[link_name].name != self.bodies[body].body
                else ""
            )
            msg = f"{self.path}: {msg} ({where}used as written; strict=True refuses it)"
            warnings.warn(msg, URDFWarning, stacklevel=5)
        if body >= 0:  # I^body = Ad_{H_body^link}ᵀ I^link Ad_{H_body^link}
            self.inertias[body] = self.inertias[body] + spatial_inertia.transform(I_link, se3.inv(H))

    def indefinite(self) -> tuple[tuple[str, str], ...]:
        """``(body, message)`` for each moving body whose merged 6x6 inertia (what enters M) is not positive
        semidefinite; with ``strict`` the first is a :class:`URDFError`."""
        found = []
        for i, I in enumerate(self.inertias):
            e = np.linalg.eigvalsh(0.5 * (I + I.T))
            if consistency.not_psd(e):
                merged = [l for l, (b, _) in self.frames.items() if b == i]
                b = self.bodies[i]
                msg = (
                    f"body '{b.body}' (moved by joint '{b.name}'; links {', '.join(merged)}) has a 6x6 inertia "
                    f"that is not positive semidefinite (smallest eigenvalue {e[0]:.6g})"
                )
                if self.strict:
                    raise _fail(self.path, msg)
                found.append((b.body, msg))
        return tuple(found)

    def parsed(
        self,
        name: str,
        source: str | None,
        root: str,
        records: tuple[dict, ...],
        floating_joint: str | None,
        indefinite,
    ) -> ParsedURDF:
        """The walk's result as the loader's read-only :class:`ParsedURDF`."""
        n, rows = len(self.bodies), self.bodies
        par = np.array([b.parent for b in rows], dtype=np.int64).reshape(n)
        par.setflags(write=False)
        return ParsedURDF(
            name=name,
            path=source,
            root=root,
            joint_names=tuple(b.name for b in rows),
            joint_types=tuple(b.type for b in rows),
            body_names=tuple(b.body for b in rows),
            parent=par,
            screw=_frozen([b.screw for b in rows], (n, 6)),
            origin=_frozen([b.origin for b in rows], (n, 4, 4)),
            inertia=_frozen(self.inertias, (n, 6, 6)),
            lower=_frozen([b.lower for b in rows], (n,)),
            upper=_frozen([b.upper for b in rows], (n,)),
            velocity_limit=_frozen([b.velocity for b in rows], (n,)),
            effort_limit=_frozen([b.effort for b in rows], (n,)),
            damping=_frozen([b.damping for b in rows], (n,)),
            friction=_frozen([b.friction for b in rows], (n,)),
            frames=self.frames,
            mimic_joints=tuple(b.name for b in rows if b.mimic),
            link_inertias=self.link_inertias,
            joints=records,
            floating_joint=floating_joint,
            indefinite=indefinite,
        )
