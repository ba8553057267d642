"""Recursive Newton–Euler inverse dynamics, in world coordinates (twists ``(ω, v)``, wrenches ``(m, f)``).

Shapes: ``q``, ``qd``, ``qdd`` are ``(B, n)``; the result ``τ`` is ``(B, n)``.
Featherstone's vocabulary: ``S`` joint twists, ``v`` body twists, ``a`` body accelerations, ``f`` body wrenches.
Because every quantity is in frame 0 no transform is needed between a body and its parent: the world
joint twist ``S_i = Ad_{H_i^0} s_i`` carries the geometry, and its rate is ``Ṡ_i = ad_{v_i} S_i``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics, se3

Array = NDArray[np.float64]


def rnea(robot, q: Array, qd: Array, qdd: Array, gravity: bool = True) -> Array:
    """``τ = M(q) q̈ + C(q, q̇) q̇ + N(q)`` (with ``gravity=False``, without ``N``)."""
    B, n = q.shape
    kin = kinematics.forward(robot, q)
    S, I = kin.S, kin.I
    v = np.zeros((B, n, 6))
    a = np.zeros((B, n, 6))
    f = np.empty((B, n, 6))
    # the fixed base "accelerates" upwards: a_0 = (0, −g⃗), so gravity enters as an inertial force
    a0 = np.zeros((B, 6))
    if gravity:
        a0[:, 3:] = -robot.gravity
    for i in range(n):  # forward pass: twists and accelerations
        p = robot.parent[i]
        vp, ap = (np.zeros((B, 6)), a0) if p < 0 else (v[:, p], a[:, p])
        # v_i = v_λ + S_i q̇_i
        v[:, i] = vp + S[:, i] * qd[:, i : i + 1]
        # a_i = a_λ + S_i q̈_i + Ṡ_i q̇_i,  Ṡ_i = ad_{v_i} S_i
        a[:, i] = ap + S[:, i] * qdd[:, i : i + 1] + se3.bracket(v[:, i], S[:, i]) * qd[:, i : i + 1]
        # f_i = I_i a_i − ad_{v_i}ᵀ (I_i v_i)   (the rate of the body's momentum, eq. 6.3 in frame 0)
        h = np.einsum("bij,bj->bi", I[:, i], v[:, i])
        f[:, i] = np.einsum("bij,bj->bi", I[:, i], a[:, i]) - se3.bracket_dual(v[:, i], h)
    tau = np.empty((B, n))
    for i in reversed(range(n)):  # backward pass: each joint carries the wrench of its subtree
        # τ_i = S_iᵀ f_i
        tau[:, i] = np.einsum("bj,bj->b", S[:, i], f[:, i])
        p = robot.parent[i]
        if p >= 0:
            f[:, p] += f[:, i]
    return tau
