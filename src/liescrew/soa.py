"""Spatial algebra with the batch axis **last**, for the recursive kernels.

Inside the algorithms every quantity keeps its components first and the B configurations last, so that each
component is one contiguous array of length B: a 3-vector is ``(3, B)``, a 3x3 matrix ``(3, 3, B)``, a twist
``(ω, v)`` or a wrench ``(m, f)`` is ``(6, B)``. The public API stays batch-first; :mod:`liescrew.batch`
transposes at the boundary.

A rigid body's inertia in world coordinates is kept as ``(m, h, J)`` — mass, first moment ``h = m c`` (``c`` the
centre of mass) and rotational inertia ``J`` about the world origin — which is the 6x6
``I = [[J, h̃], [h̃ᵀ, m 1]]`` in 10 numbers. It is linear in ``(m, h, J)``, so composite inertias are sums.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def cross(a: Array, b: Array) -> Array:
    """``a × b`` for ``(3, ...)`` arrays."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


def dot(a: Array, b: Array) -> Array:
    """``aᵀ b`` over the first axis: ``(k, ...), (k, ...) -> (...)``."""
    return (a * b).sum(axis=0)


def matvec(A: Array, x: Array) -> Array:
    """``A x``: ``(k, l, B), (l, B) -> (k, B)`` (either may lack the B axis)."""
    return (A * x[None]).sum(axis=1)


def matmul(A: Array, C: Array) -> Array:
    """``A C``: ``(3, 3, B), (3, 3, B) -> (3, 3, B)``."""
    return (A[:, :, None] * C[None, :, :]).sum(axis=1)


def outer(a: Array, b: Array) -> Array:
    """``a bᵀ``: ``(k, B), (l, B) -> (k, l, B)``."""
    return a[:, None] * b[None, :]


def bracket(T: Array, S: Array) -> Array:
    """``ad_T S = (ω × ω', ω × v' + v × ω')`` for twists ``(6, B)``."""
    return np.concatenate([cross(T[:3], S[:3]), cross(T[:3], S[3:]) + cross(T[3:], S[:3])])


def bracket_dual(T: Array, W: Array) -> Array:
    """``ad_Tᵀ W = (−ω × m − v × f, −ω × f)`` for a twist ``T`` and a wrench ``W = (m, f)``."""
    return -np.concatenate([cross(T[:3], W[:3]) + cross(T[3:], W[3:]), cross(T[:3], W[3:])])


def inertia_apply(m, h: Array, J: Array, T: Array) -> Array:
    """``I T = (J ω + h × v, m v − h × ω)`` for ``I = (m, h, J)`` and a twist ``T = (ω, v)``."""
    w, v = T[:3], T[3:]
    return np.concatenate([matvec(J, w) + cross(h, v), m * v - cross(h, w)])


def inertia_matrix(m, h: Array, J: Array) -> Array:
    """The 6x6 ``[[J, h̃], [h̃ᵀ, m 1]]`` as ``(6, 6, B)``."""
    B = h.shape[-1]
    I = np.zeros((6, 6, B))
    I[:3, :3] = J
    hx = np.zeros((3, 3, B))
    hx[0, 1], hx[0, 2], hx[1, 2] = -h[2], h[1], -h[0]
    hx[1, 0], hx[2, 0], hx[2, 1] = h[2], -h[1], h[0]
    I[:3, 3:] = hx
    I[3:, :3] = -hx
    for k in range(3):
        I[3 + k, 3 + k] = m
    return I


def inertia_rate(m, h: Array, J: Array, V: Array) -> tuple[Array, Array]:
    """``İ = −(ad_Vᵀ I + I ad_V)`` of a body moving with world twist ``V = (ω, v)``, again as ``(ṁ = 0, ḣ, J̇)``:
    ``ḣ = ω × h + m v`` (the centre of mass moves at ``ω × c + v``) and
    ``J̇ = ω̃ J − J ω̃ − (ṽ h̃ + h̃ ṽ)`` with ``ṽ h̃ + h̃ ṽ = h vᵀ + v hᵀ − 2 (v·h) 1``."""
    w, v = V[:3], V[3:]
    hd = cross(w, h) + m * v
    X = np.stack([cross(w, J[:, k]) for k in range(3)], axis=1)  # ω̃ J, column by column
    Jd = X + X.transpose(1, 0, 2) - outer(h, v) - outer(v, h)
    vh = 2.0 * dot(v, h)
    for k in range(3):
        Jd[k, k] += vh
    return hd, Jd


def rotate_t(R: Array, X: Array) -> Array:
    """``Rᵀ x`` for a stack of 3-vectors: ``(3, 3, B), (k, 3, B) -> (k, 3, B)``."""
    return (X[:, :, None] * R[None]).sum(axis=1)


def rotate(R: Array, X: Array) -> Array:
    """``R x`` for a stack of 3-vectors: ``(3, 3, B), (k, 3, B) -> (k, 3, B)``."""
    return (R[None] * X[:, None]).sum(axis=2)


def twist_to_child(R: Array, p: Array, T: Array) -> Array:
    """``Ad_{H_λ^i} T`` for a twist ``(6, B)`` of the parent, with ``H_i^λ = (R, p)``:
    ``(Rᵀ ω, Rᵀ (v + ω × p))``."""
    w, v = T[:3], T[3:]
    return rotate_t(R, np.stack([w, v + cross(w, p)])).reshape(6, -1)


def wrench_to_parent(R: Array, p: Array, W: Array) -> Array:
    """``Ad_{H_λ^i}ᵀ W`` for a wrench ``(m, f)`` ``(6, B)`` of the child: ``(R m + p × R f, R f)``."""
    Rm, Rf = rotate(R, W.reshape(2, 3, -1))
    return np.concatenate([Rm + cross(p, Rf), Rf])
