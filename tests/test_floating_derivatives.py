"""What is particular to floating robots in the derivatives and the regressor. (test_derivatives.py holds them
to Pinocchio's free flyer and to central differences on the group with the fixed-base robots.) Here: the base
blocks, every backend, wrenches and friction, a humanoid, and the regressor against computeJointTorqueRegressor
with the free base as its first body."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import central, on_the_group
from liescrew import Robot, robots
from liescrew.tools import identify
from liescrew.tools.validate import PinocchioModel, random_states, relative_error


@pytest.fixture(scope="module", params=["solo12", "quadrotor_base", "random"])
def robot(request, random_files) -> Robot:
    if request.param == "random":  # revolute, continuous, prismatic and fixed joints, massless links
        return Robot.from_urdf(random_files(9, 802, tree=True, base_inertial=True), floating=True)
    return Robot.from_urdf(robots.find(request.param), floating=True)


def test_the_base_blocks_are_not_empty(robot):
    q, qd, qdd = random_states(robot, 6, seed=2)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd)
    assert dq.shape == dv.shape == (6, robot.nv, robot.nv)
    assert np.abs(dq[:, :6, 3:6]).max() == 0.0  # shifting the whole robot changes no force
    assert np.abs(dq[:, :6, :6]).max() > 1e-3 and np.abs(dv[:, :6, :6]).max() > 1e-3  # the base blocks are there
    assert robot.dof == 0 or np.abs(dv[:, 6:, :6]).max() > 1e-3


def agree_on_every_backend(robot: Robot, backends: tuple[str, ...]) -> None:
    q, qd, qdd = random_states(robot, 3, seed=7)
    ref = robot.with_backend("generic").inverse_dynamics_derivatives(q, qd, qdd)
    for backend in backends:
        other = robot.with_backend(backend)
        for got in (
            other.inverse_dynamics_derivatives(q, qd, qdd),
            other.inverse_dynamics_derivatives(q[1], qd[1], qdd[1]),
        ):
            for a, b in zip(got, ref):
                assert relative_error(a, b if a.ndim == 3 else b[1]) < 1e-12


def test_the_generated_code_agrees(robot):
    agree_on_every_backend(robot, ("compiled",))


def test_numba_agrees(random_files):
    """numba compiles 0.2–1 ms per generated line: a small floating tree keeps the suite quick."""
    small = Robot.from_urdf(random_files(1, 803, tree=True, base_inertial=True), floating=True)  # one prismatic joint
    assert small.with_backend("numba")._kernel("rnea_derivatives").how == "numba"
    agree_on_every_backend(small, ("numba",))


@pytest.mark.parametrize("frame", ["world", "local", "local_world_aligned"])
def test_wrenches_and_friction_on_a_floating_tree(random_files, frame):
    robot = Robot.from_urdf(random_files(9, 802, tree=True, base_inertial=True), floating=True)
    robot = robot.with_friction(damping=np.linspace(0.1, 0.5, robot.dof), friction=np.linspace(0.3, 0.05, robot.dof))
    deepest = robot.body_names[int(np.argmax([len(a) for a in robot.ancestors]))]
    links = [deepest, robot.root, robot.body_names[0]]  # the root: welded to the free base, moved by it alone
    q, qd, qdd = random_states(robot, 3, seed=10)
    rng = np.random.default_rng(2)
    W = {links[0]: rng.normal(size=(3, 6)), links[1]: rng.normal(size=6), links[2]: rng.normal(size=(3, 6))}
    parts = dict(wrenches=W, wrench_frame=frame, friction=True, friction_smoothing=0.3)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd, **parts)
    dq0, dv0 = robot.inverse_dynamics_derivatives(q, qd, qdd)
    assert np.abs(dq - dq0).max() > 1e-2 and np.abs(dv - dv0).max() > 1e-2
    assert np.array_equal(dv[:, :, :6], dv0[:, :, :6])  # friction acts on the joints, never on the free base
    assert relative_error(dq, on_the_group(robot, lambda x: robot.inverse_dynamics(x, qd, qdd, **parts), q)) < 1e-6
    assert relative_error(dv, central(lambda x: robot.inverse_dynamics(q, x, qdd, **parts), qd)) < 1e-6
    tau = robot.inverse_dynamics(q, qd, qdd, **parts)
    ddq, ddv, _ = robot.forward_dynamics_derivatives(q, qd, tau, **parts)
    assert relative_error(ddq, on_the_group(robot, lambda x: robot.forward_dynamics(x, qd, tau, **parts), q)) < 1e-6
    assert relative_error(ddv, central(lambda x: robot.forward_dynamics(q, x, tau, **parts), qd)) < 1e-6


def test_a_humanoid_against_the_free_flyer():
    """Talos floating (50 velocities): the RNEA derivatives against Pinocchio, one state."""
    robot = Robot.from_urdf(robots.find("talos_full_v2"), floating=True)
    ref = PinocchioModel(robot)
    q, qd, qdd = random_states(robot, 1, seed=11)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd)
    ref.pin.computeRNEADerivatives(ref.model, ref.data, ref.q(q[0]), ref.v(qd[0]), ref.v(qdd[0]))
    iv = ref.idx_v
    assert relative_error(dq[0], ref.data.dtau_dq[np.ix_(iv, iv)]) <= 1e-9
    assert relative_error(dv[0], ref.data.dtau_dv[np.ix_(iv, iv)]) <= 1e-9


# ------------------------------------------------------------------------------------------------ the regressor
def test_regressor_tau_is_Y_pi_with_the_base_first(robot):
    q, qd, qdd = random_states(robot, 5, seed=12)
    Y, pi = robot.regressor(q, qd, qdd), robot.inertial_parameters()
    nb = robot.dof + 1
    assert Y.shape == (5, robot.nv, 10 * nb) and pi.shape == (10 * nb,)
    assert robot.parameter_bodies == (robot.root,) + robot.body_names
    np.testing.assert_allclose(pi[0], robot.base_inertia[5, 5])  # the base's mass first
    assert relative_error(Y @ pi, robot.inverse_dynamics(q, qd, qdd)) < 1e-12


def test_regressor_against_pinocchio(robot):
    ref = PinocchioModel(robot)
    m = ref.model
    # Pinocchio's columns: 10 per joint, its free flyer ("root_joint") first; ours: the base, then our joint order
    cols = [
        c
        for name in ("root_joint",) + robot.joint_names
        for c in range(10 * (m.getJointId(name) - 1), 10 * m.getJointId(name))
    ]
    q, qd, qdd = random_states(robot, 3, seed=13)
    Y = robot.regressor(q, qd, qdd)
    for s in range(len(q)):
        Yp = ref.pin.computeJointTorqueRegressor(m, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))
        assert relative_error(Y[s], Yp[ref.idx_v][:, cols]) <= 1e-9


def test_friction_columns_and_new_parameters(robot):
    r = robot.with_friction(damping=np.linspace(0.1, 0.5, robot.dof), friction=np.linspace(0.3, 0.05, robot.dof))
    q, qd, qdd = random_states(r, 4, seed=14)
    Y, pi = r.regressor(q, qd, qdd, friction=True), r.inertial_parameters(friction=True)
    assert Y.shape[-1] == pi.size == 10 * (r.dof + 1) + 2 * r.dof
    assert not Y[:, :6, 10 * (r.dof + 1) :].any()  # no friction on the base's rows
    assert relative_error(Y @ pi, r.inverse_dynamics(q, qd, qdd, friction=True)) < 1e-12
    new = pi.copy()
    new[: 10 * (r.dof + 1)] *= 1.3  # every body, the base included, 30 % heavier (still physical)
    other = r.with_inertial_parameters(new)
    np.testing.assert_allclose(other.inertial_parameters(friction=True), new, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(other.base_inertia, 1.3 * r.base_inertia, rtol=1e-12, atol=1e-14)
    assert relative_error(other.inverse_dynamics(q, qd, qdd, friction=True), Y @ new) < 1e-12
    # the link inertias move with it (for writing the URDF back): the base's mass sits on the root link
    assert other.link_inertias[r.root][0] == pytest.approx(1.3 * r.base_inertia[5, 5])


def test_bad_parameters_name_the_base(solo):
    with pytest.raises(ValueError, match=r"base_inertia must have shape \(6, 6\), got \(3, 3\)"):
        solo.with_inertia(solo.inertia, base_inertia=np.eye(3))
    with pytest.raises(ValueError, match="has a fixed base: it has no base_inertia"):
        Robot.from_urdf(robots.find("3r")).with_inertia(np.zeros((3, 6, 6)), base_inertia=np.eye(6))
    pi = solo.inertial_parameters()
    with pytest.raises(ValueError, match=r"shape \(130,\) \(10 per body \(the floating base first\)\)"):
        solo.with_inertial_parameters(pi[10:])
    bad = pi.copy()
    bad[0] = -1.0
    with pytest.raises(ValueError, match=rf"body '{solo.root}' \(the floating base\): negative mass"):
        solo.with_inertial_parameters(bad)
    bad = pi.copy()
    bad[10] = -1.0
    with pytest.raises(ValueError, match=rf"body '{solo.body_names[0]}' \(joint '{solo.joint_names[0]}'\)"):
        solo.with_inertial_parameters(bad)


def test_identification_says_it_is_fixed_base_only(solo):
    q, qd, qdd = random_states(solo, 2, seed=1)
    with pytest.raises(ValueError, match="identify.base_parameters is for fixed-base robots so far.*Robot.regressor"):
        identify.base_parameters(solo)
    with pytest.raises(ValueError, match="identify.fit is for fixed-base robots so far"):
        identify.fit(solo, q, qd, qdd, qdd)
    with pytest.raises(ValueError, match="identify.excitation is for fixed-base robots so far"):
        identify.simulate(solo)
    with pytest.raises(ValueError, match="identify.parameter_names is for fixed-base robots so far"):
        identify.parameter_names(solo)
    with pytest.raises(ValueError, match="identify.write_csv is for fixed-base robots so far"):
        identify.write_csv(solo, "never.csv", None, q, qd)


@pytest.fixture(scope="module")
def solo() -> Robot:
    return Robot.from_urdf(robots.find("solo12"), floating=True)
