"""SE(3): poses as ``(..., 4, 4)`` homogeneous matrices, twists as ``(..., 6)`` arrays **angular first**,
``T = (ω, v)``, wrenches **moment first**, ``W = (m, f)`` (see ``CONVENTIONS.md``).

``H_j^i`` is the pose of frame j seen from frame i (``p^i = H_j^i p^j``); ``T^i = Ad_{H_j^i} T^j``.
All functions take leading batch axes; small angles are handled without dividing by them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.lie import so3, soa

Array = NDArray[np.float64]


def from_rp(R: ArrayLike, p: ArrayLike) -> Array:
    """``(..., 3, 3), (..., 3) -> (..., 4, 4)``: the pose ``[[R, p], [0, 1]]``."""
    R = so3.as_array(R, (3, 3), "se3.from_rp: R")
    p = so3.as_array(p, (3,), "se3.from_rp: p")
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    H = np.zeros(shape + (4, 4), dtype=np.result_type(R, p))
    H[..., :3, :3] = R
    H[..., :3, 3] = p
    H[..., 3, 3] = 1.0
    return H


def hat(T: ArrayLike) -> Array:
    """``(..., 6) -> (..., 4, 4)``: the twist ``(ω, v)`` as the matrix ``[[ω̃, v], [0, 0]]`` of se(3)."""
    T = so3.as_array(T, (6,), "se3.hat: T")
    X = np.zeros(T.shape[:-1] + (4, 4), dtype=T.dtype)
    X[..., :3, :3] = so3.hat(T[..., :3])
    X[..., :3, 3] = T[..., 3:]
    return X


def vee(X: ArrayLike) -> Array:
    """``(..., 4, 4) -> (..., 6)``: inverse of :func:`hat`, ``(ω, v)``."""
    X = so3.as_array(X, (4, 4), "se3.vee: X")
    return np.concatenate([so3.vee(X[..., :3, :3]), X[..., :3, 3]], axis=-1)


def exp(T: ArrayLike) -> Array:
    """``(..., 6) -> (..., 4, 4)``: ``exp(T̂) = [[exp(ω̃), V v], [0, 1]]`` with ``V = 1 + B ω̃ + C ω̃²``
    (:func:`liescrew.lie.soa.se3_exp`)."""
    return from_rp(*so3.batch_last(soa.se3_exp, [so3.as_array(T, (6,), "se3.exp: T")], (1,)))


def log(H: ArrayLike) -> Array:
    """``(..., 4, 4) -> (..., 6)``: the twist ``(ω, v)`` with ``exp(T̂) = H``, ``|ω| ≤ π``.

    ``v = V⁻¹ p`` with ``V⁻¹ = 1 − ½ ω̃ + D ω̃²``, ``D = (1 − A / (2B)) / θ²`` (its series below 0.5 rad;
    :func:`liescrew.lie.soa.se3_log`).
    """
    H = so3.as_array(H, (4, 4), "se3.log: H")
    return so3.batch_last(soa.se3_log, [H[..., :3, :3], H[..., :3, 3]], (2, 1))


def inv(H: ArrayLike) -> Array:
    """``(..., 4, 4) -> (..., 4, 4)``: ``H⁻¹ = [[Rᵀ, −Rᵀ p], [0, 1]]`` (so ``H_i^j = inv(H_j^i)``)."""
    H = so3.as_array(H, (4, 4), "se3.inv: H")
    return from_rp(*so3.batch_last(soa.inverse, [H[..., :3, :3], H[..., :3, 3]], (2, 1)))


def compose(A: ArrayLike, B: ArrayLike) -> Array:
    """``H_k^i = H_j^i H_k^j``: composition is the matrix product, batched."""
    return np.asarray(A, dtype=float) @ np.asarray(B, dtype=float)


def act(H: ArrayLike, p: ArrayLike) -> Array:
    """``(..., 4, 4), (..., 3) -> (..., 3)``: the point ``p^i = R p^j + t``."""
    H = so3.as_array(H, (4, 4), "se3.act: H")
    return np.einsum("...ij,...j->...i", H[..., :3, :3], np.asarray(p, dtype=float)) + H[..., :3, 3]


def Ad(H: ArrayLike) -> Array:
    """``(..., 4, 4) -> (..., 6, 6)``: ``Ad_H = [[R, 0], [p̃ R, R]]`` (twists ``(ω, v)``)."""
    H = so3.as_array(H, (4, 4), "se3.Ad: H")
    return so3.batch_last(soa.adjoint, [H[..., :3, :3], H[..., :3, 3]], (2, 1))  # one definition, batch last


def ad(T: ArrayLike) -> Array:
    """``(..., 6) -> (..., 6, 6)``: ``ad_T = [[ω̃, 0], [ṽ, ω̃]]``, the Lie bracket ``ad_T S = [T, S]``."""
    return so3.batch_last(soa.ad, [so3.as_array(T, (6,), "se3.ad: T")], (1,))


def bracket(T: ArrayLike, S: ArrayLike) -> Array:
    """``(..., 6), (..., 6) -> (..., 6)``: ``ad_T S = (ω × ω', ω × v' + v × ω')`` without forming 6x6."""
    T = so3.as_array(T, (6,), "se3.bracket: T")
    S = so3.as_array(S, (6,), "se3.bracket: S")
    return so3.batch_last(soa.bracket, [T, S], (1, 1))  # one definition, batch last


def bracket_dual(T: ArrayLike, W: ArrayLike) -> Array:
    """``(..., 6), (..., 6) -> (..., 6)``: ``ad_Tᵀ W`` for a wrench ``W = (m, f)``:
    ``(−ω × m − v × f, −ω × f)`` (so that ``(ad_Tᵀ W)·S = W·(ad_T S)``)."""
    T = so3.as_array(T, (6,), "se3.bracket_dual: T")
    W = so3.as_array(W, (6,), "se3.bracket_dual: W")
    return so3.batch_last(soa.bracket_dual, [T, W], (1, 1))


def dexpinv(theta: ArrayLike, xi: ArrayLike) -> Array:
    """``(..., 6), (..., 6) -> (..., 6)``: ``dexp_{−θ}⁻¹ ξ = ξ + ½[θ, ξ] + 1/12 [θ, [θ, ξ]]``, the rate ``θ̇``
    of ``H(t) = H_0 exp(θ̂(t))`` whose body twist is ``ξ``, to ``O(|θ|⁴ |ξ|)``: the step of RKMK4
    (:func:`liescrew.lie.soa.dexpinv`)."""
    theta = so3.as_array(theta, (6,), "se3.dexpinv: theta")
    xi = so3.as_array(xi, (6,), "se3.dexpinv: xi")
    return so3.batch_last(soa.dexpinv, [theta, xi], (1, 1))
