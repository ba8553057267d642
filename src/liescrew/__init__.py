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
import sys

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

#: where each module of the flat layout (before the layers) lives now: ``import liescrew.so3``,
#: ``from liescrew import compiled`` and ``liescrew.validate.relative_error`` keep working, as the same module objects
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


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """``import liescrew.X`` for a module of :data:`MOVED`: the module at its new place, under both names."""

    def find_spec(self, fullname, path=None, target=None):
        head, _, name = fullname.partition(".")
        if head == "liescrew" and name in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        module = importlib.import_module("liescrew." + MOVED[spec.name.partition(".")[2]])
        self._spec = module.__spec__  # the import system sets __spec__ to the alias's: put the real one back
        return module

    def exec_module(self, module):
        module.__spec__ = self._spec


sys.meta_path.append(_Moved())
for _old, _new in MOVED.items():  # the ones already imported (``liescrew.sweep`` stays the function)
    if "liescrew." + _new in sys.modules:
        sys.modules.setdefault("liescrew." + _old, sys.modules["liescrew." + _new])


def __getattr__(name: str):
    """``liescrew.compiled`` and the other modules of :data:`MOVED`, as attributes of the package."""
    if name in MOVED:
        return importlib.import_module("liescrew." + MOVED[name])
    raise AttributeError(f"module 'liescrew' has no attribute {name!r}")
