"""Layer 4, generated code: the tracer (:mod:`~liescrew.codegen.tracer`) records an algorithm as a straight-line
program per robot; :mod:`~liescrew.codegen.compiled` writes it as Python/numba source, caches it and holds the
backend table; :mod:`~liescrew.codegen.jaxgen` and :mod:`~liescrew.codegen.jax` run the same code on JAX.

The tracer's names are re-exported here, where they were before the layers (``liescrew.codegen.Program``).
"""

from liescrew.codegen.tracer import Program as Program
from liescrew.codegen.tracer import Sym as Sym
from liescrew.codegen.tracer import TooLarge as TooLarge
from liescrew.codegen.tracer import flatten as flatten
