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


# ---------------------------------------------------------------------------------------------------------
# The same kinematics with the batch axis last (see liescrew.soa), for the recursive algorithms.


class JointConstants(NamedTuple):
    """What does not depend on ``q``, computed once per robot (shapes with ``n`` joints first)."""

    prismatic: Array  # (n,) bool
    R0: Array  # (n, 3, 3) rotation of H_i^{λ(i)}(0)
    p0: Array  # (n, 3, 1) its translation
    R0a: Array  # (n, 3, 1) the joint axis in the parent body's axes, R0 a
    K1: Array  # (n, 3, 3, 1) R0 â   (Rodrigues: R0 exp(â q) = R0 + sin q R0 â + (1 − cos q) R0 â²)
    K2: Array  # (n, 3, 3, 1) R0 â²
    m: Array  # (n,) body masses
    h: Array  # (n, 3, 1) first moments m c in the body frame
    lam: Array  # (n, 3) eigenvalues of the body's rotational inertia J_c about its centre of mass
    U: Array  # (n, 3, 3, 1) its eigenvectors (columns), in the body's axes


def joint_constants(robot) -> JointConstants:
    from . import so3

    n = robot.dof
    prismatic = np.array([t == "prismatic" for t in robot.joint_types], dtype=bool)
    R0 = robot.origin[:, :3, :3]
    p0 = robot.origin[:, :3, 3]
    a = np.where(prismatic[:, None], robot.screw[:, 3:], robot.screw[:, :3])
    A = so3.hat(a)
    K1 = np.where(prismatic[:, None, None], 0.0, R0 @ A)
    K2 = np.where(prismatic[:, None, None], 0.0, R0 @ A @ A)
    m = robot.inertia[:, 5, 5].copy()
    h = so3.vee(robot.inertia[:, :3, 3:])  # m c in the body frame
    c = h / np.where(m > 0.0, m, 1.0)[:, None]
    C = so3.hat(c)
    Jc = robot.inertia[:, :3, :3] + m[:, None, None] * (C @ C)  # J_c = J_o + m c̃ c̃ (J_o for a massless body)
    lam, U = np.linalg.eigh(0.5 * (Jc + np.swapaxes(Jc, -1, -2))) if n else (np.zeros((0, 3)), np.zeros((0, 3, 3)))
    lam = np.where(np.abs(lam) <= 1e-300, 0.0, lam)
    return JointConstants(
        prismatic, R0, p0[..., None], np.einsum("nij,nj->ni", R0, a)[..., None],
        K1[..., None], K2[..., None], m, h[..., None], lam, U[..., None],
    )


class WorldKinematics(NamedTuple):
    """Batch-last world quantities: ``R`` (n, 3, 3, B) and ``p`` (n, 3, B) body poses, ``S`` (n, 6, B) joint
    twists ``(ω, v)``, and body inertias ``(m (n,), h (n, 3, B), J (n, 3, 3, B))`` about the world origin
    (``J`` is ``None`` when not asked for)."""

    R: Array
    p: Array
    S: Array
    m: Array
    h: Array
    J: Array | None


def world(robot, q: Array, inertia: bool = True) -> WorldKinematics:
    """Forward kinematics for ``q`` of shape ``(n, B)`` (batch last). ``H_i^0 = H_λ^0 · H_i^λ(0) · exp(ŝ_i q_i)``."""
    from .soa import cross, dot, matmul, matvec, outer

    k = robot.constants
    n, B = q.shape
    R = np.empty((n, 3, 3, B))
    p = np.empty((n, 3, B))
    S = np.empty((n, 6, B))
    h = np.empty((n, 3, B))
    J = np.empty((n, 3, 3, B)) if inertia else None
    for i in range(n):
        lam = robot.parent[i]
        # local rotation R0 exp(â q) (Rodrigues, with the constant parts precomputed); prismatic: R0
        if k.prismatic[i]:
            Rl = k.R0[i][..., None]
        else:
            Rl = k.R0[i][..., None] + k.K1[i] * np.sin(q[i]) + k.K2[i] * (1.0 - np.cos(q[i]))
        if lam < 0:
            R[i] = Rl
            p[i] = k.p0[i]
            axis = np.broadcast_to(k.R0a[i], (3, B))
        else:
            R[i] = matmul(R[lam], Rl)
            p[i] = p[lam] + matvec(R[lam], k.p0[i])
            axis = matvec(R[lam], k.R0a[i])  # the joint axis in world axes (exp(â q) leaves it fixed)
        if k.prismatic[i]:
            p[i] += axis * q[i]
            S[i, :3] = 0.0
            S[i, 3:] = axis  # T_i = (0, a)
        else:
            S[i, :3] = axis
            S[i, 3:] = cross(p[i], axis)  # T_i = (ω, p × ω): a line through the joint origin
        # the body's inertia about the world origin, from the rotational inertia J_c at its centre of mass c:
        # h = m c,  J = R J_c Rᵀ + m (|c|² 1 − c cᵀ),  R J_c Rᵀ = Σ λ_k (R u_k)(R u_k)ᵀ (J_c's eigen-axes)
        h[i] = matvec(R[i], k.h[i]) + k.m[i] * p[i]
        if inertia:
            e = [matvec(R[i], k.U[i][:, c]) for c in range(3)]
            Ji = sum(k.lam[i, c] * outer(e[c], e[c]) for c in range(3) if k.lam[i, c] != 0.0)
            if k.m[i] > 0.0:
                Ji = Ji + (dot(h[i], h[i]) / k.m[i]) * np.eye(3)[..., None] - outer(h[i], h[i] / k.m[i])
            J[i] = Ji
    return WorldKinematics(R, p, S, k.m, h, J)


def local(robot, q: Array) -> tuple[list[Array], list[Array]]:
    """Each joint's pose in its parent body, ``H_i^λ(q) = H_i^λ(0) exp(ŝ_i q_i) = (R_i, p_i)``, for ``q`` of shape
    ``(n, B)``: lists of ``(3, 3, B)`` rotations (``(3, 3, 1)`` when constant) and ``(3, B)`` or ``(3, 1)`` translations."""
    k = robot.constants
    Rs, ps = [], []
    for i in range(robot.dof):
        if k.prismatic[i]:
            Rs.append(k.R0[i][..., None])
            ps.append(k.p0[i] + k.R0a[i] * q[i])  # translation along the axis
        else:
            Rs.append(k.R0[i][..., None] + k.K1[i] * np.sin(q[i]) + k.K2[i] * (1.0 - np.cos(q[i])))
            ps.append(k.p0[i])
    return Rs, ps
