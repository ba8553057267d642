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

Each formula here is the only one of its kind in the package: the batch-first :mod:`~liescrew.lie.so3`,
:mod:`~liescrew.lie.se3` and :mod:`~liescrew.lie.inertia` call it with a trailing batch axis of 1, the kernels with
their ``B`` configurations. The entries may be floats, tracer nodes (:class:`liescrew.codegen.tracer.Sym`) or SymPy
expressions (object arrays). Only the coefficients of ``exp`` and ``log`` (``sin θ/θ`` …) depend on the number
system: safe forms with ``np.where`` and series on floats, the exact quotients on symbols
(:func:`exp_coefficients`).
"""

from __future__ import annotations

import math
from typing import cast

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
    """The 6x6 ``[[J, h̃], [h̃ᵀ, m 1]]`` as ``(..., 6, 6, B)`` (``m`` a number or broadcasting against
    ``(..., 1, B)``; leading axes broadcast)."""
    shape = np.broadcast_shapes(np.shape(m)[:-2], h.shape[:-2], J.shape[:-3])
    I = np.zeros(shape + (6, 6, h.shape[-1]), dtype=np.result_type(np.asarray(m), h, J))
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
    """``Ad_{H_λ^i}ᵀ W`` for a child's wrench ``(m, f)`` ``(..., 6, B)`` (leading axes: several wrenches at once;
    ``R`` ``(..., 3, 3, B)``, ``p`` ``(..., 3, B)`` broadcast against them): ``(R m + p × R f, R f)``."""
    X = np.einsum("...ijb,...kjb->...kib", R, W.reshape(W.shape[:-2] + (2, 3, W.shape[-1])))
    Rm, Rf = X[..., 0, :, :], X[..., 1, :, :]
    return np.concatenate([Rm + cross(p, Rf), Rf], axis=-2)


_UPPER = np.triu_indices(3)  # the six entries i ≤ j of a symmetric 3x3
_ON_DIAGONAL = _UPPER[0] == _UPPER[1]


def inertia_to_parent(R: Array, p: Array, m, h: Array, J: Array | None) -> tuple[Array, Array | None]:
    """A body's inertia ``(m, h, J)`` in its own frame i, seen in its parent's frame λ with ``H_i^λ = (R, p)``
    (``Ad_{H_λ^i}ᵀ I Ad_{H_λ^i}`` in 10 numbers; ``m`` does not change): with ``g = R h``,
    ``h' = g + m p`` and ``J' = R J Rᵀ − p̃ g̃ − g̃ p̃ − m p̃ p̃`` (about the parent's origin), where
    ``p̃ g̃ + g̃ p̃ = g pᵀ + p gᵀ − 2 (p·g) 1``. ``J'`` is symmetric: its six entries ``i ≤ j`` are computed and
    mirrored. ``R`` ``(..., 3, 3, B)``, ``p``, ``h`` ``(..., 3, B)``, ``J`` ``(..., 3, 3, B)`` (or ``None``: the
    first moment alone, ``(h', None)``), ``m`` broadcasting against ``(..., 1, B)`` (leading axes broadcast).

    The one parallel-axis move: :func:`inertia_from_com` (``p = c``, ``h = 0``) and :func:`inertia_at_com`
    (``p = −c``) are this function."""
    g = matvec(R, h)
    if J is None:
        return g + m * p, None
    A = matmul(R, J)  # R J
    i, j = _UPPER
    pi, pj, gi, gj = p[..., i, :], p[..., j, :], g[..., i, :], g[..., j, :]
    # (R J Rᵀ)_ij + m (|p|² δ_ij − p_i p_j) − (g_i p_j + p_i g_j) + 2 (p·g) δ_ij, for i ≤ j
    Ju = np.einsum("...skb,...skb->...sb", A[..., i, :, :], R[..., j, :, :]) - m * (pi * pj) - (gi * pj + pi * gj)
    Ju[..., _ON_DIAGONAL, :] += m * dot(p, p)[..., None, :] + 2 * dot(p, g)[..., None, :]
    Jp = np.empty(Ju.shape[:-2] + (3, 3, Ju.shape[-1]), dtype=Ju.dtype)
    Jp[..., i, j, :] = Ju
    Jp[..., j, i, :] = Ju
    return g + m * p, Jp


def eye(x: Array) -> Array:
    """``1`` as ``(3, 3, 1)`` integers (exact on symbols), to broadcast against ``(..., 3, 3, B)`` arrays like ``x``."""
    return np.eye(3, dtype=int)[..., None]


def inertia_from_com(m, c: Array, J_c: Array, R: Array | None = None) -> tuple[Array, Array]:
    """``(h, J)`` about a frame's origin of a body of mass ``m`` whose centre of mass is at ``c`` ``(..., 3, B)``,
    with rotational inertia ``J_c`` ``(..., 3, 3, B)`` there, in the axes ``R`` ``(..., 3, 3, B)`` (``None``: the
    frame's own): ``h = m c``, ``J = R J_c Rᵀ − m c̃ c̃`` (:func:`inertia_to_parent` of the frame at the centre of
    mass)."""
    h, J = inertia_to_parent(eye(c) if R is None else R, c, m, 0 * c, J_c)
    return h, cast(Array, J)


def inertia_at_com(m, h: Array, J: Array) -> tuple[Array, Array]:
    """``(c, J_c)`` of a body ``(m, h, J)`` (``J`` about the frame's origin): ``c = h / m``, ``J_c = J + m c̃ c̃``
    (:func:`inertia_to_parent` to the centre of mass, ``p = −c``); a massless body (numbers) has ``c = 0``,
    ``J_c = J`` (a negative mass, which only a defective URDF has, is divided by as any other). Shapes as :func:`inertia_to_parent`'s."""
    if _symbolic(h) or _symbolic(m):
        c = h / m
    else:
        m = np.asarray(m, dtype=float)
        c = np.where(m != 0.0, h / np.where(m != 0.0, m, 1.0), 0.0)  # a negative mass (a broken URDF) too
    return c, cast(Array, inertia_to_parent(eye(h), -c, m, h, J)[1])


def inertia_parts(I: Array) -> tuple[Array, Array, Array]:
    """``(m, h, J)`` of the 6x6 ``[[J, h̃], [h̃ᵀ, m 1]]`` ``(..., 6, 6, B)``: ``m`` ``(..., 1, B)``, ``h`` ``(..., 3, B)``,
    ``J`` ``(..., 3, 3, B)`` (the inverse of :func:`inertia_matrix`)."""
    return I[..., 5:6, 5, :], vee(I[..., :3, 3:, :]), I[..., :3, :3, :]


# (J_xx, J_xy, J_yy, J_xz, J_yz, J_zz): the order of the ten parameters' rotational part (Pinocchio's)
_TEN = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))


def inertia_parameters(m, h: Array, J: Array) -> Array:
    """The ten numbers ``(m, h_x, h_y, h_z, J_xx, J_xy, J_yy, J_xz, J_yz, J_zz)`` ``(..., 10, B)`` of ``(m, h, J)``."""
    shape = np.broadcast_shapes(np.shape(m), h.shape[:-2] + (1, h.shape[-1]))
    Js = np.stack([J[..., a, b, :] for a, b in _TEN], axis=-2)
    return np.concatenate([np.broadcast_to(m, shape), h, Js], axis=-2)


def parameters_inertia(pi: Array) -> tuple[Array, Array, Array]:
    """``(m, h, J)`` of the ten numbers ``(..., 10, B)`` (the inverse of :func:`inertia_parameters`; ``J``
    symmetric), ``m`` ``(..., 1, B)``."""
    J = np.empty(pi.shape[:-2] + (3, 3, pi.shape[-1]), dtype=pi.dtype)
    for k, (a, b) in enumerate(_TEN):
        J[..., a, b, :] = J[..., b, a, :] = pi[..., 4 + k, :]
    return pi[..., 0:1, :], pi[..., 1:4, :], J


# ------------------------------------------------------------------ SO(3) and SE(3): vee, exp, log, Ad, ad
def vee(W: Array) -> Array:
    """``(..., 3, 3, B) -> (..., 3, B)``: the inverse of :func:`hat` (of the skew part of ``W``)."""
    return (
        np.stack(  # "/ 2": exact on SymPy rationals, the same float as 0.5 ·
            [W[..., 2, 1, :] - W[..., 1, 2, :], W[..., 0, 2, :] - W[..., 2, 0, :], W[..., 1, 0, :] - W[..., 0, 1, :]],
            axis=-2,
        )
        / 2
    )


def _symbolic(x) -> bool:
    """Whether ``x`` holds symbols (an object array: tracer nodes, SymPy expressions) rather than floats."""
    return isinstance(x, np.ndarray) and x.dtype == object or not isinstance(x, (np.ndarray, int, float, np.number))


def _fn(name: str, *xs):
    """``np.<name>`` (``sin``, ``cos``, ``sqrt``, ``arctan2``) entry by entry: on floats NumPy's; on an object array
    each entry's own method (tracer nodes have ``sin``, ``cos``, ``sqrt``), else SymPy's function."""
    if not any(_symbolic(x) for x in xs):
        return getattr(np, name)(*xs)
    xs = np.broadcast_arrays(*(np.asarray(x, dtype=object) for x in xs))
    out = np.empty(xs[0].shape, dtype=object)
    for k in np.ndindex(out.shape):
        e = [x[k] for x in xs]
        method = getattr(e[0], name, None) if len(e) == 1 else None
        if callable(method):
            out[k] = method()
        elif all(isinstance(v, (int, float, np.number)) for v in e):
            out[k] = getattr(math, "atan2" if name == "arctan2" else name)(*map(float, e))
        elif all(isinstance(v, (int, float, np.number)) or type(v).__module__.startswith("sympy") for v in e):
            import sympy  # SymPy expressions

            out[k] = getattr(sympy, "atan2" if name == "arctan2" else name)(*e)
        else:
            raise TypeError(
                f"{name} of {', '.join(type(v).__name__ for v in e)}: not an operation of this number "
                "system (a traced program has +, −, ·, /, sin, cos, sqrt)"
            )
    return out


_SMALL = 1e-4  # below this angle the Taylor series (to the term shown) are exact to rounding
_SERIES = 0.5  # below this angle C and D come from their Taylor series, which cancel nothing
# C(θ) = (θ − sin θ)/θ³ = Σ_k (−1)^k θ^{2k} / (2k + 3)!, to θ¹² (truncation < 1e-18 at θ = 0.5)
_C_SERIES = np.array([(-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 4))) for k in range(7)])
# D(θ) = (1 − (θ/2) cot(θ/2)) / θ² = −Σ_{n≥1} (−1)^n B_{2n} θ^{2n−2} / (2n)!  (B_{2n}: Bernoulli numbers)
_D_SERIES = np.array([1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160, 691 / 1307674368000, 1 / 74724249600])


def exp_coefficients(t2: Array) -> tuple[Array, Array, Array]:
    """``A = sin θ/θ``, ``B = (1 − cos θ)/θ²``, ``C = (θ − sin θ)/θ³`` from ``θ²`` (any shape, entry by entry).

    Floats: exact to rounding at every angle — ``B`` as ``½ (sin(θ/2)/(θ/2))²`` (no cancellation), ``A`` and the
    half-angle quotient by their series below 1e-4 rad, ``C`` by its series below 0.5 rad. Symbols: the quotients
    themselves, ``B`` as ``2 sin²(θ/2)/θ²`` (exact; undefined at ``θ = 0`` exactly; a traced program evaluated near
    0 loses ``C``'s digits, which there weigh ``θ²``).
    """
    if _symbolic(t2):
        t = _fn("sqrt", t2)
        s, half = _fn("sin", t), _fn("sin", t / 2)
        return s / t, 2 * half * half / t2, (t - s) / (t2 * t)  # 1 − cos θ = 2 sin²(θ/2): no cancellation
    theta = np.sqrt(t2)
    small = theta < _SMALL
    ts = np.where(small, 1.0, theta)
    A = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    half = np.where(small, 1.0 - t2 / 24.0, np.sin(0.5 * ts) / (0.5 * ts))  # sin(θ/2)/(θ/2)
    B = 0.5 * half * half
    series = theta < _SERIES
    tl = np.where(series, 1.0, theta)
    C = np.where(series, np.polynomial.polynomial.polyval(t2, _C_SERIES), (tl - np.sin(tl)) / tl**3)
    return A, B, C


def log_coefficient(t2: Array, A: Array, B: Array) -> Array:
    """``D = (1 − A / (2B)) / θ²`` of ``V⁻¹ = 1 − ½ ω̃ + D ω̃²`` (floats: its series below 0.5 rad)."""
    if _symbolic(t2):
        return (1 - A / (2 * B)) / t2
    series = t2 < _SERIES**2
    tl = np.where(series, 1.0, t2)
    return np.where(series, np.polynomial.polynomial.polyval(t2, _D_SERIES), (1.0 - A / (2.0 * B)) / tl)


def _coefficient(a):
    """A coefficient ``(..., B)`` as ``(..., 1, 1, B)``, to scale ``(..., 3, 3, B)`` matrices (a number stays one)."""
    return a[..., None, None, :] if np.ndim(a) else a


def rodrigues(E: Array, W: Array, W2: Array, a, b) -> Array:
    """``E + a W + b W²`` — the one form of ``R = 1 + A ω̃ + B ω̃²`` (Rodrigues), ``V = 1 + B ω̃ + C ω̃²`` and
    ``V⁻¹ = 1 − ½ ω̃ + D ω̃²`` (``E = 1``, ``W = ω̃``, ``W2 = ω̃²``), and of a revolute joint's
    ``R0 exp(â q) = R0 + sin q R0 â + (1 − cos q) R0 â²`` (unit axis: ``A = sin q``, ``B = 1 − cos q``; ``E = R0``,
    ``W = R0 â``, ``W2 = R0 â²``). ``E``, ``W``, ``W2`` ``(..., 3, 3, B)``; ``a``, ``b`` ``(..., B)`` or numbers."""
    return _coefficient(a) * W + _coefficient(b) * W2 + E


def so3_exp(w: Array) -> Array:
    """``(..., 3, B) -> (..., 3, 3, B)``: ``exp(ω̃) = 1 + A ω̃ + B ω̃²``."""
    A, B, _ = exp_coefficients(dot(w, w))
    W = hat(w)
    return rodrigues(eye(w), W, matmul(W, W), A, B)


def se3_exp(T: Array) -> tuple[Array, Array]:
    """``(..., 6, B) -> (R (..., 3, 3, B), p (..., 3, B))``: ``exp(T̂) = (exp(ω̃), V v)`` for ``T = (ω, v)``,
    ``V = 1 + B ω̃ + C ω̃²``."""
    w, v = T[..., :3, :], T[..., 3:, :]
    A, B, C = exp_coefficients(dot(w, w))
    W = hat(w)
    W2 = matmul(W, W)
    return rodrigues(eye(w), W, W2, A, B), matvec(rodrigues(eye(w), W, W2, B, C), v)


def so3_log(R: Array) -> Array:
    """``(..., 3, 3, B) -> (..., 3, B)``: the rotation vector ``w`` with ``exp(w̃) = R`` and ``|w| ≤ π``.

    The angle is ``atan2(sin θ, cos θ)`` with ``vee(R) = sin θ a`` and ``tr R = 1 + 2 cos θ``, and ``w = θ/sin θ ·
    vee(R)``. On floats that holds for ``θ ≤ π/2`` (``θ/sin θ = 1 + θ²/6`` near 0); beyond, where ``sin θ`` vanishes
    towards ``π``, the axis is read off the symmetric part ``(R + Rᵀ)/2 = cos θ 1 + (1 − cos θ) a aᵀ`` (its largest
    column), with the sign of the skew part. On symbols (SymPy; tracer programs have no ``atan2``) the first form
    alone: exact for ``0 < θ < π``."""
    s = vee(R)  # sin θ · a
    sin_t = _fn("sqrt", dot(s, s))
    cos_t = (R[..., 0, 0, :] + R[..., 1, 1, :] + R[..., 2, 2, :] - 1) / 2
    if _symbolic(R):
        return (_fn("arctan2", sin_t, cos_t) / sin_t)[..., None, :] * s
    cos_t = np.clip(cos_t, -1.0, 1.0)
    theta = np.arctan2(sin_t, cos_t)
    small = theta < _SMALL
    factor = np.where(small, 1.0 + theta**2 / 6.0, theta / np.where(small, 1.0, sin_t))
    w_skew = factor[..., None, :] * s
    # θ > π/2: a aᵀ = (sym(R) − cos θ 1) / (1 − cos θ); take the column with the largest diagonal.
    S = 0.5 * (R + np.swapaxes(R, -3, -2)) - _coefficient(cos_t) * eye(R)
    S = S / _coefficient(np.where(cos_t < 0.0, 1.0 - cos_t, 1.0))  # only used where cos θ < 0
    k = np.argmax(np.einsum("...iib->...ib", S), axis=-2)[..., None, :]  # (..., 1, B)
    col = np.take_along_axis(S, k[..., None, :], axis=-2)[..., 0, :]  # column k, (..., 3, B)
    axis = col / np.sqrt(np.maximum(np.take_along_axis(col, k, axis=-2), 1e-300))
    sign = np.where(dot(axis, s) < 0.0, -1.0, 1.0)
    return np.where((cos_t < 0.0)[..., None, :], (sign * theta)[..., None, :] * axis, w_skew)


def se3_log(R: Array, p: Array) -> Array:
    """``(R (..., 3, 3, B), p (..., 3, B)) -> (..., 6, B)``: the twist ``(ω, v)`` with ``exp(T̂) = (R, p)``,
    ``|ω| ≤ π``: ``ω = log R``, ``v = V⁻¹ p`` with ``V⁻¹ = 1 − ½ ω̃ + D ω̃²`` (:func:`log_coefficient`)."""
    w = so3_log(R)
    t2 = dot(w, w)
    A, B, _ = exp_coefficients(t2)
    W = hat(w)
    Vinv = rodrigues(eye(w), W / 2, matmul(W, W), -1, log_coefficient(t2, A, B))  # 1 − ½ ω̃ + D ω̃²
    return np.concatenate([w, matvec(Vinv, p)], axis=-2)


def inverse(R: Array, p: Array) -> tuple[Array, Array]:
    """``(R, p)⁻¹ = (Rᵀ, −Rᵀ p)`` for ``R`` ``(..., 3, 3, B)``, ``p`` ``(..., 3, B)``."""
    Rt = np.swapaxes(R, -3, -2)
    return Rt, -matvec(Rt, p)


def adjoint(R: Array, p: Array) -> Array:
    """``Ad_H = [[R, 0], [p̃ R, R]]`` ``(..., 6, 6, B)`` of ``H = (R, p)`` (twists ``(ω, v)``): ``Ad_H (ω, v) =
    (R ω, p × R ω + R v)``."""
    X = np.zeros(np.broadcast_shapes(R.shape[:-3], p.shape[:-2]) + (6, 6, R.shape[-1]), dtype=np.result_type(R, p))
    X[..., :3, :3, :] = R
    X[..., 3:, 3:, :] = R
    X[..., 3:, :3, :] = matmul(hat(p), R)
    return X


def ad(T: Array) -> Array:
    """``ad_T = [[ω̃, 0], [ṽ, ω̃]]`` ``(..., 6, 6, B)`` of a twist ``T = (ω, v)`` ``(..., 6, B)``: the matrix of
    :func:`bracket`; ``ad_Tᵀ`` that of :func:`bracket_dual`."""
    X = np.zeros(T.shape[:-2] + (6, 6, T.shape[-1]), dtype=T.dtype)
    W = hat(T[..., :3, :])
    X[..., :3, :3, :] = W
    X[..., 3:, 3:, :] = W
    X[..., 3:, :3, :] = hat(T[..., 3:, :])
    return X


def dexpinv(theta: Array, xi: Array) -> Array:
    """``dexp_{−θ}⁻¹ ξ = ξ + ½[θ, ξ] + 1/12 [θ, [θ, ξ]]`` for twists ``(..., 6, B)``: the rate ``θ̇`` of
    ``H(t) = H_0 exp(θ(t))`` whose body twist is ``ξ`` (Bernoulli numbers: the series
    ``Σ_k B_k/k! ad_{−θ}^k ξ``), cut before its next term ``−1/720 ad_θ⁴ ξ``: exact to ``O(|θ|⁴ |ξ|)``, the
    order a Runge–Kutta–Munthe-Kaas method of order 4 needs (its increments ``θ`` are ``O(h)``)."""
    b = bracket(theta, xi)
    return xi + 0.5 * b + bracket(theta, b) / 12.0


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
