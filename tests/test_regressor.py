"""The inertial-parameter regressor: τ = Y π, the ten numbers per body, and Pinocchio's
computeJointTorqueRegressor term by term."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.algorithms.regressor import inertia_of, parameters_of
from liescrew.tools.validate import PinocchioModel, random_states, relative_error

REAL = ["3r", "ur5_robot", "kinova", "panda"]
RANDOM = [(7, 0, False), (6, 11, True), (9, 3, True)]


def _robots(random_files):
    out = [Robot.from_urdf(robots.find(name)) for name in REAL]
    out += [Robot.from_urdf(random_files(n, seed, tree=tree)) for n, seed, tree in RANDOM]
    return out


@pytest.fixture(scope="module", params=REAL + [f"random{k}" for k in range(len(RANDOM))])
def robot(request, random_files) -> Robot:
    if request.param in REAL:
        return Robot.from_urdf(robots.find(request.param))
    n, seed, tree = RANDOM[int(request.param[6:])]
    return Robot.from_urdf(random_files(n, seed, tree=tree))


def test_random_robots_have_every_joint_kind(random_files):
    kinds = set()
    for n, seed, tree in RANDOM:
        r = Robot.from_urdf(random_files(n, seed, tree=tree))
        kinds |= set(r.joint_types)
        assert len(set(r.joint_types)) >= 2, r.joint_types
    assert kinds == {"revolute", "continuous", "prismatic"}


def test_tau_is_Y_pi(robot):
    q, qd, qdd = random_states(robot, 20, seed=3)
    Y = robot.regressor(q, qd, qdd)
    assert Y.shape == (20, robot.dof, 10 * robot.dof)
    tau = robot.inverse_dynamics(q, qd, qdd)
    assert relative_error(Y @ robot.inertial_parameters(), tau) < 1e-12


def test_tau_is_Y_pi_with_armature(robot):
    """With rotors on every other joint (``τ_j += armature_j q̈_j``): one column per rotor after the bodies', and
    ``Y π = inverse_dynamics`` again, with friction too (the docstring's promise; main left the rotors out)."""
    arm = np.where(np.arange(robot.dof) % 2 == 1, np.linspace(0.05, 0.4, robot.dof), 0.0)
    r = robot.with_armature(arm)
    q, qd, qdd = random_states(r, 8, seed=6)
    a = int(np.count_nonzero(arm))
    Y, pi = r.regressor(q, qd, qdd), r.inertial_parameters()
    assert Y.shape == (8, r.dof, 10 * r.dof + a) and pi.shape == (10 * r.dof + a,)
    assert relative_error(Y @ pi, r.inverse_dynamics(q, qd, qdd)) < 1e-12
    assert relative_error(Y @ pi, robot.inverse_dynamics(q, qd, qdd)) > 1e-6  # the rotors matter here
    Yf, pif = r.regressor(q, qd, qdd, friction=True), r.inertial_parameters(friction=True)
    assert relative_error(Yf @ pif, r.inverse_dynamics(q, qd, qdd, friction=True)) < 1e-12


@pytest.mark.parametrize("kind", ["floating", "mimic"])
def test_tau_is_Y_pi_with_armature_floating_and_mimic(kind):
    """A floating robot: the rotors' columns sit on the joints' rows only (the base's six rows carry none) and
    ``Y π = τ``; a mimic robot: a rotor on the mimic joint (its tree's joint) is projected as every column,
    ``Gᵀ Y``, and ``Y π = τ`` in the independent coordinates."""
    if kind == "floating":
        r = Robot.from_urdf(robots.find("solo12"), floating=True)
        r = r.with_armature(np.linspace(0.01, 0.12, r.dof))
        o = 6
    else:
        m = Robot.from_urdf(robots.find("panda"), mimic=True)
        r = m.with_armature({m.mimic_joints[0]: 0.3, "panda_joint2": 0.1})
        o = 0
    q, qd, qdd = random_states(r, 6, seed=8)
    Y, pi = r.regressor(q, qd, qdd), r.inertial_parameters()
    p0 = 10 * len(r.parameter_bodies)
    a = int(np.count_nonzero(r.armature))
    assert Y.shape == (6, r.nv, p0 + a) and pi.shape == (p0 + a,)
    assert relative_error(Y @ pi, r.inverse_dynamics(q, qd, qdd)) < 1e-12
    assert np.all(Y[:, :o, p0:] == 0)  # no rotor on a floating base's coordinates
    if kind == "mimic":
        full = r.full
        qf, qdf, qddf = r.full_q(q), r.full_rate(qd), r.full_rate(qdd)
        np.testing.assert_allclose(Y, r.G.T @ full.regressor(qf, qdf, qddf), atol=1e-12)


def test_friction_columns(robot):
    r = robot.with_friction(damping=np.linspace(0.1, 0.5, robot.dof), friction=np.linspace(0.3, 0.05, robot.dof))
    q, qd, qdd = random_states(r, 10, seed=4)
    Y = r.regressor(q, qd, qdd, friction=True)
    pi = r.inertial_parameters(friction=True)
    assert Y.shape == (10, r.dof, 12 * r.dof) and pi.shape == (12 * r.dof,)
    assert relative_error(Y @ pi, r.inverse_dynamics(q, qd, qdd, friction=True)) < 1e-12


def test_against_pinocchio(robot):
    ref = PinocchioModel(robot)
    pin = ref.pin
    # Pinocchio's columns: 10 per joint in its own (depth-first) order; ours: 10 per body in our joint order
    cols = np.concatenate([10 * (ref.model.getJointId(name) - 1) + np.arange(10) for name in robot.joint_names])
    q, qd, qdd = random_states(robot, 10, seed=5)
    Y = robot.regressor(q, qd, qdd)
    for s in range(len(q)):
        Yp = pin.computeJointTorqueRegressor(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))
        assert Yp.shape == (robot.dof, 10 * robot.dof)
        assert relative_error(Y[s], Yp[ref.idx_v][:, cols]) <= 1e-9
    # the parameters themselves: Inertia.toDynamicParameters of Pinocchio's bodies (fixed links merged)
    pp = np.concatenate(
        [ref.model.inertias[ref.model.getJointId(name)].toDynamicParameters() for name in robot.joint_names]
    )
    assert relative_error(robot.inertial_parameters(), pp) <= 1e-12


def test_batch_axes_and_broadcasting(arm3r):
    q, qd, qdd = random_states(arm3r, 6, seed=1)
    Y = arm3r.regressor(q.reshape(2, 3, 3), qd.reshape(2, 3, 3), qdd[0])
    assert Y.shape == (2, 3, 3, 30)
    for s in range(6):
        np.testing.assert_allclose(Y.reshape(6, 3, 30)[s], arm3r.regressor(q[s], qd[s], qdd[0]), atol=1e-13)
    assert arm3r.regressor(q[0], qd[0], qdd[0]).shape == (3, 30)


def test_parameters_and_inertia_round_trip(robot):
    np.testing.assert_allclose(inertia_of(parameters_of(robot.inertia)), robot.inertia, atol=1e-15)
    same = robot.with_inertial_parameters(robot.inertial_parameters())
    q, qd, qdd = random_states(robot, 5, seed=6)
    assert relative_error(same.inverse_dynamics(q, qd, qdd), robot.inverse_dynamics(q, qd, qdd)) < 1e-13


def test_new_parameters_give_new_dynamics(robot):
    # a heavier copy of each body, moved: τ of the new robot is Y of the old one times the new π
    rng = np.random.default_rng(0)
    pi = robot.inertial_parameters().reshape(-1, 10)
    scale = rng.uniform(0.5, 2.0, size=(robot.dof, 1))
    new = robot.with_inertial_parameters((pi * scale).reshape(-1))
    q, qd, qdd = random_states(robot, 5, seed=7)
    tau = new.inverse_dynamics(q, qd, qdd)
    assert relative_error(tau, robot.regressor(q, qd, qdd) @ (pi * scale).reshape(-1)) < 1e-12
    assert relative_error(new.inertial_parameters(), (pi * scale).reshape(-1)) < 1e-15
    assert not np.allclose(tau, robot.inverse_dynamics(q, qd, qdd))
    assert new.total_mass == pytest.approx(float((pi[:, 0] * scale[:, 0]).sum()))


def test_unphysical_parameters_are_refused(arm3r):
    pi = arm3r.inertial_parameters().reshape(3, 10)
    bad = pi.copy()
    bad[1, 0] = -1.0
    with pytest.raises(ValueError, match=f"body '{arm3r.body_names[1]}'.*negative mass"):
        arm3r.with_inertial_parameters(bad.reshape(-1))
    bad = pi.copy()
    bad[2, 4:] = [-1.0, 0.0, 1.0, 0.0, 0.0, 1.0]  # I_xx < 0
    with pytest.raises(ValueError, match=f"body '{arm3r.body_names[2]}'.*not positive semidefinite"):
        arm3r.with_inertial_parameters(bad.reshape(-1))
    bad = pi.copy()
    bad[0, 0] = 0.0  # a first moment without mass
    with pytest.raises(ValueError, match="without mass"):
        arm3r.with_inertial_parameters(bad.reshape(-1))
    with pytest.raises(ValueError, match=r"shape \(30,\)"):
        arm3r.with_inertial_parameters(np.ones(29))
    bad = pi.reshape(-1).copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        arm3r.with_inertial_parameters(bad)


def test_a_big_tree_against_pinocchio():
    robot = Robot.from_urdf(robots.find("talos_full_v2"))
    ref = PinocchioModel(robot)
    cols = np.concatenate([10 * (ref.model.getJointId(name) - 1) + np.arange(10) for name in robot.joint_names])
    q, qd, qdd = random_states(robot, 3, seed=12)
    Y = robot.regressor(q, qd, qdd)
    assert relative_error(Y @ robot.inertial_parameters(), robot.inverse_dynamics(q, qd, qdd)) < 1e-12
    for s in range(len(q)):
        Yp = ref.pin.computeJointTorqueRegressor(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))
        assert relative_error(Y[s], Yp[ref.idx_v][:, cols]) <= 1e-9
