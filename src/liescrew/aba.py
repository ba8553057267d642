"""Articulated-body algorithm for forward dynamics, in world coordinates.

``q``, ``qd``, ``tau``: ``(n, B)`` batch last → ``q̈``: ``(n, B)``. Vocabulary as Featherstone's: ``S``, ``v``,
``c`` (the velocity-product acceleration ``Ṡ_i q̇_i``), ``IA``/``pA`` (articulated inertia, ``(6, 6, B)``, and
bias wrench), ``U``, ``D``, ``u``. In frame 0 nothing is transformed between a body and its parent.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import bracket, bracket_dual, dot, inertia_apply, inertia_matrix, matvec, outer

Array = NDArray[np.float64]


def aba(robot, q: Array, qd: Array, tau: Array) -> Array:
    """``q̈ = M⁻¹(τ − C q̇ − N)``; raises ``LinAlgError`` naming a joint that moves no mass."""
    n, B = q.shape
    kin = kinematics.world(robot, q)
    S = kin.S
    v = np.empty((n, 6, B))
    c = np.empty((n, 6, B))
    pA = np.empty((n, 6, B))
    IA = np.empty((n, 6, 6, B))
    for i in range(n):  # forward pass: velocities and bias terms
        p = robot.parent[i]
        v[i] = (0.0 if p < 0 else v[p]) + S[i] * qd[i]  # v_i = v_λ + S_i q̇_i
        c[i] = bracket(v[i], S[i]) * qd[i]  # c_i = Ṡ_i q̇_i = ad_{v_i} S_i q̇_i
        # pA_i = −ad_{v_i}ᵀ I_i v_i,  IA_i = I_i
        pA[i] = -bracket_dual(v[i], inertia_apply(kin.m[i], kin.h[i], kin.J[i], v[i]))
        IA[i] = inertia_matrix(kin.m[i], kin.h[i], kin.J[i])
    U = np.empty((n, 6, B))
    D = np.empty((n, B))
    u = np.empty((n, B))
    for i in reversed(range(n)):  # backward pass: articulated inertias
        U[i] = matvec(IA[i], S[i])  # U_i = IA_i S_i
        D[i] = dot(S[i], U[i])  # D_i = S_iᵀ U_i
        scale = np.maximum(1.0, np.abs(IA[i]).max(axis=(0, 1)))
        if np.any(D[i] <= 1e-12 * scale):
            raise np.linalg.LinAlgError(
                f"M(q) is singular: joint '{robot.joint_names[i]}' moves no mass (articulated inertia "
                f"{D[i].min():.3g} along its axis)"
            )
        u[i] = tau[i] - dot(S[i], pA[i])  # u_i = τ_i − S_iᵀ pA_i
        p = robot.parent[i]
        if p >= 0:
            # Ia = IA_i − U_i U_iᵀ / D_i,  pa = pA_i + Ia c_i + U_i u_i / D_i
            Ia = IA[i] - outer(U[i], U[i] / D[i])
            IA[p] += Ia
            pA[p] += pA[i] + matvec(Ia, c[i]) + U[i] * (u[i] / D[i])
    a0 = np.concatenate([np.zeros(3), -robot.gravity])[:, None]  # a_0 = (0, −g⃗)
    a = np.empty((n, 6, B))
    qdd = np.empty((n, B))
    for i in range(n):  # forward pass: accelerations
        p = robot.parent[i]
        ap = (a0 if p < 0 else a[p]) + c[i]  # a' = a_λ + c_i
        qdd[i] = (u[i] - dot(U[i], ap)) / D[i]  # q̈_i = (u_i − U_iᵀ a') / D_i
        a[i] = ap + S[i] * qdd[i]
    return qdd
