"""An O(n²) recursion for the Christoffel-consistent Coriolis matrix ``C(q, q̇)``, in world coordinates.

Derivation (ours; the same matrix as Echeandia & Wensing 2021, "Numerical methods to compute the Coriolis
matrix and Christoffel symbols for rigid-body systems", and as Pinocchio's ``computeCoriolisMatrix``):
``C_ij = Σ_k Γ_ijk q̇_k = ½(Ṁ + A − Aᵀ)_ij`` with ``A = ∂(M q̇)/∂q``. With world joint twists ``S_i``,
their rates ``Ṡ_i = ad_{v_i} S_i``, composite inertias ``IC_i``, their rates ``İC_i = Σ_{subtree} −(ad_vᵀ I + I ad_v)``
and composite momenta ``hC_i = Σ_{subtree} I v``, for every ancestor j ⪯ i:

    C_ij = Ṡ_jᵀ IC_i S_i + ½ S_jᵀ (İC_i S_i + ad_{S_i}ᵀ hC_i)
    C_ji = S_jᵀ IC_i Ṡ_i + ½ S_jᵀ (İC_i S_i − ad_{S_i}ᵀ hC_i)

(zero for joints on different branches). Shapes: ``q``, ``qd`` ``(n, B)`` batch last → ``(n, n, B)``.

A floating robot's free base is a 6-column block at the root, an ancestor of every joint: its world screws
``S_b`` (the columns of ``Ad_{H_b^0}``) move with the base's world twist ``V_b = S_b T_b``, ``Ṡ_b = ad_{V_b} S_b``,
its composite is the whole robot; the same two formulas fill its rows and columns (within the base block the two
agree, both ``i`` and ``j`` having the same composite). Then ``q`` is ``(7 + n, B)``, ``qd`` ``(6 + n, B)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie.soa import bracket, bracket_dual, inertia_apply, inertia_rate
from liescrew.multibody import kinematics

Array = NDArray[np.float64]


def coriolis(robot, q: Array, qd: Array) -> Array:
    kin = kinematics.world(robot, q)
    S, m, base = kin.S, kin.m, kin.base
    Tb, qd = kinematics.split(robot, qd, velocity=True)
    n, B, o = S.shape[0], S.shape[-1], 0 if base is None else 6  # o: the joints' offset in C
    Vb = None if base is None else np.einsum("kxb,kb->xb", base.S, Tb)  # the base's world twist V_b = S_b T_b
    v = np.empty((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = v_λ + S_i q̇_i
        lam = robot.parent[i]
        vp = Vb if lam < 0 else v[lam]
        v[i] = S[i] * qd[i] if vp is None else vp + S[i] * qd[i]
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
    F1, H3, H4 = _products(robot.constants.m_sub, hC, JC, dh, dJ, P, S, Sd)
    C = np.zeros((o + n, o + n, B), dtype=q.dtype)
    for i in range(n):
        # for j ⪯ i:  C_ij = Ṡ_jᵀ F1_i + S_jᵀ ½(G + K)_i  and  C_ji = S_jᵀ (F2 + ½(G − K))_i
        j = robot.ancestors[i]
        C[o + i, o + j] = np.einsum("jxb,xb->jb", Sd[j], F1[i]) + np.einsum("jxb,xb->jb", S[j], H3[i])
        C[o + j, o + i] = np.einsum("jxb,xb->jb", S[j], H4[i])
    if base is not None:  # the base's six columns: an ancestor j of every joint i, and of each other
        k, r, Sb = robot.constants.base, robot.constants.roots, base.S
        Sdb = bracket(Vb, Sb)  # Ṡ_b = ad_{V_b} S_b
        dhb, dJb = inertia_rate(k.m, base.h, base.J, Vb)
        total = lambda own, x: own + x[r].sum(axis=0)  # noqa: E731  (the base's composite: itself + the roots')
        Fb1, Hb3, _ = _products(
            k.m_tot,
            total(base.h, hC),
            total(base.J, JC),
            total(dhb, dh),
            total(dJb, dJ),
            total(inertia_apply(k.m, base.h, base.J, Vb), P),
            Sb,
            Sdb,
        )
        C[:6, :6] = np.einsum("lxb,kxb->klb", Sdb, Fb1) + np.einsum("lxb,kxb->klb", Sb, Hb3)
        C[6:, :6] = np.einsum("kxb,ixb->ikb", Sdb, F1) + np.einsum("kxb,ixb->ikb", Sb, H3)
        C[:6, 6:] = np.einsum("kxb,ixb->kib", Sb, H4)
    return C


def _products(mC, hC, JC, dh, dJ, P, S, Sd) -> tuple[Array, Array, Array]:
    """``F1 = IC S``, ``H3 = ½(G + K)``, ``H4 = IC Ṡ + ½(G − K)`` with ``G = İC S``, ``K = ad_Sᵀ hC``."""
    F1 = inertia_apply(mC, hC, JC, S)  # IC_i S_i
    F2 = inertia_apply(mC, hC, JC, Sd)  # IC_i Ṡ_i
    G = inertia_apply(0.0, dh, dJ, S)  # İC_i S_i  (the mass does not change)
    K = bracket_dual(S, P)  # ad_{S_i}ᵀ hC_i
    return F1, 0.5 * (G + K), F2 + 0.5 * (G - K)
