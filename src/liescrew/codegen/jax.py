"""Pure JAX functions of a robot's dynamics, for composition: ``liescrew.codegen.jax.functions(robot)``.

Each function is the robot's generated straight-line kernel (:mod:`liescrew.codegen.jaxgen`) on ``jax.numpy``, compiled by
``jax.jit``: the same definition as every other backend, none re-implemented. They take JAX or NumPy arrays
batch first, ``(..., nq)`` / ``(..., nv)`` (batch shapes broadcast), and work under ``jax.jit``, ``jax.vmap``,
``jax.grad``, ``jax.jacfwd`` / ``jax.jacrev`` and ``jax.lax.scan``.

**They do no checks**: not the shapes, not finiteness, not a floating base's quaternion norm (a non-unit
quaternion acts as its normalised rotation), not a singular mass matrix (NaN or inf comes out). Those are the
policy of the :class:`liescrew.Robot` methods; here the caller owns the inputs.

Precision follows JAX: float64 when ``jax.config.update("jax_enable_x64", True)`` was called before (liescrew
never sets it), float32 otherwise; float32 inputs stay float32 either way. Measured accuracy against the generic
NumPy kernels (``tests/test_jax.py``, ``max|jax − generic| / max(1, max|generic|)``): float64 within 1e-12 (the
tests' bound), float32 within 1e-4 (the tests' bound, on the 3R arm's M, N, τ, q̈, P); forward dynamics and its
derivatives are as accurate as ``M`` is well conditioned.

GPU: nothing in the functions calls NumPy or moves data to the host, so they should run on a GPU as they are;
no GPU run has been made here (the project's machines have none).
"""

from __future__ import annotations

import functools
import math
import threading
from types import SimpleNamespace

import jax
import jax.numpy as jnp

from liescrew.codegen import compiled, jaxcache, jaxgen
from liescrew.multibody import floating

_LOCK = threading.Lock()
_CACHE: dict[str, "Functions"] = {}  # model hash (the armature included) -> the robot's functions, for the process


def functions(robot) -> "Functions":
    """The robot's pure JAX functions (cached per robot model in this process; a new process reads the
    generated code from liescrew's disk cache, and the XLA executables of the shapes it was called with before,
    :mod:`liescrew.codegen.jaxcache`):

    - ``mass_matrix(q)`` ``(..., nq) -> (..., nv, nv)``, ``coriolis_matrix(q, qd)`` ``-> (..., nv, nv)``,
      ``gravity_vector(q)`` ``-> (..., nv)``;
    - ``inverse_dynamics(q, qd, qdd)`` ``-> (..., nv)`` (τ = M q̈ + C q̇ + N), ``forward_dynamics(q, qd, tau)``
      ``-> (..., nv)`` (q̈ by ABA);
    - ``inverse_dynamics_derivatives(q, qd, qdd)`` ``-> ((..., nv, nv), (..., nv, nv))``: ``(∂τ/∂q, ∂τ/∂q̇)`` by
      the analytic recursions, ``∂/∂q`` on the tangent as :meth:`liescrew.Robot.inverse_dynamics_derivatives`;
    - ``kinetic_energy(q, qd)`` and ``potential_energy(q)`` ``-> (...)``;
    - ``integrate(q, v, dt=1.0)`` ``-> (..., nq)``: ``q ⊕ v dt`` as :meth:`liescrew.Robot.integrate` (a floating
      base on SE(3), ``H_b exp(T̂_b dt)``, its quaternion returned with norm 1 and ``w ≥ 0``:
      :func:`liescrew.multibody.floating.integrate_on` on ``jax.numpy``, the definition NumPy runs too).

    Twists ``(ω, v)``, wrenches ``(m, f)``; a floating base's ``q = (p, quaternion wxyz, joints)`` and its
    velocity the body twist. A robot's armature (:meth:`liescrew.Robot.with_armature`) is counted once, where the
    Robot methods count it: in the generated kernels themselves (CRBA's diagonal, RNEA's ``+ armature · q̈``, ABA's
    pivots), so ``M``, ``τ``, ``q̈`` and ``K`` include it and ``C``, ``N`` do not. No checks: see the module.
    """
    key = compiled.model_hash(robot)  # the armature is part of the model (and of the generated code)
    with _LOCK:
        if key not in _CACHE:
            _CACHE[key] = _build(robot)
        return _CACHE[key]


class Functions(SimpleNamespace):
    """The namespace :func:`functions` returns; hashable by identity, so it can be a static argument of
    ``jax.jit``."""

    __hash__ = object.__hash__

    def __eq__(self, other) -> bool:
        return self is other


def _floats(*xs):
    """JAX arrays of a floating dtype (integers become JAX's default float: float64 with x64, else float32)."""
    out = []
    for x in xs:
        x = jnp.asarray(x)
        out.append(x if jnp.issubdtype(x.dtype, jnp.floating) else x.astype(jnp.asarray(0.0).dtype))
    return out


@jax.jit
def _rows(*xs):
    """Batch-first ``(..., n_j)`` arrays as broadcast, component-first rows ``(n_j, ...)``."""
    lead = jnp.broadcast_shapes(*(x.shape[:-1] for x in xs))
    return tuple(jnp.moveaxis(jnp.broadcast_to(x, lead + x.shape[-1:]), -1, 0) for x in xs)


@functools.partial(jax.jit, static_argnums=1)
def _stack(outs, tail):
    """The kernel's outputs ``(...,)`` each, stacked as ``(...,) + tail``."""
    return jnp.reshape(jnp.stack(outs, axis=-1), outs[0].shape + tail)


def _build(robot) -> Functions:
    nv, nq, is_floating = robot.nv, robot.nq, robot.floating

    def kernel(name: str, tail: tuple[int, ...]):
        # three steps: the inputs as contiguous rows, the straight-line code on them (one computation or in
        # stages, each its own compiled computation: jaxgen.compiled_rows), the outputs stacked; only the outputs
        # the tail holds are kept (ABA: q̈ without the pivots). Under a caller's jax.jit they inline into one.
        code, _, _ = jaxgen.program(robot, name)
        core = jaxgen.compiled_rows(code, name, jnp, jaxcache.jit, math.prod(tail))

        def f(*xs):
            rows = _rows(*_floats(*xs))
            return _stack(core(*rows), tail)

        return f

    crba, coriolis, gravity = kernel("crba", (nv, nv)), kernel("coriolis", (nv, nv)), kernel("gravity", (nv,))
    rnea, aba = kernel("rnea", (nv,)), kernel("aba", (nv,))  # ABA's rows (q̈, D, scale): q̈ alone
    derivs, potential = kernel("rnea_derivatives", (2, nv, nv)), kernel(jaxgen.POTENTIAL, (1,))

    def mass_matrix(q):
        """``M(q)``, ``(..., nq) -> (..., nv, nv)`` (CRBA's generated code, the armature on its diagonal)."""
        return crba(q)

    def coriolis_matrix(q, qd):
        """``C(q, q̇)`` with ``C q̇`` the Coriolis and centrifugal torques, ``-> (..., nv, nv)``."""
        return coriolis(q, qd)

    def gravity_vector(q):
        """``N(q)``, ``-> (..., nv)``."""
        return gravity(q)

    def inverse_dynamics(q, qd, qdd):
        """``τ = M q̈ + C q̇ + N``, ``-> (..., nv)`` (RNEA's generated code, ``+ armature · q̈`` in it)."""
        return rnea(q, qd, qdd)

    def forward_dynamics(q, qd, tau):
        """``q̈ = M⁻¹(τ − C q̇ − N)``, ``-> (..., nv)`` (ABA's generated code, the armature in its pivots)."""
        return aba(q, qd, tau)

    def inverse_dynamics_derivatives(q, qd, qdd):
        """``(∂τ/∂q, ∂τ/∂q̇)``, each ``(..., nv, nv)``: the analytic recursions' generated code (∂/∂q on the tangent)."""
        d = derivs(q, qd, qdd)
        return d[..., 0, :, :], d[..., 1, :, :]

    def kinetic_energy(q, qd):
        """``K = ½ q̇ᵀ M q̇``, ``-> (...)``."""
        M = mass_matrix(q)
        qd = jnp.asarray(qd, dtype=M.dtype)
        return 0.5 * jnp.einsum("...i,...ij,...j->...", qd, M, qd)

    def potential_energy(q):
        """``P(q) = −g⃗ · Σ m_i c_i`` over the moving bodies, ``-> (...)``."""
        return potential(q)[..., 0]

    def integrate(q, v, dt=1.0):
        """``q ⊕ v dt``, ``(..., nq), (..., nv) -> (..., nq)``."""
        q, v, dt = _floats(q, v, dt)
        if not is_floating:
            return q + v * dt[..., None]
        return floating.integrate_on(jnp, q, v, dt)  # the one definition, on jax.numpy

    fs = dict(
        mass_matrix=mass_matrix,
        coriolis_matrix=coriolis_matrix,
        gravity_vector=gravity_vector,
        inverse_dynamics=inverse_dynamics,
        forward_dynamics=forward_dynamics,
        inverse_dynamics_derivatives=inverse_dynamics_derivatives,
        kinetic_energy=kinetic_energy,
        potential_energy=potential_energy,
        integrate=integrate,
    )
    fs["integrate"] = jax.jit(integrate)
    # the others are not wrapped in one more jax.jit: called directly, each kernel runs as its own compiled
    # computations (one, or its stages: see _build.kernel); under a caller's jax.jit XLA fuses them and the
    # stacking into one (slower on CPU: benchmarks/JAX.md, "one computation vs stages")
    out = Functions(**fs)
    out.nq, out.nv, out.floating, out.robot_name = nq, nv, is_floating, robot.name
    return out
