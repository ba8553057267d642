"""liescrew: rigid-body dynamics in the language of Lie groups and screw theory, in pure NumPy.

Twists are angular first ``(ω, v)``, wrenches moment first ``(m, f)``, as in the text; see the README.
"""

from . import inertia, se3, so3
from . import jaxgen as jaxgen  # registers backend="jax" (JAX itself is imported only when it is used)
from . import mimic as mimic  # registers MimicRobot for Robot.from_urdf(..., mimic=True)
from ._version import __version__ as __version__
from .errors import BackendError, BackendWarning, CacheWarning, URDFError, URDFWarning
from .model import Robot
from .sweep import sweep

__all__ = ["BackendError", "BackendWarning", "CacheWarning", "Robot", "URDFError", "URDFWarning", "inertia", "se3",
           "so3", "sweep"]
