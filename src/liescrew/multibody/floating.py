"""The free base of a floating robot: its configuration group SE(3) × Rⁿ and the centroidal quantities.

Coordinates (batch first, leading axes as everywhere):

- ``q = (p, quaternion, joints)``, size ``nq = 7 + n``: ``p = (x, y, z)`` the base frame's origin in world
  coordinates, the quaternion **scalar first** ``(w, x, y, z)`` (Hamilton, ``R = R(quat)`` maps base axes to
  world axes), then one coordinate per joint as for a fixed robot.
- ``v = (T_b, q̇)``, size ``nv = 6 + n``: ``T_b = (ω, v)`` the base's **body** twist in base coordinates (the twist
  of section 6.1, ``Ḣ_b = H_b T̂_b``), then the joint rates. Generalized forces and accelerations have the same
  layout: the base block is a wrench ``(m, f)`` in base coordinates, moment first.

A quaternion whose norm differs from 1 by more than ``QUATERNION_TOLERANCE`` is **rejected** (``ValueError``);
within it the rotation of ``quat / |quat|`` is used (so rounding drift never matters). The group operations never
add quaternions: :func:`integrate` is ``H_b exp(T̂_b dt)`` on SE(3), :func:`difference` its inverse (``log``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.lie import se3

Array = NDArray[np.float64]
QUATERNION_TOLERANCE = 1e-6
# labels of the base's coordinates, for tables and stored datasets (the joints follow, by name)
BASE_CONFIGURATION_NAMES = ("base.x", "base.y", "base.z", "base.qw", "base.qx", "base.qy", "base.qz")
BASE_VELOCITY_NAMES = ("base.ωx", "base.ωy", "base.ωz", "base.vx", "base.vy", "base.vz")


def configuration_names(robot) -> tuple[str, ...]:
    """Labels of ``q``'s ``nq`` entries: a floating robot's :data:`BASE_CONFIGURATION_NAMES`, then the joints."""
    return (BASE_CONFIGURATION_NAMES if robot.floating else ()) + tuple(robot.joint_names)


def velocity_names(robot) -> tuple[str, ...]:
    """Labels of the ``nv`` entries of ``q̇``, ``q̈``, ``τ`` (and of M's rows): a floating robot's base body twist
    :data:`BASE_VELOCITY_NAMES` (its wrench ``(m, f)`` for τ), then the joints."""
    return (BASE_VELOCITY_NAMES if robot.floating else ()) + tuple(robot.joint_names)


def quaternion_to_rotation(quat: ArrayLike) -> Array:
    """``(..., 4) -> (..., 3, 3)``: the rotation of ``quat / |quat|``, ``quat = (w, x, y, z)``."""
    from liescrew.lie.so3 import quaternion_rotation

    quat = np.asarray(quat, dtype=float)
    return np.moveaxis(quaternion_rotation(np.moveaxis(quat, -1, 0)), (0, 1), (-2, -1))


def rotation_to_quaternion(R: ArrayLike) -> Array:
    """``(..., 3, 3) -> (..., 4)``: the unit quaternion ``(w, x, y, z)`` with ``w ≥ 0`` of a rotation (Shepperd:
    each candidate is computed from the largest of ``1 + tr R``, ``1 + 2 R_ii − tr R``, so none divides by ~0)."""
    R = np.asarray(R, dtype=float)
    tr = np.einsum("...ii->...", R)
    # 4 w², 4 x², 4 y², 4 z²
    d = np.stack([1.0 + tr] + [1.0 + 2.0 * R[..., i, i] - tr for i in range(3)], axis=-1)
    k = np.argmax(d, axis=-1)
    s = np.sqrt(np.take_along_axis(d, k[..., None], -1)[..., 0]) * 2.0  # 4 |q_k|
    a = R[..., 2, 1] - R[..., 1, 2]
    b = R[..., 0, 2] - R[..., 2, 0]
    c = R[..., 1, 0] - R[..., 0, 1]
    xy, xz, yz = R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1]
    cands = np.stack([
        np.stack([s / 4, a / s, b / s, c / s], -1),
        np.stack([a / s, s / 4, xy / s, xz / s], -1),
        np.stack([b / s, xy / s, s / 4, yz / s], -1),
        np.stack([c / s, xz / s, yz / s, s / 4], -1),
    ], -2)
    q = np.take_along_axis(cands, k[..., None, None], -2)[..., 0, :]
    q = q * np.where(q[..., :1] < 0.0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def unit_quaternions(q: Array) -> Array:
    """``(..., nq) -> (...)`` bool: whether the base quaternion ``q[..., 3:7]`` has norm 1 (to
    ``QUATERNION_TOLERANCE``); false for a non-finite one."""
    with np.errstate(invalid="ignore", over="ignore"):
        norm = np.sqrt(np.einsum("...i,...i->...", q[..., 3:7], q[..., 3:7]))
        return np.abs(norm - 1.0) <= QUATERNION_TOLERANCE


def check_quaternions(q: Array, name: str = "q") -> None:
    """Rejects base quaternions ``q[..., 3:7]`` whose norm is not 1 (to ``QUATERNION_TOLERANCE``)."""
    q = np.asarray(q, dtype=float)
    bad = ~unit_quaternions(q)
    if np.any(bad):
        norm = np.linalg.norm(q[..., 3:7], axis=-1)
        worst = float(np.asarray(norm)[bad].flat[0])
        raise ValueError(f"{name}[..., 3:7] is the base quaternion (w, x, y, z) and must have norm 1 "
                         f"(to {QUATERNION_TOLERANCE:g}); got norm {worst:.6g}. Normalise it, or build q with "
                         f"Robot.integrate / Robot.neutral / Robot.random_configuration")


def base_pose(qb: ArrayLike) -> Array:
    """``(..., 7) -> (..., 4, 4)``: ``H_b^0`` from ``(p, quaternion wxyz)``."""
    qb = np.asarray(qb, dtype=float)
    return se3.from_rp(quaternion_to_rotation(qb[..., 3:7]), qb[..., :3])


def pose_coordinates(H: ArrayLike) -> Array:
    """``(..., 4, 4) -> (..., 7)``: ``(p, quaternion wxyz)`` of a pose (inverse of :func:`base_pose`)."""
    H = np.asarray(H, dtype=float)
    return np.concatenate([H[..., :3, 3], rotation_to_quaternion(H[..., :3, :3])], axis=-1)


def integrate(q: ArrayLike, v: ArrayLike, dt: ArrayLike = 1.0) -> Array:
    """``q ⊕ v dt``: the base moves as ``H_b exp(T̂_b dt)`` (SE(3), body twist), the joints as ``q + q̇ dt``.
    ``(..., 7 + n), (..., 6 + n) -> (..., 7 + n)``."""
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    dt = np.asarray(dt, dtype=float)[..., None]
    H = base_pose(q[..., :7]) @ se3.exp(v[..., :6] * dt)
    lead = np.broadcast_shapes(q.shape[:-1], v.shape[:-1], dt.shape[:-1])
    joints = np.broadcast_to(q[..., 7:] + v[..., 6:] * dt, lead + (q.shape[-1] - 7,))
    return np.concatenate([np.broadcast_to(pose_coordinates(H), lead + (7,)), joints], axis=-1)


def difference(q0: ArrayLike, q1: ArrayLike) -> Array:
    """``v`` with ``integrate(q0, v, 1) = q1``: ``T_b = log(H_0⁻¹ H_1)`` (``|ω| ≤ π``), joints ``q1 − q0``."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    T = se3.log(se3.inv(base_pose(q0[..., :7])) @ base_pose(q1[..., :7]))
    d = q1[..., 7:] - q0[..., 7:]
    lead = np.broadcast_shapes(T.shape[:-1], d.shape[:-1])
    return np.concatenate([np.broadcast_to(T, lead + (6,)), np.broadcast_to(d, lead + d.shape[-1:])], axis=-1)


def random_quaternions(rng: np.random.Generator, shape: tuple[int, ...]) -> Array:
    """Uniformly distributed unit quaternions ``(w, x, y, z)``, ``shape + (4,)``."""
    x = rng.normal(size=shape + (4,))
    return x / np.linalg.norm(x, axis=-1, keepdims=True)
