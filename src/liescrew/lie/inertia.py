"""Spatial inertia: 6x6 tensors ``(..., 6, 6)``, angular block first (pairs twists ``(ω, v)`` with momenta
``P = (L, p)``, moment first).

At the principal frame at the centre of mass the text's inertia is ``diag(J, m·1)`` (eq. 6.2). Seen from a
frame i, ``I^i = Ad_{H_i^k}ᵀ I^k Ad_{H_i^k}`` (``H_i^k``: frame i seen from frame k). A body's 6x6 inertia in a
frame is ``[[J, h̃], [h̃ᵀ, m 1]]`` with ``h = m c`` and ``J`` about the frame's origin; its ten inertial parameters
are ``(m, h_x, h_y, h_z, J_xx, J_xy, J_yy, J_xz, J_yz, J_zz)`` (Pinocchio's order). The formulas are
:mod:`liescrew.lie.soa`'s (batch last), called here with a batch axis of 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.lie import se3, so3, soa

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
    if rotation is None:
        return so3.batch_last(
            lambda m, c, J: soa.inertia_matrix(m[None], *soa.inertia_from_com(m[None], c, J)), [m, c, J], (0, 1, 2)
        )
    R = so3.as_array(rotation, (3, 3), "inertia.spatial: rotation")
    return so3.batch_last(
        lambda m, c, J, R: soa.inertia_matrix(m[None], *soa.inertia_from_com(m[None], c, J, R)),
        [m, c, J, R],
        (0, 1, 2, 2),
    )


def transform(I: ArrayLike, H: ArrayLike) -> Array:
    """``Ad_Hᵀ I Ad_H``: with ``I = I^k`` (inertia in frame k) and ``H = H_i^k`` this is ``I^i``.

    Shapes: ``(..., 6, 6), (..., 4, 4) -> (..., 6, 6)``.
    """
    X = se3.Ad(H)
    return np.swapaxes(X, -1, -2) @ np.asarray(I, dtype=float) @ X


def mass_of(I: ArrayLike) -> Array:
    """``(..., 6, 6) -> (...,)``: the mass (the linear block is ``m 1``)."""
    return np.asarray(I, dtype=float)[..., 5, 5]


def first_moment_of(I: ArrayLike) -> Array:
    """``(..., 6, 6) -> (..., 3)``: the first moment ``h = m c`` (the upper-right block is ``h̃``)."""
    return so3.batch_last(
        lambda I: soa.inertia_parts(I)[1], [so3.as_array(I, (6, 6), "inertia.first_moment_of: I")], (2,)
    )


def at_com(I: ArrayLike) -> tuple[Array, Array, Array]:
    """``(..., 6, 6) -> (m (...,), c (..., 3), J_c (..., 3, 3))``: mass, centre of mass and rotational inertia about
    it, ``J_c = J + m c̃ c̃`` — the inverse of :func:`spatial` (a massless body: ``c = 0``, ``J_c = J``)."""

    def parts(I: Array) -> tuple[Array, Array, Array]:
        m, h, J = soa.inertia_parts(I)
        return (m[0], *soa.inertia_at_com(m, h, J))

    return so3.batch_last(parts, [so3.as_array(I, (6, 6), "inertia.at_com: I")], (2,))


def com_of(I: ArrayLike) -> Array:
    """``(..., 6, 6) -> (..., 3)``: the centre of mass (``m c̃`` is the upper-right block); zero if massless."""
    return at_com(np.asarray(I, dtype=float))[1]


def parameters_of(I: ArrayLike) -> Array:
    """``(..., 6, 6) -> (..., 10)``: ``(m, h, J_xx, J_xy, J_yy, J_xz, J_yz, J_zz)`` of ``[[J, h̃], [h̃ᵀ, m 1]]``."""
    I = so3.as_array(I, (6, 6), "inertia.parameters_of: I")
    return so3.batch_last(lambda I: soa.inertia_parameters(*soa.inertia_parts(I)), [I], (2,))


def inertia_of(pi: ArrayLike) -> Array:
    """``(..., 10) -> (..., 6, 6)``, the inverse of :func:`parameters_of` (``J`` symmetric)."""
    pi = so3.as_array(pi, (10,), "inertia.inertia_of: pi")
    return so3.batch_last(lambda pi: soa.inertia_matrix(*soa.parameters_inertia(pi)), [pi], (1,))
