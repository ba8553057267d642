"""Forward kinematics by products of exponentials, and the quantities every algorithm starts from.

Shapes: ``q`` is ``(B, n)`` here (the public methods flatten leading batch axes to ``B``). Twists are
``(ω, v)``, angular first, in world (frame 0) coordinates unless said otherwise.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import inertia, se3

Array = NDArray[np.float64]


class Kinematics(NamedTuple):
    """World-frame quantities at one batch of configurations.

    ``H``: ``(B, n, 4, 4)`` body poses ``H_i^0``; ``S``: ``(B, n, 6)`` the joint twists ``T_i`` of eq. 6.8
    (unit screw of joint i in world coordinates, ``T_i = Ad_{H_i^0} s_i``); ``I``: ``(B, n, 6, 6)`` body
    inertias in world coordinates, ``I_i^0 = Ad_{H_0^i}ᵀ I_i Ad_{H_0^i}``.
    """

    H: Array
    S: Array
    I: Array


def body_poses(robot, q: Array) -> Array:
    """``(B, n) -> (B, n, 4, 4)``: ``H_i^0(q) = H_{λ(i)}^0(q) · H_i^{λ(i)}(0) · exp(ŝ_i q_i)``."""
    B, n = q.shape
    H = np.empty((B, n, 4, 4))
    # exp(ŝ_i q_i) for all joints at once
    E = se3.exp(robot.screw[None, :, :] * q[:, :, None])
    for i in range(n):
        p = robot.parent[i]
        base = robot.origin[i] if p < 0 else H[:, p] @ robot.origin[i]
        H[:, i] = base @ E[:, i]
    return H


def forward(robot, q: Array) -> Kinematics:
    """Poses, world joint twists and world inertias for ``q`` of shape ``(B, n)``."""
    H = body_poses(robot, q)
    S = np.einsum("bnij,nj->bni", se3.Ad(H), robot.screw)  # T_i = Ad_{H_i^0} s_i
    I = inertia.transform(robot.inertia[None], se3.inv(H))  # I_i^0 = Ad_{H_0^i}ᵀ I_i Ad_{H_0^i}
    return Kinematics(H, S, I)
