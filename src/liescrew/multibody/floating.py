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

from liescrew.lie import se3, soa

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
    cands = np.stack(
        [
            np.stack([s / 4, a / s, b / s, c / s], -1),
            np.stack([a / s, s / 4, xy / s, xz / s], -1),
            np.stack([b / s, xy / s, s / 4, yz / s], -1),
            np.stack([c / s, xz / s, yz / s, s / 4], -1),
        ],
        -2,
    )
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
        raise ValueError(
            f"{name}[..., 3:7] is the base quaternion (w, x, y, z) and must have norm 1 "
            f"(to {QUATERNION_TOLERANCE:g}); got norm {worst:.6g}. Normalise it, or build q with "
            f"Robot.integrate / Robot.neutral / Robot.random_configuration"
        )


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
    ``(..., 7 + n), (..., 6 + n) -> (..., 7 + n)``; the quaternion comes back with norm 1 and ``w ≥ 0``.
    The formulas are :func:`integrate_on`'s, on NumPy."""
    return integrate_on(np, np.asarray(q, dtype=float), np.asarray(v, dtype=float), np.asarray(dt, dtype=float))


def integrate_on(xp, q, v, dt):
    """:func:`integrate` on array namespace ``xp`` (NumPy, ``jax.numpy``: the one definition of both), on arrays
    of its own, ``dt`` an array of shape ``(...)``. Written over components, with ``xp.sqrt``, ``xp.sin``,
    ``xp.cos``, ``xp.where``, ``xp.stack``, ``xp.concatenate`` and ``xp.broadcast_to`` only, so that it traces
    (``jax.jit``, ``jax.grad``: every branch is a ``where`` whose discarded side is finite).

    With ``θ = ω dt`` and ``u = v dt`` (the body twist times ``dt``): ``exp(T̂ dt) = (exp θ̃, V(θ) u)``, so the
    base's quaternion is ``quat ⊗ (cos |θ|/2, sin(|θ|/2)/|θ| θ)`` and its position ``p + R V(θ) u`` with
    ``V = 1 + B θ̃ + C θ̃²``, ``B = (1 − cos |θ|)/|θ|²``, ``C = (|θ| − sin |θ|)/|θ|³`` (as
    :func:`liescrew.lie.soa.exp_coefficients`: near 0 from their series, so that first derivatives are exact there
    too); ``quat`` is used as ``quat / |quat|``, ``R`` its rotation as in :func:`base_pose`."""
    w = [v[..., k] * dt for k in range(3)]  # θ = ω dt
    u = [v[..., 3 + k] * dt for k in range(3)]  # v dt
    n = xp.sqrt(q[..., 3] ** 2 + q[..., 4] ** 2 + q[..., 5] ** 2 + q[..., 6] ** 2)
    qw, r = q[..., 3] / n, [q[..., 4 + k] / n for k in range(3)]  # the unit quaternion (qw, r)
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    small = t2 < soa._SMALL**2
    t = xp.sqrt(xp.where(small, 1.0, t2))  # never sqrt(0): its derivative is infinite
    half_cos = xp.where(small, 1.0 - t2 / 8.0, xp.cos(0.5 * t))  # cos(θ/2)
    half_sin = xp.where(small, 0.5 - t2 / 48.0, xp.sin(0.5 * t) / t)  # sin(θ/2)/θ
    B = 2.0 * half_sin * half_sin  # (1 − cos θ)/θ² = 2 (sin(θ/2)/θ)²
    series = t2 < soa._SERIES**2
    tl = xp.where(series, 1.0, t)
    poly = 0.0
    for c in soa._C_SERIES[::-1].tolist():  # Σ_k c_k θ^{2k}, Horner
        poly = poly * t2 + c
    C = xp.where(series, poly, (tl - xp.sin(tl)) / tl**3)  # (θ − sin θ)/θ³
    wu = _cross(w, u)
    Vu = [u[k] + B * wu[k] + C * c for k, c in enumerate(_cross(w, wu))]  # V(θ) u
    p = [q[..., k] + (R[0] * Vu[0] + R[1] * Vu[1] + R[2] * Vu[2]) for k, R in enumerate(_rotation(q))]  # p + R V u
    d = [half_sin * w[k] for k in range(3)]  # exp(θ) = (cos θ/2, sin(θ/2)/θ θ)
    rd = _cross(r, d)
    new = [qw * half_cos - (r[0] * d[0] + r[1] * d[1] + r[2] * d[2])] + [
        qw * d[k] + half_cos * r[k] + rd[k] for k in range(3)
    ]  # quat ⊗ exp(θ)
    m = xp.sqrt(new[0] ** 2 + new[1] ** 2 + new[2] ** 2 + new[3] ** 2)
    s = xp.where(new[0] < 0.0, -1.0, 1.0) / m  # norm 1 and w ≥ 0, as rotation_to_quaternion
    joints = q[..., 7:] + v[..., 6:] * dt[..., None]
    lead = tuple(xp.broadcast_shapes(q.shape[:-1], v.shape[:-1], dt.shape))
    base = xp.stack([xp.broadcast_to(x, lead) for x in p + [s * c for c in new]], axis=-1)
    return xp.concatenate([base, xp.broadcast_to(joints, lead + joints.shape[-1:])], axis=-1)


def _rotation(q):
    """The rows of ``R`` of the base quaternion ``q[..., 3:7]``, each three components: the quadratic form of
    :func:`liescrew.lie.so3.quaternion_rotation` (``2/|quat|²``: the rotation of ``quat / |quat|``), written
    without item assignment so that it traces. (Applying ``R`` as ``x + 2 w r × x + 2 r × (r × x)`` rounded
    positions ~25 % worse, in RMS against 40-digit arithmetic.)"""
    w, x, y, z = q[..., 3], q[..., 4], q[..., 5], q[..., 6]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return [
        [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
        [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
        [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)],
    ]


def _cross(a, b):
    """``a × b`` of vectors given as three components (arrays of any broadcastable shapes)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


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
