"""Composite-rigid-body algorithm for ``M(q)``, Featherstone-style in body coordinates. ``q``: ``(n, B)`` →
``(n, n, B)``.

Vocabulary as :mod:`liescrew.algorithms.rnea`: ``Xup_i = H_i^λ(q) = (R, p)``, ``S_i`` the joint screw (constant in body i).
Backward pass: each body's composite inertia ``IC_i = I_i + Σ_{children c} Xup_cᵀ IC_c Xup_c`` in its own frame,
kept as the 10 numbers ``(m, h, J)`` (the composite masses are constants). Then ``F_i = IC_i S_i``, the momentum
the subtree of i takes per unit ``q̇_i``, is carried up the tree, ``F ← Xup_jᵀ F`` into each ancestor's frame, and
``M_ji = S_jᵀ F`` for every ancestor j ⪯ i (eq. 6.9 regrouped by subtrees; zero across branches). A joint
carries the ``F`` of its whole subtree at once (one transform for all of them), and a screw along a body axis
makes ``S_jᵀ F`` one component of ``F``.

A floating robot's free base is a 6-column block at the root, with the body twist ``T_b`` as its velocity: in the
base's own frame its screws are the identity, so ``M_bb = IC_b`` (the whole robot's composite inertia, as 6x6)
and ``M_bi = F_i`` carried into the base frame. ``q`` is then ``(7 + n, B)``, ``M`` ``(6 + n, 6 + n, B)``.
A joint's armature (:meth:`liescrew.Robot.with_armature`) is added to its diagonal entry.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie.soa import inertia_apply, inertia_matrix, inertia_to_parent, wrench_to_parent
from liescrew.multibody import kinematics

Array = NDArray[np.float64]


def crba(robot, q: Array) -> Array:
    """The joint-space inertia matrix, full and symmetric, ``(nv, nv, B)``."""
    qb, q = kinematics.split(robot, q)
    n, B = q.shape
    k = robot.constants
    o = 0 if qb is None else 6  # the joints' offset in M
    R, p = kinematics.local(robot, q)  # Xup_i = H_i^λ(q)
    S, m = k.screw, k.m_sub  # S_i constant in body i; composite masses
    hC = np.array(np.broadcast_to(k.h[:, :, None], (n, 3, B)), dtype=q.dtype)  # each body's own (h, J) in its frame
    JC = np.array(np.broadcast_to(robot.inertia[:, :3, :3, None], (n, 3, 3, B)), dtype=q.dtype)
    children = [[] for _ in range(n)]
    for i in range(n):
        if robot.parent[i] >= 0:
            children[robot.parent[i]].append(i)
    for i in reversed(range(n)):  # backward: IC_λ += Xup_iᵀ IC_i Xup_i
        lam = robot.parent[i]
        if lam >= 0:
            h, J = inertia_to_parent(R[i], p[i], m[i], hC[i], JC[i])
            hC[lam] += h
            JC[lam] += J
    F = inertia_apply(m, hC, JC, S)  # F_i = IC_i S_i, in frame i
    M = np.zeros((o + n, o + n, B), dtype=q.dtype)
    sub: list = [None] * n  # sub[j]: the joints of j's subtree, j first
    up: list = [None] * n  # up[j]: their F carried into the frame of j's parent
    for j in reversed(range(n)):
        sub[j] = [j] + [i for c in children[j] for i in sub[c]]
        Fs = np.concatenate([F[j][None]] + [up[c] for c in children[j]])  # F_i for i in subtree(j), in frame j
        # M_ji = S_jᵀ F_i (and symmetric)
        cols = np.array(sub[j]) + o
        M[o + j, cols] = np.einsum("x,ixb->ib", S[j, :, 0], Fs)
        M[cols, o + j] = M[o + j, cols]
        if robot.parent[j] >= 0 or qb is not None:  # F_i ← Xup_jᵀ F_i, into the parent's frame (the base's)
            up[j] = wrench_to_parent(R[j], p[j], Fs)
    if qb is not None:  # the free base: its screws are the identity in its own frame
        b = k.base
        hb = np.broadcast_to(b.h[:, None], (3, B)).astype(q.dtype)
        Jb = np.broadcast_to(np.asarray(robot.base_inertia)[:3, :3, None], (3, 3, B)).astype(q.dtype)
        for r in k.roots:  # IC_b = I_b + Σ_roots Xup_rᵀ IC_r Xup_r
            h, J = inertia_to_parent(R[r], p[r], m[r], hC[r], JC[r])
            hb, Jb = hb + h, Jb + J
            cols = np.array(sub[r]) + o
            M[:6, cols] = np.swapaxes(up[r], 0, 1)  # M_bi = F_i in the base frame
            M[cols, :6] = up[r]
        M[:6, :6] = inertia_matrix(b.m_tot, hb, Jb)  # M_bb = IC_b
    for j in np.flatnonzero(robot.armature):  # a joint's rotor inertia on its diagonal: M_jj += armature_j
        M[o + j, o + j] = M[o + j, o + j] + robot.armature[j]
    return M
