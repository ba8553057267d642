"""SO(3): rotations as ``(..., 3, 3)`` arrays, angular velocities / rotation vectors as ``(..., 3)``.

Every function takes leading batch axes and never squeezes them. Small angles (near identity) and angles
near pi are handled with ``np.where`` and safe denominators, so nothing divides by a tiny angle.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.lie import soa  # the component formulas, batch last: the batch-first functions here add a batch axis of 1

Array = NDArray[np.float64]

def as_array(x: ArrayLike, tail: tuple[int, ...], where: str) -> Array:
    """``x`` as a float array whose last axes are ``tail``, else a ``ValueError`` naming ``where`` and the shape.
    An object array (entries that are symbols: tracer nodes, SymPy expressions) stays one."""
    a = np.asarray(x)
    a = a if a.dtype == object else np.asarray(a, dtype=float)
    if a.shape[a.ndim - len(tail):] != tail or a.ndim < len(tail):
        want = ", ".join(map(str, tail))
        raise ValueError(f"{where} must have shape (..., {want}), got {a.shape}")
    return a


_SMALL = 1e-4  # below this angle the Taylor series (to the term shown) are exact to rounding


def hat(w: ArrayLike) -> Array:
    """``(..., 3) -> (..., 3, 3)``: the skew matrix ``w̃`` with ``w̃ y = w × y``."""
    return soa.hat(as_array(w, (3,), "so3.hat: w")[..., None])[..., 0]  # one definition, batch last


def cross(a: ArrayLike, b: ArrayLike) -> Array:
    """``(..., 3), (..., 3) -> (..., 3)``: ``a × b`` (component-wise: ``np.cross`` is slow on small arrays)."""
    a = as_array(a, (3,), "so3.cross: a")
    b = as_array(b, (3,), "so3.cross: b")
    return soa.cross(a[..., None], b[..., None])[..., 0]


def vee(W: ArrayLike) -> Array:
    """``(..., 3, 3) -> (..., 3)``: inverse of :func:`hat` (of the skew part of ``W``)."""
    W = as_array(W, (3, 3), "so3.vee: W")
    return np.stack(  # "/ 2": exact on SymPy rationals, the same float as 0.5 ·
        [W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], axis=-1
    ) / 2


def _angle(w: Array) -> tuple[Array, Array]:
    """Rotation angle ``θ = |w|`` and ``θ²``, shape ``(...,)``."""
    t2 = np.einsum("...i,...i->...", w, w)
    return np.sqrt(t2), t2


_SERIES = 0.5  # below this angle C (and se3's D) come from their Taylor series, which cancel nothing

# C(θ) = (θ − sin θ)/θ³ = Σ_k (−1)^k θ^{2k} / (2k + 3)!, to θ¹² (truncation < 1e-18 at θ = 0.5)
_C_SERIES = np.array([(-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 4))) for k in range(7)])


def exp_coefficients(theta: Array, t2: Array) -> tuple[Array, Array, Array]:
    """``A = sin θ/θ``, ``B = (1 − cos θ)/θ²``, ``C = (θ − sin θ)/θ³``, each exact to rounding at every angle.

    ``B`` is computed as ``½ (sin(θ/2)/(θ/2))²`` (no cancellation), ``C`` by its series below 0.5 rad.
    """
    small = theta < _SMALL
    ts = np.where(small, 1.0, theta)
    A = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    half = np.where(small, 1.0 - t2 / 24.0, np.sin(0.5 * ts) / (0.5 * ts))  # sin(θ/2)/(θ/2)
    B = 0.5 * half * half
    series = theta < _SERIES
    tl = np.where(series, 1.0, theta)
    C = np.where(series, np.polynomial.polynomial.polyval(t2, _C_SERIES), (tl - np.sin(tl)) / tl**3)
    return A, B, C


def exp(w: ArrayLike) -> Array:
    """``(..., 3) -> (..., 3, 3)``: Rodrigues' formula ``R = 1 + A w̃ + B w̃²``."""
    w = as_array(w, (3,), "so3.exp: w")
    theta, t2 = _angle(w)
    A, B, _ = exp_coefficients(theta, t2)
    W = hat(w)
    return np.eye(3) + A[..., None, None] * W + B[..., None, None] * (W @ W)


def log(R: ArrayLike) -> Array:
    """``(..., 3, 3) -> (..., 3)``: the rotation vector ``w`` with ``exp(w) = R`` and ``|w| ≤ π``.

    The angle comes from ``atan2(sin θ, cos θ)``. For ``θ ≤ π/2`` the axis is read off the skew part
    (``vee(R − Rᵀ) = 2 sin θ a``); beyond, where ``sin θ`` vanishes towards ``π``, it is read off the symmetric
    part ``(R + Rᵀ)/2 = cos θ 1 + (1 − cos θ) a aᵀ`` (its largest column), with the sign of the skew part.
    """
    R = as_array(R, (3, 3), "so3.log: R")
    s_vec = vee(R)  # sin θ · a
    sin_t = np.linalg.norm(s_vec, axis=-1)
    cos_t = np.clip(0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    theta = np.arctan2(sin_t, cos_t)
    # θ ≤ π/2: w = θ / sin θ · vee(R), with θ/sin θ = 1 + θ²/6 near 0.
    small = theta < _SMALL
    ss = np.where(small, 1.0, sin_t)
    factor = np.where(small, 1.0 + theta**2 / 6.0, theta / ss)
    w_skew = factor[..., None] * s_vec
    # θ > π/2: a aᵀ = (sym(R) − cos θ 1) / (1 − cos θ); take the column with the largest diagonal.
    S = 0.5 * (R + np.swapaxes(R, -1, -2)) - cos_t[..., None, None] * np.eye(3)
    S = S / np.where(cos_t < 0.0, 1.0 - cos_t, 1.0)[..., None, None]  # only used where cos θ < 0
    k = np.argmax(np.diagonal(S, axis1=-2, axis2=-1), axis=-1)
    col = np.take_along_axis(S, k[..., None, None], axis=-1)[..., 0]
    axis = col / np.sqrt(np.maximum(np.take_along_axis(col, k[..., None], axis=-1), 1e-300))
    sign = np.where(np.einsum("...i,...i->...", axis, s_vec) < 0.0, -1.0, 1.0)
    w_sym = (sign * theta)[..., None] * axis
    return np.where((cos_t < 0.0)[..., None], w_sym, w_skew)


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
