"""Articulated-body algorithm for forward dynamics, in world coordinates.

``q``, ``qd``, ``tau``: ``(n, B)`` batch last → ``q̈``: ``(n, B)``. Vocabulary as Featherstone's: ``S``, ``v``,
``c`` (the velocity-product acceleration ``Ṡ_i q̇_i``), ``IA``/``pA`` (articulated inertia, ``(n, 6, 6, B)``, and
bias wrench), ``U``, ``D``, ``u``. In frame 0 nothing is transformed between a body and its parent.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import bracket, bracket_dual, dot, inertia_apply, inertia_matrix, outer

Array = NDArray[np.float64]


def aba(robot, q: Array, qd: Array, tau: Array) -> Array:
    """``q̈ = M⁻¹(τ − C q̇ − N)``. A joint that moves no mass gives ``inf``/``nan``: the wrapper
    (``Robot.forward_dynamics``) checks the pivots of :func:`aba_pivots` and names it."""
    return aba_pivots(robot, q, qd, tau)[0]


def aba_pivots(robot, q: Array, qd: Array, tau: Array) -> tuple[Array, Array, Array]:
    """:func:`aba` and its pivots: ``(q̈, D, scale)``, each ``(n, B)``, ``D_i = S_iᵀ IA_i S_i`` and
    ``scale_i = trace IA_i`` (≥ ``max|IA_i|``, ``IA_i`` being PSD)."""
    n, B = q.shape
    kin = kinematics.world(robot, q)
    S = kin.S
    v = np.empty((n, 6, B))
    for i in range(n):  # forward: v_i = v_λ + S_i q̇_i
        lam = robot.parent[i]
        v[i] = S[i] * qd[i] if lam < 0 else v[lam] + S[i] * qd[i]
    c = bracket(v, S) * qd[:, None]  # c_i = Ṡ_i q̇_i = ad_{v_i} S_i q̇_i
    pA = -bracket_dual(v, inertia_apply(kin.m, kin.h, kin.J, v))  # pA_i = −ad_{v_i}ᵀ I_i v_i
    IA = inertia_matrix(kin.m, kin.h, kin.J)  # IA_i = I_i
    U = np.empty((n, 6, B))
    D = np.empty((n, B))
    u = np.empty((n, B))
    scale = np.empty((n, B))
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero D_i is reported by the wrapper, by joint
        for i in reversed(range(n)):  # backward: articulated inertias
            U[i] = np.einsum("ijb,jb->ib", IA[i], S[i])  # U_i = IA_i S_i
            D[i] = dot(S[i], U[i])  # D_i = S_iᵀ U_i
            scale[i] = np.einsum("iib->b", IA[i])  # the trace ≥ max|IA_i| (IA_i is PSD)
            u[i] = tau[i] - dot(S[i], pA[i])  # u_i = τ_i − S_iᵀ pA_i
            lam = robot.parent[i]
            if lam >= 0:
                # Ia = IA_i − U_i U_iᵀ / D_i,  pa = pA_i + Ia c_i + U_i u_i / D_i
                Ia = IA[i] - outer(U[i], U[i] / D[i])
                IA[lam] += Ia
                pA[lam] += pA[i] + np.einsum("ijb,jb->ib", Ia, c[i]) + U[i] * (u[i] / D[i])
    a0 = np.concatenate([np.zeros(3), -robot.gravity])[:, None]  # a_0 = (0, −g⃗)
    a = np.empty((n, 6, B))
    qdd = np.empty((n, B))
    for i in range(n):  # forward: accelerations
        lam = robot.parent[i]
        ap = (a0 if lam < 0 else a[lam]) + c[i]  # a' = a_λ + c_i
        qdd[i] = (u[i] - dot(U[i], ap)) / D[i]  # q̈_i = (u_i − U_iᵀ a') / D_i
        a[i] = ap + S[i] * qdd[i]
    return qdd, D, scale
