"""Recursive Newton–Euler inverse dynamics, Featherstone-style in body coordinates (twists ``(ω, v)``,
wrenches ``(m, f)``), and the gravity vector ``N(q)``.

Shapes: ``q``, ``qd``, ``qdd`` are ``(n, B)``, batch last (see :mod:`liescrew.soa`); ``τ`` is ``(n, B)``.
Vocabulary as spatial_v2: ``Xup`` the joint's pose in its parent body, ``H_i^λ(q) = (R, p)`` (twists go down
with ``Ad_{H_λ^i}``, wrenches come up with its transpose), ``S`` the joint screw (constant in body i), ``v``, ``a``
body twists and accelerations, ``f`` body wrenches. Each body's 6x6 inertia is constant in its own frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import bracket, bracket_dual, cross, dot, rotate_t, wrench_to_parent

Array = NDArray[np.float64]


def rnea(robot, q: Array, qd: Array, qdd: Array) -> Array:
    """``τ = M(q) q̈ + C(q, q̇) q̇ + N(q)``."""
    n, B = q.shape
    R, p = kinematics.local(robot, q)  # Xup_i = H_i^λ(q)
    S, I = robot.screw, robot.inertia
    v = np.empty((n, 6, B))
    a = np.empty((n, 6, B))
    f = np.empty((n, 6, B))
    # the fixed base "accelerates" upwards: a_0 = (0, −g⃗), so gravity enters as an inertial force
    a0 = np.broadcast_to(np.concatenate([np.zeros(3), -robot.gravity])[:, None], (6, B))
    for i in range(n):  # forward pass: twists, accelerations, wrenches, each in its body's frame
        lam = robot.parent[i]
        s = S[i][:, None]
        vp, ap = (np.zeros((6, B)), a0) if lam < 0 else (v[lam], a[lam])
        # (v_λ, a_λ) seen from body i: Ad_{H_λ^i} T = (Rᵀ ω, Rᵀ (v + ω × p)), both at once
        down = rotate_t(R[i], np.stack([vp[:3], vp[3:] + cross(vp[:3], p[i]), ap[:3], ap[3:] + cross(ap[:3], p[i])]))
        down = down.reshape(2, 6, B)
        # v_i = Xup v_λ + S_i q̇_i
        v[i] = down[0] + s * qd[i]
        # a_i = Xup a_λ + S_i q̈_i + ad_{v_i} S_i q̇_i
        a[i] = down[1] + s * qdd[i] + bracket(v[i], s) * qd[i]
        # f_i = I_i a_i − ad_{v_i}ᵀ (I_i v_i)   (the rate of the body's momentum, eq. 6.3)
        f[i] = I[i] @ a[i] - bracket_dual(v[i], I[i] @ v[i])
    tau = np.empty((n, B))
    for i in reversed(range(n)):  # backward pass: each joint carries the wrench of its subtree
        tau[i] = S[i] @ f[i]  # τ_i = S_iᵀ f_i
        lam = robot.parent[i]
        if lam >= 0:
            f[lam] += wrench_to_parent(R[i], p[i], f[i])  # f_λ += Xupᵀ f_i
    return tau


def gravity(robot, q: Array) -> Array:
    """``N(q)``: RNEA at rest. With ``q̇ = q̈ = 0`` every body has ``a_i = a_0 = (0, −g⃗)`` and
    ``f_i = I_i a_0 = (−h_i × g⃗, −m_i g⃗)``, so only first moments are needed, summed over subtrees."""
    n, B = q.shape
    kin = kinematics.world(robot, q, inertia=False)
    g = robot.gravity[:, None]
    mC = kin.m.copy()
    hC = kin.h.copy()
    N = np.empty((n, B))
    for i in reversed(range(n)):
        # τ_i = S_iᵀ (−hC_i × g⃗, −mC_i g⃗)
        N[i] = -dot(kin.S[i, :3], cross(hC[i], g)) - mC[i] * dot(kin.S[i, 3:], g)
        p = robot.parent[i]
        if p >= 0:
            mC[p] += mC[i]
            hC[p] += hC[i]
    return N
