"""Recursive Newton–Euler inverse dynamics, Featherstone-style in body coordinates (twists ``(ω, v)``,
wrenches ``(m, f)``), and the gravity vector ``N(q)``.

Shapes: ``q``, ``qd``, ``qdd`` are ``(n, B)``, batch last; per-joint quantities are ``(n, 6, B)`` (see
:mod:`liescrew.lie.soa`). Vocabulary as spatial_v2: ``Xup`` the joint's pose in its parent body,
``H_i^λ(q) = (R, p)`` (twists go down with ``Ad_{H_λ^i}``, wrenches come up with its transpose), ``S`` the joint
screw (constant in body i), ``v``, ``a`` body twists and accelerations, ``f`` body wrenches. Each body's 6x6
inertia is constant in its own frame. Only the recursions loop over joints; the rest is done for all at once.

A floating robot (:mod:`liescrew.multibody.floating`) has one more body at the root: the free base, body "0" of the
recursion, with the body twist ``v_b = T_b`` (the first six velocities), its own constant inertia, and
``a_b = Ṫ_b − (0, R_bᵀ g⃗)``; its wrench ``f_b`` (base frame, moment first) is the first six generalized forces.
The rows are then ``(nq, B)`` for ``q`` and ``(nv, B)`` for ``qd``, ``qdd`` and the result.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie.soa import bracket, bracket_dual, cross, dot, twist_to_child, wrench_to_parent
from liescrew.multibody import kinematics

Array = NDArray[np.float64]


def rnea(robot, q: Array, qd: Array, qdd: Array) -> Array:
    """``τ = M(q) q̈ + C(q, q̇) q̇ + N(q)``, ``(nv, B)`` (a floating robot's base wrench first); ``M`` includes the
    joints' armature (``τ_i += armature_i q̈_i``)."""
    qb, q = kinematics.split(robot, q)
    (vb, qd), (ab, qdd) = kinematics.split(robot, qd, True), kinematics.split(robot, qdd, True)
    n, B = q.shape
    k = robot.constants
    R, p = kinematics.local(robot, q)  # Xup_i = H_i^λ(q)
    S, I = k.screw, robot.inertia  # I_i: constant in body i's frame
    # a fixed base "accelerates" upwards, a_0 = (0, −g⃗), so gravity enters as an inertial force; a free base
    # adds its own acceleration, in its own axes: a_b = Ṫ_b + (0, −R_bᵀ g⃗)
    if qb is None:
        a0 = np.broadcast_to(np.concatenate([np.zeros(3), -robot.gravity])[:, None], (6, B))
    else:
        a0 = kinematics.base_acceleration(robot, qb, ab)
    v = np.empty((n, 6, B), dtype=q.dtype)
    a = np.empty((n, 6, B), dtype=q.dtype)
    for i in range(n):  # forward: v_i = Xup_i v_λ + S_i q̇_i  (v_λ = T_b or 0 at the root)
        lam = robot.parent[i]
        vp = vb if lam < 0 else v[lam]
        v[i] = S[i] * qd[i] if vp is None else twist_to_child(R[i], p[i], vp) + S[i] * qd[i]
    # the part of a_i that body i adds itself: S_i q̈_i + ad_{v_i} S_i q̇_i
    c = S * qdd[:, None] + bracket(v, S) * qd[:, None]
    for i in range(n):  # forward: a_i = Xup_i a_λ + S_i q̈_i + ad_{v_i} S_i q̇_i
        lam = robot.parent[i]
        a[i] = twist_to_child(R[i], p[i], a0 if lam < 0 else a[lam]) + c[i]
    # f_i = I_i a_i − ad_{v_i}ᵀ (I_i v_i)   (the rate of the body's momentum, eq. 6.3), all bodies at once
    f = np.einsum("nij,njb->nib", I, a) - bracket_dual(v, np.einsum("nij,njb->nib", I, v))
    if qb is not None:  # the free base's own f_b = I_b a_b − ad_{T_b}ᵀ (I_b T_b)
        Ib = k.base.inertia
        fb = np.einsum("ij,jb->ib", Ib, a0) - bracket_dual(vb, np.einsum("ij,jb->ib", Ib, vb))
    for i in reversed(range(n)):  # backward: each joint carries the wrench of its subtree, f_λ += Xupᵀ f_i
        lam = robot.parent[i]
        if lam >= 0:
            f[lam] += wrench_to_parent(R[i], p[i], f[i])
        elif qb is not None:
            fb = fb + wrench_to_parent(R[i], p[i], f[i])
    tau = dot(S, f)  # τ_i = S_iᵀ f_i
    for i in np.flatnonzero(robot.armature):  # the rotor's own inertia: τ_i += armature_i q̈_i
        tau[i] = tau[i] + robot.armature[i] * qdd[i]
    return tau if qb is None else np.concatenate([fb, tau])  # the base: τ_b = f_b (S_b = 1 in its own frame)


def gravity(robot, q: Array) -> Array:
    """``N(q)``: RNEA at rest, in world coordinates. With ``q̇ = q̈ = 0`` every body has ``a_i = a_0 = (0, −g⃗)``
    and ``f_i = I_i a_0 = (−h_i × g⃗, −m_i g⃗)``, so only first moments are needed, summed over subtrees.
    A free base's block is ``S_bᵀ`` (its six world screws) times the whole robot's gravity wrench."""
    kin = kinematics.world(robot, q, inertia=False)
    n = kin.S.shape[0]
    g = robot.gravity[:, None]
    hC = kin.h
    for i in reversed(range(n)):  # backward: hC_λ += hC_i
        lam = robot.parent[i]
        if lam >= 0:
            hC[lam] += hC[i]
    # τ_i = S_iᵀ (−hC_i × g⃗, −mC_i g⃗)
    S, k = kin.S, robot.constants
    N = -dot(S[:, :3], cross(hC, g)) - k.m_sub[:, 0] * dot(S[:, 3:], g)
    if kin.base is None:
        return N
    hT = kin.base.h + hC[k.roots].sum(axis=0)  # the whole robot's first moment
    W = np.concatenate(
        [-cross(hT, g), np.broadcast_to(-k.base.m_tot * g, hT.shape)]
    )  # its gravity wrench about the world origin
    return np.concatenate([np.einsum("kxb,xb->kb", kin.base.S, W), N])
