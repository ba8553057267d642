"""Simulation: energy conservation, dissipation by friction, agreement with Pinocchio's aba."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate

from liescrew import robots, validate
from liescrew.simulate import integrate, simulate

Q0 = np.array([0.3, 0.8, -0.5])
QD0 = np.array([0.5, -0.5, 1.0])


def test_rk4_conserves_energy_over_ten_seconds(arm3r):
    traj = simulate(arm3r, Q0, QD0, t_final=10.0, dt=1e-3)
    E = traj.energy
    drift = np.abs(E - E[0]).max() / abs(E[0])
    print(f"\n3R arm, RK4, dt = 1e-3, 10 s: relative energy drift {drift:.2e} (E0 = {E[0]:.4f} J)")
    assert traj.q.shape == (10001, 3) and traj.kinetic.shape == (10001,)
    assert np.ptp(traj.kinetic) > 1.0  # it really moves: energy flows between K and P
    assert drift <= 2e-8  # the README says 4e-9


def test_symplectic_euler_keeps_energy_bounded(arm3r):
    traj = simulate(arm3r, Q0, QD0, t_final=4.0, dt=1e-3, method="symplectic_euler")
    E = traj.energy
    err = np.abs(E - E[0]) / abs(E[0])
    assert err.max() < 1e-2  # first order: bounded, not conserved to rounding
    # no secular drift: the second half's error is not larger than the first half's
    half = len(E) // 2
    assert err[half:].max() < 2.0 * err[:half].max() + 1e-12


def test_damping_dissipates_exactly_the_friction_power(arm3r):
    viscous = arm3r.with_friction(friction=[0.0, 0.0, 0.0])  # damping only: smooth, so RK4 keeps its order
    traj = simulate(viscous, Q0, QD0, t_final=2.0, dt=1e-3, friction=True)
    E = traj.energy
    assert np.all(np.diff(E) <= 1e-12)  # decreases monotonically
    # the reference is written here, not taken from friction_torque: τ_f = −b q̇ with the URDF's damping
    b = np.array([0.1, 0.1, 0.05])  # robots/3r.urdf: <dynamics damping=...> of joint1..3
    np.testing.assert_array_equal(viscous.damping, b)
    power = -np.einsum("i,ti,ti->t", b, traj.qd, traj.qd)  # q̇ᵀ τ_f = −Σ b_i q̇_i² ≤ 0
    dissipated = scipy.integrate.cumulative_simpson(power, x=traj.t, initial=0.0)  # ∫ q̇ᵀ τ_f dt, O(dt⁴)
    assert np.abs((E - E[0]) - dissipated).max() <= 1e-7 * np.abs(dissipated).max()  # measured 2e-8
    assert E[-1] < E[0] - 0.1


def test_coulomb_friction_dissipates(arm3r):
    traj = simulate(arm3r, Q0, QD0, t_final=1.0, dt=1e-3, friction=True, friction_smoothing=1e-2)
    assert traj.energy[-1] < traj.energy[0]


def test_agrees_with_pinocchio_aba_at_one_second():
    path = robots.find("3r")
    from liescrew import Robot

    robot = Robot.from_urdf(path)
    ref = validate.PinocchioModel(robot, path)

    def pin_acc(t, q, qd):
        return pin.aba(ref.model, ref.data, ref.q(q), ref.v(qd), np.zeros(robot.dof))[ref.idx_v]

    _, Qp, QDp = integrate(pin_acc, Q0, QD0, 1.0, 1e-3)
    traj = simulate(robot, Q0, QD0, 1.0, 1e-3)
    assert validate.relative_error(traj.q[-1], Qp[-1]) <= 1e-9
    assert validate.relative_error(traj.qd[-1], QDp[-1]) <= 1e-9


def test_gravity_compensation_holds_still(arm3r):
    traj = simulate(arm3r, Q0, np.zeros(3), 0.5, 1e-3, torque=lambda t, q, qd: arm3r.gravity_vector(q))
    np.testing.assert_allclose(traj.q, np.broadcast_to(Q0, traj.q.shape), atol=1e-12)
    np.testing.assert_allclose(traj.tau[0], arm3r.gravity_vector(Q0), atol=1e-12)


def test_a_batch_of_initial_states_is_integrated_together(arm3r):
    q0 = np.stack([Q0, -Q0])
    qd0 = np.stack([QD0, 0 * QD0])
    both = simulate(arm3r, q0, qd0, 0.2, 1e-3)
    assert both.q.shape == (201, 2, 3) and both.kinetic.shape == (201, 2)
    one = simulate(arm3r, -Q0, 0 * QD0, 0.2, 1e-3)
    np.testing.assert_allclose(both.q[:, 1], one.q, atol=1e-13)
    np.testing.assert_allclose(both.qdd[:, 1], one.qdd, atol=1e-10)


def test_bad_arguments(arm3r):
    with pytest.raises(ValueError, match="method"):
        simulate(arm3r, Q0, QD0, 1.0, 1e-3, method="leapfrog")
    with pytest.raises(ValueError, match="dt"):
        simulate(arm3r, Q0, QD0, 1.0, 0.0)
