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
    S = kin.S
    mC, hC, JC = kin.m.copy(), kin.h, kin.J
    v = np.empty((n, 6, B))
    Sd = np.empty((n, 6, B))
    dh = np.empty((n, 3, B))
    dJ = np.empty((n, 3, 3, B))
    P = np.empty((n, 6, B))
    for i in range(n):  # forward pass
        p = robot.parent[i]
        v[i] = (0.0 if p < 0 else v[p]) + S[i] * qd[i]  # v_i = v_λ + S_i q̇_i
        Sd[i] = bracket(v[i], S[i])  # Ṡ_i = ad_{v_i} S_i
        dh[i], dJ[i] = inertia_rate(kin.m[i], kin.h[i], kin.J[i], v[i])  # İ_i = −(ad_vᵀ I + I ad_v)
        P[i] = inertia_apply(kin.m[i], kin.h[i], kin.J[i], v[i])  # momentum I_i v_i
    for i in reversed(range(n)):  # backward pass: IC, İC and hC over subtrees
        p = robot.parent[i]
        if p >= 0:
            mC[p] += mC[i]
            hC[p] += hC[i]
            JC[p] += JC[i]
            dh[p] += dh[i]
            dJ[p] += dJ[i]
            P[p] += P[i]
    C = np.empty((n, n, B))
    for i in range(n):
        F1 = inertia_apply(mC[i], hC[i], JC[i], S[i])  # IC_i S_i
        F2 = inertia_apply(mC[i], hC[i], JC[i], Sd[i])  # IC_i Ṡ_i
        G = inertia_apply(0.0, dh[i], dJ[i], S[i])  # İC_i S_i  (the mass does not change)
        K = bracket_dual(S[i], P[i])  # ad_{S_i}ᵀ hC_i
        j = robot.ancestors[i]
        C[i] = 0.0
        C[:, i] = 0.0
        C[i, j] = (Sd[j] * F1[None]).sum(axis=1) + (S[j] * (0.5 * (G + K))[None]).sum(axis=1)
        C[j, i] = (S[j] * (F2 + 0.5 * (G - K))[None]).sum(axis=1)
    return C
