"""Analytic derivatives of inverse dynamics, ``∂τ/∂q`` and ``∂τ/∂q̇``, by an O(n·depth) recursion in world
coordinates. Shapes: ``q`` ``(nq, B)``, ``qd``, ``qdd`` ``(nv, B)`` batch last → two ``(nv, nv, B)`` (``nq = nv = n``
for a fixed base; a floating robot's free base, its six coordinates first, is :func:`_base_derivatives`).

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

zero across branches, where ``BC_iᵀ S_i = İC_i S_i + ad_{S_i}ᵀ PC_i`` (as in :mod:`liescrew.algorithms.coriolis`). A prismatic
joint is a screw like any other (``S = (0, a)``). ``∂τ/∂q̈ = M``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie.soa import bracket, bracket_dual, inertia_apply, inertia_rate
from liescrew.multibody import kinematics

Array = NDArray[np.float64]


def rnea_derivatives(robot, q: Array, qd: Array, qdd: Array) -> Array:
    """``(∂τ/∂q, ∂τ/∂q̇)`` as one ``(2, nv, nv, B)`` array, ``[0, i, k] = ∂τ_i/∂q_k``, ``[1, i, k] = ∂τ_i/∂q̇_k``
    (``q`` ``(nq, B)``; a floating robot's base block first, ``∂/∂q`` along the base's body twist)."""
    kin = kinematics.world(robot, q)
    (vb, qd), (ab, qdd) = kinematics.split(robot, qd, True), kinematics.split(robot, qdd, True)
    n, B = qd.shape
    S, m, base = kin.S, kin.m, kin.base
    a0 = np.concatenate([0 * robot.gravity, -robot.gravity])[:, None] + 0 * q[0]  # a_0 = (0, −g⃗)
    if base is not None:  # the free base: world twist V_b = Σ_k S_bk T_bk, acceleration a_0 + Σ_k S_bk Ṫ_bk
        Sb = base.S
        Vb = np.einsum("kxb,kb->xb", Sb, vb)
        Ab = a0 + np.einsum("kxb,kb->xb", Sb, ab)
    v = np.zeros((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = v_λ + S_i q̇_i
        lam = robot.parent[i]
        v[i] = (v[lam] if lam >= 0 else 0 if base is None else Vb) + S[i] * qd[i]
    Sd = bracket(v, S)  # Ṡ_i = ad_{v_i} S_i (= ad_{v_λ} S_i, since ad_{S_i} S_i = 0)
    c = S * qdd[:, None] + Sd * qd[:, None]  # what joint i adds to its body's acceleration
    a = np.zeros((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: a_i = a_λ + S_i q̈_i + Ṡ_i q̇_i
        lam = robot.parent[i]
        a[i] = (a[lam] if lam >= 0 else a0 if base is None else Ab) + c[i]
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

    IC = lambda X: inertia_apply(mC, hC, JC, X)  # noqa: E731  IC_k X for every k
    G = inertia_apply(0.0, dh, dJ, S)  # İC_i S_i
    K = bracket_dual(S, P)  # ad_{S_i}ᵀ PC_i
    U1 = IC(S)  # IC_i S_i
    U2 = G + K  # BC_iᵀ S_i = İC_i S_i + ad_{S_i}ᵀ PC_i
    # with BC_k X = İC_k X − ad_Xᵀ PC_k:
    Phi_q = (
        IC(psi) + inertia_apply(0.0, dh, dJ, Sd) - bracket_dual(Sd, P) - bracket_dual(S, f)
    )  # IC ψ + BC Ṡ − ad_Sᵀ FC
    Phi_v = 2.0 * IC(Sd) + G - K  # 2 IC_k Ṡ_k + BC_k S_k
    o = 0 if base is None else 6
    out = np.zeros((2, o + n, o + n, B), dtype=q.dtype)
    dq, dv = out[0, o:, o:], out[1, o:, o:]
    for i in range(n):
        j = robot.ancestors[i]  # j ⪯ i, root first
        # ∂τ_i/∂x_j for the ancestors j of i (and j = i)
        dq[i, j] = np.einsum("xb,jxb->jb", U1[i], psi[j]) + np.einsum("xb,jxb->jb", U2[i], Sd[j])
        dv[i, j] = 2.0 * np.einsum("xb,jxb->jb", U1[i], Sd[j]) + np.einsum("xb,jxb->jb", U2[i], S[j])
        # ∂τ_j/∂x_i for the strict ancestors j ≺ i
        s = j[:-1]
        dq[s, i] = np.einsum("jxb,xb->jb", S[s], Phi_q[i])
        dv[s, i] = np.einsum("jxb,xb->jb", S[s], Phi_v[i])
    if base is not None:
        _base_derivatives(robot, out, a0, Sb, Vb, base, U1, U2, Phi_q, Phi_v, hC, JC, dh, dJ, P)
    return out


def _base_derivatives(robot, out, a0, Sb, Vb, base, U1, U2, Phi_q, Phi_v, hC, JC, dh, dJ, P) -> None:
    """The free base's rows and columns of :func:`rnea_derivatives`, written into ``out`` ``(2, 6 + n, 6 + n, B)``.

    The base's six coordinates are six screws ``S_bk`` (the columns of ``Ad_{H_b^0}``) on one body, every body's
    ancestor and each other's: moving ``q_bk`` (``H_b → H_b exp(ê_k ε)``) turns the whole robot, base included,
    about ``S_bk``, and leaves only ``a_0`` behind. In the terms of the module's derivation: ``ψ_bk = ad_{a_0} S_bk``
    and no ``Ṡ`` (the parent, the world, does not move). For ``q̇``, ``∂v_j/∂T_bk = S_bk`` and (the base's own
    ``Σ_k ad_{V_b} S_bk T_bk = ad_{V_b} V_b`` is zero) ``∂a_j/∂T_bk = ad_{S_bk}(v_j − V_b) = ad_{S_bk} v_j + E_bk``
    with ``E_bk = ad_{V_b} S_bk`` in place of a joint's ``2 Ṡ_k``. The base's generalized force is ``S_bᵀ F_T``, the
    whole robot's wrench; ``IC_T``, ``İC_T``, ``PC_T``, ``FC_T`` are the whole robot's composites."""
    roots = robot.constants.roots
    Ib = base.m, base.h, base.J
    Pb = inertia_apply(*Ib, Vb)  # the base's own P_b = I_b V_b and İ_b (its f_b cancels: FC_T only turns)
    dhb, dJb = inertia_rate(*Ib, Vb)
    # the whole robot's composites: the base plus the subtrees hanging from it
    hT, JT = base.h + hC[roots].sum(axis=0), base.J + JC[roots].sum(axis=0)
    dhT, dJT = dhb + dh[roots].sum(axis=0), dJb + dJ[roots].sum(axis=0)
    PT = Pb + P[roots].sum(axis=0)
    psi_b = bracket(a0[None], Sb)  # ψ_bk = ad_{a_0} S_bk
    E_b = bracket(Vb[None], Sb)  # E_bk = ad_{V_b} S_bk
    U1T = inertia_apply(robot.constants.base.m_tot, hT, JT, Sb)  # IC_T S_bl
    U2T = inertia_apply(0.0, dhT, dJT, Sb) + bracket_dual(Sb, PT[None])  # BC_Tᵀ S_bl = İC_T S_bl + ad_{S_bl}ᵀ PC_T
    dq, dv = out[0], out[1]
    # joints i below the base (k ⪯ i): ∂τ_i/∂q_bk = (IC_i S_i)ᵀ ψ_bk,  ∂τ_i/∂T_bk = (IC_i S_i)ᵀ E_bk + (BC_iᵀ S_i)ᵀ S_bk
    dq[6:, :6] = np.einsum("ixb,kxb->ikb", U1, psi_b)
    dv[6:, :6] = np.einsum("ixb,kxb->ikb", U1, E_b) + np.einsum("ixb,kxb->ikb", U2, Sb)
    # the base's own block, the same with the whole robot's composites
    dq[:6, :6] = np.einsum("lxb,kxb->lkb", U1T, psi_b)
    dv[:6, :6] = np.einsum("lxb,kxb->lkb", U1T, E_b) + np.einsum("lxb,kxb->lkb", U2T, Sb)
    # the base's rows for the joints k below it (base ≺ k): S_blᵀ Φ_k
    dq[:6, 6:] = np.einsum("lxb,kxb->lkb", Sb, Phi_q)
    dv[:6, 6:] = np.einsum("lxb,kxb->lkb", Sb, Phi_v)


def wrench_torque_derivative(robot, q: Array, wrenches: dict, frame: str = "local") -> Array:
    """``∂(Σ_links J_linkᵀ W_link)/∂q``, ``(B, nq) -> (B, nv, nv)`` (batch first, as :mod:`liescrew.algorithms.jacobian`), for
    wrenches ``W = (m, f)`` held constant in ``frame`` (each ``(6,)`` or ``(B, 6)``). With ``W⁰`` the wrench in world
    coordinates and ``τ_j = S_jᵀ W⁰`` for the joints ``j ⪯ b`` that move the link's body ``b`` (a floating robot's
    base coordinates are six more screws ``S_bk``, ancestors of every body and of each other, never strictly):

    - ``"world"``: ``W⁰`` is fixed, only ``S_j`` turns: ``∂τ_j/∂q_k = (ad_{S_k} S_j)ᵀ W⁰`` for ``k ⪯ j``;
    - ``"local"``: ``W⁰ = Ad_{H_0^link}ᵀ W`` turns with the link, ``∂W⁰/∂q_k = −ad_{S_k}ᵀ W⁰``: the two cancel for
      ``k ⪯ j``, and ``∂τ_j/∂q_k = (ad_{S_j} S_k)ᵀ W⁰`` for ``j ≺ k ⪯ b``;
    - ``"local_world_aligned"``: ``W⁰ = (m + p × f, f)`` with the link origin ``p`` moving at ``ṗ_k = ω_k × p + v_k``
      per unit ``q̇_k``: the world case plus ``ω_jᵀ (ṗ_k × f)`` for ``j, k ⪯ b``.
    """
    from liescrew.algorithms import jacobian as _jacobian

    if frame not in _jacobian.FRAMES:
        raise ValueError(f"frame must be one of {', '.join(_jacobian.FRAMES)}, got {frame!r}")
    B, nv = q.shape[0], robot.nv
    D = np.zeros((B, nv, nv))
    if not wrenches:
        return D
    kin = kinematics.forward(robot, q)
    S, anc, Hb = kinematics.columns(robot, q, kin)  # anc[a, b] = a ⪯ b (the base's six first, if floating)
    strict = anc & ~anc.T  # a ≺ b
    w, v = S[..., :3], S[..., 3:]
    wk, vk, wj, vj = w[:, None], v[:, None], w[:, :, None], v[:, :, None]
    AD = np.concatenate([np.cross(wk, wj), np.cross(wk, vj) + np.cross(vk, wj)], axis=-1)  # [b, j, k] = ad_{S_k} S_j
    for link, W in wrenches.items():
        W = np.asarray(W, dtype=float)
        if W.shape[-1:] != (6,):
            raise ValueError(f"the wrench on {link!r} must have shape (..., 6) (moment first), got {W.shape}")
        W = np.broadcast_to(W, (B, 6)) if W.ndim == 1 else W.reshape(-1, 6)
        body, H_lb = _jacobian.link_frame(robot, link)
        if body < 0 and Hb is None:
            continue  # welded to the fixed base: no joint feels it
        H = (kin.H[:, body] if body >= 0 else Hb) @ H_lb
        R, p = H[:, :3, :3], H[:, :3, 3]
        moves = kinematics.moving(robot, anc, body)  # j ⪯ body
        below = anc.T & moves[:, None]  # [j, k]: k ⪯ j ⪯ body
        if frame == "local":
            Rm, Rf = np.einsum("bij,bj->bi", R, W[:, :3]), np.einsum("bij,bj->bi", R, W[:, 3:])
            W0 = np.concatenate([Rm + np.cross(p, Rf), Rf], axis=-1)
            above = strict & moves[None, :]  # [j, k]: j ≺ k ⪯ body
            D -= np.einsum("bjkx,bx->bjk", AD, W0) * above
            continue
        m, f = W[:, :3], W[:, 3:]
        W0 = W if frame == "world" else np.concatenate([m + np.cross(p, f), f], axis=-1)
        D += np.einsum("bjkx,bx->bjk", AD, W0) * below
        if frame == "local_world_aligned":
            pd = np.cross(w, p[:, None]) + v  # ṗ_k = ω_k × p + v_k
            both = moves[:, None] & moves[None, :]
            D += np.einsum("bjx,bkx->bjk", w, np.cross(pd, f[:, None])) * both
    return D
