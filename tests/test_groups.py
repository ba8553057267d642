"""Layer 1: group properties of SO(3), SE(3) and spatial inertia, against SciPy and Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from liescrew import inertia, se3, so3

finite = st.floats(-3.0, 3.0, allow_nan=False)
vec3 = arrays(np.float64, (3,), elements=finite)
vec6 = arrays(np.float64, (6,), elements=finite)


def random_twists(shape, seed=0, scale=1.0):
    return np.random.default_rng(seed).normal(size=shape + (6,)) * scale


def swap(x):
    """(v, ω) <-> (ω, v): Pinocchio orders twists linear first."""
    return np.concatenate([x[3:], x[:3]])


def test_hat_vee_roundtrip_and_cross_product():
    w = np.random.default_rng(1).normal(size=(4, 5, 3))
    y = np.random.default_rng(2).normal(size=(4, 5, 3))
    assert so3.hat(w).shape == (4, 5, 3, 3)
    np.testing.assert_allclose(so3.vee(so3.hat(w)), w)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", so3.hat(w), y), np.cross(w, y))
    T = random_twists((2, 3))
    np.testing.assert_allclose(se3.vee(se3.hat(T)), T)


@settings(max_examples=60, deadline=None)
@given(vec3)
def test_so3_exp_matches_expm_and_log_inverts(w):
    R = so3.exp(w)
    np.testing.assert_allclose(R, scipy.linalg.expm(so3.hat(w)), atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(so3.exp(so3.log(R)), R, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(vec6)
def test_se3_exp_matches_expm_and_log_inverts(T):
    H = se3.exp(T)
    np.testing.assert_allclose(H, scipy.linalg.expm(se3.hat(T)), atol=1e-11)
    np.testing.assert_allclose(se3.exp(se3.log(H)), H, atol=1e-11)
    if np.linalg.norm(T[:3]) < np.pi - 1e-6:  # the principal branch: log(exp T) = T
        np.testing.assert_allclose(se3.log(H), T, atol=1e-9)


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-8, 1e-5, 1e-4, 1.0001e-4, 1e-3, 0.5])
def test_near_identity(theta):
    rng = np.random.default_rng(3)
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    T = np.concatenate([theta * a, rng.normal(size=3)])
    H = se3.exp(T)
    np.testing.assert_allclose(H, scipy.linalg.expm(se3.hat(T)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(se3.log(H), T, rtol=0, atol=1e-14)
    np.testing.assert_allclose(so3.log(so3.exp(theta * a)), theta * a, rtol=0, atol=1e-15)
    assert np.all(np.isfinite(se3.log(np.eye(4))))


@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.2])
def test_near_pi(eps):
    rng = np.random.default_rng(4)
    for _ in range(5):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        w = (np.pi - eps) * a
        R = so3.exp(w)
        w2 = so3.log(R)
        np.testing.assert_allclose(so3.exp(w2), R, atol=1e-13)
        assert abs(np.linalg.norm(w2) - (np.pi - eps)) < 1e-12
        if eps > 1e-9:  # away from exactly π the axis sign is determined
            np.testing.assert_allclose(w2, w, atol=1e-9)
        T = np.concatenate([w, rng.normal(size=3)])
        np.testing.assert_allclose(se3.exp(se3.log(se3.exp(T))), se3.exp(T), atol=1e-12)


def test_log_matches_scipy_logm():
    T = random_twists((20,), seed=5, scale=0.8)
    for t in T:
        H = se3.exp(t)
        np.testing.assert_allclose(se3.hat(se3.log(H)), np.real(scipy.linalg.logm(H)), atol=1e-9)


def test_batches_keep_their_axes():
    T = random_twists((2, 3, 4))
    H = se3.exp(T)
    assert H.shape == (2, 3, 4, 4, 4)
    assert se3.log(H).shape == (2, 3, 4, 6)
    assert se3.Ad(H).shape == (2, 3, 4, 6, 6) and se3.ad(T).shape == (2, 3, 4, 6, 6)
    # batched equals looped
    for idx in np.ndindex(2, 3, 4):
        np.testing.assert_allclose(H[idx], se3.exp(T[idx]))
    one = se3.exp(T[0, 0, :1])  # a batch of one stays a batch of one
    assert one.shape == (1, 4, 4)
    # arguments' leading axes broadcast against each other (one twist against a batch)
    S = random_twists((4,), seed=1)
    np.testing.assert_allclose(se3.bracket(T, S), se3.bracket(T, np.broadcast_to(S, T.shape)))
    assert se3.bracket(T[0, 0, 0], S).shape == (4, 6) and so3.cross(T[..., :3], S[0, :3]).shape == (2, 3, 4, 3)
    np.testing.assert_allclose(so3.cross(T[..., :3], S[0, :3]), np.cross(T[..., :3], S[0, :3]), atol=1e-14)
    I = inertia.spatial(np.ones(4), S[:, :3], np.eye(3))  # masses (4,) with one rotational inertia
    assert I.shape == (4, 6, 6) and inertia.spatial(1.0, np.zeros(3), np.eye(3)).shape == (6, 6)


def test_adjoint_identities():
    A, B = se3.exp(random_twists((10,), 6)), se3.exp(random_twists((10,), 7))
    T, S = random_twists((10,), 8), random_twists((10,), 9)
    np.testing.assert_allclose(se3.Ad(A @ B), se3.Ad(A) @ se3.Ad(B), atol=1e-12)
    np.testing.assert_allclose(se3.Ad(se3.inv(A)), np.linalg.inv(se3.Ad(A)), atol=1e-11)
    np.testing.assert_allclose(se3.inv(A) @ A, np.broadcast_to(np.eye(4), A.shape), atol=1e-12)
    # Ad_H ad_T Ad_H^{-1} = ad_{Ad_H T}
    AdT = np.einsum("bij,bj->bi", se3.Ad(A), T)
    np.testing.assert_allclose(se3.Ad(A) @ se3.ad(T) @ se3.Ad(se3.inv(A)), se3.ad(AdT), atol=1e-11)
    # ad_T T = 0; the bracket is the matrix commutator of se(3)
    np.testing.assert_allclose(np.einsum("bij,bj->bi", se3.ad(T), T), 0.0, atol=1e-14)
    Th, Sh = se3.hat(T), se3.hat(S)
    np.testing.assert_allclose(se3.hat(se3.bracket(T, S)), Th @ Sh - Sh @ Th, atol=1e-12)
    np.testing.assert_allclose(se3.bracket(T, S), np.einsum("bij,bj->bi", se3.ad(T), S), atol=1e-14)
    W = random_twists((10,), 10)
    np.testing.assert_allclose(se3.bracket_dual(T, W), np.einsum("bji,bj->bi", se3.ad(T), W), atol=1e-14)
    # T^i = Ad_{H_j^i} T^j is how a twist's matrix moves: H T̂ H⁻¹
    np.testing.assert_allclose(se3.hat(AdT), A @ se3.hat(T) @ se3.inv(A), atol=1e-12)


def _body_twist_of_moving_exponent(theta, eta):
    """``ξ`` with ``ξ̂ = exp(−θ̂) d/dt exp(θ̂ + t η̂)`` at ``t = 0`` (the body twist of ``H_0 exp(θ̂(t))``, ``θ̇ = η``),
    exactly: the derivative of the exponential is the corner of ``expm([[θ̂, η̂], [0, θ̂]])``."""
    A, E = se3.hat(theta), se3.hat(eta)
    D = scipy.linalg.expm(np.block([[A, E], [np.zeros((4, 4)), A]]))[:4, 4:]
    return se3.vee(scipy.linalg.expm(-A) @ D)


@pytest.mark.parametrize("scale", [0.4, 0.1, 0.02])
def test_dexpinv_inverts_the_derivative_of_exp_to_its_order(scale):
    """``se3.dexpinv(θ, ξ)`` gives back ``θ̇ = η`` from the body twist ``ξ`` of ``exp(θ̂(t))``, and what it leaves
    out is the series' next term, ``−1/720 ad_θ⁴ ξ``, up to ``O(|θ|⁶)``: the order RKMK4 needs (checked against
    SciPy's ``expm``, not against the series itself)."""
    theta, eta = random_twists((8,), 11, scale), random_twists((8,), 12)
    xi = np.stack([_body_twist_of_moving_exponent(a, e) for a, e in zip(theta, eta)])
    got = se3.dexpinv(theta, xi)
    assert got.shape == (8, 6)
    ad = se3.ad(theta)
    left_out = np.einsum("bij,bj->bi", np.linalg.matrix_power(ad, 4), xi) / 720.0
    a = np.linalg.norm(ad, 2, axis=(1, 2))
    bound = 2.0 * a**6 * np.linalg.norm(xi, axis=1) / 30240.0 + 1e-13  # the term after: B_6/6! ad_θ⁶ ξ
    assert (np.linalg.norm(got - eta - left_out, axis=1) <= bound).all()  # got = η + (what it leaves out)
    assert (np.linalg.norm(got - eta, axis=1) <= 2.0 * a**4 * np.linalg.norm(xi, axis=1) / 720.0 + 1e-13).all()
    np.testing.assert_allclose(se3.dexpinv(theta[0], xi[0]), got[0], rtol=0, atol=1e-15)  # one twist: (6,)


def test_against_pinocchio_exp6_log6_action():
    for t in random_twists((15,), 11):
        H = se3.exp(t)
        M = pin.exp6(pin.Motion(swap(t)))
        np.testing.assert_allclose(H, M.homogeneous, atol=1e-12)
        np.testing.assert_allclose(se3.log(H), swap(pin.log6(M).vector), atol=1e-10)
        A = M.action  # Pinocchio's Ad, linear first
        P = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
        np.testing.assert_allclose(se3.Ad(H), P @ A @ P, atol=1e-12)


def test_spatial_inertia_is_ad_transform_of_principal_inertia():
    rng = np.random.default_rng(12)
    m = 2.5
    J = np.diag([0.1, 0.2, 0.25])
    R = so3.exp(rng.normal(size=3))
    c = rng.normal(size=3)
    # the principal frame k seen from frame i: H_k^i = (R, c); I^i = Ad_{H_i^k}^T I^k Ad_{H_i^k}
    Ik = np.diag([0.1, 0.2, 0.25, m, m, m])
    Ii = inertia.transform(Ik, se3.inv(se3.from_rp(R, c)))
    np.testing.assert_allclose(inertia.spatial(m, c, J, rotation=R), Ii, atol=1e-14)
    np.testing.assert_allclose(Ii, Ii.T, atol=1e-15)
    assert inertia.mass_of(Ii) == pytest.approx(m)
    np.testing.assert_allclose(inertia.com_of(Ii), c, atol=1e-14)
    # kinetic energy is frame-independent: ½ T^iᵀ I^i T^i = ½ T^kᵀ I^k T^k with T^k = Ad_{H_i^k} T^i
    T = rng.normal(size=6)
    Tk = se3.Ad(se3.inv(se3.from_rp(R, c))) @ T
    assert T @ Ii @ T == pytest.approx(Tk @ Ik @ Tk, rel=1e-13)
    # and matches Pinocchio's inertia (linear first) at the same frame
    I_pin = pin.Inertia(m, c, R @ J @ R.T).matrix()
    P = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    np.testing.assert_allclose(Ii, P @ I_pin @ P, atol=1e-14)


def test_ten_parameters_and_the_centre_of_mass_form_match_pinocchio():
    """``inertia.parameters_of`` is Pinocchio's ``toDynamicParameters`` (same order), ``inertia_of`` its inverse,
    and ``inertia.at_com`` gives back Pinocchio's mass, lever and rotational inertia about the centre of mass."""
    rng = np.random.default_rng(13)
    P = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    Is, pis, coms = [], [], []
    for _ in range(5):
        R = so3.exp(rng.normal(size=3))
        Jc = R @ np.diag(rng.uniform(0.05, 0.5, size=3)) @ R.T
        I_pin = pin.Inertia(rng.uniform(0.5, 3.0), rng.normal(size=3), Jc)
        Is.append(P @ I_pin.matrix() @ P)
        pis.append(I_pin.toDynamicParameters())
        coms.append((I_pin.mass, I_pin.lever, I_pin.inertia))
    I = np.array(Is)
    np.testing.assert_allclose(inertia.parameters_of(I), np.array(pis), atol=1e-13)
    np.testing.assert_allclose(inertia.inertia_of(np.array(pis)), I, atol=1e-13)
    m, c, Jc = inertia.at_com(I)
    np.testing.assert_allclose(m, [x[0] for x in coms], atol=1e-14)
    np.testing.assert_allclose(c, np.array([x[1] for x in coms]), atol=1e-13)
    np.testing.assert_allclose(Jc, np.array([x[2] for x in coms]), atol=1e-13)
    np.testing.assert_allclose(inertia.spatial(m, c, Jc), I, atol=1e-13)
