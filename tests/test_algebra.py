"""The spatial algebra over every number system it runs on: NumPy batch first (``so3``, ``se3``, ``inertia``),
NumPy batch last (``soa``, the kernels'), tracer scalars (``codegen.Sym``: the formulas traced into a program, the
program's source run on floats) and SymPy expressions (object arrays: the identities hold exactly).

Every batch-first function of ``so3``, ``se3`` and ``inertia`` is its batch-last formula in ``soa`` with a batch
axis of 1 (one definition), so each identity below is checked on the formula itself in the four number systems.
``exp`` and ``log`` take their coefficients (``sin θ/θ`` …) per number system: safe forms with ``np.where`` and
series on floats, the exact quotients on symbols. Their identities — ``exp(log H) = H``, ``log(exp T) = T``,
``Ad_{H1 H2} = Ad_{H1} Ad_{H2}``, ``ad`` as the derivative of ``Ad``, ``exp`` against ``scipy.linalg.expm`` — are
checked near the identity, near π and at random in each system; SymPy's in exact arithmetic evaluated to 50 digits
(so to 1e-30, not to a float's rounding). A traced program has no ``atan2``: ``log`` refuses tracer nodes.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from liescrew import inertia, se3, so3
from liescrew.codegen import tracer as codegen
from liescrew.lie import soa

RNG = np.random.default_rng(20)


# ------------------------------------------------------------------ the four number systems, for a formula f
def run_traced(f, *xs: np.ndarray) -> np.ndarray:
    """``f`` (batch last) traced on one configuration, its program's source run on the floats of ``xs``
    (each ``(..., B)``; configuration by configuration)."""
    p = codegen.Program()
    ins = [p.inputs_array(f"a{k}", x.shape[:-1]) for k, x in enumerate(xs)]
    out = f(*ins)
    outs = codegen.flatten(out)
    ns: dict = {}
    exec(
        p.source("g", [f"a{k}" for k in range(len(xs))], outs),
        {"sin": np.sin, "cos": np.cos, "sqrt": np.sqrt},
        ns,
    )
    shape = np.asarray(out, dtype=object).shape[:-1]
    cols = [
        np.array(ns["g"](*[x[..., b].reshape(-1).tolist() for x in xs]), dtype=float).reshape(shape)
        for b in range(xs[0].shape[-1])
    ]
    return np.stack(cols, axis=-1)


def symbols(name: str, shape: tuple[int, ...]) -> np.ndarray:
    n = int(np.prod(shape))
    return np.array(sp.symbols(f"{name}0:{n}", real=True), dtype=object).reshape(shape)


def exactly_zero(a) -> bool:
    return all(sp.expand(sp.cancel(sp.sympify(e))) == 0 for e in np.asarray(a, dtype=object).reshape(-1))


SYSTEMS = ("numpy_first", "numpy_last", "tracer", "sympy")


# ------------------------------------------------------------------ identities of the formulas
@pytest.mark.parametrize("system", SYSTEMS)
def test_hat_is_the_cross_product_and_vee_inverts_it(system):
    if system == "sympy":
        w, v = symbols("w", (3, 1)), symbols("v", (3, 1))
        assert exactly_zero(soa.matvec(soa.hat(w), v) - soa.cross(w, v))
        assert exactly_zero(so3.vee(so3.hat(w[:, 0])) - w[:, 0])
        return
    w, v = RNG.normal(size=(3, 5)), RNG.normal(size=(3, 5))
    want = np.cross(w.T, v.T).T
    if system == "numpy_first":
        got = np.einsum("bij,bj->ib", so3.hat(w.T), v.T)
        np.testing.assert_allclose(so3.vee(so3.hat(w.T)), w.T, atol=1e-15)
        np.testing.assert_allclose(so3.cross(w.T, v.T), want.T, atol=1e-15)
    elif system == "numpy_last":
        got = soa.matvec(soa.hat(w), v)
    else:
        got = run_traced(lambda a, b: soa.matvec(soa.hat(a), b), w, v)
    np.testing.assert_allclose(got, want, atol=1e-14)


@pytest.mark.parametrize("system", SYSTEMS)
def test_bracket_is_ad_and_its_dual_pairs_with_it(system):
    """``ad_T S`` is the matrix ``ad_T`` applied to ``S``, ``(ad_Tᵀ W)·S = W·(ad_T S)``, ``ad_T T = 0``."""
    if system == "sympy":
        T, S, W = symbols("t", (6,)), symbols("s", (6,)), symbols("f", (6,))
        assert exactly_zero(se3.bracket(T, S) - se3.ad(T) @ S)
        assert exactly_zero(se3.bracket_dual(T, W) @ S - W @ se3.bracket(T, S))
        assert exactly_zero(se3.bracket(T, T))
        return
    T, S, W = (RNG.normal(size=(6, 7)) for _ in range(3))
    if system == "numpy_first":
        br, du = se3.bracket(T.T, S.T).T, se3.bracket_dual(T.T, W.T).T
        np.testing.assert_allclose(br, np.einsum("bij,bj->ib", se3.ad(T.T), S.T), atol=1e-14)
    elif system == "numpy_last":
        br, du = soa.bracket(T, S), soa.bracket_dual(T, W)
    else:
        br, du = run_traced(soa.bracket, T, S), run_traced(soa.bracket_dual, T, W)
    np.testing.assert_allclose(br, np.einsum("bij,bj->ib", se3.ad(T.T), S.T), atol=1e-14)
    np.testing.assert_allclose(np.einsum("ib,ib->b", du, S), np.einsum("ib,ib->b", W, br), atol=1e-13)


def poses(B: int, kind: str) -> np.ndarray:
    """``(B, 4, 4)``: random, near the identity (angle 1e-9) or near π (π − 1e-7)."""
    T = RNG.normal(size=(B, 6))
    if kind != "random":
        axis = T[:, :3] / np.linalg.norm(T[:, :3], axis=1, keepdims=True)
        T[:, :3] = axis * (1e-9 if kind == "identity" else np.pi - 1e-7)
    return se3.exp(T)


@pytest.mark.parametrize("kind", ["random", "identity", "pi"])
def test_exp_of_log_and_Ad_of_a_product(kind):
    H1, H2 = poses(8, kind), poses(8, kind)
    np.testing.assert_allclose(se3.exp(se3.log(H1)), H1, atol=1e-12)
    np.testing.assert_allclose(so3.exp(so3.log(H1[:, :3, :3])), H1[:, :3, :3], atol=1e-12)
    np.testing.assert_allclose(se3.Ad(H1 @ H2), se3.Ad(H1) @ se3.Ad(H2), atol=1e-12)
    # leading axes are kept, never squeezed
    assert se3.log(H1.reshape(2, 4, 4, 4)).shape == (2, 4, 6)


@pytest.mark.parametrize("kind", ["random", "identity", "pi"])
def test_ad_is_the_derivative_of_Ad(kind):
    """``d/dt Ad_{H exp(t X)} |_{t=0} = Ad_H ad_X`` (central differences: the test's check, not the library's)."""
    H, X = poses(4, kind), RNG.normal(size=(4, 6))
    h = 1e-6
    d = (se3.Ad(H @ se3.exp(h * X)) - se3.Ad(H @ se3.exp(-h * X))) / (2 * h)
    np.testing.assert_allclose(d, se3.Ad(H) @ se3.ad(X), atol=1e-8)


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_batch_last_transforms_are_Ad(system):
    """``twist_to_child(R, p, T) = Ad_{H⁻¹} T`` and ``wrench_to_parent(R, p, W) = Ad_{H⁻¹}ᵀ W`` for ``H = (R, p)``,
    and the two are dual: ``(Ad_{H⁻¹}ᵀ W)·T = W·(Ad_{H⁻¹} T)``."""
    if system == "sympy":
        quat = np.array([sp.Rational(1, 2), sp.Rational(1, 3), sp.Rational(-2, 3), sp.Rational(1, 5)], dtype=object)
        R, p = so3.quaternion_rotation(quat[:, None]), symbols("p", (3, 1))
        T, W = symbols("t", (6, 1)), symbols("f", (6, 1))
        H = se3.from_rp(R[..., 0], p[:, 0])
        assert exactly_zero(soa.twist_to_child(R, p, T)[:, 0] - se3.Ad(se3.inv(H)) @ T[:, 0])
        assert exactly_zero(soa.wrench_to_parent(R, p, W)[:, 0] - se3.Ad(se3.inv(H)).T @ W[:, 0])
        return
    H = poses(5, "random")
    R, p = np.moveaxis(H[:, :3, :3], 0, -1), H[:, :3, 3].T
    T, W = RNG.normal(size=(6, 5)), RNG.normal(size=(6, 5))
    X = se3.Ad(se3.inv(H))
    want_t, want_w = np.einsum("bij,jb->ib", X, T), np.einsum("bji,jb->ib", X, W)
    if system == "numpy_first":
        got_t, got_w = want_t, want_w
        np.testing.assert_allclose(np.einsum("ib,ib->b", got_w, T), np.einsum("ib,ib->b", W, got_t), atol=1e-12)
        return
    f = (lambda *a: run_traced(*a)) if system == "tracer" else (lambda g, *a: g(*a))
    np.testing.assert_allclose(f(soa.twist_to_child, R, p, T), want_t, atol=1e-12)
    np.testing.assert_allclose(f(soa.wrench_to_parent, R, p, W), want_w, atol=1e-12)


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_parallel_axis_move_is_Ad_transpose_I_Ad(system):
    """``inertia_to_parent`` (the 10 numbers, batch last) equals ``Ad_{H⁻¹}ᵀ I Ad_{H⁻¹}`` of the 6x6 (batch first)."""
    if system == "sympy":
        quat = np.array([sp.Rational(2, 3), sp.Rational(-1, 3), sp.Rational(1, 4), sp.Rational(1, 2)], dtype=object)
        R, p = so3.quaternion_rotation(quat[:, None]), symbols("p", (3, 1))
        m, c, J = sp.Symbol("m", positive=True), symbols("c", (3,)), symbols("J", (3, 3))
        J = (J + J.T) / 2
        I = inertia.spatial(np.array(m, dtype=object), c, J)
        h, Jo = so3.vee(I[:3, 3:]), I[:3, :3]
        h2, J2 = soa.inertia_to_parent(R, p, m, h[:, None], Jo[..., None])
        X = se3.Ad(se3.inv(se3.from_rp(R[..., 0], p[:, 0])))
        I2 = X.T @ I @ X
        assert exactly_zero(h2[:, 0] - so3.vee(I2[:3, 3:])) and exactly_zero(J2[..., 0] - I2[:3, :3])
        return
    H = poses(4, "random")
    m = RNG.uniform(0.5, 2.0, size=4)
    I = inertia.spatial(m, RNG.normal(size=(4, 3)), np.eye(3) * 0.3 + 0.05 * np.diag(RNG.uniform(size=3)))
    I2 = inertia.transform(I, se3.inv(H))
    R, p = np.moveaxis(H[:, :3, :3], 0, -1), H[:, :3, 3].T
    h, J = so3.vee(I[:, :3, 3:]).T, np.moveaxis(I[:, :3, :3], 0, -1)
    if system == "numpy_first":  # the 6x6 form is symmetric and keeps the mass
        np.testing.assert_allclose(I2, np.swapaxes(I2, -1, -2), atol=1e-12)
        np.testing.assert_allclose(I2[:, 5, 5], m, atol=1e-12)
        return
    mm = m[None, :]  # (1, B): the mass, one row
    if system == "numpy_last":
        h2, J2 = soa.inertia_to_parent(R, p, mm, h, J)
    else:
        out = run_traced(
            lambda a, b, c, d, e: np.concatenate(
                [x.reshape(-1, x.shape[-1]) for x in soa.inertia_to_parent(a, b, c, d, e)]
            ),
            R,
            p,
            mm,
            h,
            J,
        )
        h2, J2 = out[:3], out[3:].reshape(3, 3, -1)
    np.testing.assert_allclose(h2, so3.vee(I2[:, :3, 3:]).T, atol=1e-12)
    np.testing.assert_allclose(J2, np.moveaxis(I2[:, :3, :3], 0, -1), atol=1e-12)


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_quaternion_rotation_is_a_rotation(system):
    if system == "sympy":
        quat = symbols("q", (4, 1))
        R = so3.quaternion_rotation(quat)[..., 0]
        assert exactly_zero(R @ R.T - np.eye(3, dtype=int))
        return
    quat = RNG.normal(size=(4, 6)) * 3.0  # not unit: the rotation of quat / |quat|
    R = run_traced(so3.quaternion_rotation, quat) if system == "tracer" else so3.quaternion_rotation(quat)
    if system == "numpy_first":
        from liescrew.multibody import floating

        R = np.moveaxis(floating.quaternion_to_rotation(quat.T), 0, -1)
    np.testing.assert_allclose(
        np.einsum("ijb,kjb->ikb", R, R), np.broadcast_to(np.eye(3)[..., None], R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(np.moveaxis(R, -1, 0)), 1.0, atol=1e-12)


# ------------------------------------------------------------------ the groups, in every number system
def twists(B: int, kind: str, seed: int = 0) -> np.ndarray:
    """``(B, 6)``: random (``|ω| < π``), near the identity (``|ω| = 1e-9``) or near π (``|ω| = π − 1e-7``)."""
    rng = np.random.default_rng(seed)
    T = rng.normal(size=(B, 6))
    axis = T[:, :3] / np.linalg.norm(T[:, :3], axis=1, keepdims=True)
    angle = {"random": rng.uniform(0.1, 3.0, size=(B, 1)), "identity": 1e-9, "pi": np.pi - 1e-7}[kind]
    T[:, :3] = axis * angle
    return T


def exact(x: np.ndarray) -> np.ndarray:
    """Floats as the SymPy rationals they are exactly."""
    return np.array([sp.Rational(float(e)) for e in np.asarray(x).reshape(-1)], dtype=object).reshape(np.shape(x))


def digits(x) -> np.ndarray:
    """SymPy entries evaluated to 50 digits, as exact as the number system is (an mpmath float each)."""
    return np.array([sp.N(e, 50) for e in np.asarray(x, dtype=object).reshape(-1)], dtype=object).reshape(np.shape(x))


def pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Batch last ``R`` ``(3, 3, B)``, ``p`` ``(3, B)`` -> the top rows ``[R | p]`` ``(3, 4, B)``."""
    return np.concatenate([R, p[:, None]], axis=1)


class Group:
    """exp, log, Ad, ad of SE(3) in one number system, all batch first ``(B, 6)`` / ``(B, 4, 4)`` / ``(B, 6, 6)``
    in and out (SymPy: exact inputs, entries evaluated to 50 digits; the others: floats)."""

    def __init__(self, system: str):
        self.system = system
        self.tol = 1e-30 if system == "sympy" else 1e-12

    def _last(self, f, *xs):  # xs batch last, f batch last, the result batch last
        if self.system == "numpy_last":
            return f(*xs)
        if self.system == "tracer":
            return run_traced(f, *xs)
        return digits(f(*(exact(x) for x in xs)))

    def exp(self, T: np.ndarray) -> np.ndarray:
        if self.system == "numpy_first":
            return se3.exp(T)
        top = np.moveaxis(self._last(lambda t: pose(*soa.se3_exp(t)), T.T), -1, 0)
        return np.concatenate([top, np.broadcast_to([0, 0, 0, 1], (len(T), 1, 4))], axis=1)

    def log(self, H: np.ndarray) -> np.ndarray:
        if self.system == "numpy_first":
            return se3.log(H)
        return self._last(lambda R, p: soa.se3_log(R, p), np.moveaxis(H[:, :3, :3], 0, -1), H[:, :3, 3].T).T

    def Ad(self, H: np.ndarray) -> np.ndarray:
        if self.system == "numpy_first":
            return se3.Ad(H)
        return np.moveaxis(self._last(soa.adjoint, np.moveaxis(H[:, :3, :3], 0, -1), H[:, :3, 3].T), -1, 0)

    def ad(self, T: np.ndarray) -> np.ndarray:
        if self.system == "numpy_first":
            return se3.ad(T)
        return np.moveaxis(self._last(soa.ad, T.T), -1, 0)

    def close(self, a, b, tol: float | None = None) -> None:
        err = np.max(np.abs(np.asarray(a, dtype=object) - np.asarray(b, dtype=object)).astype(float))
        assert err <= (self.tol if tol is None else tol), err


KINDS = ("random", "identity", "pi")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("system", SYSTEMS)
def test_exp_is_the_matrix_exponential(system, kind):
    """``exp(T̂)`` against ``scipy.linalg.expm`` (floats: to rounding; SymPy's 50 digits against expm's float)."""
    g, T = Group(system), twists(3, kind, seed=1)
    H = g.exp(T)
    g.close(H, scipy.linalg.expm(se3.hat(T)), tol=1e-12)
    if system == "sympy":  # and R is a rotation in exact arithmetic, to 50 digits
        R = H[:, :3, :3]
        g.close(np.einsum("bij,bkj->bik", R, R), np.broadcast_to(np.eye(3), R.shape))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("system", SYSTEMS)
def test_log_inverts_exp(system, kind):
    """``log(exp T) = T`` on the principal branch and ``exp(log H) = H``; a traced program refuses ``log``."""
    g, T = Group(system), twists(3, kind, seed=2)
    H = se3.exp(T)
    if system == "tracer":
        with pytest.raises(TypeError, match="arctan2 of Sym"):
            g.log(H)
        return
    # near π the angle's rounding in H (~1e-16) moves the translation's V⁻¹ by up to ~1/(π − θ) of it
    g.close(g.log(H), T, tol={"random": 1e-12, "identity": 1e-12, "pi": 1e-8}[kind])
    # SymPy's log reads the axis off the skew part alone, exact on an exact rotation; on a rounded H near π that
    # part is ~1e-7, so the rounding (1e-16) comes back ~1e-9: the exact case is checked below
    g.close(g.exp(np.asarray(g.log(H), dtype=float)), H, tol=1e-8 if (system, kind) == ("sympy", "pi") else 1e-12)
    if system == "sympy":  # exactly: exp(log H) = H for an exact H (a rational rotation), to 50 digits
        quat = {"random": (2, 1, -3, 5), "identity": (1, 10**-9, 2 * 10**-9, -(10**-9)), "pi": (10**-7, 1, -2, 2)}[kind]
        q = np.array([sp.nsimplify(x) for x in quat], dtype=object)[:, None]
        R, p = so3.quaternion_rotation(q), exact(np.array([[0.3], [-1.2], [0.7]]))
        w = soa.se3_log(R, p)
        R2, p2 = soa.se3_exp(w)
        g.close(digits(pose(R2, p2)), digits(pose(R, p)))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("system", SYSTEMS)
def test_Ad_of_a_product_is_the_product_of_Ad(system, kind):
    """``Ad_{H1 H2} = Ad_{H1} Ad_{H2}`` (SymPy: exactly, with the translations symbols)."""
    if system == "sympy":
        q1 = np.array([sp.Rational(1, 2), sp.Rational(1, 3), sp.Rational(-2, 3), sp.Rational(1, 5)], dtype=object)
        q2 = (
            np.array([sp.Rational(1, 10**7), 1, 2, -2], dtype=object)
            if kind == "pi"
            else np.array([1, sp.Rational(1, 10**9), 0, 0], dtype=object)
            if kind == "identity"
            else np.array([sp.Integer(k) for k in (3, -1, 2, 1)], dtype=object)
        )  # SymPy integers: 2 / |q|² exact
        R1, R2 = so3.quaternion_rotation(q1[:, None]), so3.quaternion_rotation(q2[:, None])
        p1, p2 = symbols("p", (3, 1)), symbols("r", (3, 1))
        R12, p12 = soa.matmul(R1, R2), p1 + soa.matvec(R1, p2)  # H1 H2
        X1, X2 = soa.adjoint(R1, p1)[..., 0], soa.adjoint(R2, p2)[..., 0]
        assert exactly_zero(soa.adjoint(R12, p12)[..., 0] - X1 @ X2)
        return
    g = Group(system)
    H1, H2 = se3.exp(twists(4, kind, seed=3)), se3.exp(twists(4, kind, seed=4))
    g.close(g.Ad(H1 @ H2), g.Ad(H1) @ g.Ad(H2))
    g.close(g.Ad(se3.inv(H1)) @ g.Ad(H1), np.broadcast_to(np.eye(6), (4, 6, 6)))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("system", SYSTEMS)
def test_ad_is_the_derivative_of_Ad_of_exp(system, kind):
    """``d/dt Ad_{H exp(t X)} = Ad_{H exp(t X)} ad_X``: at ``t = 0`` (``H`` near the identity, near π or random) by
    central differences of the system's own ``exp`` and ``Ad``; SymPy exactly (``d/dt`` by SymPy) at ``t = 1/3``."""
    g = Group(system)
    X = twists(3, "random", seed=5)
    if system == "sympy":
        t = sp.Symbol("t", positive=True)
        Xe = exact(X[:1]).T  # one configuration, (6, 1)
        Xt = soa.adjoint(*soa.se3_exp(Xe * t))[..., 0]  # Ad_{exp(t X)} as expressions in t
        d = np.vectorize(lambda e: sp.diff(e, t).subs(t, sp.Rational(1, 3)), otypes=[object])(Xt)
        want = soa.adjoint(*soa.se3_exp(Xe / 3))[..., 0] @ soa.ad(Xe)[..., 0]
        g.close(digits(d), digits(want))
        return
    H, h = se3.exp(twists(3, kind, seed=6)), 1e-6
    d = (g.Ad(H @ g.exp(h * X)) - g.Ad(H @ g.exp(-h * X))) / (2 * h)
    g.close(d, g.Ad(H) @ g.ad(X), tol=1e-8)
    # and ad_X S is the bracket, in the same system
    S = twists(3, "random", seed=7)
    g.close(np.einsum("bij,bj->bi", g.ad(X), S), se3.bracket(X, S), tol=1e-12)


# ------------------------------------------------------------------ the inertia's parallel-axis move and ten numbers
def bodies(B: int, seed: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``B`` bodies: masses ``(B,)``, centres of mass ``(B, 3)``, rotational inertias there ``(B, 3, 3)``, rotations
    ``(B, 3, 3)``."""
    rng = np.random.default_rng(seed)
    U = so3.exp(rng.normal(size=(B, 3)))
    Jc = np.einsum("bij,bj,bkj->bik", U, rng.uniform(0.1, 1.0, size=(B, 3)), U)
    return rng.uniform(0.5, 3.0, size=B), rng.normal(size=(B, 3)), Jc, so3.exp(rng.normal(size=(B, 3)))


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_parallel_axis_move_and_the_ten_numbers_round_trip(system):
    """``inertia_at_com(inertia_from_com(m, c, J_c)) = (c, J_c)`` (the move there and back), the moved ``J`` is
    ``R J_c Rᵀ − m c̃ c̃``, and the ten numbers ``(m, h, J)`` -> ``π`` -> ``(m, h, J)`` give back the 6x6."""
    m, c, Jc, R = bodies(4)
    if system == "sympy":
        mm, cc, JJ = sp.Symbol("m", positive=True), symbols("c", (3, 1)), symbols("J", (3, 3))
        JJ = ((JJ + JJ.T) / 2)[..., None]
        h, J = soa.inertia_from_com(mm, cc, JJ)
        c2, J2 = soa.inertia_at_com(mm, h, J)
        assert exactly_zero(c2 - cc) and exactly_zero(J2 - JJ)
        C = soa.hat(cc)[..., 0]
        assert exactly_zero(J[..., 0] - (JJ[..., 0] - mm * (C @ C)))
        I = soa.inertia_matrix(mm, h, J)
        m3, h3, J3 = soa.parameters_inertia(soa.inertia_parameters(*soa.inertia_parts(I)))
        assert exactly_zero(soa.inertia_matrix(m3, h3, J3) - I)
        return
    if system == "numpy_first":
        I = inertia.spatial(m, c, Jc, R)
        m2, c2, J2 = inertia.at_com(I)
        np.testing.assert_allclose(m2, m, atol=1e-14)
        np.testing.assert_allclose(c2, c, atol=1e-13)
        np.testing.assert_allclose(J2, R @ Jc @ np.swapaxes(R, -1, -2), atol=1e-13)
        np.testing.assert_allclose(inertia.inertia_of(inertia.parameters_of(I)), I, atol=1e-14)
        assert inertia.parameters_of(I.reshape(2, 2, 6, 6)).shape == (2, 2, 10)  # leading axes kept
        np.testing.assert_allclose(inertia.com_of(I), c, atol=1e-13)
        return
    last = lambda x: np.moveaxis(x, 0, -1)  # noqa: E731
    mm, cc, JJ, RR = m[None], c.T, last(Jc), last(R)

    def there_and_back(m_, c_, J_, R_):  # (m, c, J_c, R) -> (c, R J_c Rᵀ, the 6x6 from the ten numbers − the 6x6)
        h, J = soa.inertia_from_com(m_, c_, J_, R_)
        c2, J2 = soa.inertia_at_com(m_, h, J)
        I = soa.inertia_matrix(m_, h, J)
        I2 = soa.inertia_matrix(*soa.parameters_inertia(soa.inertia_parameters(m_, h, J)))
        return np.concatenate([c2, J2.reshape(9, -1), (I2 - I).reshape(36, -1)])

    out = there_and_back(mm, cc, JJ, RR) if system == "numpy_last" else run_traced(there_and_back, mm, cc, JJ, RR)
    np.testing.assert_allclose(out[:3], cc, atol=1e-13)
    np.testing.assert_allclose(out[3:12].reshape(3, 3, -1), last(R @ Jc @ np.swapaxes(R, -1, -2)), atol=1e-13)
    np.testing.assert_allclose(out[12:], 0.0, atol=1e-15)


def test_a_massless_body_has_its_centre_at_the_origin():
    I = inertia.spatial(np.zeros(2), np.zeros((2, 3)), np.eye(3) * 0.1)
    m, c, Jc = inertia.at_com(I)
    assert np.all(m == 0) and np.all(c == 0)
    np.testing.assert_allclose(Jc, np.broadcast_to(np.eye(3) * 0.1, (2, 3, 3)))
