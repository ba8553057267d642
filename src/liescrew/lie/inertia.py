"""Spatial inertia: 6x6 tensors ``(..., 6, 6)``, angular block first (pairs twists ``(ω, v)`` with momenta
``P = (L, p)``, moment first).

At the principal frame at the centre of mass the text's inertia is ``diag(J, m·1)`` (eq. 6.2). Seen from a
frame i, ``I^i = Ad_{H_i^k}ᵀ I^k Ad_{H_i^k}`` (``H_i^k``: frame i seen from frame k).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.lie import se3, so3

Array = NDArray[np.float64]


def spatial(mass: ArrayLike, com: ArrayLike, rot_inertia: ArrayLike, rotation: ArrayLike | None = None) -> Array:
    """The 6x6 inertia of a body in some frame i (numbers, or symbols in object arrays).

    Args:
        mass: ``(...,)`` mass ``m``.
        com: ``(..., 3)`` centre of mass ``c`` in frame i.
        rot_inertia: ``(..., 3, 3)`` rotational inertia about the centre of mass, in the axes of the frame
            ``k`` whose orientation relative to frame i is ``rotation`` (identity if ``None``).
        rotation: ``(..., 3, 3)`` the rotation ``R_k^i`` of those axes.

    Returns:
        ``(..., 6, 6)``: ``[[J_c − m c̃ c̃, m c̃], [m c̃ᵀ, m 1]]`` with ``J_c = R J Rᵀ`` — the same as
        ``Ad_{H_i^k}ᵀ diag(J, m 1) Ad_{H_i^k}`` for ``H_k^i = (R, c)`` (see :func:`transform`).
    """
    m = so3.as_array(mass, (), "inertia.spatial: mass")
    c = so3.as_array(com, (3,), "inertia.spatial: com")
    J = so3.as_array(rot_inertia, (3, 3), "inertia.spatial: rot_inertia")
    if rotation is not None:
        R = so3.as_array(rotation, (3, 3), "inertia.spatial: rotation")
        J = R @ J @ np.swapaxes(R, -1, -2)
    C = so3.hat(c)
    shape = np.broadcast_shapes(m.shape, c.shape[:-1], J.shape[:-2])
    I = np.zeros(shape + (6, 6), dtype=np.result_type(m, c, J))
    mm = m[..., None, None]
    I[..., :3, :3] = J - mm * (C @ C)
    I[..., :3, 3:] = mm * C
    I[..., 3:, :3] = -mm * C
    I[..., 3:, 3:] = mm * np.eye(3, dtype=int)  # integer: exact on symbols
    return I


def transform(I: ArrayLike, H: ArrayLike) -> Array:
    """``Ad_Hᵀ I Ad_H``: with ``I = I^k`` (inertia in frame k) and ``H = H_i^k`` this is ``I^i``.

    Shapes: ``(..., 6, 6), (..., 4, 4) -> (..., 6, 6)``.
    """
    X = se3.Ad(H)
    return np.swapaxes(X, -1, -2) @ np.asarray(I, dtype=float) @ X


def mass_of(I: ArrayLike) -> Array:
    """``(..., 6, 6) -> (...,)``: the mass (the linear block is ``m 1``)."""
    return np.asarray(I, dtype=float)[..., 5, 5]


def com_of(I: ArrayLike) -> Array:
    """``(..., 6, 6) -> (..., 3)``: the centre of mass (``m c̃`` is the upper-right block); zero if massless."""
    I = np.asarray(I, dtype=float)
    m = I[..., 5, 5]
    mc = so3.vee(I[..., :3, 3:])
    return mc / np.where(m > 0.0, m, 1.0)[..., None]
