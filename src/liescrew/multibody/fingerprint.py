"""One fingerprint of a robot's fields: the SHA-256 every robot hash of liescrew is built from.

A cache, a store or a result computed for a robot is keyed by :func:`fingerprint` of the fields it depends on, a
named set of :data:`SETS`:

- ``"all"``: every field of :class:`liescrew.Robot` (its constructor's arguments, as pickling passes them);
- ``"sweep"``: every field but where the URDF lies (``urdf_path``) and which backend computes (``backend``): what
  a sweep's stored states and terms depend on (:func:`liescrew.tools.sweep.robot_hash`); a store written for a
  robot is refused for ``robot.with_armature(…)``, ``with_gravity``, other limits, other inertias …;
- ``"codegen"``: what the generated kernels are traced from — the joints, the links' frames, the kinematic and
  inertial arrays, gravity and the armature (:func:`liescrew.codegen.compiled.model_hash` adds liescrew's version
  and the kernels' source);
- ``"identification"``: what the regressor's columns depend on — the joints, kinematics and gravity, and which
  joints have a rotor (``rotors``: one column each), not the values identification estimates (inertias,
  armature, friction) (:func:`liescrew.tools.identify.model_hash`).

:data:`EXCLUDED` gives, per set, the fields left out and why; every field of ``Robot`` is in each set or in its
exclusions (``tests/test_sweep.py`` checks it), so a new field is never silently left out. A mimic robot
(:class:`liescrew.api.mimic.MimicRobot`) is fingerprinted as its tree's fields plus its map ``q_full = G q + b``.

Values are encoded with their type, shape and dtype (arrays as little-endian int64 / float64 bytes, mappings
sorted by key), so that neither a reordering nor a change of representation can make two robots collide.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping
from typing import Any

import numpy as np

VERSION = b"liescrew-fingerprint-1\0"

# fields derived from others that a set may name: what the fields imply without being a field themselves
DERIVED = {"rotors": lambda robot: np.flatnonzero(np.asarray(robot.armature))}

# the fields each set leaves out, and why ("all" leaves out none)
EXCLUDED: dict[str, dict[str, str]] = {
    "all": {},
    "sweep": {"urdf_path": "where the file lies", "backend": "which backend computes the same numbers"},
    "codegen": {
        "name": "in the cache folder's name, not in the code",
        "body_names": "links' names: the frames hold their bodies",
        "lower": "limits: the methods' policy",
        "upper": "limits: the methods' policy",
        "velocity_limit": "limits: the methods' policy",
        "effort_limit": "limits: the methods' policy",
        "damping": "friction: api/_parts.py, not the kernels",
        "friction": "friction: api/_parts.py, not the kernels",
        "root": "a name",
        "urdf_path": "where the file lies",
        "mimic_joints": "mimic: a projection of the tree's kernels",
        "link_inertias": "the URDF links' inertias: inertia holds what the kernels use",
        "urdf_joints": "the URDF's joints: the arrays hold what the kernels use",
        "backend": "one cache for every backend",
        "base_joint": "a name",
    },
    "identification": {
        "body_names": "names: the columns follow the joints",
        "inertia": "estimated",
        "base_inertia": "estimated",
        "armature": "estimated (which joints have one: rotors)",
        "damping": "estimated",
        "friction": "estimated",
        "lower": "limits: not in the regressor",
        "upper": "limits: not in the regressor",
        "velocity_limit": "limits: not in the regressor",
        "effort_limit": "limits: not in the regressor",
        "root": "a name",
        "urdf_path": "where the file lies",
        "mimic_joints": "a mimic robot adds its map itself",
        "frames": "links' frames: not in the regressor",
        "link_inertias": "estimated",
        "urdf_joints": "the arrays hold what the regressor uses",
        "backend": "which backend computes the same numbers",
        "base_joint": "a name",
    },
}
SETS = tuple(EXCLUDED)
# the derived entries each set adds
ADDED: dict[str, tuple[str, ...]] = {"identification": ("rotors",)}


def fields(robot) -> tuple[str, ...]:
    """The names of ``robot``'s fields: its dataclass's constructor arguments, in order."""
    return tuple(f.name for f in dataclasses.fields(robot) if f.init)


def members(robot, which: str) -> tuple[str, ...]:
    """The fields (and derived entries) that set ``which`` of :data:`SETS` fingerprints, for ``robot``'s class."""
    if which not in EXCLUDED:
        raise ValueError(f"fingerprint: unknown field set {which!r}: choose from {', '.join(SETS)}")
    return tuple(f for f in fields(_tree(robot)) if f not in EXCLUDED[which]) + ADDED.get(which, ())


def fingerprint(robot, which: str = "all", salt: str = "") -> str:
    """The SHA-256 (64 hex digits) of set ``which`` of ``robot``'s fields (:data:`SETS`), and of ``salt`` (what a
    caller's result depends on besides the robot, e.g. ``"friction=True"``)."""
    h = hashlib.sha256(VERSION + which.encode() + b"\0" + salt.encode("utf-8") + b"\0")
    tree = _tree(robot)
    if tree is not robot:  # a mimic robot: its map, then its tree
        _encode(h, ("mimic", robot.space.G, robot.space.offset))
    for name in members(robot, which):
        value = DERIVED[name](tree) if name in DERIVED else getattr(tree, name)
        _encode(h, (name, value))
    return h.hexdigest()


def _tree(robot):
    """A mimic robot's full tree (whose fields it has), else the robot."""
    full = getattr(robot, "full", None)
    return robot if full is None or not dataclasses.is_dataclass(full) else full


def _encode(h, value: Any) -> None:
    """Feeds ``value`` to ``h`` with its type, so that different values never give the same bytes."""
    if value is None or isinstance(value, (bool, np.bool_)):
        h.update(f"<{value!r}>".encode())
    elif isinstance(value, str):
        b = value.encode("utf-8")
        h.update(b"s%d:" % len(b) + b)
    elif isinstance(value, (int, np.integer)):
        h.update(b"i%d;" % int(value))
    elif isinstance(value, (float, np.floating)):
        h.update(b"f" + np.float64(value).astype("<f8").tobytes())
    elif isinstance(value, np.ndarray):
        a = value.astype("<i8") if value.dtype.kind in "iub" else value.astype("<f8")
        h.update(b"a" + repr(a.shape).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    elif isinstance(value, Mapping):
        h.update(b"{%d" % len(value))
        for key in sorted(value, key=repr):
            _encode(h, key)
            _encode(h, value[key])
        h.update(b"}")
    elif isinstance(value, (tuple, list)):
        h.update(b"(%d" % len(value))
        for x in value:
            _encode(h, x)
        h.update(b")")
    else:
        raise TypeError(f"fingerprint: cannot encode a {type(value).__name__} ({value!r})")
