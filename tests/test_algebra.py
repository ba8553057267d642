"""The spatial algebra over every number system it runs on: NumPy batch first (``so3``, ``se3``, ``inertia``),
NumPy batch last (``soa``, the kernels'), tracer scalars (``codegen.Sym``: the formulas traced into a program, the
program's source run on floats) and SymPy expressions (object arrays: the identities hold exactly).

The batch-first ``hat``, ``cross``, ``bracket`` and ``bracket_dual`` are the batch-last formulas with a batch axis
of 1 (one definition), so each identity below is checked on the formula itself in the four number systems.
``exp``/``log`` branch on the angle (``np.where``), so they run on NumPy only: their identities are checked batch
first with leading axes, near the identity, near π and at random.
"""

from __future__ import annotations

import numpy as np
import pytest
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
    exec(p.source("g", [f"a{k}" for k in range(len(xs))], outs, "tuple"), {"sin": np.sin, "cos": np.cos,
                                                                          "sqrt": np.sqrt}, ns)
    shape = np.asarray(out, dtype=object).shape[:-1]
    cols = [np.array(ns["g"](*[x[..., b].reshape(-1).tolist() for x in xs]), dtype=float).reshape(shape)
            for b in range(xs[0].shape[-1])]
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
        out = run_traced(lambda a, b, c, d, e: np.concatenate(
            [x.reshape(-1, x.shape[-1]) for x in soa.inertia_to_parent(a, b, c, d, e)]), R, p, mm, h, J)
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
    np.testing.assert_allclose(np.einsum("ijb,kjb->ikb", R, R), np.broadcast_to(np.eye(3)[..., None], R.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(np.moveaxis(R, -1, 0)), 1.0, atol=1e-12)
