"""Jacobians of links, friction, external wrenches and other torques: τ = τ_q + τ_f + τ_i + τ_o.

Jacobians and wrenches are checked against Pinocchio (``computeFrameJacobian``, ``rnea``/``aba`` with
``fext``, whose forces are in each joint's local frame, linear first)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from liescrew import Robot, robots, se3
from liescrew.tools import validate

TOL = validate.TOLERANCE
PIN_FRAMES = {
    "world": pin.ReferenceFrame.WORLD,
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}


def swap(x):
    """Pinocchio's (linear, angular) rows <-> our (angular, linear)."""
    return np.concatenate([x[3:], x[:3]])


@pytest.fixture(scope="module", params=["3r", "panda", "tree"])
def case(request, random_files):
    path = random_files(8, 700, tree=True) if request.param == "tree" else robots.find(request.param)
    robot = Robot.from_urdf(path)
    return robot, validate.PinocchioModel(robot, path)


def some_links(robot, k=4):
    names = sorted(robot.frames)
    rng = np.random.default_rng(0)
    return list(rng.choice(names, size=min(k, len(names)), replace=False)) + [robot.root]


@pytest.mark.parametrize("frame", list(PIN_FRAMES))
def test_jacobian_against_pinocchio(case, frame):
    robot, ref = case
    q, _, _ = validate.random_states(robot, 3, seed=1)
    for link in some_links(robot):
        J = robot.jacobian(q, link, frame)
        assert J.shape == (3, 6, robot.dof)
        fid = ref.model.getFrameId(link)
        for s in range(3):
            Jp = pin.computeFrameJacobian(ref.model, ref.data, ref.q(q[s]), fid, PIN_FRAMES[frame])
            Jp = np.concatenate([Jp[3:], Jp[:3]])[:, ref.idx_v]
            assert validate.relative_error(J[s], Jp) <= TOL, (link, frame)


def test_jacobian_maps_joint_velocities_to_link_twists(arm3r):
    """J q̇ is the link's twist: compare with the derivative of its pose (finite differences)."""
    q, qd, _ = validate.random_states(arm3r, 2, seed=2)
    h = 1e-6
    H = arm3r.link_pose(q, "tool")
    Hd = (arm3r.link_pose(q + h * qd, "tool") - arm3r.link_pose(q - h * qd, "tool")) / (2 * h)
    T_body = se3.vee(se3.inv(H) @ Hd)
    T_space = se3.vee(Hd @ se3.inv(H))
    np.testing.assert_allclose(np.einsum("bij,bj->bi", arm3r.jacobian(q, "tool", "local"), qd), T_body, atol=1e-8)
    np.testing.assert_allclose(np.einsum("bij,bj->bi", arm3r.jacobian(q, "tool", "world"), qd), T_space, atol=1e-8)


def test_jacobian_errors(arm3r):
    with pytest.raises(ValueError, match="no link named 'nope'"):
        arm3r.jacobian(np.zeros(3), "nope")
    with pytest.raises(ValueError, match="frame"):
        arm3r.jacobian(np.zeros(3), "tool", frame="body")
    np.testing.assert_array_equal(arm3r.jacobian(np.zeros(3), "base"), 0.0)  # the fixed base does not move


def pin_fext(ref, robot, q, wrenches_local):
    """Our link-frame wrenches (moment first) as Pinocchio's per-joint forces (local joint frame, force first)."""
    fext = [pin.Force.Zero() for _ in range(ref.model.njoints)]
    for link, W in wrenches_local.items():
        frame = ref.model.frames[ref.model.getFrameId(link)]
        fext[frame.parentJoint] += frame.placement.act(pin.Force(swap(W)))
    return fext


@pytest.mark.parametrize("wrench_frame", ["local", "world", "local_world_aligned"])
def test_wrenches_against_pinocchio_rnea_and_aba(case, wrench_frame):
    robot, ref = case
    q, qd, qdd = validate.random_states(robot, 3, seed=3)
    rng = np.random.default_rng(4)
    links = some_links(robot, 3)
    W = {link: rng.normal(size=(3, 6)) for link in links}
    tau_q = robot.inverse_dynamics(q, qd, qdd, wrenches=W, wrench_frame=wrench_frame)
    qdd_back = robot.forward_dynamics(q, qd, tau_q, wrenches=W, wrench_frame=wrench_frame)
    assert validate.relative_error(qdd_back, qdd) < 1e-9
    for s in range(3):
        local = {}
        for link in links:
            H = robot.link_pose(q[s], link)  # H_link^0
            if wrench_frame == "local":
                local[link] = W[link][s]
            elif wrench_frame == "world":  # (W^l)ᵀ = Ad_{H_l^0}ᵀ (W^0)ᵀ
                local[link] = se3.Ad(H).T @ W[link][s]
            else:  # world axes at the link origin: rotate into link axes
                R = H[:3, :3]
                local[link] = np.concatenate([R.T @ W[link][s][:3], R.T @ W[link][s][3:]])
        fext = pin_fext(ref, robot, q[s], local)
        tau_pin = pin.rnea(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]), fext)[ref.idx_v]
        assert validate.relative_error(tau_q[s], tau_pin) <= TOL
        qdd_pin = pin.aba(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(tau_q[s]), fext)[ref.idx_v]
        assert validate.relative_error(qdd_back[s], qdd_pin) <= 1e-9
    # the Lagrangian path takes the same parts
    lag = robot.inverse_dynamics(q, qd, qdd, method="lagrange", wrenches=W, wrench_frame=wrench_frame)
    assert validate.relative_error(lag, tau_q) < 1e-12


def test_friction(arm3r):
    qd = np.array([[0.5, -2.0, 0.0], [1e-3, -1e-3, 3.0]])
    b, fc = arm3r.damping, arm3r.friction
    np.testing.assert_allclose(arm3r.friction_torque(qd), -b * qd - fc * np.sign(qd))
    np.testing.assert_allclose(arm3r.friction_torque(qd, smoothing=1e-2), -b * qd - fc * np.tanh(qd / 1e-2))
    assert np.all(arm3r.friction_torque(qd) * qd <= 0.0)  # friction never adds energy
    q = np.zeros((2, 3))
    tau = arm3r.inverse_dynamics(q, qd, 0 * qd, friction=True)
    np.testing.assert_allclose(tau, arm3r.inverse_dynamics(q, qd, 0 * qd) - arm3r.friction_torque(qd))
    # overridden per joint from Python
    other = arm3r.with_friction(damping={"joint2": 1.5}, friction=[0.0, 0.0, 0.0])
    assert other.damping[1] == 1.5 and other.damping[0] == arm3r.damping[0]
    np.testing.assert_array_equal(other.friction, 0.0)
    with pytest.raises(ValueError, match="no moving joint named 'elbow'"):
        arm3r.with_friction(damping={"elbow": 1.0})
    with pytest.raises(ValueError, match=r"\(3,\)"):
        arm3r.with_friction(friction=[1.0, 2.0])


def test_other_torque_callback_and_the_whole_tau(arm3r):
    q, qd, qdd = validate.random_states(arm3r, 4, seed=5)
    calls = []

    def spring(t, q, qd):
        calls.append(t)
        return -10.0 * q + t

    W = {"tool": np.array([0.1, 0.0, 0.2, 1.0, -2.0, 3.0])}
    parts = dict(t=0.5, wrenches=W, friction=True, torque_other=spring)
    tau_q = arm3r.inverse_dynamics(q, qd, qdd, **parts)
    # M q̈ + C q̇ + N = τ_q + τ_f + τ_i + τ_o
    lhs = arm3r.inverse_dynamics(q, qd, qdd)
    J = arm3r.jacobian(q, "tool", "local")
    rhs = tau_q + arm3r.friction_torque(qd) + np.einsum("bkn,k->bn", J, W["tool"]) + (-10.0 * q + 0.5)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    np.testing.assert_allclose(arm3r.forward_dynamics(q, qd, tau_q, **parts), qdd, atol=1e-9)
    assert calls and all(t == 0.5 for t in calls)
    with pytest.raises(ValueError, match=r"wrenches\['tool'\]"):
        arm3r.inverse_dynamics(q, qd, qdd, wrenches={"tool": np.zeros(5)})
