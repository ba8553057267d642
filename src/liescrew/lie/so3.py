"""SO(3): rotations as ``(..., 3, 3)`` arrays, angular velocities / rotation vectors as ``(..., 3)``.

Every function takes leading batch axes and never squeezes them. Small angles (near identity) and angles
near pi are handled with ``np.where`` and safe denominators, so nothing divides by a tiny angle.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.lie import soa  # the component formulas, batch last: the functions here call them (batch_last)

Array = NDArray[np.float64]


def as_array(x: ArrayLike, tail: tuple[int, ...], where: str) -> Array:
    """``x`` as a float array whose last axes are ``tail``, else a ``ValueError`` naming ``where`` and the shape.
    An object array (entries that are symbols: tracer nodes, SymPy expressions) stays one."""
    a = np.asarray(x)
    a = a if a.dtype == object else np.asarray(a, dtype=float)
    if a.shape[a.ndim - len(tail) :] != tail or a.ndim < len(tail):
        want = ", ".join(map(str, tail))
        raise ValueError(f"{where} must have shape (..., {want}), got {a.shape}")
    return a


def batch_last(f, args: list[Array], tails: tuple[int, ...]):
    """``f`` (a formula of :mod:`~liescrew.lie.soa`, batch last) on batch-first ``args``: argument ``k`` ends in
    ``tails[k]`` component axes; their leading axes broadcast and are flattened into one batch axis ``N`` moved
    last (contiguous rows, as the kernels'), and each result ``(..., N)`` is given back as ``(*leading, ...)``."""
    leads = [a.shape[: a.ndim - t] for a, t in zip(args, tails)]
    lead = leads[0] if all(x == leads[0] for x in leads) else np.broadcast_shapes(*leads)
    n = math.prod(lead)
    xs = []
    for a, t, own in zip(args, tails, leads):
        tail = a.shape[a.ndim - t :]
        if n == 1:  # one configuration: a trailing axis of 1 (a view)
            xs.append(a.reshape(tail + (1,)))
            continue
        a = a if own == lead else np.broadcast_to(a, lead + tail)
        xs.append(np.ascontiguousarray(a.reshape((n,) + tail).transpose(tuple(range(1, t + 1)) + (0,))))
    out = f(*xs)

    def back(y: Array) -> Array:
        if n == 1:
            return y.reshape(lead + y.shape[:-1])
        k = y.ndim - 1
        return y.transpose((k,) + tuple(range(k))).reshape(lead + y.shape[:-1])

    return tuple(back(y) for y in out) if isinstance(out, tuple) else back(out)


def hat(w: ArrayLike) -> Array:
    """``(..., 3) -> (..., 3, 3)``: the skew matrix ``w̃`` with ``w̃ y = w × y``."""
    return batch_last(soa.hat, [as_array(w, (3,), "so3.hat: w")], (1,))  # one definition, batch last


def cross(a: ArrayLike, b: ArrayLike) -> Array:
    """``(..., 3), (..., 3) -> (..., 3)``: ``a × b`` (component-wise: ``np.cross`` is slow on small arrays)."""
    a = as_array(a, (3,), "so3.cross: a")
    b = as_array(b, (3,), "so3.cross: b")
    return batch_last(soa.cross, [a, b], (1, 1))


def vee(W: ArrayLike) -> Array:
    """``(..., 3, 3) -> (..., 3)``: inverse of :func:`hat` (of the skew part of ``W``)."""
    return batch_last(soa.vee, [as_array(W, (3, 3), "so3.vee: W")], (2,))


def exp_coefficients(theta: Array, t2: Array) -> tuple[Array, Array, Array]:
    """``A = sin θ/θ``, ``B = (1 − cos θ)/θ²``, ``C = (θ − sin θ)/θ³`` for ``θ`` and ``θ²`` (``(...,)``), each exact
    to rounding at every angle (:func:`liescrew.lie.soa.exp_coefficients`, which needs ``θ²`` alone)."""
    return soa.exp_coefficients(np.asarray(t2))


def exp(w: ArrayLike) -> Array:
    """``(..., 3) -> (..., 3, 3)``: Rodrigues' formula ``R = 1 + A w̃ + B w̃²`` (:func:`liescrew.lie.soa.so3_exp`)."""
    return batch_last(soa.so3_exp, [as_array(w, (3,), "so3.exp: w")], (1,))


def log(R: ArrayLike) -> Array:
    """``(..., 3, 3) -> (..., 3)``: the rotation vector ``w`` with ``exp(w) = R`` and ``|w| ≤ π``.

    The angle comes from ``atan2(sin θ, cos θ)``. For ``θ ≤ π/2`` the axis is read off the skew part
    (``vee(R − Rᵀ) = 2 sin θ a``); beyond, where ``sin θ`` vanishes towards ``π``, it is read off the symmetric
    part ``(R + Rᵀ)/2 = cos θ 1 + (1 − cos θ) a aᵀ`` (its largest column), with the sign of the skew part
    (:func:`liescrew.lie.soa.so3_log`).
    """
    return batch_last(soa.so3_log, [as_array(R, (3, 3), "so3.log: R")], (2,))


def quaternion_rotation(quat: Array) -> Array:
    """``(4, ...) -> (3, 3, ...)``, components first (batch-last kernels, tracer nodes, SymPy entries): the
    rotation of the quaternion ``(w, x, y, z)``, of ``quat / |quat|`` (the quadratic form divided by ``|quat|²``,
    so polynomial but for one division: traceable). Batch-first: :func:`liescrew.multibody.floating.quaternion_to_rotation`."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    s = 2 / (w * w + x * x + y * y + z * z)  # integer literals: exact on SymPy rationals
    R = np.empty((3, 3) + quat.shape[1:], dtype=quat.dtype)
    R[0, 0], R[0, 1], R[0, 2] = 1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)
    return R
