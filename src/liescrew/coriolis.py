"""An O(n²) recursion for the Christoffel-consistent Coriolis matrix ``C(q, q̇)``, in world coordinates.

Derivation (ours; the same matrix as Echeandia & Wensing 2021, "Numerical methods to compute the Coriolis
matrix and Christoffel symbols for rigid-body systems", and as Pinocchio's ``computeCoriolisMatrix``):
``C_ij = Σ_k Γ_ijk q̇_k = ½(Ṁ + A − Aᵀ)_ij`` with ``A = ∂(M q̇)/∂q``. With world joint twists ``S_i``,
their rates ``Ṡ_i = ad_{v_i} S_i``, composite inertias ``IC_i``, their rates ``İC_i = Σ_{subtree} −(ad_vᵀ I + I ad_v)``
and composite momenta ``hC_i = Σ_{subtree} I v``, for every ancestor j ⪯ i:

    C_ij = Ṡ_jᵀ IC_i S_i + ½ S_jᵀ (İC_i S_i + ad_{S_i}ᵀ hC_i)
    C_ji = S_jᵀ IC_i Ṡ_i + ½ S_jᵀ (İC_i S_i − ad_{S_i}ᵀ hC_i)

(zero for joints on different branches). Shapes: ``q``, ``qd`` ``(B, n)`` → ``(B, n, n)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics, se3

Array = NDArray[np.float64]


def coriolis(robot, q: Array, qd: Array) -> Array:
    B, n = q.shape
    kin = kinematics.forward(robot, q)
    S, I = kin.S, kin.I
    v = np.zeros((B, n, 6))
    Sd = np.empty((B, n, 6))
    for i in range(n):  # forward pass: v_i = v_λ + S_i q̇_i, Ṡ_i = ad_{v_i} S_i
        p = robot.parent[i]
        v[:, i] = (0.0 if p < 0 else v[:, p]) + S[:, i] * qd[:, i : i + 1]
        Sd[:, i] = se3.bracket(v[:, i], S[:, i])
    adv = se3.ad(v)  # (B, n, 6, 6)
    IC = I.copy()
    dIC = -(np.swapaxes(adv, -1, -2) @ I + I @ adv)  # İ_i = −(ad_{v_i}ᵀ I_i + I_i ad_{v_i})
    hC = np.einsum("bnij,bnj->bni", I, v)  # h_i = I_i v_i
    for i in reversed(range(n)):  # backward pass: accumulate over subtrees
        p = robot.parent[i]
        if p >= 0:
            IC[:, p] += IC[:, i]
            dIC[:, p] += dIC[:, i]
            hC[:, p] += hC[:, i]
    F1 = np.einsum("bnij,bnj->bni", IC, S)  # IC_i S_i
    F2 = np.einsum("bnij,bnj->bni", IC, Sd)  # IC_i Ṡ_i
    G = np.einsum("bnij,bnj->bni", dIC, S)  # İC_i S_i
    K = se3.bracket_dual(S, hC)  # ad_{S_i}ᵀ hC_i
    F3, F4 = 0.5 * (G + K), F2 + 0.5 * (G - K)
    C = np.zeros((B, n, n))
    for i in range(n):
        j = robot.ancestors[i]  # j ⪯ i
        C[:, i, j] = np.einsum("bjk,bk->bj", Sd[:, j], F1[:, i]) + np.einsum("bjk,bk->bj", S[:, j], F3[:, i])
        C[:, j, i] = np.einsum("bjk,bk->bj", S[:, j], F4[:, i])
    return C
