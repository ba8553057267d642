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
    """What does not depend on ``q``, computed once per robot, shaped ``(n, ...)`` to broadcast against the
    kernels' ``(n, ..., B)`` arrays."""

    prismatic: Array  # (n, 1, 1) 1.0 for a prismatic joint, else 0.0
    R0: Array  # (n, 3, 3, 1) rotation of H_i^{λ(i)}(0)
    p0: Array  # (n, 3, 1) its translation
    R0a: Array  # (n, 3, 1) the joint axis in the parent body's axes, R0 a
    K1: Array  # (n, 3, 3, 1) R0 â   (Rodrigues: R0 exp(â q) = R0 + sin q R0 â + (1 − cos q) R0 â²); 0 if prismatic
    K2: Array  # (n, 3, 3, 1) R0 â²
    m: Array  # (n, 1, 1) body masses
    m_inv: Array  # (n, 1, 1) 1/m, 0 for a massless body
    m_sub: Array  # (n, 1, 1) mass of each joint's subtree
    h: Array  # (n, 3) first moments m c in the body frame
    lam: Array  # (n, 3) eigenvalues of the body's rotational inertia J_c about its centre of mass
    U: Array  # (n, 3, 3) its eigenvectors (columns), in the body's axes
    screw: Array  # (n, 6, 1) joint screws in their own frames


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
    m_sub = m.copy()
    for i in reversed(range(n)):
        if robot.parent[i] >= 0:
            m_sub[robot.parent[i]] += m_sub[i]
    m_inv = np.where(m > 0.0, 1.0 / np.where(m > 0.0, m, 1.0), 0.0)
    col = lambda x: np.ascontiguousarray(x)[..., None]  # noqa: E731  (add the batch axis)
    return JointConstants(
        prismatic=col(prismatic.astype(float)[:, None]), R0=col(R0), p0=col(p0),
        R0a=col(np.einsum("nij,nj->ni", R0, a)), K1=col(K1), K2=col(K2), m=col(m[:, None]),
        m_inv=col(m_inv[:, None]), m_sub=col(m_sub[:, None]), h=h, lam=lam, U=U, screw=col(robot.screw),
    )


class WorldKinematics(NamedTuple):
    """Batch-last world quantities: ``R`` (n, 3, 3, B) and ``p`` (n, 3, B) body poses, ``S`` (n, 6, B) joint
    twists ``(ω, v)``, and body inertias ``(m (n, 1, 1), h (n, 3, B), J (n, 3, 3, B))`` about the world origin
    (``J`` is ``None`` when not asked for)."""

    R: Array
    p: Array
    S: Array
    m: Array
    h: Array
    J: Array | None


def local(robot, q: Array) -> tuple[Array, Array]:
    """Each joint's pose in its parent body, ``H_i^λ(q) = H_i^λ(0) exp(ŝ_i q_i) = (R, p)``, for ``q`` of shape
    ``(n, B)``: ``R`` (n, 3, 3, B) by Rodrigues with the constant parts precomputed, ``p`` (n, 3, B)."""
    k = robot.constants
    R = k.K1 * np.sin(q)[:, None, None]
    R += k.K2 * (1.0 - np.cos(q))[:, None, None]
    R += k.R0
    if not robot.has_prismatic:
        return R, np.broadcast_to(k.p0, k.p0.shape[:-1] + q.shape[-1:])
    p = k.p0 + k.R0a * (k.prismatic * q[:, None])  # a prismatic joint translates along its axis
    return R, p


def world(robot, q: Array, inertia: bool = True) -> WorldKinematics:
    """Forward kinematics for ``q`` of shape ``(n, B)`` (batch last): ``H_i^0 = H_λ^0 H_i^λ(q)``."""
    from .soa import cross, diagonal, dot, matmul

    k = robot.constants
    n, B = q.shape
    Rl, pl = local(robot, q)
    R = np.empty((n, 3, 3, B), dtype=q.dtype)
    p = np.empty((n, 3, B), dtype=q.dtype)
    axis = np.empty((n, 3, B), dtype=q.dtype)  # each joint's axis in world axes (exp(â q) leaves it where it is)
    for i in range(n):  # the only recursion: compose the poses down the tree
        lam = robot.parent[i]
        if lam < 0:
            R[i], p[i], axis[i] = Rl[i], pl[i], k.R0a[i]
        else:
            R[i] = matmul(R[lam], Rl[i])
            p[i] = p[lam] + np.einsum("ijb,jb->ib", R[lam], pl[i])
            axis[i] = np.einsum("ijb,j->ib", R[lam], k.R0a[i, :, 0])
    # joint twists T_i: revolute (ω, p × ω), a line through the joint origin; prismatic (0, a)
    if robot.has_prismatic:
        rev = 1.0 - k.prismatic
        S = np.concatenate([axis * rev, cross(p, axis) * rev + axis * k.prismatic], axis=1)
    else:
        S = np.concatenate([axis, cross(p, axis)], axis=1)
    # the bodies' inertias about the world origin, from the rotational inertia J_c at the centre of mass c:
    # h = m c,  J = R J_c Rᵀ + m (|c|² 1 − c cᵀ),  R J_c Rᵀ = Σ_k λ_k (R u_k)(R u_k)ᵀ  (J_c's eigen-axes)
    h = np.einsum("nijb,nj->nib", R, k.h) + k.m * p
    J = None
    if inertia:
        E = np.einsum("nijb,njc->nicb", R, k.U)  # R u_k, the eigen-axes in world axes
        J = np.einsum("nicb,njcb->nijb", E * k.lam[:, None, :, None], E)
        hs = h * np.sqrt(k.m_inv)  # m (|c|² 1 − c cᵀ) = |hs|² 1 − hs hsᵀ with hs = h / √m
        J -= np.einsum("nib,njb->nijb", hs, hs)
        diagonal(J)[...] += dot(hs, hs)[:, None, :]
    return WorldKinematics(R, p, S, k.m, h, J)
