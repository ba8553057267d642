"""The text's own (Lagrangian) path, sections 6.2 and 6.3: ``M`` by eq. 6.9, ``∂M/∂q`` by Lie brackets,
Christoffel symbols (6.11), the potential ``P`` and ``N = ∂P/∂q``.

All functions take ``q``, ``qd`` of shape ``(B, n)``; twists ``(ω, v)`` in world coordinates. Nothing here
differentiates numerically: the derivative of a joint twist is a bracket, ``∂T_j/∂q_k = ad_{T_k} T_j`` for
an ancestor k of j, and of a world inertia ``∂I_i^0/∂q_k = −(ad_{T_k}ᵀ I_i^0 + I_i^0 ad_{T_k})``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics, se3

Array = NDArray[np.float64]


def mass_matrix(robot, q: Array) -> Array:
    """``(B, n) -> (B, n, n)``: ``M(q) = Σ_i J_iᵀ Ad_{H_0^i}ᵀ I_i Ad_{H_0^i} J_i`` (eq. 6.9)."""
    kin = kinematics.forward(robot, q)
    M = np.zeros(q.shape + (q.shape[-1],))
    for i in range(robot.dof):
        # J_i = (T_1 … T_i 0 … 0): the twists of the joints that move body i (its ancestors and itself)
        J = kin.S * robot.ancestor[:, i][None, :, None]  # (B, n, 6), rows are columns of J_i
        M += J @ kin.I[:, i] @ np.swapaxes(J, -1, -2)
    return M


def _composite(robot, I: Array) -> Array:
    """``IC_j = Σ_{i in subtree(j)} I_i`` (world frame, so a plain sum), ``(B, n, 6, 6)``."""
    IC = I.copy()
    for i in reversed(range(robot.dof)):
        p = robot.parent[i]
        if p >= 0:
            IC[:, p] += IC[:, i]
    return IC


def mass_matrix_derivative(robot, q: Array) -> Array:
    """``(B, n) -> (B, n, n, n)``: ``dM[a, b, k] = ∂M_ab/∂q_k``.

    Eq. 6.9 regrouped by subtrees: ``M_ab = T_aᵀ IC_c T_b`` with ``c`` the deeper of a, b (zero off a branch).
    Differentiating, with ``Q_kc = ∂IC_c/∂q_k`` written as ``−(ad_kᵀ Q + Q ad_k)``, ``Q = IC_c`` if k ⪯ c and
    ``Q = IC_k`` if c ≺ k:
    ``∂M_ab/∂q_k = (ad_k T_a)ᵀ ([k ⪯ a] IC_c − Q) T_b + T_aᵀ ([k ⪯ b] IC_c − Q) (ad_k T_b)``.
    """
    n = robot.dof
    kin = kinematics.forward(robot, q)
    T, IC = kin.S, _composite(robot, kin.I)
    anc = robot.ancestor  # anc[j, i]: j ⪯ i
    deep = robot.deeper  # (n, n) index of the deeper of a, b, or -1 off a branch
    on_branch = (deep >= 0)[None, :, :, None, None]
    ICab = np.where(on_branch, IC[:, np.maximum(deep, 0)], 0.0)  # (B, n, n, 6, 6)
    dM = np.zeros(q.shape[:1] + (n, n, n))
    for k in range(n):
        adT = se3.bracket(T[:, k : k + 1], T)  # ad_{T_k} T_a for every a, (B, n, 6)
        # Q_k[c]: the part of IC_c that joint k moves
        below = anc[k][None, :, None, None]  # k ⪯ c
        above = (anc[:, k] & (np.arange(n) != k))[None, :, None, None]  # c ≺ k
        Q = np.where(below, IC, 0.0) + np.where(above, IC[:, k : k + 1], 0.0)
        Qab = np.where(on_branch, Q[:, np.maximum(deep, 0)], 0.0)
        La = anc[k][None, :, None, None, None] * ICab - Qab  # [k ⪯ a] IC_c − Q
        Lb = anc[k][None, None, :, None, None] * ICab - Qab  # [k ⪯ b] IC_c − Q
        dM[:, :, :, k] = np.einsum("zai,zabij,zbj->zab", adT, La, T) + np.einsum(
            "zai,zabij,zbj->zab", T, Lb, adT
        )
    return dM


def christoffel_symbols(robot, q: Array) -> Array:
    """``(B, n) -> (B, n, n, n)``: ``Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`` (eq. 6.11)."""
    dM = mass_matrix_derivative(robot, q)
    return 0.5 * (dM + np.swapaxes(dM, -1, -2) - np.transpose(dM, (0, 3, 1, 2)))


def coriolis_matrix(robot, q: Array, qd: Array) -> Array:
    """``C_ij = Σ_k Γ_ijk q̇_k``, ``(B, n, n)``."""
    return np.einsum("zijk,zk->zij", christoffel_symbols(robot, q), qd)


def _first_moments(robot, kin: kinematics.Kinematics) -> tuple[Array, Array]:
    """Subtree masses ``(B, n)`` and first moments ``Σ m_i p_{c_i}^0`` ``(B, n, 3)`` in world coordinates."""
    m = kin.I[..., 5, 5].copy()
    mc = se3.so3.vee(kin.I[..., :3, 3:])  # the block m c̃ of a world inertia holds m · c
    for i in reversed(range(robot.dof)):
        p = robot.parent[i]
        if p >= 0:
            m[:, p] += m[:, i]
            mc[:, p] += mc[:, i]
    return m, mc


def potential_energy(robot, q: Array) -> Array:
    """``P(q) = −Σ_i m_i g⃗ · p_{c_i}^0(q)`` (eq. 6.10 for any gravity vector), ``(B,)``.

    The fixed base and what is welded to it do not move: their constant share is left out (as Pinocchio).
    """
    kin = kinematics.forward(robot, q)
    mc = se3.so3.vee(kin.I[..., :3, 3:])
    P = -np.einsum("zni,i->z", mc, robot.gravity)
    if robot.floating:  # the free base moves too: its own m_b c_b = R_b h_b + m_b p_b
        Hb, k = kinematics.base_pose(robot, q), robot.constants.base
        mcb = np.einsum("zij,j->zi", Hb[:, :3, :3], k.h) + k.m[0, 0] * Hb[:, :3, 3]
        P = P - mcb @ robot.gravity
    return P


def gravity_vector(robot, q: Array) -> Array:
    """``N_k = ∂P/∂q_k = −g⃗ · (ω_k × Σ m_i p_{c_i} + v_k Σ m_i)`` over the subtree of k, ``(B, n)``.

    (Joint k moves the point p of its subtree at ``ω_k × p + v_k``, ``T_k = (ω_k, v_k)``.)
    """
    kin = kinematics.forward(robot, q)
    m, mc = _first_moments(robot, kin)
    w, v = kin.S[..., :3], kin.S[..., 3:]
    dp = se3.so3.cross(w, mc) + m[..., None] * v
    return -np.einsum("zni,i->zn", dp, robot.gravity)
