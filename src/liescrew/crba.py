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
    """The joint-space inertia matrix, full and symmetric, batch last."""
    n, B = q.shape
    kin = kinematics.world(robot, q)
    S = kin.S
    mC, hC, JC = kin.m.copy(), kin.h, kin.J  # kin's arrays are ours to overwrite
    for i in reversed(range(n)):  # backward pass: IC_λ += IC_i
        p = robot.parent[i]
        if p >= 0:
            mC[p] += mC[i]
            hC[p] += hC[i]
            JC[p] += JC[i]
    M = np.empty((n, n, B))
    for i in range(n):
        # F = IC_i S_i, the momentum the subtree of i takes per unit q̇_i
        F = inertia_apply(mC[i], hC[i], JC[i], S[i])
        # M_ji = S_jᵀ F for j = i and each ancestor of i; zero for joints on other branches
        j = robot.ancestors[i]
        M[i] = 0.0
        M[j, i] = (S[j] * F[None]).sum(axis=1)
        M[i, j] = M[j, i]
    return M
