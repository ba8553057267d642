"""Recursive Newton–Euler inverse dynamics, Featherstone-style in body coordinates (twists ``(ω, v)``,
wrenches ``(m, f)``), and the gravity vector ``N(q)``.

Shapes: ``q``, ``qd``, ``qdd`` are ``(n, B)``, batch last; per-joint quantities are ``(n, 6, B)`` (see
:mod:`liescrew.soa`). Vocabulary as spatial_v2: ``Xup`` the joint's pose in its parent body,
``H_i^λ(q) = (R, p)`` (twists go down with ``Ad_{H_λ^i}``, wrenches come up with its transpose), ``S`` the joint
screw (constant in body i), ``v``, ``a`` body twists and accelerations, ``f`` body wrenches. Each body's 6x6
inertia is constant in its own frame. Only the recursions loop over joints; the rest is done for all at once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import bracket, bracket_dual, cross, dot, twist_to_child, wrench_to_parent

Array = NDArray[np.float64]


def rnea(robot, q: Array, qd: Array, qdd: Array) -> Array:
    """``τ = M(q) q̈ + C(q, q̇) q̇ + N(q)``, ``(n, B)``."""
    n, B = q.shape
    k = robot.constants
    R, p = kinematics.local(robot, q)  # Xup_i = H_i^λ(q)
    S, I = k.screw, robot.inertia  # I_i: constant in body i's frame
    v = np.empty((n, 6, B), dtype=q.dtype)
    a = np.empty((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = Xup_i v_λ + S_i q̇_i
        lam = robot.parent[i]
        v[i] = S[i] * qd[i] if lam < 0 else twist_to_child(R[i], p[i], v[lam]) + S[i] * qd[i]
    # the part of a_i that body i adds itself: S_i q̈_i + ad_{v_i} S_i q̇_i
    c = S * qdd[:, None] + bracket(v, S) * qd[:, None]
    # the fixed base "accelerates" upwards, a_0 = (0, −g⃗), so gravity enters as an inertial force
    a0 = np.broadcast_to(np.concatenate([np.zeros(3), -robot.gravity])[:, None], (6, B))
    for i in range(n):  # forward: a_i = Xup_i a_λ + S_i q̈_i + ad_{v_i} S_i q̇_i
        lam = robot.parent[i]
        a[i] = twist_to_child(R[i], p[i], a0 if lam < 0 else a[lam]) + c[i]
    # f_i = I_i a_i − ad_{v_i}ᵀ (I_i v_i)   (the rate of the body's momentum, eq. 6.3), all bodies at once
    f = np.einsum("nij,njb->nib", I, a) - bracket_dual(v, np.einsum("nij,njb->nib", I, v))
    for i in reversed(range(n)):  # backward: each joint carries the wrench of its subtree, f_λ += Xupᵀ f_i
        lam = robot.parent[i]
        if lam >= 0:
            f[lam] += wrench_to_parent(R[i], p[i], f[i])
    return dot(S, f)  # τ_i = S_iᵀ f_i


def gravity(robot, q: Array) -> Array:
    """``N(q)``: RNEA at rest, in world coordinates. With ``q̇ = q̈ = 0`` every body has ``a_i = a_0 = (0, −g⃗)``
    and ``f_i = I_i a_0 = (−h_i × g⃗, −m_i g⃗)``, so only first moments are needed, summed over subtrees."""
    n, B = q.shape
    kin = kinematics.world(robot, q, inertia=False)
    g = robot.gravity[:, None]
    hC = kin.h
    for i in reversed(range(n)):  # backward: hC_λ += hC_i
        lam = robot.parent[i]
        if lam >= 0:
            hC[lam] += hC[i]
    # τ_i = S_iᵀ (−hC_i × g⃗, −mC_i g⃗)
    S = kin.S
    return -dot(S[:, :3], cross(hC, g)) - robot.constants.m_sub[:, 0] * dot(S[:, 3:], g)
