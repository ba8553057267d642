"""An O(n²) recursion for the Christoffel-consistent Coriolis matrix ``C(q, q̇)``, in world coordinates.

Derivation (ours; the same matrix as Echeandia & Wensing 2021, "Numerical methods to compute the Coriolis
matrix and Christoffel symbols for rigid-body systems", and as Pinocchio's ``computeCoriolisMatrix``):
``C_ij = Σ_k Γ_ijk q̇_k = ½(Ṁ + A − Aᵀ)_ij`` with ``A = ∂(M q̇)/∂q``. With world joint twists ``S_i``,
their rates ``Ṡ_i = ad_{v_i} S_i``, composite inertias ``IC_i``, their rates ``İC_i = Σ_{subtree} −(ad_vᵀ I + I ad_v)``
and composite momenta ``hC_i = Σ_{subtree} I v``, for every ancestor j ⪯ i:

    C_ij = Ṡ_jᵀ IC_i S_i + ½ S_jᵀ (İC_i S_i + ad_{S_i}ᵀ hC_i)
    C_ji = S_jᵀ IC_i Ṡ_i + ½ S_jᵀ (İC_i S_i − ad_{S_i}ᵀ hC_i)

(zero for joints on different branches). Shapes: ``q``, ``qd`` ``(n, B)`` batch last → ``(n, n, B)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import bracket, bracket_dual, inertia_apply, inertia_rate

Array = NDArray[np.float64]


def coriolis(robot, q: Array, qd: Array) -> Array:
    n, B = q.shape
    kin = kinematics.world(robot, q)
    S, m = kin.S, kin.m
    v = np.empty((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = v_λ + S_i q̇_i
        lam = robot.parent[i]
        v[i] = S[i] * qd[i] if lam < 0 else v[lam] + S[i] * qd[i]
    Sd = bracket(v, S)  # Ṡ_i = ad_{v_i} S_i
    dh, dJ = inertia_rate(m, kin.h, kin.J, v)  # İ_i = −(ad_vᵀ I + I ad_v), as (0, ḣ, J̇)
    P = inertia_apply(m, kin.h, kin.J, v)  # momenta I_i v_i
    hC, JC = kin.h, kin.J
    for i in reversed(range(n)):  # backward: IC, İC and hC over subtrees
        lam = robot.parent[i]
        if lam >= 0:
            hC[lam] += hC[i]
            JC[lam] += JC[i]
            dh[lam] += dh[i]
            dJ[lam] += dJ[i]
            P[lam] += P[i]
    mC = robot.constants.m_sub
    F1 = inertia_apply(mC, hC, JC, S)  # IC_i S_i
    F2 = inertia_apply(mC, hC, JC, Sd)  # IC_i Ṡ_i
    G = inertia_apply(0.0, dh, dJ, S)  # İC_i S_i  (the mass does not change)
    K = bracket_dual(S, P)  # ad_{S_i}ᵀ hC_i
    H3, H4 = 0.5 * (G + K), F2 + 0.5 * (G - K)
    C = np.zeros((n, n, B), dtype=q.dtype)
    for i in range(n):
        # for j ⪯ i:  C_ij = Ṡ_jᵀ F1_i + S_jᵀ ½(G + K)_i  and  C_ji = S_jᵀ (F2 + ½(G − K))_i
        j = robot.ancestors[i]
        C[i, j] = np.einsum("jxb,xb->jb", Sd[j], F1[i]) + np.einsum("jxb,xb->jb", S[j], H3[i])
        C[j, i] = np.einsum("jxb,xb->jb", S[j], H4[i])
    return C
