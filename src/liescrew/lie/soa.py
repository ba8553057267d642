"""Spatial algebra with the batch axis **last**, for the recursive kernels.

Inside the algorithms every quantity ends in its components and then the B configurations: a 3-vector is
``(..., 3, B)``, a 3x3 matrix ``(..., 3, 3, B)``, a twist ``(ω, v)`` or a wrench ``(m, f)`` ``(..., 6, B)``, where
``...`` is empty for one joint and ``(n,)`` for all joints at once. Each component of each joint is then one
contiguous array of length B, and the same function serves one joint inside a recursion or every joint
outside it. The public API stays batch-first; :mod:`liescrew.api.robot` transposes at the boundary.

A rigid body's inertia is kept as ``(m, h, J)`` — mass, first moment ``h = m c`` (``c`` the centre of mass) and
rotational inertia ``J`` about the frame's origin (the world's in the world-frame kernels, a body's own in CRBA) —
which is the 6x6 ``I = [[J, h̃], [h̃ᵀ, m 1]]`` in 10 numbers. It is linear in ``(m, h, J)``, so composite inertias
in one frame are sums (:func:`inertia_to_parent` moves one into its parent's frame).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def cross(a: Array, b: Array) -> Array:
    """``a × b`` for ``(..., 3, B)`` arrays (leading axes broadcast)."""
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    a0, a1, a2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b0, b1, b2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    out[..., 0, :] = a1 * b2 - a2 * b1
    out[..., 1, :] = a2 * b0 - a0 * b2
    out[..., 2, :] = a0 * b1 - a1 * b0
    return out


def dot(a: Array, b: Array) -> Array:
    """``aᵀ b`` over the component axis: ``(..., k, B), (..., k, B) -> (..., B)``."""
    return np.einsum("...ib,...ib->...b", a, b)


def matvec(A: Array, x: Array) -> Array:
    """``A x``: ``(..., k, l, B), (..., l, B) -> (..., k, B)``."""
    return np.einsum("...klb,...lb->...kb", A, x)


def matmul(A: Array, C: Array) -> Array:
    """``A C``: ``(..., 3, 3, B), (..., 3, 3, B) -> (..., 3, 3, B)``."""
    return np.einsum("...ijb,...jkb->...ikb", A, C)


def outer(a: Array, b: Array) -> Array:
    """``a bᵀ``: ``(..., k, B), (..., l, B) -> (..., k, l, B)``."""
    return a[..., :, None, :] * b[..., None, :, :]


def hat(w: Array) -> Array:
    """``(..., 3, B) -> (..., 3, 3, B)``: the skew matrix ``w̃``."""
    W = np.zeros(w.shape[:-2] + (3, 3, w.shape[-1]), dtype=w.dtype)
    W[..., 0, 1, :], W[..., 0, 2, :], W[..., 1, 2, :] = -w[..., 2, :], w[..., 1, :], -w[..., 0, :]
    W[..., 1, 0, :], W[..., 2, 0, :], W[..., 2, 1, :] = w[..., 2, :], -w[..., 1, :], w[..., 0, :]
    return W


def diagonal(A: Array) -> Array:
    """A writeable view ``(..., k, B)`` of the diagonal of ``(..., k, k, B)``."""
    return np.einsum("...iib->...ib", A)


def bracket(T: Array, S: Array) -> Array:
    """``ad_T S = (ω × ω', ω × v' + v × ω')`` for twists ``(..., 6, B)``."""
    w, v, ws, vs = T[..., :3, :], T[..., 3:, :], S[..., :3, :], S[..., 3:, :]
    return np.concatenate([cross(w, ws), cross(w, vs) + cross(v, ws)], axis=-2)


def bracket_dual(T: Array, W: Array) -> Array:
    """``ad_Tᵀ W = (−ω × m − v × f, −ω × f)`` for a twist ``T`` and a wrench ``W = (m, f)``."""
    w, v, m, f = T[..., :3, :], T[..., 3:, :], W[..., :3, :], W[..., 3:, :]
    return -np.concatenate([cross(w, m) + cross(v, f), cross(w, f)], axis=-2)


def inertia_apply(m, h: Array, J: Array, T: Array) -> Array:
    """``I T = (J ω + h × v, m v − h × ω)`` for ``I = (m, h, J)`` and a twist ``T = (ω, v)``."""
    w, v = T[..., :3, :], T[..., 3:, :]
    return np.concatenate([matvec(J, w) + cross(h, v), m * v - cross(h, w)], axis=-2)


def inertia_matrix(m, h: Array, J: Array) -> Array:
    """The 6x6 ``[[J, h̃], [h̃ᵀ, m 1]]`` as ``(..., 6, 6, B)``."""
    I = np.zeros(h.shape[:-2] + (6, 6, h.shape[-1]), dtype=np.result_type(h, J))
    I[..., :3, :3, :] = J
    hx = hat(h)
    I[..., :3, 3:, :] = hx
    I[..., 3:, :3, :] = -hx
    diagonal(I[..., 3:, 3:, :])[...] = m
    return I


def inertia_rate(m, h: Array, J: Array, V: Array) -> tuple[Array, Array]:
    """``İ = −(ad_Vᵀ I + I ad_V)`` of a body moving with world twist ``V = (ω, v)``, again as ``(ṁ = 0, ḣ, J̇)``:
    ``ḣ = ω × h + m v`` (the centre of mass moves at ``ω × c + v``) and
    ``J̇ = ω̃ J − J ω̃ − (ṽ h̃ + h̃ ṽ)`` with ``ṽ h̃ + h̃ ṽ = h vᵀ + v hᵀ − 2 (v·h) 1``."""
    w, v = V[..., :3, :], V[..., 3:, :]
    hd = cross(w, h) + m * v
    X = matmul(hat(w), J)  # ω̃ J;  −J ω̃ = (ω̃ J)ᵀ since J is symmetric
    Jd = X + np.swapaxes(X, -3, -2) - outer(h, v) - outer(v, h)
    diagonal(Jd)[...] += 2.0 * dot(v, h)[..., None, :]
    return hd, Jd


def twist_to_child(R: Array, p: Array, T: Array) -> Array:
    """``Ad_{H_λ^i} T`` for a parent's twist ``(6, B)``, with ``H_i^λ = (R, p)`` (``(3, 3, B)``, ``(3, B)``):
    ``(Rᵀ ω, Rᵀ (v + ω × p))``."""
    w, v = T[:3], T[3:]
    X = np.stack([w, v + cross(w, p)])  # (2, 3, B)
    return np.einsum("kjb,jib->kib", X, R).reshape(6, -1)


def wrench_to_parent(R: Array, p: Array, W: Array) -> Array:
    """``Ad_{H_λ^i}ᵀ W`` for a child's wrench ``(m, f)`` ``(..., 6, B)`` (leading axes: several wrenches at once):
    ``(R m + p × R f, R f)``."""
    X = np.einsum("ijb,...kjb->...kib", R, W.reshape(W.shape[:-2] + (2, 3, W.shape[-1])))
    Rm, Rf = X[..., 0, :, :], X[..., 1, :, :]
    return np.concatenate([Rm + cross(p, Rf), Rf], axis=-2)


_UPPER = np.triu_indices(3)  # the six entries i ≤ j of a symmetric 3x3
_ON_DIAGONAL = _UPPER[0] == _UPPER[1]


def inertia_to_parent(R: Array, p: Array, m, h: Array, J: Array) -> tuple[Array, Array]:
    """A body's inertia ``(m, h, J)`` in its own frame i, seen in its parent's frame λ with ``H_i^λ = (R, p)``
    (``Ad_{H_λ^i}ᵀ I Ad_{H_λ^i}`` in 10 numbers; ``m`` does not change): with ``g = R h``,
    ``h' = g + m p`` and ``J' = R J Rᵀ − p̃ g̃ − g̃ p̃ − m p̃ p̃`` (about the parent's origin), where
    ``p̃ g̃ + g̃ p̃ = g pᵀ + p gᵀ − 2 (p·g) 1``. ``J'`` is symmetric: its six entries ``i ≤ j`` are computed and
    mirrored. ``R`` ``(3, 3, B)``, ``p``, ``h`` ``(3, B)``, ``J`` ``(3, 3, B)``."""
    g = matvec(R, h)
    A = matmul(R, J)  # R J
    i, j = _UPPER
    # (R J Rᵀ)_ij + m (|p|² δ_ij − p_i p_j) − (g_i p_j + p_i g_j) + 2 (p·g) δ_ij, for i ≤ j
    Ju = np.einsum("skb,skb->sb", A[i], R[j]) - m * (p[i] * p[j]) - (g[i] * p[j] + p[i] * g[j])
    Ju[_ON_DIAGONAL] += m * dot(p, p) + 2 * dot(p, g)
    Jp = np.empty(J.shape, dtype=Ju.dtype)
    Jp[i, j] = Ju
    Jp[j, i] = Ju
    return g + m * p, Jp


def solve_spd(A: Array, b: Array) -> tuple[Array, Array]:
    """``x`` with ``A x = b`` for a small symmetric positive-definite ``A`` ``(k, k, B)``, ``b`` ``(k, B)``, by an
    unrolled ``L D Lᵀ`` factorisation (no square root, no pivoting: straight-line, so traceable). Returns
    ``(x, d)``, ``d`` ``(k, B)`` the pivots ``D`` (checked by the caller, as ABA's)."""
    k = b.shape[0]
    L: dict = {}
    d: list = []
    for j in range(k):
        # d_j = A_jj − Σ_m L_jm² d_m,  L_ij = (A_ij − Σ_m L_im L_jm d_m) / d_j
        d.append(A[j, j] - sum((L[j, m] * L[j, m] * d[m] for m in range(j)), 0.0))
        for i in range(j + 1, k):
            L[i, j] = (A[i, j] - sum((L[i, m] * L[j, m] * d[m] for m in range(j)), 0.0)) / d[j]
    y: list = []
    for i in range(k):  # L y = b
        y.append(b[i] - sum((L[i, m] * y[m] for m in range(i)), 0.0))
    x: list = [None] * k
    for i in reversed(range(k)):  # D Lᵀ x = y
        x[i] = y[i] / d[i] - sum((L[m, i] * x[m] for m in range(i + 1, k)), 0.0)
    return np.stack(x), np.stack(d)
