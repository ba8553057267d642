"""Analytic derivatives of inverse and forward dynamics: against Pinocchio's computeRNEADerivatives and
computeABADerivatives, and against central differences of liescrew's own functions (the independent check)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import central, on_the_group
from liescrew import Robot, robots
from liescrew.tools.validate import PinocchioModel, random_states, relative_error

REAL = ["3r", "ur5_robot", "kinova", "double_pendulum", "panda"]
# chains and trees with revolute, continuous, prismatic and fixed joints and massless links
RANDOM = [(7, 0, False), (6, 11, True), (9, 3, True), (8, 5, False)]
# free flyers: legged robots, a lone free body, a floating arm, random floating trees with a massive base
FLOATING = ["solo12", "anymal", "quadrotor_base", "ur5_robot"]
RANDOM_FLOATING = [(5, 801), (9, 802)]
PARAMS = (
    REAL
    + [f"random{k}" for k in range(len(RANDOM))]
    + [f"{name}:floating" for name in FLOATING]
    + [f"random{k}:floating" for k in range(len(RANDOM_FLOATING))]
)


@pytest.fixture(scope="module", params=PARAMS)
def robot(request, random_files) -> Robot:
    name, floating = request.param.split(":")[0], request.param.endswith(":floating")
    if not name.startswith("random"):
        return Robot.from_urdf(robots.find(name), floating=floating)
    if floating:
        n, seed = RANDOM_FLOATING[int(name[6:])]
        return Robot.from_urdf(random_files(n, seed, tree=True, base_inertial=True), floating=True)
    n, seed, tree = RANDOM[int(name[6:])]
    return Robot.from_urdf(random_files(n, seed, tree=tree))


def test_random_robots_cover_every_kind(random_files):
    from liescrew.multibody import random_robot

    kinds, massless, fixed = set(), 0, 0
    for n, seed, tree in RANDOM:
        r = Robot.from_urdf(random_files(n, seed, tree=tree))
        kinds |= set(r.joint_types)
        text = random_robot.random_urdf(n, seed, tree=tree)
        fixed += text.count('type="fixed"')
        massless += len(r.frames) - 1 - text.count("<inertial>")
    assert kinds == {"revolute", "continuous", "prismatic"} and fixed > 0 and massless > 0


def test_random_floating_trees_cover_every_kind(random_files):
    kinds = set()
    for n, seed in RANDOM_FLOATING:
        kinds |= set(Robot.from_urdf(random_files(n, seed, tree=True, base_inertial=True), floating=True).joint_types)
    assert kinds == {"revolute", "continuous", "prismatic"}


def test_rnea_derivatives_against_pinocchio(robot):
    ref = PinocchioModel(robot)
    pin, iv = ref.pin, ref.idx_v
    q, qd, qdd = random_states(robot, 8, seed=2)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd)
    assert dq.shape == dv.shape == (8, robot.nv, robot.nv)
    for s in range(len(q)):
        pin.computeRNEADerivatives(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))
        assert relative_error(dq[s], ref.data.dtau_dq[np.ix_(iv, iv)]) <= 1e-9
        assert relative_error(dv[s], ref.data.dtau_dv[np.ix_(iv, iv)]) <= 1e-9


def test_aba_derivatives_against_pinocchio(robot):
    ref = PinocchioModel(robot)
    pin, iv = ref.pin, ref.idx_v
    q, qd, qdd = random_states(robot, 8, seed=3)
    tau = robot.inverse_dynamics(q, qd, qdd)
    ddq, ddv, Minv = robot.forward_dynamics_derivatives(q, qd, tau)
    for s in range(len(q)):
        pin.computeABADerivatives(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(tau[s]))
        Mp = np.triu(ref.data.Minv)
        Mp = (Mp + np.triu(Mp, 1).T)[np.ix_(iv, iv)]
        # q̈ solves with M: no double-precision pair can agree better than about n κ(M) ε
        tol = max(1e-9, robot.nv * np.linalg.cond(Mp) * np.finfo(float).eps)
        assert relative_error(Minv[s], Mp) <= tol
        assert relative_error(ddq[s], ref.data.ddq_dq[np.ix_(iv, iv)]) <= tol
        assert relative_error(ddv[s], ref.data.ddq_dv[np.ix_(iv, iv)]) <= tol


def test_rnea_derivatives_against_central_differences(robot):
    q, qd, qdd = random_states(robot, 4, seed=4)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd)
    assert relative_error(dq, on_the_group(robot, lambda x: robot.inverse_dynamics(x, qd, qdd), q)) < 1e-6
    # τ and q̈ are quadratic in q̇: a central difference is exact there but for rounding, so a wide step is best
    assert relative_error(dv, central(lambda x: robot.inverse_dynamics(q, x, qdd), qd, h=1e-3)) < 1e-6


def test_aba_derivatives_against_central_differences(robot):
    q, qd, _ = random_states(robot, 4, seed=5)
    tau = np.random.default_rng(1).normal(size=qd.shape)
    ddq, ddv, Minv = robot.forward_dynamics_derivatives(q, qd, tau)
    # q̈ comes from a solve with M: its rounding (κ(M) ε |q̈|, ~1e-11 on a floating UR5) over a step h is the
    # difference's noise, so the step is 1e-5 (noise ~1e-6 at h = 1e-6, which would test the rounding, not ∂q̈/∂q)
    fd = on_the_group(robot, lambda x: robot.forward_dynamics(x, qd, tau), q, h=1e-5)
    assert relative_error(ddq, fd) < 1e-6
    assert relative_error(ddv, central(lambda x: robot.forward_dynamics(q, x, tau), qd, h=1e-3)) < 1e-6
    assert relative_error(Minv, central(lambda x: robot.forward_dynamics(q, qd, x), tau)) < 1e-6
    assert relative_error(Minv @ robot.mass_matrix(q), np.broadcast_to(np.eye(robot.nv), Minv.shape)) < 1e-10


def test_euler_identity_and_nontrivial(robot):
    # C(q, q̇) q̇ is homogeneous of degree 2 in q̇, so (∂τ/∂q̇) q̇ = 2 C q̇ = 2 (τ(q, q̇, q̈) − τ(q, 0, q̈))
    q, qd, qdd = random_states(robot, 4, seed=6)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd)
    Cqd = robot.inverse_dynamics(q, qd, qdd) - robot.inverse_dynamics(q, 0 * qd, qdd)
    assert relative_error(np.einsum("bij,bj->bi", dv, qd), 2 * Cqd) < 1e-12
    assert np.abs(dq).max() > 1e-3


@pytest.mark.parametrize("smoothing", [None, 0.2])
def test_friction_option(arm3r, smoothing):
    r = arm3r.with_friction(damping=[0.3, 0.2, 0.1], friction=[0.5, 0.4, 0.3])
    q, qd, qdd = random_states(r, 5, seed=7)
    parts = dict(friction=True, friction_smoothing=smoothing)
    dq, dv = r.inverse_dynamics_derivatives(q, qd, qdd, **parts)
    dq0, dv0 = r.inverse_dynamics_derivatives(q, qd, qdd)
    np.testing.assert_array_equal(dq, dq0)
    assert not np.allclose(dv, dv0)
    assert relative_error(dv, central(lambda x: r.inverse_dynamics(q, x, qdd, **parts), qd)) < 1e-6
    tau = r.inverse_dynamics(q, qd, qdd, **parts)
    ddq, ddv, _ = r.forward_dynamics_derivatives(q, qd, tau, **parts)
    assert relative_error(ddv, central(lambda x: r.forward_dynamics(q, x, tau, **parts), qd)) < 1e-6
    assert relative_error(ddq, central(lambda x: r.forward_dynamics(x, qd, tau, **parts), q)) < 1e-6


def test_any_gravity(arm3r):
    r = arm3r.with_gravity([1.0, -2.0, 3.0])
    q, qd, qdd = random_states(r, 3, seed=8)
    dq, _ = r.inverse_dynamics_derivatives(q, qd, qdd)
    assert relative_error(dq, central(lambda x: r.inverse_dynamics(x, qd, qdd), q)) < 1e-6


def test_batch_axes(arm3r):
    q, qd, qdd = random_states(arm3r, 6, seed=9)
    dq, dv = arm3r.inverse_dynamics_derivatives(q.reshape(2, 3, 3), qd.reshape(2, 3, 3), qdd[0])
    assert dq.shape == dv.shape == (2, 3, 3, 3)
    one = arm3r.inverse_dynamics_derivatives(q[4], qd[4], qdd[0])
    assert one[0].shape == (3, 3)
    np.testing.assert_allclose(dq[1, 1], one[0], atol=1e-13)
    np.testing.assert_allclose(dv[1, 1], one[1], atol=1e-13)
    a, b, c = arm3r.forward_dynamics_derivatives(q.reshape(3, 2, 3), qd.reshape(3, 2, 3), qdd.reshape(3, 2, 3))
    assert a.shape == b.shape == c.shape == (3, 2, 3, 3)


def test_bad_input(arm3r, tmp_path):
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 3\)"):
        arm3r.inverse_dynamics_derivatives(np.zeros(3), np.zeros(4), np.zeros(3))
    # a joint that moves no mass: M is singular and forward dynamics names it
    path = tmp_path / "massless.urdf"
    path.write_text(
        '<robot name="m"><link name="base"/><link name="a"/>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    r = Robot.from_urdf(path)
    with pytest.raises(np.linalg.LinAlgError, match="joint 'j' moves no mass"):
        r.forward_dynamics_derivatives(np.zeros(1), np.zeros(1), np.zeros(1))


@pytest.mark.parametrize("frame", ["world", "local", "local_world_aligned"])
def test_wrench_option(random_files, frame):
    robot = Robot.from_urdf(random_files(7, 0))  # a chain: its last links are moved by many joints
    depth = [len(a) for a in robot.ancestors]
    deepest = robot.body_names[int(np.argmax(depth))]
    welded = [link for link, (body, _) in robot.frames.items() if body >= 0 and link not in robot.body_names]
    assert welded, "the chain should hold a link on a fixed joint"
    links = [deepest, welded[0], robot.body_names[1]]
    q, qd, qdd = random_states(robot, 3, seed=10)
    rng = np.random.default_rng(2)
    W = {links[0]: rng.normal(size=(3, 6)), links[1]: rng.normal(size=6), links[2]: rng.normal(size=(3, 6))}
    parts = dict(wrenches=W, wrench_frame=frame)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd, **parts)
    dq0, dv0 = robot.inverse_dynamics_derivatives(q, qd, qdd)
    np.testing.assert_array_equal(dv, dv0)
    assert np.abs(dq - dq0).max() > 1e-2
    assert relative_error(dq, central(lambda x: robot.inverse_dynamics(x, qd, qdd, **parts), q)) < 1e-6
    tau = robot.inverse_dynamics(q, qd, qdd, **parts)
    ddq, _, _ = robot.forward_dynamics_derivatives(q, qd, tau, **parts)
    assert relative_error(ddq, central(lambda x: robot.forward_dynamics(x, qd, tau, **parts), q)) < 1e-6


def test_benchmark_script_runs(tmp_path):
    """benchmarks/derivatives.py runs and writes its table (a smoke run: nothing here asserts a speed)."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "derivatives.py"
    out = tmp_path / "DERIVATIVES.md"
    p = subprocess.run(
        [sys.executable, str(script), "--batch", "8", "--repeats", "1", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    assert "| UR5 | 6 |" in text and "| Panda | 9 |" in text and "CPU:" in text and "computeRNEADerivatives" in text


def test_a_big_tree_against_pinocchio():
    """Talos (44 joints, a tree of legs, arms, grippers and head): RNEA and ABA derivatives against Pinocchio."""
    robot = Robot.from_urdf(robots.find("talos_full_v2"))
    ref = PinocchioModel(robot)
    pin, iv = ref.pin, ref.idx_v
    q, qd, qdd = random_states(robot, 3, seed=11)
    dq, dv = robot.inverse_dynamics_derivatives(q, qd, qdd)
    tau = robot.inverse_dynamics(q, qd, qdd)
    ddq, ddv, _ = robot.forward_dynamics_derivatives(q, qd, tau)
    for s in range(len(q)):
        pin.computeRNEADerivatives(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))
        assert relative_error(dq[s], ref.data.dtau_dq[np.ix_(iv, iv)]) <= 1e-9
        assert relative_error(dv[s], ref.data.dtau_dv[np.ix_(iv, iv)]) <= 1e-9
        pin.computeABADerivatives(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(tau[s]))
        M = robot.mass_matrix(q[s])
        tol = max(1e-9, robot.dof * np.linalg.cond(M) * np.finfo(float).eps)
        assert relative_error(ddq[s], ref.data.ddq_dq[np.ix_(iv, iv)]) <= tol
        assert relative_error(ddv[s], ref.data.ddq_dv[np.ix_(iv, iv)]) <= tol
