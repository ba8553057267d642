"""Simulation: energy conservation, dissipation by friction, agreement with Pinocchio's aba."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate

from liescrew import robots
from liescrew.tools import validate
from liescrew.tools.simulate import _rkmk4_step, integrate, simulate

Q0 = np.array([0.3, 0.8, -0.5])
QD0 = np.array([0.5, -0.5, 1.0])


def test_the_rkmk4_step_is_fourth_order_on_se3():
    """The one RKMK4 step (of ``integrate`` on a free base and of the free rigid body): on SE(3) with the exact
    solution ``g(t) = exp(t Â) exp(t B̂)`` (body twist ``ξ(t) = Ad_{exp(−t B̂)} A + B``) one step's error is
    ``O(h⁵)``: halving ``h`` divides it by about 32, and the vector part ``ẋ = cos t`` is RK4's."""
    from liescrew import se3

    A, B = np.array([0.3, -1.1, 0.7, 0.2, 0.5, -0.4]), np.array([-0.6, 0.4, 0.9, 1.0, -0.3, 0.2])

    def rates(t, g, x):
        return se3.Ad(se3.exp(-t * B)) @ A + B, np.cos([t])

    def error(h):
        g, x = _rkmk4_step(rates, 0.0, np.eye(4), np.zeros(1), h, lambda g, th: g @ se3.exp(th), se3.dexpinv)
        return np.abs(g - se3.exp(h * A) @ se3.exp(h * B)).max(), abs(x[0] - np.sin(h))

    (e1, x1), (e2, x2) = error(0.2), error(0.1)
    assert 0 < e1 < 1e-4 and 24.0 < e1 / e2 < 40.0, (e1, e2)
    assert 24.0 < x1 / x2 < 40.0, (x1, x2)


def test_rk4_conserves_energy_over_ten_seconds(arm3r):
    traj = simulate(arm3r, Q0, QD0, t_final=10.0, dt=1e-3, limits="ignore")
    E = traj.energy
    drift = np.abs(E - E[0]).max() / abs(E[0])
    print(f"\n3R arm, RK4, dt = 1e-3, 10 s: relative energy drift {drift:.2e} (E0 = {E[0]:.4f} J)")
    assert traj.q.shape == (10001, 3) and traj.kinetic.shape == (10001,)
    assert np.ptp(traj.kinetic) > 1.0  # it really moves: energy flows between K and P
    assert drift <= 2e-8  # the README says 4e-9


def test_symplectic_euler_keeps_energy_bounded(arm3r):
    traj = simulate(arm3r, Q0, QD0, t_final=4.0, dt=1e-3, method="symplectic_euler", limits="ignore")
    E = traj.energy
    err = np.abs(E - E[0]) / abs(E[0])
    assert err.max() < 1e-2  # first order: bounded, not conserved to rounding
    # no secular drift: the second half's error is not larger than the first half's
    half = len(E) // 2
    assert err[half:].max() < 2.0 * err[:half].max() + 1e-12


def test_damping_dissipates_exactly_the_friction_power(arm3r):
    viscous = arm3r.with_friction(friction=[0.0, 0.0, 0.0])  # damping only: smooth, so RK4 keeps its order
    traj = simulate(viscous, Q0, QD0, t_final=2.0, dt=1e-3, friction=True, limits="ignore")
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
    traj = simulate(arm3r, Q0, QD0, t_final=1.0, dt=1e-3, friction=True, friction_smoothing=1e-2, limits="ignore")
    assert traj.energy[-1] < traj.energy[0]


def test_agrees_with_pinocchio_aba_at_one_second():
    path = robots.find("3r")
    from liescrew import Robot

    robot = Robot.from_urdf(path)
    ref = validate.PinocchioModel(robot, path)

    def pin_acc(t, q, qd):
        return pin.aba(ref.model, ref.data, ref.q(q), ref.v(qd), np.zeros(robot.dof))[ref.idx_v]

    _, Qp, QDp = integrate(pin_acc, Q0, QD0, 1.0, 1e-3)
    traj = simulate(robot, Q0, QD0, 1.0, 1e-3, limits="ignore")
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


# ------------------------------------------------------------------------------ faults: non-finite states, limits
def test_a_state_that_stops_being_finite_stops_the_run_naming_time_and_coordinate(arm3r):
    from liescrew.tools.simulate import NonFiniteState

    def unstable(t, q, qd):  # a controller that blows up after 5 ms
        return np.full(3, np.nan) if t >= 0.005 else np.zeros(3)

    with pytest.raises(NonFiniteState, match=r"stopped being finite at t = 0\.005 s: qd\[joint1\] = nan"):
        simulate(arm3r, Q0, QD0, 1.0, 1e-3, torque=unstable, limits="ignore")


def test_a_joint_leaving_its_limits_is_warned_about_once(arm3r):
    from liescrew.tools.simulate import JointLimitWarning

    with pytest.warns(JointLimitWarning) as record:
        traj = simulate(arm3r, Q0, QD0, 1.5, 1e-3)
    assert np.abs(traj.q[:, 1]).max() > 2.0  # joint2's limits are ±2 (robots/3r.urdf) and it passes them
    mine = [str(w.message) for w in record if issubclass(w.category, JointLimitWarning)]
    assert any("joint 'joint2' left its URDF limits [-2, 2]" in m for m in mine)
    for j in arm3r.joint_names:  # once per joint at most, over 1500 steps
        assert sum(f"joint '{j}' left" in m for m in mine) <= 1


def test_limits_clamp_or_error(arm3r):
    from liescrew.tools.simulate import JointLimitError

    traj = simulate(arm3r, Q0, QD0, 1.5, 1e-3, limits="clamp")
    assert np.all(np.abs(traj.q[:, 1]) <= 2.0) and np.isclose(np.abs(traj.q[:, 1]).max(), 2.0)
    with pytest.raises(JointLimitError, match=r"joint 'joint2' left its URDF limits \[-2, 2\] at t = 0\.6"):
        simulate(arm3r, Q0, QD0, 1.5, 1e-3, limits="error")
    with pytest.raises(ValueError, match="limits must be one of"):
        simulate(arm3r, Q0, QD0, 0.1, 1e-3, limits="wrap")


# ------------------------------------------------------------------------------ contacts
FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]


@pytest.fixture(scope="module")
def standing():
    """Solo-12 on four point feet at z = 0, knees bent, with the joint torques that hold it (static equilibrium
    ``N = Sᵀ τ + Jᵀ λ`` with the base unactuated, the smallest contact forces) plus a PD on the joints."""
    from liescrew import Robot

    solo = Robot.from_urdf(robots.find("solo12"), floating=True)
    q0 = solo.neutral()
    q0[7:] = [0, 0.8, -1.6, 0, 0.8, -1.6, 0, -0.8, 1.6, 0, -0.8, 1.6]
    q0[2] = -min(solo.link_pose(q0, f)[2, 3] for f in FEET)
    J = np.concatenate([solo.jacobian(q0, f, "local_world_aligned")[3:] for f in FEET])
    N = solo.gravity_vector(q0)
    lam = np.linalg.lstsq(J[:, :6].T, N[:6], rcond=None)[0]
    tau0 = N - J.T @ lam
    assert np.abs(tau0[:6]).max() < 1e-12  # the base needs no actuation

    def torque(t, q, qd):
        tau = np.broadcast_to(tau0, qd.shape).copy()
        tau[..., 6:] += 5.0 * (q0[7:] - q[..., 7:]) - 0.1 * qd[..., 6:]
        return tau

    return solo, q0, torque, lam


def test_solo_stands_on_four_feet(standing):
    """Under gravity, held by its feet and the standing torques, the base does not move (measured over 5 s at
    dt = 1e-3 in benchmarks/TASKSPACE.md; here 0.2 s to keep the suite fast), and each foot carries a quarter of
    the weight."""
    solo, q0, torque, lam = standing
    contacts = [(f, "point", "local_world_aligned") for f in FEET]
    traj = simulate(solo, q0, np.zeros(solo.nv), 0.2, 1e-3, torque=torque, contacts=contacts)
    assert np.abs(traj.q[:, 2] - q0[2]).max() <= 1e-9
    assert traj.drift.max() <= 1e-9
    weight = solo.total_mass * 9.81
    np.testing.assert_allclose(traj.contact_forces[-1].reshape(4, 3)[:, 2], weight / 4, rtol=1e-9)
    np.testing.assert_allclose(traj.contact_forces[0], lam, atol=1e-9)


def test_solo_pushed_keeps_its_feet_and_the_stabilisation_bounds_the_drift(standing):
    """A random push (projected on the contacts by an inelastic impact): the robot moves, the feet stay (drift
    bounded by Baumgarte's kp, kd), and the recorded forces and accelerations satisfy M q̈ + h = τ + Jᵀ λ."""
    solo, q0, torque, _ = standing
    contacts = [(f, "point", "local_world_aligned") for f in FEET]
    v, _ = solo.impulse_dynamics(q0, np.random.default_rng(3).normal(size=solo.nv), contacts)
    traj = simulate(solo, q0, v, 0.1, 1e-3, torque=torque, contacts=contacts)
    assert np.ptp(traj.q[:, 2]) > 1e-4  # it moves
    assert traj.drift.max() <= 1e-6
    k = 50
    J = np.concatenate([solo.jacobian(traj.q[k], f, "local_world_aligned")[3:] for f in FEET])
    lhs = solo.mass_matrix(traj.q[k]) @ traj.qdd[k] + solo.inverse_dynamics(traj.q[k], traj.qd[k], np.zeros(18))
    np.testing.assert_allclose(lhs, traj.tau[k] + J.T @ traj.contact_forces[k], atol=1e-8)


def _link(name, mass, length):
    return (
        f'<link name="{name}"><inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="0.001" ixy="0" ixz="0" iyy="{mass * length**2 / 12}" iyz="0" '
        f'izz="{mass * length**2 / 12}"/></inertial></link>'
    )


def _joint(name, parent, child, x):
    return (
        f'<joint name="{name}" type="continuous"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} 0 0"/><axis xyz="0 1 0"/></joint>'
    )


FOUR_BAR = (
    '<robot name="four_bar"><link name="ground"/>'
    + _link("crank", 1.0, 0.3)
    + _link("coupler", 0.8, 0.6)
    + _link("rocker", 1.2, 0.5)
    + '<link name="pin"/>'
    + _joint("a", "ground", "crank", 0.0)
    + _joint("b", "crank", "coupler", 0.3)
    + _joint("c", "coupler", "rocker", 0.6)
    + '<joint name="tip" type="fixed"><parent link="rocker"/><child link="pin"/><origin xyz="0.5 0 0"/>'
    "</joint></robot>"
)


def test_a_four_bar_linkage_is_a_tree_plus_a_loop_constraint():
    """A planar 3R chain (three parallel axes, a robot of the test's own making) with its tip pinned to the ground
    is a four-bar linkage, one degree of freedom. The pin's out-of-plane row is redundant (J M⁻¹ Jᵀ is singular:
    the rank-revealing solve drops it); the pin's force does no work, so K + P is conserved; the pin holds."""
    from liescrew import Robot

    robot = Robot.from_urdf_string(FOUR_BAR)
    q0 = np.array([1.2, -1.6, -1.5])
    contacts = [("pin", "point", "local_world_aligned")]
    v, _ = robot.impulse_dynamics(q0, np.array([3.0, 0.0, 0.0]), contacts)
    assert np.abs(v).max() > 0.5  # the linkage moves
    traj = simulate(robot, q0, v, 1.0, 2e-3, contacts=contacts)  # drift ~7e-11, energy ~1e-9 (1e-3: 4e-12, 7e-11)
    assert np.ptp(traj.q[:, 0]) > 0.1
    assert traj.drift.max() <= 1e-7
    E = traj.energy
    assert np.abs(E - E[0]).max() <= 1e-6 * max(1.0, np.abs(traj.kinetic).max())


# ------------------------------------------------------------------------------ the command line
def test_cli_simulate_with_contacts_and_what_it_calls_conserved(capsys):
    from liescrew.cli import main

    solo = str(robots.find("solo12"))
    bent = "FL_HFE=0.8,FL_KFE=-1.6,FR_HFE=0.8,FR_KFE=-1.6,HL_HFE=-0.8,HL_KFE=1.6,HR_HFE=-0.8,HR_KFE=1.6"
    feet = [x for f in FEET for x in ("--contact", f)]
    assert main(["simulate", solo, "--floating", "--t", "0.02", "--quiet", "--q0", bent] + feet) == 0
    out = capsys.readouterr().out
    assert "4 contacts: FL_FOOT (point)" in out and "constraint drift max |e(q)|: " in out
    assert "spatial momentum about the world origin: not conserved (gravity acts on the robot)" in out
    # free flight from rest: the momentum is conserved and starts at 0, so its change is absolute, never ÷ 0
    assert main(["simulate", solo, "--floating", "--gravity", "0,0,0", "--t", "0.01", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "conserved (no gravity, no contacts)" in out and "(absolute: the start is 0" in out
    assert "e+2" not in out.split("spatial momentum")[1].split("\n")[0]  # no 1e+282 from a division by 0
    # friction: energy is reported as dissipated, not as conserved
    assert main(["simulate", str(robots.find("3r")), "--t", "0.05", "--friction", "--quiet"]) == 0
    assert "not conserved" in capsys.readouterr().out
    assert main(["simulate", solo, "--floating", "--contact", "FL_FOOT:line"]) == 2
    assert "the kind after ':' must be 'point' or 'frame'" in capsys.readouterr().err
    assert (
        main(
            [
                "simulate",
                str(robots.find("3r")),
                "--t",
                "1.5",
                "--q0",
                "0.3,0.8,-0.5",
                "--qd0",
                "0.5,-0.5,1",
                "--limits",
                "error",
                "--quiet",
            ]
        )
        == 2
    )
    assert "joint 'joint2' left its URDF limits" in capsys.readouterr().err


def test_cli_dynamics_prints_the_task_frame(capsys):
    from liescrew import Robot
    from liescrew.cli import main

    path = str(robots.find("panda"))
    q = "0,0.3,0,-1.5,0,1.8,0.7,0.01,0.01"
    qd = "0.1,0.2,-0.3,0.1,0.5,-0.2,0.3,0,0"
    assert main(["dynamics", path, "--q", q, "--qd", qd, "--link", "panda_hand", "--json"]) == 0
    import json

    task = json.loads(capsys.readouterr().out)["task"]
    robot = Robot.from_urdf(path)
    qv, qdv = np.array(q.split(","), float), np.array(qd.split(","), float)
    lwa = "local_world_aligned"
    np.testing.assert_allclose(task["velocity"], robot.frame_velocity(qv, qdv, "panda_hand", lwa), atol=1e-12)
    np.testing.assert_allclose(
        task["classical_acceleration"],
        robot.frame_acceleration(qv, qdv, np.zeros(9), "panda_hand", lwa, "classical"),
        atol=1e-12,
    )
    np.testing.assert_allclose(task["Lambda"], robot.operational_space_inertia(qv, "panda_hand", lwa), rtol=1e-12)
    assert main(["dynamics", path, "--q", q, "--link", "panda_hand", "--frame", "local"]) == 0
    out = capsys.readouterr().out
    assert "link 'panda_hand', frame 'local'" in out and "Λ = (J M⁻¹ Jᵀ)⁻¹ (operational-space inertia)" in out
    assert main(["dynamics", str(robots.find("3r")), "--link", "tool"]) == 0  # Λ is singular for a 3-dof arm
    assert "Λ = (J M⁻¹ Jᵀ)⁻¹: not defined here" in capsys.readouterr().out
    assert main(["dynamics", str(robots.find("3r")), "--link", "tol"]) == 2
    assert "no link named 'tol'" in capsys.readouterr().err


def test_talos_stands_on_two_soles():
    """A humanoid on two 6-D sole contacts (welds, link axes) under gravity, with its standing torques (the
    smallest sole wrenches that carry it, from the base's rows): the base stays put, each sole carries half the
    weight."""
    from liescrew import Robot

    talos = Robot.from_urdf(robots.find("talos_full_v2"), floating=True)
    soles = ["left_sole_link", "right_sole_link"]
    contacts = [(s, "frame", "local_world_aligned") for s in soles]
    q0 = talos.neutral()
    q0[7:] = np.clip(q0[7:], np.nan_to_num(talos.lower, nan=-np.inf), np.nan_to_num(talos.upper, nan=np.inf))
    q0[2] = -min(talos.link_pose(q0, s)[2, 3] for s in soles)
    J = np.concatenate([talos.jacobian(q0, s, "local_world_aligned") for s in soles])
    N = talos.gravity_vector(q0)
    lam = np.linalg.lstsq(J[:, :6].T, N[:6], rcond=None)[0]
    tau0 = N - J.T @ lam
    assert np.abs(tau0[:6]).max() < 1e-9
    traj = simulate(talos, q0, np.zeros(talos.nv), 0.03, 1e-3, torque=tau0, contacts=contacts)
    assert np.abs(traj.q[:, :3] - q0[:3]).max() <= 1e-9
    assert traj.drift.max() <= 1e-9
    f = traj.contact_forces[-1].reshape(2, 6)[:, 5]  # the vertical forces (m, f): f_z last
    np.testing.assert_allclose(f.sum(), talos.total_mass * 9.81, rtol=1e-9)
    np.testing.assert_allclose(f, talos.total_mass * 9.81 / 2, rtol=1e-4)  # Talos is not exactly symmetric


# ------------------------------------------------------------------------------ the arguments, checked up front
def test_a_contact_with_its_own_reference_is_pulled_to_it(arm3r):
    """A point contact given its own reference (the docstring allows it) a few mm from where the tool starts: the
    stabilisation makes the error obey ë + kd ė + kp e = 0 (kp = 100, kd = 20, critically damped at 10 rad/s),
    so e(t) = e0 (1 + 10 t) e^(−10 t) from rest, and the tool ends at the reference; one reference serves a batch."""
    q0 = np.array([0.3, 0.8, -0.5])
    p0 = arm3r.link_pose(q0, "tool")[:3, 3]
    ref = p0 + np.array([1e-3, -2e-3, 5e-4])
    contacts = [("tool", "point", "world", ref)]
    traj = simulate(arm3r, q0, np.zeros(3), 1.0, 1e-3, contacts=contacts, limits="ignore")
    e0 = p0 - ref
    closed = e0 * ((1 + 10 * traj.t) * np.exp(-10 * traj.t))[:, None]
    np.testing.assert_array_equal(traj.constraint_error[0], e0)
    assert np.abs(traj.constraint_error - closed).max() <= 1e-9  # measured 2e-13 (RK4, dt = 1e-3)
    np.testing.assert_allclose(arm3r.link_pose(traj.q[-1], "tool")[:3, 3], ref + closed[-1], atol=1e-12)
    both = simulate(arm3r, np.stack([q0, q0]), np.zeros(3), 0.1, 1e-3, contacts=contacts, limits="ignore")
    assert both.constraint_error.shape == (101, 2, 3)
    np.testing.assert_allclose(both.constraint_error[:, 1], traj.constraint_error[:101], atol=1e-15)


@pytest.mark.parametrize(
    "t_final, dt, kind, fragment",
    [
        (np.inf, 1e-3, ValueError, "t_final must be finite"),
        (np.nan, 1e-3, ValueError, "t_final must be finite"),
        (-1.0, 1e-3, ValueError, "t_final must be ≥ 0"),
        ("1", 1e-3, TypeError, "t_final must be a number"),
        (1.0, np.inf, ValueError, "dt must be finite"),
        (1.0, -1e-3, ValueError, "dt must be > 0"),
        (1.0, 0.0, ValueError, "dt must be > 0"),
        (1.0, None, TypeError, "dt must be a number"),
        (1e9, 1e-9, ValueError, r"t_final / dt must be at most 1e\+12 steps"),
    ],
)
def test_times_are_checked_by_name_before_the_run(arm3r, t_final, dt, kind, fragment):
    with pytest.raises(kind, match=fragment):
        simulate(arm3r, Q0, QD0, t_final, dt)
    with pytest.raises(kind, match=fragment):
        integrate(lambda t, q, qd: 0 * q, Q0, QD0, t_final, dt)


def test_a_trajectory_that_would_not_fit_in_memory_is_refused_before_it_is_allocated(arm3r, monkeypatch):
    monkeypatch.setenv("LIESCREW_MAX_BYTES", str(10**5))
    with pytest.raises(ValueError, match=r"t_final / dt: a trajectory of 10001 samples would need about 1.07 MB"):
        simulate(arm3r, Q0, QD0, 10.0, 1e-3, limits="ignore")  # 10⁴ samples of 3 + 3·3 + 2 numbers
    assert simulate(arm3r, Q0, QD0, 0.01, 1e-3).q.shape == (11, 3)  # a short one still runs


def test_a_constant_or_returned_torque_of_the_wrong_shape_is_named(arm3r):
    with pytest.raises(
        ValueError, match=r"torque must have shape \(nv,\) = \(3,\) \(joint1, joint2, joint3\), got \(2,\)"
    ):
        simulate(arm3r, Q0, QD0, 0.01, 1e-3, torque=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"torque must have shape .* or \(2, 3\), got \(3, 3\)"):
        simulate(arm3r, np.stack([Q0, -Q0]), QD0, 0.01, 1e-3, torque=np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"torque must be finite"):
        simulate(arm3r, Q0, QD0, 0.01, 1e-3, torque=[0.0, np.nan, 0.0])
    with pytest.raises(TypeError, match=r"torque must be a callable, None or numbers"):
        simulate(arm3r, Q0, QD0, 0.01, 1e-3, torque="zero")
    with pytest.raises(ValueError, match=r"torque\(t, q, qd\) must return shape \(3,\) .*got \(2,\) at t = 0 s"):
        simulate(arm3r, Q0, QD0, 0.01, 1e-3, torque=lambda t, q, qd: np.zeros(2))
    # one torque row per initial state is a constant too
    per_state = simulate(arm3r, np.stack([Q0, -Q0]), QD0, 0.01, 1e-3, torque=np.array([[0.0] * 3, [1.0] * 3]))
    np.testing.assert_array_equal(per_state.tau[:, 1], np.ones((11, 3)))


def test_one_initial_rate_serves_a_batch_of_configurations_and_the_other_way_round(arm3r):
    """q0 and qd0 follow the state policy: their leading axes broadcast together (docs/simulation.md)."""
    q0 = np.stack([Q0, -Q0])
    both = simulate(arm3r, q0, QD0, 0.05, 1e-3)
    for i in range(2):
        one = simulate(arm3r, q0[i], QD0, 0.05, 1e-3)
        np.testing.assert_allclose(both.q[:, i], one.q, atol=1e-13)
    qd0 = np.stack([QD0, 0 * QD0])
    other = simulate(arm3r, Q0, qd0, 0.05, 1e-3)
    np.testing.assert_allclose(other.qd[:, 1], simulate(arm3r, Q0, 0 * QD0, 0.05, 1e-3).qd, atol=1e-13)
    with pytest.raises(ValueError, match=r"leading batch axes disagree: q0\(2, 3\), qd0\(3, 3\)"):
        simulate(arm3r, q0, np.zeros((3, 3)), 0.05, 1e-3)
    with pytest.raises(ValueError, match=r"qd0 must have shape \(\.\.\., 3\)"):
        simulate(arm3r, Q0, np.zeros(2), 0.05, 1e-3)


@pytest.mark.parametrize("contacts", [None, [("tool", "point", "world")]])
def test_a_non_finite_initial_state_is_refused_naming_the_argument_and_the_row(arm3r, contacts):
    with pytest.raises(ValueError, match=r"qd0 must be finite: qd0\[joint1\] = nan"):
        simulate(arm3r, Q0, [np.nan, 0.0, 0.0], 0.01, 1e-3, contacts=contacts)
    q0 = np.stack([Q0, Q0, Q0])
    q0[2, 1] = np.inf
    with pytest.raises(ValueError, match=r"q0 must be finite: q0\[joint2\] = inf at index 2 of the batch"):
        simulate(arm3r, q0, np.zeros(3), 0.01, 1e-3, contacts=contacts)
    with pytest.raises(TypeError, match=r"q0 must be real numbers .*entry 1 is None"):
        simulate(arm3r, [0.1, None, 0.2], np.zeros(3), 0.01, 1e-3, contacts=contacts)


MIMIC = """<robot name="mimic_arm"><link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01"
    iyz="0" izz="0.01"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01"
    iyz="0" izz="0.01"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="ja" multiplier="2" offset="0"/></joint>
</robot>"""


def test_mimic_joints_are_held_to_their_own_limits():
    """jb = 2 ja leaves its limits [−1, 1] when ja passes 0.5, long before ja reaches its own: the mimic joint's
    position, computed from ja, is what the limits check (named jb), clamped through ja."""
    from liescrew import Robot
    from liescrew.tools.simulate import JointLimitError, JointLimitWarning

    r = Robot.from_urdf_string(MIMIC, mimic=True)
    assert r.joint_names == ("ja",)
    # the arm turns about the vertical (no gravity torque) at about 2 rad/s: ja passes 0.5 near t = 0.1 s
    with pytest.raises(JointLimitError, match=r"joint 'jb' left its URDF limits \[-1, 1\] at t = 0\.0\d+ s"):
        simulate(r, [0.3], [2.0], 0.5, 1e-3, limits="error")
    with pytest.warns(JointLimitWarning, match=r"joint 'jb' left its URDF limits \[-1, 1\] at t = 0\.0\d+ s"):
        simulate(r, [0.3], [2.0], 0.2, 1e-3)  # (ja reaches its own limit later, near 0.3 s)
    clamped = simulate(r, [0.3], [2.0], 0.5, 1e-3, limits="clamp")
    jb = 2 * clamped.q[:, 0]
    assert jb.max() == 1.0 and np.isclose(clamped.q[-1, 0], 0.5)  # stopped where jb meets its limit
    assert clamped.qd[-1, 0] == 0.0


def test_clamp_zeroes_the_outward_rate_of_the_clamped_joint_and_nothing_else(arm3r):
    """limits="clamp": at the first sample where joint2 (limits ±2) is clamped, its rate is exactly 0 and the
    other joints' rates are those of the unclamped run (the same history up to there); on a batch, a joint past
    its limit but moving back keeps its rate, and every row within its limits is untouched."""
    free = simulate(arm3r, Q0, QD0, 1.0, 1e-3, limits="ignore")
    clamped = simulate(arm3r, Q0, QD0, 1.0, 1e-3, limits="clamp")
    k = int(np.argmax(np.abs(free.q[:, 1]) > 2.0))  # the first sample past the limit
    assert k > 0 and np.sign(free.q[k, 1]) * free.qd[k, 1] > 0  # it crossed moving outwards
    np.testing.assert_array_equal(clamped.q[:k], free.q[:k])
    assert np.abs(clamped.q[k, 1]) == 2.0 and clamped.qd[k, 1] == 0.0
    np.testing.assert_array_equal(clamped.qd[k, [0, 2]], free.qd[k, [0, 2]])
    np.testing.assert_array_equal(clamped.q[k, [0, 2]], free.q[k, [0, 2]])

    from liescrew.tools.simulate import _limit_guard

    guard = _limit_guard(arm3r, "clamp")
    q = np.array([[0.1, 2.5, 0.2], [0.1, 2.5, 0.2], [0.1, -2.5, 0.2], [0.1, 1.0, 0.2]])
    qd = np.array([[0.3, 1.0, -0.4], [0.3, -1.0, -0.4], [0.3, -1.0, -0.4], [0.3, 1.0, -0.4]])
    q2, qd2 = guard(0.0, q, qd)
    np.testing.assert_array_equal(q2[:, 1], [2.0, 2.0, -2.0, 1.0])
    np.testing.assert_array_equal(qd2[:, 1], [0.0, -1.0, 0.0, 1.0])  # outwards zeroed, inwards kept, in range kept
    np.testing.assert_array_equal(qd2[:, [0, 2]], qd[:, [0, 2]])
    np.testing.assert_array_equal(q2[:, [0, 2]], q[:, [0, 2]])


def test_clamp_on_a_floating_base_zeroes_the_joints_rate_not_a_base_component():
    """A floating robot's q has 7 base entries and q̇ 6: the clamped joint's rate is q̇[6 + j], and the base's
    twist is untouched."""
    from liescrew import Robot
    from liescrew.tools.simulate import _limit_guard

    r = Robot.from_urdf(robots.find("3r"), floating=True)
    q = r.neutral()
    q[7:] = [0.1, 2.5, -0.2]  # joint2 past +2
    qd = np.arange(1.0, 10.0)  # every rate positive: joint2's points outwards
    q2, qd2 = _limit_guard(r, "clamp")(0.0, q, qd)
    np.testing.assert_array_equal(q2[7:], [0.1, 2.0, -0.2])
    np.testing.assert_array_equal(q2[:7], q[:7])
    expected = qd.copy()
    expected[6 + 1] = 0.0
    np.testing.assert_array_equal(qd2, expected)


@pytest.mark.parametrize("contacts", [None, [("tool", "point", "world")]])
def test_an_empty_batch_of_initial_states_gives_an_empty_trajectory(arm3r, contacts):
    traj = simulate(arm3r, np.zeros((0, 3)), np.zeros(3), 0.01, 1e-3, contacts=contacts)
    assert traj.q.shape == traj.qd.shape == traj.qdd.shape == traj.tau.shape == (11, 0, 3)
    assert traj.energy.shape == (11, 0)
    if contacts:
        assert traj.contact_forces.shape == traj.constraint_error.shape == (11, 0, 3) and traj.drift.shape == (11, 0)
