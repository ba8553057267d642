"""Geometric Jacobians of any link, and the generalised forces of wrenches applied to links (``τ_i = Σ Jᵀ W``).

Twists are ``(ω, v)``, wrenches ``(m, f)``; shapes: ``q`` ``(B, n)`` → ``J`` ``(B, 6, n)``. The three frames:

- ``"world"``: the space twist of eq. 6.8, ``T^{0,0} = J q̇``: ``ω`` and the velocity ``v`` of the point of the
  body that is at the world origin, in world axes. Its dual wrench is a moment about the world origin.
- ``"local"``: the body twist ``T^{i,0}`` in the link's own frame, ``Ad_{H_0^i} J_world``.
- ``"local_world_aligned"``: ``ω`` and the velocity of the link's origin, both in world axes.

A floating robot's Jacobians have ``nv = 6 + n`` columns, the base's six first: in the world frame they are the
columns of ``Ad_{H_b^0}`` (the base's body twist seen in world coordinates), for every link.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liescrew.lie import se3, so3
from liescrew.multibody import kinematics

Array = NDArray[np.float64]
FRAMES = ("world", "local", "local_world_aligned")


def link_frame(robot, link: str) -> tuple[int, Array]:
    """``(body index or -1, H_link^body)`` for any URDF link (fixed-joint links included)."""
    try:
        return robot.frames[link]
    except (KeyError, TypeError):
        import difflib

        near = difflib.get_close_matches(str(link), list(robot.frames), n=3, cutoff=0.4)
        hint = f"; closest: {', '.join(map(repr, near))}" if near else ""
        known = ", ".join(sorted(robot.frames)[:12]) + (" …" if len(robot.frames) > 12 else "")
        raise ValueError(f"robot {robot.name!r} has no link named {link!r}{hint} (links: {known})") from None


def link_pose(robot, q: Array, link: str) -> Array:
    """``(B, nq) -> (B, 4, 4)``: ``H_link^0(q)``."""
    body, H = link_frame(robot, link)
    if body >= 0:
        return kinematics.body_poses(robot, q)[:, body] @ H
    if robot.floating:  # welded to the free base
        return kinematics.base_pose(robot, q) @ H
    return np.broadcast_to(H, (q.shape[0], 4, 4)).copy()


def jacobian(robot, q: Array, link: str, frame: str = "world") -> Array:
    """``(B, nq) -> (B, 6, nv)``: the geometric Jacobian of ``link`` in ``frame`` (see the module doc)."""
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {', '.join(map(repr, FRAMES))}, got {frame!r}")
    body, H_link_body = link_frame(robot, link)
    B = q.shape[0]
    if body < 0 and not robot.floating:  # welded to the fixed base: nothing moves it
        return np.zeros((B, 6, robot.nv))
    kin = kinematics.forward(robot, q)
    # J_world = (T_1 … T_i 0 … 0): the world twists of the joints that move the body (eq. 6.8); the free base
    # moves every link: its world screws Ad_{H_b} first
    T, anc, Hb = kinematics.columns(robot, q, kin)
    J = np.swapaxes(T * kinematics.moving(robot, anc, body)[None, :, None], -1, -2)
    if frame == "world":
        return J
    H = (kin.H[:, body] if body >= 0 else Hb) @ H_link_body  # H_link^0
    if frame == "local":
        return se3.Ad(se3.inv(H)) @ J  # T^i = Ad_{H_0^i} T^0
    # velocity of the link origin p: v + ω × p = v − p̃ ω
    X = np.broadcast_to(np.eye(6), (B, 6, 6)).copy()
    X[:, 3:, :3] = -so3.hat(H[:, :3, 3])
    return X @ J


def wrench_torque(robot, q: Array, wrenches: dict, frame: str = "local") -> Array:
    """``τ_i = Σ_links J_linkᵀ W_link``, ``(B, n)``, for wrenches ``W = (m, f)`` given in ``frame``:
    ``"local"`` (link frame, about the link origin), ``"world"`` (world axes, moment about the world origin) or
    ``"local_world_aligned"`` (world axes, about the link origin). Each ``W`` is ``(6,)`` or ``(B, 6)``."""
    tau = np.zeros((q.shape[0], robot.nv))
    for link, W in wrenches.items():
        W = np.asarray(W, dtype=float)
        if W.shape[-1:] != (6,):
            raise ValueError(f"the wrench on {link!r} must have shape (..., 6) (moment first), got {W.shape}")
        W = np.broadcast_to(W, (q.shape[0], 6)) if W.ndim == 1 else W.reshape(-1, 6)
        if W.shape[0] != q.shape[0]:
            raise ValueError(f"the wrench on {link!r} has {W.shape[0]} rows for {q.shape[0]} configurations")
        tau += np.einsum("bkn,bk->bn", jacobian(robot, q, link, frame), W)
    return tau
