"""Momentum and the centre of mass, for fixed and floating robots (batch first: ``q`` ``(B, nq)``, ``v`` ``(B, nv)``).

The spatial momentum of the robot about the world origin, in world coordinates and moment first, is
``h_0 = Σ_i I_i^0 V_i = A_0 v`` with ``A_0 = Σ_i I_i^0 J_i``: column ``c`` of ``A_0`` is ``IC_c T_c``, the composite
inertia of what column ``c`` moves times its world twist (the free base's six columns move everything). About the
centre of mass ``c``: ``h_G = X(c) h_0``, ``X(c) = [[1, −c̃], [0, 1]]`` (the moment ``m_0 − c × f``), so the
centroidal momentum matrix is ``A_G = X(c) A_0`` (rows: angular momentum about the CoM, linear momentum, world
axes). Its rate at ``v̇ = 0`` is ``Ȧ_G v = X(c) Ȧ_0 v`` (``Ẋ h_0 = (−ċ × m ċ, 0) = 0``) with
``Ȧ_0 v = Σ_i (I_i a_i − ad_{V_i}ᵀ I_i V_i)``, ``a_i = Σ_{c moves i} Ṫ_c v_c``, ``Ṫ_c = ad_{V_{body(c)}} T_c``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.algorithms.lagrange import Columns
from liescrew.lie import inertia, se3, so3

Array = NDArray[np.float64]


def _mass(cols: Columns) -> tuple[Array, Array]:
    """Total mass ``(B,)`` and first moment ``Σ m_i c_i`` ``(B, 3)`` of the moving bodies (a free base included)."""
    return cols.I[:, :, 5, 5].sum(axis=1), inertia.first_moment_of(cols.I).sum(axis=1)


def center_of_mass(robot, q: Array) -> Array:
    """``(B, nq) -> (B, 3)``: the centre of mass of the moving bodies, world coordinates."""
    m, mc = _mass(Columns(robot, q))
    return mc / m[:, None]


def momentum_matrix(robot, q: Array) -> Array:
    """``A_0`` ``(B, 6, nv)``: ``h_0 = A_0 v`` about the world origin, world coordinates, moment first."""
    cols = Columns(robot, q)
    return np.einsum("bcij,bcj->bic", cols.IC, cols.T)


def _about_com(mc: Array, m: Array, X: Array) -> Array:
    """``X(c) x`` for ``x`` ``(B, 6, …)``: the moment about the centre of mass ``m_0 − c × f``."""
    c = mc / m[:, None]
    out = X.copy()
    out[:, :3] -= np.einsum("bij,bj...->bi...", so3.hat(c), X[:, 3:])
    return out


def centroidal_momentum_matrix(robot, q: Array) -> Array:
    """``A_G`` ``(B, 6, nv)``: rows (angular momentum about the CoM, linear momentum), world axes."""
    cols = Columns(robot, q)
    m, mc = _mass(cols)
    return _about_com(mc, m, np.einsum("bcij,bcj->bic", cols.IC, cols.T))


def com_jacobian(robot, q: Array) -> Array:
    """``J_c`` ``(B, 3, nv)`` with ``ċ = J_c v``: the linear rows of ``A_0`` over the mass."""
    cols = Columns(robot, q)
    m, _ = _mass(cols)
    return np.einsum("bcij,bcj->bic", cols.IC[:, :, 3:], cols.T) / m[:, None, None]


def centroidal_momentum_bias(robot, q: Array, v: Array) -> Array:
    """``Ȧ_G v`` ``(B, 6)``: the rate of the centroidal momentum at ``v̇ = 0`` (module doc)."""
    cols = Columns(robot, q)
    m, mc = _mass(cols)
    n = robot.dof
    own = np.concatenate([np.zeros(6, dtype=int), 1 + np.arange(n)]) if robot.floating else np.arange(n)
    moves = cols.moves.astype(float)
    Tv = cols.T * v[:, :, None]  # T_c v_c
    V = np.einsum("cm,bcx->bmx", moves, Tv)  # each body's world twist
    Td = se3.bracket(V[:, own], Tv)  # Ṫ_c v_c = ad_{V_body(c)} T_c v_c
    a = np.einsum("cm,bcx->bmx", moves, Td)
    P = np.einsum("bmij,bmj->bmi", cols.I, V)
    rate = (np.einsum("bmij,bmj->bmi", cols.I, a) - se3.bracket_dual(V, P)).sum(axis=1)
    return _about_com(mc, m, rate)
