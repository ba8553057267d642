"""liescrew: rigid-body dynamics in the language of Lie groups and screw theory, in pure NumPy.

Twists are angular first ``(ω, v)``, wrenches moment first ``(m, f)``, as in the text (Lynch and Park, *Modern
Robotics*, chapter 6). The package is a stack of layers, each importing only from those below it
(``docs/architecture.md``): :mod:`liescrew.lie` (the algebra), :mod:`liescrew.multibody` (URDF, kinematics,
coordinate spaces), :mod:`liescrew.algorithms` (the recursive kernels), :mod:`liescrew.codegen` (the tracer and
the backends), :mod:`liescrew.api` (``Robot`` and the state policy), :mod:`liescrew.tools` (simulation,
identification, sweeps, validation, symbolic forms) and :mod:`liescrew.cli`.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import os
import sys
import types
import warnings
from importlib.machinery import ModuleSpec

from liescrew._version import __version__ as __version__
from liescrew.api import mimic as _mimic  # noqa: F401  (registers MimicRobot for Robot.from_urdf(..., mimic=True))
from liescrew.api.robot import Robot
from liescrew.codegen import jaxgen as _jaxgen  # noqa: F401  (registers backend="jax"; JAX is imported when used)
from liescrew.errors import BackendError, BackendWarning, CacheWarning, URDFError, URDFWarning
from liescrew.lie import inertia, se3, so3
from liescrew.multibody import robots as robots
from liescrew.tools.sweep import sweep

__all__ = [
    "BackendError",
    "BackendWarning",
    "CacheWarning",
    "Robot",
    "URDFError",
    "URDFWarning",
    "inertia",
    "robots",
    "se3",
    "so3",
    "sweep",
]

#: where each module of the flat layout (before the layers, liescrew 0.1.0) lives now. The old names are deprecated
#: aliases in this release and go in the next: ``import liescrew.so3``, ``from liescrew import compiled`` and
#: ``liescrew.model.Robot`` still give the same module objects, with a DeprecationWarning (once per name per process)
#: that names the new module; a pickle of 0.1.0 (it refers to ``liescrew.model.Robot``) still loads, with the warning.
#: ``from liescrew import so3, se3, inertia, robots, sweep`` are the package's own names (``__all__``), not aliases.
MOVED = {
    "soa": "lie.soa",
    "so3": "lie.so3",
    "se3": "lie.se3",
    "inertia": "lie.inertia",
    "consistency": "lie.consistency",
    "urdf": "multibody.urdf",
    "robots": "multibody.robots",
    "random_robot": "multibody.random_robot",
    "floating": "multibody.floating",
    "space": "multibody.space",
    "kinematics": "multibody.kinematics",
    "checks": "multibody.checks",
    "batch": "multibody.batch",
    "rnea": "algorithms.rnea",
    "crba": "algorithms.crba",
    "aba": "algorithms.aba",
    "coriolis": "algorithms.coriolis",
    "lagrange": "algorithms.lagrange",
    "jacobian": "algorithms.jacobian",
    "derivatives": "algorithms.derivatives",
    "regressor": "algorithms.regressor",
    "centroidal": "algorithms.centroidal",
    "taskspace": "algorithms.taskspace",
    "contacts": "algorithms.contacts",
    "compiled": "codegen.compiled",
    "jaxgen": "codegen.jaxgen",
    "jax": "codegen.jax",
    "policy": "api.policy",
    "model": "api.robot",
    "mimic": "api.mimic",
    "simulate": "tools.simulate",
    "rigid_body": "tools.rigid_body",
    "identify": "tools.identify",
    "identify_data": "tools.identify_data",
    "sweep": "tools.sweep",
    "reductions": "tools.reductions",
    "validate": "tools.validate",
    "symbolic": "tools.symbolic",
    "identify_cli": "cli.identify",
}


_WARNED: set[str] = set()  # the old names warned of in this process


def _warn_moved(old: str) -> None:
    """The DeprecationWarning of a use of the old name ``liescrew.<old>``, once per name per process.

    It is attributed to the first frame outside this file and outside importlib (the user's ``import`` line, or
    their ``pickle.load`` call), found by walking the stack: a fixed ``stacklevel`` cannot say where that is, as
    ``import liescrew.X``, ``from liescrew import X``, ``importlib.import_module`` and unpickling each reach
    here through a different number of frames.
    """
    if old in _WARNED:
        return
    _WARNED.add(old)
    new = "liescrew." + MOVED[old]
    kept = f" (`from liescrew import {old}` stays: the package's own name)" if old in __all__ else ""
    message = (
        f"liescrew.{old} is a deprecated alias of {new}: import {new} instead{kept}; the alias goes in the next "
        f"release (a pickle of liescrew 0.1.0 naming liescrew.{old} loads in this one: load it and pickle it again)"
    )
    frame = sys._getframe(1)
    while frame.f_back is not None and _internal(frame.f_code.co_filename):
        frame = frame.f_back
    g = frame.f_globals
    warnings.warn_explicit(
        message,
        DeprecationWarning,
        frame.f_code.co_filename,
        frame.f_lineno,
        module=g.get("__name__", "<string>"),
        registry=g.setdefault("__warningregistry__", {}),
    )


_IMPORTLIB = os.path.dirname(importlib.__file__)


def _internal(filename: str) -> bool:
    """Whether a frame of ``filename`` is this file's or the import system's (not the user's)."""
    return filename == __file__ or filename.startswith("<frozen importlib") or os.path.dirname(filename) == _IMPORTLIB


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """``import liescrew.X`` for a module of :data:`MOVED`: the module at its new place, under both names, with
    the deprecation warning (given when it is imported, not when an import system only looks for it)."""

    def find_spec(self, fullname: str, path: object = None, target: object = None) -> ModuleSpec | None:
        head, _, name = fullname.partition(".")
        if head == "liescrew" and name in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec: ModuleSpec) -> types.ModuleType:
        old = spec.name.partition(".")[2]
        _warn_moved(old)
        module = importlib.import_module("liescrew." + MOVED[old])
        spec.loader_state = module.__spec__  # the import system sets __spec__ to the alias's: put it back below
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        alias = module.__spec__
        if alias is not None:
            module.__spec__ = alias.loader_state


class _Package(types.ModuleType):
    """The package's module type: after ``import liescrew.X`` the import system binds the module as the package's
    attribute ``X``; for an alias of :data:`MOVED` it does not (``liescrew.sweep`` stays the function, and every
    use of an old name goes through :func:`__getattr__`)."""

    def __setattr__(self, name: str, value: object) -> None:
        if name in MOVED and getattr(value, "__name__", None) == "liescrew." + MOVED[name]:
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
sys.meta_path.append(_Moved())


def __getattr__(name: str) -> types.ModuleType:
    """``liescrew.compiled`` and the other old names of :data:`MOVED`, as attributes of the package (deprecated)."""
    if name in MOVED:
        _warn_moved(name)
        return importlib.import_module("liescrew." + MOVED[name])
    raise AttributeError(f"module 'liescrew' has no attribute {name!r}")
