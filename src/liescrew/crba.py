"""Composite-rigid-body algorithm for ``M(q)``, in world coordinates. ``q``: ``(n, B)`` → ``(n, n, B)``.

In frame 0 a composite inertia is a plain sum over the subtree, ``IC_i = I_i + Σ_{children c} IC_c`` (a sum of
the 10 numbers ``(m, h, J)``, see :mod:`liescrew.soa`), and ``M_ji = S_jᵀ IC_i S_i`` for every ancestor j ⪯ i —
eq. 6.9 regrouped by subtrees.

A floating robot's free base is a 6-column block at the root: its world screws ``S_b`` (the columns of
``Ad_{H_b^0}``) see the whole robot's composite inertia ``IC_b = I_b + Σ_{roots r} IC_r``, and are ancestors of
every joint: ``M_bb = S_bᵀ IC_b S_b``, ``M_bi = S_bᵀ IC_i S_i``. ``q`` is then ``(7 + n, B)``, ``M`` ``(6 + n, 6 + n, B)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import inertia_apply

Array = NDArray[np.float64]


def crba(robot, q: Array) -> Array:
    """The joint-space inertia matrix, full and symmetric, ``(nv, nv, B)``."""
    kin = kinematics.world(robot, q)
    S, hC, JC, base = kin.S, kin.h, kin.J, kin.base  # kin's arrays are ours to accumulate into
    n, B, o = S.shape[0], S.shape[-1], 0 if base is None else 6  # o: the joints' offset in M
    for i in reversed(range(n)):  # backward pass: IC_λ += IC_i (the composite masses are constants)
        lam = robot.parent[i]
        if lam >= 0:
            hC[lam] += hC[i]
            JC[lam] += JC[i]
    # F_i = IC_i S_i, the momentum the subtree of i takes per unit q̇_i
    F = inertia_apply(robot.constants.m_sub, hC, JC, S)
    M = np.zeros((o + n, o + n, B), dtype=q.dtype)
    for i in range(n):
        # M_ji = S_jᵀ F_i for j = i and each ancestor of i (and symmetric); zero across branches
        j = robot.ancestors[i] + o
        M[j, o + i] = np.einsum("jxb,xb->jb", S[j - o], F[i])
        M[o + i, j] = M[j, o + i]
    if base is not None:  # the free base: an ancestor of every joint, with the whole robot as composite body
        r = robot.constants.roots
        Fb = inertia_apply(robot.constants.base.m_tot, base.h + hC[r].sum(axis=0), base.J + JC[r].sum(axis=0), base.S)
        M[:6, :6] = np.einsum("kxb,lxb->klb", base.S, Fb)  # M_bb = S_bᵀ IC_b S_b
        M[:6, 6:] = np.einsum("kxb,ixb->kib", base.S, F)  # M_bi = S_bᵀ IC_i S_i
        M[6:, :6] = np.swapaxes(M[:6, 6:], 0, 1)
    return M
