"""The text's own (Lagrangian) path, sections 6.2 and 6.3: ``M`` by eq. 6.9, ``∂M/∂q`` by Lie brackets,
Christoffel symbols (6.11) and ``N = ∂P/∂q`` (``P`` itself: :func:`liescrew.multibody.kinematics.potential`).

All functions take ``q``, ``qd`` of shape ``(B, n)``; twists ``(ω, v)`` in world coordinates. Nothing here
differentiates numerically: the derivative of a joint twist is a bracket, ``∂T_j/∂q_k = ad_{T_k} T_j`` for
an ancestor k of j, and of a world inertia ``∂I_i^0/∂q_k = −(ad_{T_k}ᵀ I_i^0 + I_i^0 ad_{T_k})``.

A floating robot adds the free base: six more columns at the front of every ``J_i`` — the base's world screws
``S_b``, the columns of ``Ad_{H_b^0}`` — and one more body, the base, moved by those six only. A base column is an
"ancestor" of every column, the other base columns included: moving the base by ``exp(ε e_k)`` on the right
moves every world screw (its own five others too) by ``ad_{S_k}``. ``∂/∂q_k`` of a base column is that right
derivative, so ``Ṁ = Σ_k ∂_k M v_k`` still holds. The base velocity is a quasi-velocity (no coordinates), so the
Christoffel symbols are those of ``M`` in the exponential coordinates ``H_b exp(ξ)`` at ``ξ = 0``, where
``T_b = ξ̇ − ½ ad_ξ ξ̇ + …``: ``∂_k M̃ = ∂_k M − ½ (ad_kᵀ M + M ad_k)``, and ``C = C̃ + ½ M ad_{T_b}`` (ad on the
base block) — the ``C`` with ``C q̇`` the bias and ``Ṁ = C + Cᵀ``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie import inertia, se3
from liescrew.multibody import kinematics

Array = NDArray[np.float64]


class Columns:
    """The columns of the ``J_i`` and the bodies they move: ``T`` (B, nv, 6) world twists (a floating base's six
    first), ``I`` (B, nb, 6, 6) world inertias of the moving bodies (the base first), ``moves`` (nv, nb) which
    column moves which body, ``anc`` (nv, nv) column a ⪯ column c (a moves all that c moves), ``deep`` (nv, nv)
    the column whose subtree is the intersection (−1 if none), ``IC`` (B, nv, 6, 6) each column's composite."""

    def __init__(self, robot, q: Array):
        kin = kinematics.forward(robot, q)
        if not robot.floating:
            self.T, self.I, self.moves, self.anc, self.deep = kin.S, kin.I, robot.ancestor, robot.ancestor, robot.deeper
            IC = kin.I.copy()
            for i in reversed(range(robot.dof)):  # IC_j = Σ_{i in subtree(j)} I_i (world frame: a plain sum)
                p = robot.parent[i]
                if p >= 0:
                    IC[:, p] += IC[:, i]
            self.IC = IC
            return
        n = robot.dof
        self.T, anc, Hb = kinematics.columns(robot, q, kin)
        Ib = inertia.transform(robot.base_inertia, se3.inv(Hb))  # I_b^0
        self.I = np.concatenate([Ib[:, None], kin.I], axis=1)
        moves = np.zeros((6 + n, 1 + n), dtype=bool)
        moves[:6] = True  # the base columns move every body; a joint moves its subtree
        moves[6:, 1:] = robot.ancestor
        self.moves, self.anc = moves, anc
        idx = np.arange(6 + n)
        self.deep = np.where(anc, idx[None, :], np.where(anc.T, idx[:, None], -1))
        self.IC = np.einsum("cm,bmij->bcij", moves.astype(float), self.I)


def mass_matrix(robot, q: Array) -> Array:
    """``(B, nq) -> (B, nv, nv)``: ``M(q) = Σ_i J_iᵀ Ad_{H_0^i}ᵀ I_i Ad_{H_0^i} J_i`` (eq. 6.9)."""
    cols = Columns(robot, q)
    M = np.zeros(cols.T.shape[:2] + cols.T.shape[1:2])
    for i in range(cols.I.shape[1]):
        # J_i = (T_1 … T_i 0 … 0): the twists of the joints that move body i (its ancestors and itself)
        J = cols.T * cols.moves[:, i][None, :, None]  # (B, nv, 6), rows are columns of J_i
        M += J @ cols.I[:, i] @ np.swapaxes(J, -1, -2)
    return M


def mass_matrix_derivative(robot, q: Array) -> Array:
    """``(B, n) -> (B, n, n, n)``: ``dM[a, b, k] = ∂M_ab/∂q_k``.

    Eq. 6.9 regrouped by subtrees: ``M_ab = T_aᵀ IC_c T_b`` with ``c`` the deeper of a, b (zero off a branch).
    Differentiating, with ``Q_kc = ∂IC_c/∂q_k`` written as ``−(ad_kᵀ Q + Q ad_k)``, ``Q = IC_c`` if k ⪯ c and
    ``Q = IC_k`` if c ≺ k:
    ``∂M_ab/∂q_k = (ad_k T_a)ᵀ ([k ⪯ a] IC_c − Q) T_b + T_aᵀ ([k ⪯ b] IC_c − Q) (ad_k T_b)``.
    """
    cols = Columns(robot, q)
    T, IC = cols.T, cols.IC
    n = T.shape[1]
    anc = cols.anc  # anc[j, i]: j ⪯ i
    deep = cols.deep  # (n, n) index of the deeper of a, b, or -1 off a branch
    on_branch = (deep >= 0)[None, :, :, None, None]
    ICab = np.where(on_branch, IC[:, np.maximum(deep, 0)], 0.0)  # (B, n, n, 6, 6)
    dM = np.zeros(q.shape[:1] + (n, n, n))
    for k in range(n):
        adT = se3.bracket(T[:, k : k + 1], T)  # ad_{T_k} T_a for every a, (B, n, 6)
        # Q_k[c]: the part of IC_c that joint k moves
        below = anc[k][None, :, None, None]  # k ⪯ c
        above = (anc[:, k] & ~anc[k])[None, :, None, None]  # c ≺ k
        Q = np.where(below, IC, 0.0) + np.where(above, IC[:, k : k + 1], 0.0)
        Qab = np.where(on_branch, Q[:, np.maximum(deep, 0)], 0.0)
        La = anc[k][None, :, None, None, None] * ICab - Qab  # [k ⪯ a] IC_c − Q
        Lb = anc[k][None, None, :, None, None] * ICab - Qab  # [k ⪯ b] IC_c − Q
        dM[:, :, :, k] = np.einsum("zai,zabij,zbj->zab", adT, La, T) + np.einsum("zai,zabij,zbj->zab", T, Lb, adT)
    return dM


def christoffel_symbols(robot, q: Array) -> Array:
    """``(B, n) -> (B, n, n, n)``: ``Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`` (eq. 6.11); for a floating
    robot, those of ``M̃`` (exponential coordinates of the base, see the module doc) plus ``½ (M ad_k)_ij`` for a
    base velocity k, so that ``C_ij = Σ_k Γ_ijk q̇_k`` still."""
    dM = mass_matrix_derivative(robot, q)
    if not robot.floating:
        return 0.5 * (dM + np.swapaxes(dM, -1, -2) - np.transpose(dM, (0, 3, 1, 2)))
    M = mass_matrix(robot, q)
    ad = np.zeros((6, robot.nv, robot.nv))  # ad_{e_k} on the base block
    ad[:, :6, :6] = se3.ad(np.eye(6))
    MA = np.einsum("zil,klj->zijk", M, ad)  # (M ad_k)_ij
    dM[..., :6] -= 0.5 * (np.swapaxes(MA[..., :6], 1, 2) + MA[..., :6])  # ∂_k M̃ = ∂_k M − ½(ad_kᵀ M + M ad_k)
    G = 0.5 * (dM + np.swapaxes(dM, -1, -2) - np.transpose(dM, (0, 3, 1, 2)))
    G[..., :6] += 0.5 * MA[..., :6]
    return G


def coriolis_matrix(robot, q: Array, qd: Array) -> Array:
    """``C_ij = Σ_k Γ_ijk q̇_k``, ``(B, n, n)``."""
    return np.einsum("zijk,zk->zij", christoffel_symbols(robot, q), qd)


def _first_moments(robot, kin: kinematics.Kinematics) -> tuple[Array, Array]:
    """Subtree masses ``(B, n)`` and first moments ``Σ m_i p_{c_i}^0`` ``(B, n, 3)`` in world coordinates."""
    m = kin.I[..., 5, 5].copy()
    mc = inertia.first_moment_of(kin.I)  # the block m c̃ of a world inertia holds m · c
    for i in reversed(range(robot.dof)):
        p = robot.parent[i]
        if p >= 0:
            m[:, p] += m[:, i]
            mc[:, p] += mc[:, i]
    return m, mc


def gravity_vector(robot, q: Array) -> Array:
    """``N_k = ∂P/∂q_k = −g⃗ · (ω_k × Σ m_i p_{c_i} + v_k Σ m_i)`` over the subtree of k, ``(B, n)``.

    (Joint k moves the point p of its subtree at ``ω_k × p + v_k``, ``T_k = (ω_k, v_k)``.)
    """
    kin = kinematics.forward(robot, q)
    m, mc = _first_moments(robot, kin)
    T = kin.S
    if robot.floating:  # the base's six columns move the whole robot, base included
        cols = Columns(robot, q)
        mt = cols.I[:, :, 5, 5].sum(axis=1)
        mct = inertia.first_moment_of(cols.I).sum(axis=1)
        T = cols.T
        m = np.concatenate([np.repeat(mt[:, None], 6, axis=1), m], axis=1)
        mc = np.concatenate([np.repeat(mct[:, None], 6, axis=1), mc], axis=1)
    w, v = T[..., :3], T[..., 3:]
    dp = se3.so3.cross(w, mc) + m[..., None] * v
    return -np.einsum("zni,i->zn", dp, robot.gravity)
