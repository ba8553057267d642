"""liescrew: rigid-body dynamics in the language of Lie groups and screw theory, in pure NumPy.

Twists are angular first ``(ω, v)``, wrenches moment first ``(m, f)``, as in the text; see the README.
"""

from . import inertia, se3, so3
from .errors import URDFError
from .model import Robot
from .sweep import sweep

__all__ = ["Robot", "URDFError", "inertia", "se3", "so3", "sweep"]
__version__ = "0.1.0"
