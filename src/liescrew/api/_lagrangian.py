"""The ``method="lagrange"`` path of :class:`~liescrew.api.robot.Robot`'s terms: eq. 6.9's ``M``, ``C``, ``N``
from :mod:`liescrew.algorithms.lagrange` (the text's independent derivation, the cross-check of the recursive
kernels) over leading batch axes, with the armature added as the recursive kernels add it (on ``M``'s diagonal),
and forward dynamics as a solve of ``M q̈ = τ − C q̇ − N`` by ``M = Lᵀ D L``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.algorithms import lagrange, taskspace
from liescrew.api._kernels import batched

Array = NDArray[np.float64]

# configurations per chunk: the Lagrangian terms hold (n, n, n) arrays per configuration
CHUNK = 64


def mass_matrix(robot, q: ArrayLike) -> Array:
    """``M(q) + diag(armature)``, ``(..., nv, nv)``."""
    M = batched(robot, lambda q: lagrange.mass_matrix(robot, q), (robot.nv, robot.nv), CHUNK, q=q)
    return M + np.diag(robot._armature_v) if robot.has_armature else M


def coriolis_matrix(robot, q: ArrayLike, qd: ArrayLike) -> Array:
    """``C(q, q̇)``, ``(..., nv, nv)``."""
    return batched(robot, lambda q, qd: lagrange.coriolis_matrix(robot, q, qd), (robot.nv, robot.nv), CHUNK, q=q, qd=qd)


def gravity_vector(robot, q: ArrayLike) -> Array:
    """``N(q) = ∂P/∂q``, ``(..., nv)``."""
    return batched(robot, lambda q: lagrange.gravity_vector(robot, q), (robot.nv,), CHUNK, q=q)


def christoffel_symbols(robot, q: ArrayLike) -> Array:
    """``Γ_ijk``, ``(..., nv, nv, nv)``."""
    n = robot.nv
    return batched(robot, lambda q: lagrange.christoffel_symbols(robot, q), (n, n, n), CHUNK, q=q)


def mass_matrix_derivative(robot, q: ArrayLike) -> Array:
    """``∂M_ab/∂q_k``, ``(..., nv, nv, nv)``."""
    n = robot.nv
    return batched(robot, lambda q: lagrange.mass_matrix_derivative(robot, q), (n, n, n), CHUNK, q=q)


def inverse_dynamics(robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
    """``τ = M q̈ + C q̇ + N`` (``+ armature · q̈``), ``(..., nv)``."""

    def kernel(q, qd, qdd):
        M = lagrange.mass_matrix(robot, q)
        C = lagrange.coriolis_matrix(robot, q, qd)
        N = lagrange.gravity_vector(robot, q)
        return np.einsum("bij,bj->bi", M, qdd) + np.einsum("bij,bj->bi", C, qd) + N

    tau = batched(robot, kernel, (robot.nv,), CHUNK, q=q, qd=qd, qdd=qdd)
    return tau + robot._armature_v * np.asarray(qdd, dtype=float) if robot.has_armature else tau


def forward_dynamics(robot, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Array:
    """``q̈`` solving ``(M + diag(armature)) q̈ = τ − C q̇ − N`` by ``M = Lᵀ D L``, ``(..., nv)``; a singular ``M``
    raises ``LinAlgError`` naming the joint (:func:`liescrew.algorithms.taskspace.check_pivots`)."""

    def kernel(q, qd, tau):
        M = lagrange.mass_matrix(robot, q) + np.diag(robot._armature_v)  # (M + diag(armature)) q̈ = …
        rhs = tau - np.einsum("bij,bj->bi", lagrange.coriolis_matrix(robot, q, qd), qd)
        rhs = rhs - lagrange.gravity_vector(robot, q)
        x, D = taskspace.mass_solve(robot, M, rhs[:, :, None])  # M's one factorisation, M = Lᵀ D L
        return np.stack([x[:, :, 0], D, np.einsum("bii->bi", M)], axis=-1)

    with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot is named just below
        out = batched(robot, kernel, (robot.nv, 3), CHUNK, q=q, qd=qd, tau=tau)
    taskspace.check_pivots(robot, out[..., 1], out[..., 2], count=True)
    return out[..., 0]
