"""Composite-rigid-body algorithm for ``M(q)``, in world coordinates. ``q``: ``(B, n)`` → ``(B, n, n)``.

In frame 0 a composite inertia is a plain sum over the subtree, ``IC_i = I_i + Σ_{children c} IC_c``, and
``M_ji = S_jᵀ IC_i S_i`` for every ancestor j of i — eq. 6.9 regrouped by subtrees.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import kinematics

Array = NDArray[np.float64]


def crba(robot, q: Array) -> Array:
    """The joint-space inertia matrix, full and symmetric."""
    B, n = q.shape
    kin = kinematics.forward(robot, q)
    S = kin.S
    IC = kin.I.copy()
    for i in reversed(range(n)):  # backward pass: IC_λ += IC_i
        p = robot.parent[i]
        if p >= 0:
            IC[:, p] += IC[:, i]
    M = np.zeros((B, n, n))
    for i in range(n):
        # F = IC_i S_i, the momentum the subtree of i takes per unit q̇_i
        F = np.einsum("bjk,bk->bj", IC[:, i], S[:, i])
        # M_ji = S_jᵀ F for j = i and each ancestor of i
        j = robot.ancestors[i]
        M[:, j, i] = np.einsum("bjk,bk->bj", S[:, j], F)
        M[:, i, j] = M[:, j, i]
    return M
