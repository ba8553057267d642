"""Analytic derivatives of inverse dynamics, ``∂τ/∂q`` and ``∂τ/∂q̇``, by an O(n·depth) recursion in world
coordinates. Shapes: ``q``, ``qd``, ``qdd`` ``(n, B)`` batch last → two ``(n, n, B)``.

Derivation (ours, from the chapter's ``∂T_j/∂q_k = ad_{T_k} T_j``; the same structure as Carpentier & Mansard
2018, "Analytical derivatives of rigid body dynamics algorithms", RSS, whose result Pinocchio's
``computeRNEADerivatives`` implements). In frame 0 RNEA reads, with world joint twists ``S_i``, body twists
``v_i = v_λ + S_i q̇_i``, ``Ṡ_i = ad_{v_i} S_i``, accelerations ``a_i = a_λ + S_i q̈_i + Ṡ_i q̇_i`` (``a_0 = (0, −g⃗)``,
``v_0 = 0``), momenta ``P_i = I_i v_i``:

    f_i = I_i a_i − ad_{v_i}ᵀ P_i,    F_i = Σ_{j ⪰ i} f_j,    τ_i = S_iᵀ F_i.

Moving ``q_k`` turns the whole subtree of ``k`` about the screw ``S_k``: for every ``j ⪰ k`` the attached quantities
change by the bracket, ``∂S_j = ad_{S_k} S_j``, ``∂I_j = −(ad_{S_k}ᵀ I_j + I_j ad_{S_k})``, and (summing the chain)
``∂v_j = ad_{S_k}(v_j − v_λk)``, ``∂a_j = ad_{S_k}(a_j − a_λk) − ad_{ad_{S_k} v_λk}(v_j − v_λk)`` (Jacobi identity).
Were the parent's motion ``v_λk``, ``a_λk`` turned too, ``f_j`` would just turn, ``∂f_j = −ad_{S_k}ᵀ f_j``
(everything is covariant). What is left is the parent's motion seen from the turned subtree:
``δv_j = Ṡ_k``, ``δa_j = ψ_k + ad_{Ṡ_k} v_j`` with ``ψ_k = ad_{a_λk} S_k + ad_{v_λk} Ṡ_k`` (``= S̈_k``), so

    ∂f_j/∂q_k = −ad_{S_k}ᵀ f_j + I_j ψ_k + B_j Ṡ_k,     B_j X = İ_j X − ad_Xᵀ P_j,  İ_j = −(ad_{v_j}ᵀ I_j + I_j ad_{v_j}).

In the same way ``∂v_j/∂q̇_k = S_k`` and ``∂a_j/∂q̇_k = ad_{S_k} v_j + 2 Ṡ_k`` give ``∂f_j/∂q̇_k = 2 I_j Ṡ_k + B_j S_k``.
Summed over subtrees (composites ``IC``, ``BC``, ``FC`` — sums of ``I``, ``B``, ``f``), and with
``(ad_{S_k} S_i)ᵀ F_i − S_iᵀ ad_{S_k}ᵀ F_i = 0`` for ``k ⪯ i``:

    k ⪯ i:  ∂τ_i/∂q_k = (IC_i S_i)ᵀ ψ_k + (BC_iᵀ S_i)ᵀ Ṡ_k,     ∂τ_i/∂q̇_k = 2 (IC_i S_i)ᵀ Ṡ_k + (BC_iᵀ S_i)ᵀ S_k,
    i ≺ k:  ∂τ_i/∂q_k = S_iᵀ (IC_k ψ_k + BC_k Ṡ_k − ad_{S_k}ᵀ FC_k),   ∂τ_i/∂q̇_k = S_iᵀ (2 IC_k Ṡ_k + BC_k S_k),

zero across branches, where ``BC_iᵀ S_i = İC_i S_i + ad_{S_i}ᵀ PC_i`` (as in :mod:`liescrew.coriolis`). A prismatic
joint is a screw like any other (``S = (0, a)``). ``∂τ/∂q̈ = M``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import bracket, bracket_dual, inertia_apply, inertia_rate

Array = NDArray[np.float64]


def rnea_derivatives(robot, q: Array, qd: Array, qdd: Array) -> Array:
    """``(∂τ/∂q, ∂τ/∂q̇)`` as one ``(2, n, n, B)`` array, ``[0, i, k] = ∂τ_i/∂q_k``, ``[1, i, k] = ∂τ_i/∂q̇_k``."""
    n, B = q.shape
    kin = kinematics.world(robot, q)
    S, m = kin.S, kin.m
    a0 = np.concatenate([0 * robot.gravity, -robot.gravity])[:, None] + 0 * q[0]  # a_0 = (0, −g⃗)
    v = np.zeros((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = v_λ + S_i q̇_i
        lam = robot.parent[i]
        v[i] = S[i] * qd[i] if lam < 0 else v[lam] + S[i] * qd[i]
    Sd = bracket(v, S)  # Ṡ_i = ad_{v_i} S_i (= ad_{v_λ} S_i, since ad_{S_i} S_i = 0)
    c = S * qdd[:, None] + Sd * qd[:, None]  # what joint i adds to its body's acceleration
    a = np.zeros((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: a_i = a_λ + S_i q̈_i + Ṡ_i q̇_i
        lam = robot.parent[i]
        a[i] = (a0 if lam < 0 else a[lam]) + c[i]
    # ψ_i = ad_{a_λ} S_i + ad_{v_λ} Ṡ_i = ad_{a_i} S_i + ad_{v_i} Ṡ_i (the q̇_i, q̈_i parts cancel: ad_X Y = −ad_Y X)
    psi = bracket(a, S) + bracket(v, Sd)
    P = inertia_apply(m, kin.h, kin.J, v)  # P_i = I_i v_i
    f = inertia_apply(m, kin.h, kin.J, a) - bracket_dual(v, P)  # f_i = I_i a_i − ad_{v_i}ᵀ P_i
    dh, dJ = inertia_rate(m, kin.h, kin.J, v)  # İ_i as (0, ḣ, J̇)
    hC, JC = kin.h, kin.J
    for i in reversed(range(n)):  # backward: composites IC, İC, PC, FC over subtrees
        lam = robot.parent[i]
        if lam >= 0:
            hC[lam] = hC[lam] + hC[i]
            JC[lam] = JC[lam] + JC[i]
            dh[lam] = dh[lam] + dh[i]
            dJ[lam] = dJ[lam] + dJ[i]
            P[lam] = P[lam] + P[i]
            f[lam] = f[lam] + f[i]
    mC = robot.constants.m_sub

    def IC(X):  # IC_k X for every k
        return inertia_apply(mC, hC, JC, X)

    def BC(X):  # BC_k X = İC_k X − ad_Xᵀ PC_k
        return inertia_apply(0.0, dh, dJ, X) - bracket_dual(X, P)

    U1 = IC(S)  # IC_i S_i
    U2 = inertia_apply(0.0, dh, dJ, S) + bracket_dual(S, P)  # BC_iᵀ S_i = İC_i S_i + ad_{S_i}ᵀ PC_i
    Phi_q = IC(psi) + BC(Sd) - bracket_dual(S, f)  # IC_k ψ_k + BC_k Ṡ_k − ad_{S_k}ᵀ FC_k
    Phi_v = 2.0 * IC(Sd) + BC(S)  # 2 IC_k Ṡ_k + BC_k S_k
    out = np.zeros((2, n, n, B), dtype=q.dtype)
    dq, dv = out[0], out[1]
    for i in range(n):
        j = robot.ancestors[i]  # j ⪯ i, root first
        # ∂τ_i/∂x_j for the ancestors j of i (and j = i)
        dq[i, j] = np.einsum("xb,jxb->jb", U1[i], psi[j]) + np.einsum("xb,jxb->jb", U2[i], Sd[j])
        dv[i, j] = 2.0 * np.einsum("xb,jxb->jb", U1[i], Sd[j]) + np.einsum("xb,jxb->jb", U2[i], S[j])
        # ∂τ_j/∂x_i for the strict ancestors j ≺ i
        s = j[:-1]
        dq[s, i] = np.einsum("jxb,xb->jb", S[s], Phi_q[i])
        dv[s, i] = np.einsum("jxb,xb->jb", S[s], Phi_v[i])
    return out

