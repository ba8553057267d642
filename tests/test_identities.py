"""Layer 2: dynamics identities on random chains and trees, and the two paths (recursive, Lagrangian)
against each other. Finite differences appear here only as an independent check."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, se3

from liescrew.multibody import kinematics
from conftest import states

ROBOTS = [(7, 0, False), (6, 1, False), (5, 2, True), (9, 3, True), (12, 4, True)]


@pytest.fixture(scope="module", params=ROBOTS, ids=lambda p: f"{'tree' if p[2] else 'chain'}{p[0]}-s{p[1]}")
def robot(request, random_files) -> Robot:
    n, seed, tree = request.param
    return Robot.from_urdf(random_files(n, seed, tree=tree))


@pytest.fixture(params=["3r", "random"])
def any_robot(request, robot, arm3r):
    return arm3r if request.param == "3r" else robot


def rel(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


def test_mass_matrix_symmetric_positive_definite(any_robot):
    q, _, _ = states(any_robot, (20,))
    for method in ("recursive", "lagrange"):
        M = any_robot.mass_matrix(q, method=method)
        np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0.0


def test_recursive_equals_lagrange(any_robot):
    q, qd, qdd = states(any_robot, (10,), seed=1)
    r = any_robot
    assert rel(r.mass_matrix(q), r.mass_matrix(q, method="lagrange")) < 1e-12
    assert rel(r.coriolis_matrix(q, qd), r.coriolis_matrix(q, qd, method="lagrange")) < 1e-12
    assert rel(r.gravity_vector(q), r.gravity_vector(q, method="lagrange")) < 1e-12
    tau = r.inverse_dynamics(q, qd, qdd)
    assert rel(tau, r.inverse_dynamics(q, qd, qdd, method="lagrange")) < 1e-12
    assert rel(r.forward_dynamics(q, qd, tau, method="lagrange"), qdd) < 1e-9


def test_aba_inverts_rnea(any_robot):
    q, qd, qdd = states(any_robot, (10,), seed=2)
    tau = any_robot.inverse_dynamics(q, qd, qdd)
    assert rel(any_robot.forward_dynamics(q, qd, tau), qdd) < 1e-9


def test_mdot_minus_2c_is_skew(any_robot):
    q, qd, _ = states(any_robot, (5,), seed=3)
    C = any_robot.coriolis_matrix(q, qd)
    # Ṁ by central differences along q̇ (independent of our ∂M/∂q)
    h = 1e-6
    Md = (any_robot.mass_matrix(q + h * qd) - any_robot.mass_matrix(q - h * qd)) / (2 * h)
    S = Md - 2 * C
    assert rel(S, -np.swapaxes(S, -1, -2)) < 1e-7
    # and with the analytic ∂M/∂q: exact skew-symmetry
    Md_exact = np.einsum("zabk,zk->zab", any_robot.mass_matrix_derivative(q), qd)
    assert rel(Md_exact, Md) < 1e-7
    S = Md_exact - 2 * C
    np.testing.assert_allclose(S, -np.swapaxes(S, -1, -2), atol=1e-11)


def test_coriolis_vanishes_at_rest_and_is_linear_in_qd(any_robot):
    q, qd, _ = states(any_robot, (5,), seed=4)
    for method in ("recursive", "lagrange"):
        np.testing.assert_array_equal(any_robot.coriolis_matrix(q, 0 * qd, method=method), 0.0)
        C1 = any_robot.coriolis_matrix(q, qd, method=method)
        np.testing.assert_allclose(any_robot.coriolis_matrix(q, 3 * qd, method=method), 3 * C1, atol=1e-12)


def test_christoffel_against_finite_differences_of_M(any_robot):
    q, qd, _ = states(any_robot, (1,), seed=5)
    n = any_robot.dof
    h = 1e-6
    dM = np.empty((n, n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        dM[:, :, k] = (any_robot.mass_matrix(q[0] + e) - any_robot.mass_matrix(q[0] - e)) / (2 * h)
    G = 0.5 * (dM + np.swapaxes(dM, 1, 2) - np.transpose(dM, (2, 0, 1)))
    assert rel(any_robot.christoffel_symbols(q)[0], G) < 1e-7
    # C q̇ = Σ_jk Γ_ijk q̇_j q̇_k is the velocity term of the Euler–Lagrange equations
    tau_v = any_robot.inverse_dynamics(q, qd, 0 * qd) - any_robot.gravity_vector(q)
    assert rel(np.einsum("zij,zj->zi", any_robot.coriolis_matrix(q, qd), qd), tau_v) < 1e-12


def test_kinetic_energy_from_body_twists(any_robot):
    """K = ½ q̇ᵀ M q̇ equals Σ_i ½ T_iᵀ I_i T_i with body twists T_i from differentiated poses (eq. 6.7)."""
    q, qd, _ = states(any_robot, (3,), seed=6)
    h = 1e-6
    Hp = kinematics.body_poses(any_robot, q + h * qd)
    Hm = kinematics.body_poses(any_robot, q - h * qd)
    H = kinematics.body_poses(any_robot, q)
    Hdot = (Hp - Hm) / (2 * h)
    T = se3.vee(se3.inv(H) @ Hdot)  # body twist, (ω, v)
    K = 0.5 * np.einsum("zni,nij,znj->z", T, any_robot.inertia, T)
    assert rel(any_robot.kinetic_energy(q, qd), K) < 1e-7
    assert rel(any_robot.kinetic_energy(q, qd, method="lagrange"), any_robot.kinetic_energy(q, qd)) < 1e-13


def test_gravity_is_gradient_of_potential(any_robot):
    q, _, _ = states(any_robot, (2,), seed=7)
    h = 1e-6
    n = any_robot.dof
    N_fd = np.stack(
        [(any_robot.potential_energy(q + h * e) - any_robot.potential_energy(q - h * e)) / (2 * h) for e in np.eye(n)],
        axis=-1,
    )
    for method in ("recursive", "lagrange"):
        assert rel(any_robot.gravity_vector(q, method=method), N_fd) < 1e-7


def test_the_potential_has_one_definition(monkeypatch, arm3r):
    """``P`` is kinematics.potential alone: the robot's value is its value, and it is what the JAX kernel and the
    symbolic forms trace (``jaxgen.potential`` calls it), so no second formula can drift from it."""
    from liescrew.codegen import jaxgen

    q, _, _ = states(arm3r, (3,), seed=9)
    calls = []
    one = kinematics.potential
    monkeypatch.setattr(kinematics, "potential", lambda robot, q: calls.append(q.shape) or one(robot, q))
    P = arm3r.potential_energy(q)
    assert calls == [(arm3r.nq, 3)], "Robot.potential_energy computes P by kinematics.potential"
    np.testing.assert_array_equal(P, one(arm3r, q.T))
    np.testing.assert_array_equal(jaxgen.potential(arm3r, q.T)[0], P)
    assert len(calls) == 2, "jaxgen.potential (the JAX kernel's P) is kinematics.potential"


def test_any_gravity_vector(arm3r):
    q, _, _ = states(arm3r, (4,), seed=8)
    sideways = arm3r.with_gravity((3.0, -1.0, 0.5))
    np.testing.assert_allclose(sideways.gravity_vector(q), sideways.gravity_vector(q, method="lagrange"), atol=1e-12)
    zero = arm3r.with_gravity((0.0, 0.0, 0.0))
    np.testing.assert_array_equal(zero.gravity_vector(q), 0.0)
    # z-up gravity: joint 1 (vertical axis) feels no gravity torque
    np.testing.assert_allclose(arm3r.gravity_vector(q)[:, 0], 0.0, atol=1e-12)


def test_power_balance(any_robot):
    """d/dt (K + P) = q̇ᵀ τ along a motion driven by τ = rnea(q, q̇, q̈)."""
    q, qd, qdd = states(any_robot, (3,), seed=9)
    h = 1e-5

    def energy(t):
        qt, qdt = q + qd * t + 0.5 * qdd * t * t, qd + qdd * t
        return any_robot.kinetic_energy(qt, qdt) + any_robot.potential_energy(qt)

    dE = (energy(h) - energy(-h)) / (2 * h)
    power = np.einsum("zi,zi->z", qd, any_robot.inverse_dynamics(q, qd, qdd))
    assert rel(dE, power) < 1e-6


@pytest.mark.parametrize("method", ["recursive", "lagrange"])
def test_batched_equals_looped(any_robot, method):
    q, qd, qdd = states(any_robot, (2, 3), seed=10)
    r = any_robot
    M, C = r.mass_matrix(q, method=method), r.coriolis_matrix(q, qd, method=method)
    N, tau = r.gravity_vector(q, method=method), r.inverse_dynamics(q, qd, qdd, method=method)
    qdd2 = r.forward_dynamics(q, qd, tau, method=method)
    K, P = r.kinetic_energy(q, qd, method=method), r.potential_energy(q)
    n = r.dof
    assert M.shape == (2, 3, n, n) and N.shape == (2, 3, n) and K.shape == (2, 3) and P.shape == (2, 3)
    for idx in np.ndindex(2, 3):
        np.testing.assert_allclose(M[idx], r.mass_matrix(q[idx], method=method), atol=1e-13)
        np.testing.assert_allclose(C[idx], r.coriolis_matrix(q[idx], qd[idx], method=method), atol=1e-13)
        np.testing.assert_allclose(N[idx], r.gravity_vector(q[idx], method=method), atol=1e-12)
        np.testing.assert_allclose(tau[idx], r.inverse_dynamics(q[idx], qd[idx], qdd[idx], method=method), atol=1e-12)
        np.testing.assert_allclose(qdd2[idx], r.forward_dynamics(q[idx], qd[idx], tau[idx], method=method), atol=1e-10)
        assert K[idx] == pytest.approx(r.kinetic_energy(q[idx], qd[idx], method=method), rel=1e-13)
    assert r.mass_matrix(q[0, 0]).shape == (n, n)  # a single state gives a single matrix


def test_broadcasting_and_chunks(arm3r):
    from liescrew.multibody import batch
    from liescrew.algorithms import crba

    q, qd, qdd = states(arm3r, (2 * batch.chunk_for(arm3r.dof) + 7,), seed=11)  # two chunks and a remainder
    # a batch larger than the chunk equals the same batch done in one piece

    M = arm3r.mass_matrix(q)
    np.testing.assert_allclose(M, np.moveaxis(crba.crba(arm3r, np.ascontiguousarray(q.T)), -1, 0), atol=1e-14)
    # one q̇ broadcast against many q
    tau = arm3r.inverse_dynamics(q, qd[0], qdd[0])
    np.testing.assert_allclose(tau[7], arm3r.inverse_dynamics(q[7], qd[0], qdd[0]), atol=1e-12)
