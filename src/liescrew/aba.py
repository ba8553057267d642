"""Articulated-body algorithm for forward dynamics, in world coordinates.

``q``, ``qd``, ``tau``: ``(B, n)`` → ``q̈``: ``(B, n)``. Vocabulary as Featherstone's: ``S``, ``v``, ``c`` (the
velocity-product acceleration ``Ṡ_i q̇_i``), ``IA``/``pA`` (articulated inertia and bias wrench), ``U``, ``D``,
``u``. In frame 0 nothing is transformed between a body and its parent.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics, se3

Array = NDArray[np.float64]


def aba(robot, q: Array, qd: Array, tau: Array) -> Array:
    """``q̈ = M⁻¹(τ − C q̇ − N)``; raises ``LinAlgError`` naming a joint that moves no mass."""
    B, n = q.shape
    kin = kinematics.forward(robot, q)
    S, IA = kin.S, kin.I.copy()
    v = np.zeros((B, n, 6))
    c = np.zeros((B, n, 6))
    pA = np.empty((B, n, 6))
    for i in range(n):  # forward pass: velocities and bias terms
        p = robot.parent[i]
        v[:, i] = (0.0 if p < 0 else v[:, p]) + S[:, i] * qd[:, i : i + 1]
        # c_i = Ṡ_i q̇_i = ad_{v_i} S_i q̇_i
        c[:, i] = se3.bracket(v[:, i], S[:, i]) * qd[:, i : i + 1]
        # pA_i = −ad_{v_i}ᵀ I_i v_i
        pA[:, i] = -se3.bracket_dual(v[:, i], np.einsum("bij,bj->bi", IA[:, i], v[:, i]))
    U = np.empty((B, n, 6))
    D = np.empty((B, n))
    u = np.empty((B, n))
    for i in reversed(range(n)):  # backward pass: articulated inertias
        U[:, i] = np.einsum("bij,bj->bi", IA[:, i], S[:, i])  # U_i = IA_i S_i
        D[:, i] = np.einsum("bj,bj->b", S[:, i], U[:, i])  # D_i = S_iᵀ U_i
        scale = np.maximum(1.0, np.abs(IA[:, i]).max(axis=(-1, -2)))
        if np.any(D[:, i] <= 1e-12 * scale):
            raise np.linalg.LinAlgError(
                f"M(q) is singular: joint '{robot.joint_names[i]}' moves no mass (articulated inertia "
                f"{D[:, i].min():.3g} along its axis)"
            )
        u[:, i] = tau[:, i] - np.einsum("bj,bj->b", S[:, i], pA[:, i])  # u_i = τ_i − S_iᵀ pA_i
        p = robot.parent[i]
        if p >= 0:
            # Ia = IA_i − U_i U_iᵀ / D_i,  pa = pA_i + Ia c_i + U_i u_i / D_i
            Ia = IA[:, i] - np.einsum("bi,bj->bij", U[:, i], U[:, i]) / D[:, i, None, None]
            pa = pA[:, i] + np.einsum("bij,bj->bi", Ia, c[:, i]) + U[:, i] * (u[:, i] / D[:, i])[:, None]
            IA[:, p] += Ia
            pA[:, p] += pa
    a0 = np.zeros((B, 6))
    a0[:, 3:] = -robot.gravity  # a_0 = (0, −g⃗)
    a = np.empty((B, n, 6))
    qdd = np.empty((B, n))
    for i in range(n):  # forward pass: accelerations
        p = robot.parent[i]
        ap = (a0 if p < 0 else a[:, p]) + c[:, i]  # a' = a_λ + c_i
        qdd[:, i] = (u[:, i] - np.einsum("bj,bj->b", U[:, i], ap)) / D[:, i]  # q̈_i = (u_i − U_iᵀ a') / D_i
        a[:, i] = ap + S[:, i] * qdd[:, i : i + 1]
    return qdd
