"""Articulated-body algorithm for forward dynamics, in world coordinates.

``q``, ``qd``, ``tau``: ``(n, B)`` batch last → ``q̈``: ``(n, B)``. Vocabulary as Featherstone's: ``S``, ``v``,
``c`` (the velocity-product acceleration ``Ṡ_i q̇_i``), ``IA``/``pA`` (articulated inertia, ``(n, 6, 6, B)``, and
bias wrench), ``U``, ``D``, ``u``. In frame 0 nothing is transformed between a body and its parent.

A floating robot's free base is a 6-DoF joint at the root with world screws ``S_b`` (the columns of
``Ad_{H_b^0}``), ``c_b = Ṡ_b T_b = ad_{V_b} V_b = 0``, whose articulated inertia is the whole robot's: its
``D_b = S_bᵀ IA_b S_b`` is 6x6 and ``Ṫ_b = D_b⁻¹ (τ_b − S_bᵀ (pA_b + IA_b a_0))`` is solved by an unrolled
``L D Lᵀ`` (:func:`liescrew.lie.soa.solve_spd`). ``q`` is then ``(7 + n, B)``, the rest ``(6 + n, B)``.

A joint's armature (its rotor's inertia, :meth:`liescrew.Robot.with_armature`) is part of its pivot,
``D_i = S_iᵀ IA_i S_i + armature_i``, as in Pinocchio: the whole recursion then solves ``(M + diag(armature)) q̈``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie.soa import bracket, bracket_dual, dot, inertia_apply, inertia_matrix, outer, solve_spd
from liescrew.multibody import kinematics

Array = NDArray[np.float64]


def articulated(robot, q: Array, qd: Array, tau: Array) -> tuple[Array, Array, Array]:
    """The recursion itself: ``(q̈, D, scale)``, each ``(n, B)``. ``D_i = S_iᵀ IA_i S_i`` is the articulated
    inertia along joint i and ``scale_i = tr IA_i ≥ max|IA_i|`` (IA_i is PSD) its scale, which ``Robot.forward_dynamics`` checks (naming the joint and the configuration).
    Straight-line in the values (no test on them), so that it can be traced (:mod:`liescrew.codegen.tracer`)."""
    kin = kinematics.world(robot, q)
    S, base = kin.S, kin.base
    (Tb, qd), (taub, tau) = kinematics.split(robot, qd, True), kinematics.split(robot, tau, True)
    n, B = S.shape[0], S.shape[-1]
    Vb = None if base is None else np.einsum("kxb,kb->xb", base.S, Tb)  # the base's world twist V_b = S_b T_b
    v = np.empty((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = v_λ + S_i q̇_i
        lam = robot.parent[i]
        vp = Vb if lam < 0 else v[lam]
        v[i] = S[i] * qd[i] if vp is None else vp + S[i] * qd[i]
    c = bracket(v, S) * qd[:, None]  # c_i = Ṡ_i q̇_i = ad_{v_i} S_i q̇_i
    pA = -bracket_dual(v, inertia_apply(kin.m, kin.h, kin.J, v))  # pA_i = −ad_{v_i}ᵀ I_i v_i
    IA = inertia_matrix(kin.m, kin.h, kin.J)  # IA_i = I_i
    U = np.empty((n, 6, B), dtype=q.dtype)
    D = np.empty((n, B), dtype=q.dtype)
    u = np.empty((n, B), dtype=q.dtype)
    scale = np.empty((n, B), dtype=q.dtype)
    if base is not None:  # the free base's own IA_b = I_b, pA_b = −ad_{V_b}ᵀ I_b V_b
        IAb = inertia_matrix(base.m, base.h, base.J)
        pAb = -bracket_dual(Vb, inertia_apply(base.m, base.h, base.J, Vb))
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero D_i is reported by the caller, by joint
        for i in reversed(range(n)):  # backward: articulated inertias
            U[i] = np.einsum("ijb,jb->ib", IA[i], S[i])  # U_i = IA_i S_i
            D[i] = dot(S[i], U[i])  # D_i = S_iᵀ U_i (+ the joint's armature, its rotor inertia along S_i)
            scale[i] = np.einsum("iib->b", IA[i])  # the trace ≥ max|IA_i| (IA_i is PSD)
            if robot.armature[i]:
                D[i] = D[i] + robot.armature[i]
                scale[i] = scale[i] + robot.armature[i]
            u[i] = tau[i] - dot(S[i], pA[i])  # u_i = τ_i − S_iᵀ pA_i
            lam = robot.parent[i]
            if lam >= 0 or base is not None:
                # Ia = IA_i − U_i U_iᵀ / D_i,  pa = pA_i + Ia c_i + U_i u_i / D_i
                Ia = IA[i] - outer(U[i], U[i] / D[i])
                pa = pA[i] + np.einsum("ijb,jb->ib", Ia, c[i]) + U[i] * (u[i] / D[i])
                if lam >= 0:
                    IA[lam] += Ia
                    pA[lam] += pa
                else:  # a root joint hangs from the free base
                    IAb, pAb = IAb + Ia, pAb + pa
        a0 = np.concatenate([np.zeros(3), -robot.gravity])[:, None]  # a_0 = (0, −g⃗)
        if base is not None:  # D_b Ṫ_b = τ_b − S_bᵀ (pA_b + IA_b a_0),  a_b = a_0 + S_b Ṫ_b  (c_b = 0)
            Ub = np.einsum("ijb,kjb->kib", IAb, base.S)  # U_b = IA_b S_b, six columns
            ub = taub - np.einsum("kxb,xb->kb", base.S, pAb + np.einsum("ijb,j->ib", IAb, a0[:, 0]))
            dTb, Db = solve_spd(np.einsum("kxb,lxb->klb", base.S, Ub), ub)
            a0 = a0 + np.einsum("kxb,kb->xb", base.S, dTb)
        a = np.empty((n, 6, B), dtype=q.dtype)
        qdd = np.empty((n, B), dtype=q.dtype)
        for i in range(n):  # forward: accelerations
            lam = robot.parent[i]
            ap = (a0 if lam < 0 else a[lam]) + c[i]  # a' = a_λ + c_i
            qdd[i] = (u[i] - dot(U[i], ap)) / D[i]  # q̈_i = (u_i − U_iᵀ a') / D_i
            a[i] = ap + S[i] * qdd[i]
    if base is None:
        return qdd, D, scale
    trace = np.broadcast_to(np.einsum("iib->b", IAb), (6, B))  # the base's pivots are checked on its scale
    return np.concatenate([dTb, qdd]), np.concatenate([Db, D]), np.concatenate([trace, scale])
