"""Composite-rigid-body algorithm for ``M(q)``, in world coordinates. ``q``: ``(n, B)`` → ``(n, n, B)``.

In frame 0 a composite inertia is a plain sum over the subtree, ``IC_i = I_i + Σ_{children c} IC_c`` (a sum of
the 10 numbers ``(m, h, J)``, see :mod:`liescrew.soa`), and ``M_ji = S_jᵀ IC_i S_i`` for every ancestor j ⪯ i —
eq. 6.9 regrouped by subtrees.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .soa import inertia_apply

Array = NDArray[np.float64]


def crba(robot, q: Array) -> Array:
    """The joint-space inertia matrix, full and symmetric, ``(n, n, B)``."""
    n, B = q.shape
    kin = kinematics.world(robot, q)
    S, hC, JC = kin.S, kin.h, kin.J  # kin's arrays are ours to accumulate into
    for i in reversed(range(n)):  # backward pass: IC_λ += IC_i (the composite masses are constants)
        lam = robot.parent[i]
        if lam >= 0:
            hC[lam] += hC[i]
            JC[lam] += JC[i]
    # F_i = IC_i S_i, the momentum the subtree of i takes per unit q̇_i
    F = inertia_apply(robot.constants.m_sub, hC, JC, S)
    M = np.zeros((n, n, B), dtype=q.dtype)
    for i in range(n):
        # M_ji = S_jᵀ F_i for j = i and each ancestor of i (and symmetric); zero across branches
        j = robot.ancestors[i]
        M[j, i] = np.einsum("jxb,xb->jb", S[j], F[i])
        M[i, j] = M[j, i]
    return M
