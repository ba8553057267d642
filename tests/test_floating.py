"""Floating base: the free body of section 6.1 at the root of the tree.

Layer 3 (Pinocchio's ``JointModelFreeFlyer``) on the legged robots and humanoids of example-robot-data, a
quadrotor and random floating trees; layer 1 (the configuration group) and layer 2 (identities) beside it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from liescrew import Robot, URDFError, robots, se3
from liescrew.multibody import floating
from liescrew.tools import validate

TOL = validate.TOLERANCE
LEGGED = [
    "solo12",
    "anymal",
    "go2",
    "talos_full_v2",
    "g1_29dof_with_hand_rev_1_0",
    "icub",
    "romeo_small",
    "quadrotor_base",
]


def check(report: validate.Report, log: list) -> None:
    """Every term ≤ 1e-9, and so is Pinocchio's own equation of motion at our q̈ (``qdd_residual``); only q̈
    itself may be held to ``n κ(M) ε`` where M is that ill-conditioned (icub: κ ≈ 10¹⁰, tiny eye links) — no
    double-precision solver can do better there, Pinocchio's included."""
    log.append(report)
    bad = {
        k: v for k, v in report.errors.items() if not v <= (report.tolerance_of(k) if k.split(":")[0] == "qdd" else TOL)
    }
    assert not bad, f"{report.name}: terms off against Pinocchio's free flyer: {bad}"
    assert len(report.errors) == 15  # M, C, N, K, P, τ, q̈, q̈ residual, both methods (P once)
    assert report.passed


@pytest.mark.parametrize("name", LEGGED)
def test_legged_robots_and_humanoids_against_the_free_flyer(name, validation_log):
    samples = 2 if name in ("talos_full_v2", "g1_29dof_with_hand_rev_1_0") else 3
    check(
        validate.compare(robots.find(name), samples=samples, seed=3, name=f"{name} (floating)", floating=True),
        validation_log,
    )


@pytest.mark.parametrize("n, seed", [(1, 0), (7, 1), (18, 2), (40, 3)])
def test_random_floating_trees(random_files, n, seed, validation_log):
    path = random_files(n, 700 + seed, tree=True, base_inertial=True)
    check(
        validate.compare(
            path, samples=2 if n > 20 else 3, seed=seed, name=f"random_tree_{n} (floating)", floating=True
        ),
        validation_log,
    )


def test_a_fixed_arm_loads_floating_too(validation_log):
    check(validate.compare(robots.find("ur5_robot"), samples=3, name="ur5 (floating)", floating=True), validation_log)


def test_quadrotor_reduces_to_the_rigid_body_of_section_6_1():
    """One free body: ``M`` is its 6x6 inertia, ``C T = −ad_Tᵀ (I T)``, and forward dynamics is section 6.1's
    ``I Ṫ = ad_Tᵀ I T + W`` with gravity as a wrench in body axes."""
    from liescrew.tools.rigid_body import RigidBody

    robot = Robot.from_urdf(robots.find("quadrotor_base"), floating=True)
    assert robot.dof == 0 and robot.nq == 7 and robot.nv == 6
    body = RigidBody(robot.base_inertia)
    rng = np.random.default_rng(0)
    q, T, W = robot.random_configuration(rng), rng.normal(size=6), rng.normal(size=6)
    np.testing.assert_allclose(robot.mass_matrix(q), robot.base_inertia, atol=1e-14)
    np.testing.assert_allclose(robot.coriolis_matrix(q, T) @ T, -body.gyroscopic(T), atol=1e-13)
    R = floating.quaternion_to_rotation(q[3:7])
    m, c = body.inertia[5, 5], se3.so3.vee(body.inertia[:3, 3:]) / body.inertia[5, 5]
    g_body = R.T @ robot.gravity
    W_gravity = np.concatenate([np.cross(c, m * g_body), m * g_body])  # m g at the centre of mass, base axes
    Td = np.linalg.solve(body.inertia, body.gyroscopic(T) + W + W_gravity)
    np.testing.assert_allclose(robot.forward_dynamics(q, T, W), Td, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------------ the configuration group
@pytest.fixture(scope="module")
def solo():
    return Robot.from_urdf(robots.find("solo12"), floating=True)


def test_sizes_and_coordinates(solo):
    assert (solo.dof, solo.nq, solo.nv) == (12, 19, 18)
    q0 = solo.neutral()
    assert q0.shape == (19,) and np.array_equal(q0[:7], [0, 0, 0, 1, 0, 0, 0])
    q = solo.random_configuration(0, (5, 2))
    assert q.shape == (5, 2, 19)
    np.testing.assert_allclose(np.linalg.norm(q[..., 3:7], axis=-1), 1.0, atol=1e-15)


def test_integrate_is_the_exponential_on_se3_and_difference_its_inverse(solo):
    rng = np.random.default_rng(1)
    q0 = solo.random_configuration(rng, (4,))
    v = rng.normal(size=(4, 18))
    q1 = solo.integrate(q0, v, 0.3)
    H = floating.base_pose(q0[:, :7]) @ se3.exp(0.3 * v[:, :6])  # H exp(T dt)
    np.testing.assert_allclose(floating.base_pose(q1[:, :7]), H, atol=1e-14)
    np.testing.assert_allclose(q1[:, 7:], q0[:, 7:] + 0.3 * v[:, 6:], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(q1[:, 3:7], axis=-1), 1.0, atol=1e-15)
    np.testing.assert_allclose(solo.difference(q0, q1), 0.3 * v, atol=1e-12)
    np.testing.assert_allclose(solo.integrate(q0, solo.difference(q0, q1)), q1, atol=1e-12)  # both with w ≥ 0


def test_integrate_agrees_with_the_matrix_exponential_from_zero_angle_to_past_pi():
    """floating.integrate (componentwise: floating.integrate_on) against H_b exp(T̂ dt) on 4x4 matrices, by
    se3.exp, for rotation angles 0, 1e-12 .. 1e-3 (series branches), moderate, π ± 1e-9 and 10 rad: the same
    pose to rounding, the quaternion of norm 1 with w ≥ 0."""
    rng = np.random.default_rng(7)
    n = 64
    q = np.concatenate([rng.normal(size=(n, 3)), rng.normal(size=(n, 4)), rng.normal(size=(n, 2))], axis=1)
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.concatenate(
        [
            [0.0],
            np.logspace(-12, -3, 15),
            rng.uniform(0.0, 3.0, 16),
            np.pi + rng.uniform(-1e-9, 1e-9, 16),
            np.full(16, 10.0),
        ]
    )
    v = np.concatenate([axis * angle[:, None], rng.normal(size=(n, 3)), rng.normal(size=(n, 2))], axis=1)
    q1 = floating.integrate(q, v, 0.5)
    H = floating.base_pose(q[:, :7]) @ se3.exp(0.5 * v[:, :6])
    np.testing.assert_allclose(floating.base_pose(q1[:, :7]), H, rtol=0, atol=4e-15)
    np.testing.assert_allclose(q1[:, 7:], q[:, 7:] + 0.5 * v[:, 6:], rtol=0, atol=4e-15)
    np.testing.assert_allclose(np.linalg.norm(q1[:, 3:7], axis=-1), 1.0, rtol=0, atol=4e-16)
    assert np.all(q1[:, 3] >= 0.0)


def test_quaternion_round_trip():
    rng = np.random.default_rng(2)
    quat = floating.random_quaternions(rng, (200,))
    quat *= np.sign(quat[:, :1])
    R = floating.quaternion_to_rotation(quat)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(floating.rotation_to_quaternion(R), quat, atol=1e-14)
    # near the four branches of Shepperd's method
    for axis in np.eye(3):
        Rp = se3.so3.exp(np.pi * axis * (1 - 1e-12))
        np.testing.assert_allclose(floating.quaternion_to_rotation(floating.rotation_to_quaternion(Rp)), Rp, atol=1e-12)


def test_a_non_unit_quaternion_is_rejected(solo):
    q = solo.neutral()
    q[3] = 1.1
    with pytest.raises(ValueError, match=r"quaternion \(w, x, y, z\) and must have norm 1"):
        solo.mass_matrix(q)
    q[3] = 1.0 + 1e-9  # rounding drift is fine: the rotation of quat/|quat| is used
    assert np.isfinite(solo.mass_matrix(q)).all()


def test_wrong_sizes_name_both_and_the_base(solo):
    with pytest.raises(
        ValueError,
        match=r"q must have shape \(\.\.\., 19\) \(7 base coordinates .* \+ 12 joints, "
        r"floating base\), got \(12,\)",
    ):
        solo.mass_matrix(np.zeros(12))
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 18\) \(6 base .* floating base\)"):
        solo.coriolis_matrix(solo.neutral(), np.zeros(12))
    fixed = Robot.from_urdf(robots.find("solo12"))
    with pytest.raises(
        ValueError,
        match=r"\(\.\.\., 12\) \(one value per joint: 12 joints, fixed base; a floating "
        r"base would make it 7 \+ 12 = 19",
    ):
        fixed.mass_matrix(np.zeros(19))


def test_pinocchio_conversions_round_trip(solo):
    rng = np.random.default_rng(3)
    q = solo.random_configuration(rng, (3,))
    v = rng.normal(size=(3, 18))
    qp, vp = validate.to_pinocchio(solo, q, v)
    assert qp.shape == (3, 19) and vp.shape == (3, 18)
    np.testing.assert_allclose(qp[:, 3:7], np.concatenate([q[:, 4:7], q[:, 3:4]], axis=1))  # xyzw
    np.testing.assert_allclose(vp[:, :3], v[:, 3:6])  # linear first
    q2, v2 = validate.from_pinocchio(solo, qp, vp)
    np.testing.assert_allclose(q2, q, atol=1e-15)
    np.testing.assert_allclose(v2, v)
    # Pinocchio's own integrate agrees with ours (the same group, the same body twist)
    model = pin.buildModelFromUrdf(str(solo.urdf_path), pin.JointModelFreeFlyer())
    q1 = pin.integrate(model, qp[0], 0.7 * vp[0])
    ours = validate.from_pinocchio(solo, q1)[0]
    np.testing.assert_allclose(solo.integrate(q[0], v[0], 0.7), ours, atol=1e-12)


def test_continuous_joints_map_to_cos_sin(random_files):
    path = random_files(6, 750, tree=True, kinds=("continuous",))
    robot = Robot.from_urdf(path, floating=True)
    q = robot.random_configuration(4)
    qp, _ = validate.to_pinocchio(robot, q)
    assert qp.shape == (7 + 2 * robot.dof,)
    np.testing.assert_allclose(validate.from_pinocchio(robot, qp)[0], q, atol=1e-14)


# ------------------------------------------------------------------------------------ identities
def test_mdot_minus_2c_is_skew_and_c_qd_is_the_bias(random_files):
    robot = Robot.from_urdf(random_files(9, 760, tree=True), floating=True, gravity=(0, 0, 0))
    rng = np.random.default_rng(5)
    q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
    C = robot.coriolis_matrix(q, v)
    h = 1e-6  # finite differences along the motion, on the group (a test may differentiate)
    Md = (robot.mass_matrix(robot.integrate(q, v, h)) - robot.mass_matrix(robot.integrate(q, v, -h))) / (2 * h)
    np.testing.assert_allclose(Md, C + C.T, atol=1e-7)
    np.testing.assert_allclose(C @ v, robot.inverse_dynamics(q, v, np.zeros(robot.nv)), atol=1e-12)
    np.testing.assert_allclose(robot.mass_matrix_derivative(q) @ v, Md, atol=1e-7)


def test_gravity_is_the_gradient_of_the_potential_on_the_group(random_files):
    robot = Robot.from_urdf(random_files(5, 770, tree=True), floating=True, gravity=(0.3, -1.0, -9.81))
    q = robot.random_configuration(6)
    h, N = 1e-6, np.empty(robot.nv)
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        N[k] = (robot.potential_energy(robot.integrate(q, e)) - robot.potential_energy(robot.integrate(q, -e))) / (
            2 * h
        )
    np.testing.assert_allclose(robot.gravity_vector(q), N, atol=1e-7)


def test_a_massless_base_under_one_joint_is_singular_and_named(random_files):
    robot = Robot.from_urdf(random_files(1, 790), floating=True)  # the root link 'base' has no inertia
    q = robot.random_configuration(0)
    for method in ("recursive", "lagrange"):
        with pytest.raises(np.linalg.LinAlgError, match="M\\(q\\) is singular: (the floating base|joint)"):
            robot.forward_dynamics(q, np.zeros(robot.nv), np.zeros(robot.nv), method=method)


def test_batches_and_a_fixed_robot_unchanged(random_files):
    path = random_files(6, 780, tree=True)
    robot = Robot.from_urdf(path, floating=True)
    rng = np.random.default_rng(7)
    q, v, a = (
        robot.random_configuration(rng, (2, 3)),
        rng.normal(size=(2, 3, robot.nv)),
        rng.normal(size=(2, 3, robot.nv)),
    )
    tau = robot.inverse_dynamics(q, v, a)
    assert tau.shape == (2, 3, robot.nv)
    np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, atol=1e-9)
    np.testing.assert_allclose(tau[1, 2], robot.inverse_dynamics(q[1, 2], v[1, 2], a[1, 2]), atol=1e-13)
    fixed = Robot.from_urdf(path)
    assert not fixed.floating and fixed.nq == fixed.nv == fixed.dof == robot.dof


# ------------------------------------------------------------------------------------ URDF
def test_a_root_floating_joint_from_world_is_the_free_base(tmp_path):
    text = robots.find("solo12").read_text()
    i = text.index("<link")
    world = (
        '<link name="world"/><joint name="root_joint" type="floating"><parent link="world"/>'
        '<child link="base_link"/></joint>\n'
    )
    path = tmp_path / "solo_world.urdf"
    path.write_text(text[:i] + world + text[i:])
    robot = Robot.from_urdf(path, floating=True)
    assert robot.base_joint == "root_joint" and robot.root == "base_link" and robot.dof == 12
    ref = Robot.from_urdf(robots.find("solo12"), floating=True)
    q = ref.random_configuration(0)
    np.testing.assert_allclose(robot.mass_matrix(q), ref.mass_matrix(q), atol=1e-14)
    with pytest.raises(
        URDFError,
        match=r"'root_joint' is a floating joint from the root link 'world': load the "
        r"robot with floating=True",
    ):
        Robot.from_urdf(path)


def test_a_planar_root_joint_is_still_an_error(tmp_path):
    path = tmp_path / "planar.urdf"
    path.write_text(
        '<robot name="p"><link name="world"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<joint name="j" type="planar"><parent link="world"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(URDFError, match=r"joint 'j' has unsupported type 'planar'"):
        Robot.from_urdf(path, floating=True)


# ------------------------------------------------------------------------------------ Jacobians, momentum, CoM
PIN_FRAMES = {"world": pin.WORLD, "local": pin.LOCAL, "local_world_aligned": pin.LOCAL_WORLD_ALIGNED}


@pytest.mark.parametrize("name", ["solo12", "talos_full_v2", "quadrotor_base", "random"])
def test_jacobians_com_and_centroidal_momentum_against_pinocchio(name, random_files):
    path = random_files(12, 800, tree=True, base_inertial=True) if name == "random" else robots.find(name)
    robot = Robot.from_urdf(path, floating=True)
    ref = validate.PinocchioModel(robot, path)
    model, data, iv = ref.model, ref.data, ref.idx_v
    rng = np.random.default_rng(8)
    q, v = robot.random_configuration(rng, (2,)), rng.normal(size=(2, robot.nv))
    swap = lambda X: np.concatenate([X[3:], X[:3]])  # noqa: E731  (Pinocchio: linear first)
    links = sorted(robot.frames)
    links = [robot.root] + [links[k] for k in np.random.default_rng(0).choice(len(links), 3)]
    AG, dAG = robot.centroidal_momentum_matrix(q), robot.centroidal_momentum_bias(q, v)
    com, Jc = robot.center_of_mass(q), robot.com_jacobian(q)
    J = {(link, f): robot.jacobian(q, link, f) for link in links for f in PIN_FRAMES}
    for s in range(2):
        pq, pv = ref.q(q[s]), ref.v(v[s])
        assert validate.relative_error(AG[s], swap(pin.ccrba(model, data, pq, pv))[:, iv]) <= TOL
        pin.computeCentroidalMomentumTimeVariation(model, data, pq, pv, np.zeros(model.nv))
        assert validate.relative_error(dAG[s], swap(data.dhg.vector)) <= TOL
        assert validate.relative_error(com[s], pin.centerOfMass(model, data, pq)) <= TOL
        assert validate.relative_error(Jc[s], pin.jacobianCenterOfMass(model, data, pq)[:, iv]) <= TOL
        pin.framesForwardKinematics(model, data, pq)
        for link in links:
            H = data.oMf[model.getFrameId(link)].homogeneous
            assert validate.relative_error(robot.link_pose(q[s], link), H) <= TOL, link
        for (link, f), Js in J.items():
            assert Js.shape == (2, 6, robot.nv)
            Jp = swap(pin.computeFrameJacobian(model, data, pq, model.getFrameId(link), PIN_FRAMES[f]))[:, iv]
            assert validate.relative_error(Js[s], Jp) <= TOL, (link, f)


def test_an_external_wrench_is_the_rate_of_the_total_momentum(random_files):
    """In zero gravity, at any velocity: ``ḣ_0 = A_0 q̈ + Ȧ_0 q̇ = W`` (world wrench about the origin), whatever
    link the wrench is applied to — the whole robot's ``Ṗ = W``."""
    robot = Robot.from_urdf(random_files(10, 810, tree=True, base_inertial=True), floating=True, gravity=(0, 0, 0))
    rng = np.random.default_rng(9)
    q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
    W = rng.normal(size=6)
    for link in (robot.root, robot.body_names[-1]):
        qdd = robot.forward_dynamics(q, v, np.zeros(robot.nv), wrenches={link: W}, wrench_frame="world")
        A0 = robot.centroidal_momentum_matrix(q)  # about the CoM: move W there too
        c = robot.center_of_mass(q)
        WG = np.concatenate([W[:3] - np.cross(c, W[3:]), W[3:]])
        np.testing.assert_allclose(A0 @ qdd + robot.centroidal_momentum_bias(q, v), WG, atol=1e-10)


def test_friction_acts_on_the_joints_only(solo):
    robot = solo.with_friction(damping=np.full(12, 0.5))
    v = np.arange(18.0)
    tau = robot.friction_torque(v)
    assert np.array_equal(tau[:6], np.zeros(6)) and np.allclose(tau[6:], -0.5 * v[6:])


# ------------------------------------------------------------------------------------ simulation on SE(3)
@pytest.fixture(scope="module")
def flyer(tmp_path_factory):
    from liescrew.multibody import random_robot

    path = tmp_path_factory.mktemp("flyer") / "flyer.urdf"
    path.write_text(random_robot.random_urdf(3, 21, tree=True, base_inertial=True, kinds=("revolute", "continuous")))
    return path


def test_free_flight_keeps_energy_and_all_six_momentum_components(flyer):
    """No gravity, no contact, RK4 (RKMK4 on the base) at dt = 1e-3 for 1 s (the README's 5 s run of solo12 keeps
    them to the same order): K and h_0 = Σ I_i V_i are constant to ≤ 1e-8 relative."""
    from liescrew.tools.simulate import simulate

    robot = Robot.from_urdf(flyer, floating=True, gravity=(0, 0, 0))
    rng = np.random.default_rng(11)
    q0, v0 = robot.random_configuration(rng), rng.normal(size=robot.nv)
    traj = simulate(robot, q0, v0, 1.0, 1e-3)
    assert traj.q.shape == (1001, robot.nq) and traj.qd.shape == (1001, robot.nv)
    np.testing.assert_allclose(np.linalg.norm(traj.q[:, 3:7], axis=-1), 1.0, atol=1e-14)  # never a sum of quaternions
    E = traj.energy
    assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])
    h = robot.spatial_momentum(traj.q, traj.qd)
    assert np.abs(h - h[0]).max() <= 1e-8 * np.abs(h[0]).max()
    assert np.abs(traj.qd[-1] - v0).max() > 1e-2  # the robot did move: its twist is not constant


def test_with_gravity_the_centre_of_mass_follows_the_parabola(flyer):
    from liescrew.tools.simulate import simulate

    g = np.array([0.5, -1.0, -9.81])
    robot = Robot.from_urdf(flyer, floating=True, gravity=g)
    rng = np.random.default_rng(12)
    q0, v0 = robot.random_configuration(rng), rng.normal(size=robot.nv)
    traj = simulate(robot, q0, v0, 0.5, 1e-3)
    c = robot.center_of_mass(traj.q)
    cd0 = robot.com_jacobian(q0) @ v0
    t = traj.t[:, None]
    expect = c[0] + cd0 * t + 0.5 * g * t**2
    assert np.abs(c - expect).max() <= 1e-8 * max(1.0, np.abs(c).max())


def test_symplectic_euler_stays_on_the_group(flyer):
    from liescrew.tools.simulate import simulate

    robot = Robot.from_urdf(flyer, floating=True)
    traj = simulate(robot, robot.random_configuration(3), np.ones(robot.nv), 0.05, 1e-3, method="symplectic_euler")
    np.testing.assert_allclose(np.linalg.norm(traj.q[:, 3:7], axis=-1), 1.0, atol=1e-14)
    assert traj.qdd.shape == (51, robot.nv) and np.isfinite(traj.qdd).all()


def test_the_symbolic_path_takes_a_floating_base_unsimplified(solo):
    # issue 20: the symbolic path runs the kernels, free base included (checked against the numbers in
    # tests/test_symbolic.py); only the closed-form simplification is for fixed bases, and it says so
    from liescrew.tools import symbolic

    with pytest.raises(ValueError, match="floating base.*simplify=False"):
        symbolic.dynamics(solo, simplify=True)
    assert "floating=True" in repr(solo)


def test_group_operations_of_a_fixed_robot_are_plain_sums(arm3r):
    rng = np.random.default_rng(13)
    q0 = arm3r.random_configuration(rng, (4,))
    assert q0.shape == (4, 3) and np.array_equal(arm3r.neutral(), np.zeros(3))
    v = rng.normal(size=(4, 3))
    np.testing.assert_allclose(arm3r.integrate(q0, v, 0.5), q0 + 0.5 * v)
    np.testing.assert_allclose(arm3r.difference(q0, q0 + v), v, atol=1e-15)


def test_pinocchio_conversions_of_a_fixed_robot(random_files):
    path = random_files(7, 820, tree=True)
    robot = Robot.from_urdf(path)
    ref = validate.PinocchioModel(robot, path)
    rng = np.random.default_rng(14)
    q, v = robot.random_configuration(rng, (3,)), rng.normal(size=(3, robot.nv))
    qp, vp = validate.to_pinocchio(robot, q, v)
    assert qp.shape == (3, ref.model.nq) and vp.shape == (3, ref.model.nv)
    M = pin.crba(ref.model, ref.data, qp[0])
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(vp[0] @ M @ vp[0], v[0] @ robot.mass_matrix(q[0]) @ v[0], rtol=1e-12)
    q2, v2 = validate.from_pinocchio(robot, qp, vp)
    np.testing.assert_allclose(np.cos(q2), np.cos(q), atol=1e-14)  # continuous joints come back modulo 2π
    np.testing.assert_allclose(v2, v)


def test_a_humanoid_in_free_flight_keeps_energy_and_momentum_for_5_s():
    """The issue's test as stated: a humanoid (simple_humanoid, 29 joints) thrown into free flight without gravity,
    5 s at dt = 1e-3 with RK4 (RKMK4 on the base): energy and all six components of the spatial momentum about the
    world origin constant to ≤ 1e-8 relative (the compiled kernels make it ~15 s of wall time)."""
    from liescrew.tools.simulate import simulate

    robot = Robot.from_urdf(robots.find("simple_humanoid"), floating=True, gravity=(0, 0, 0), backend="compiled")
    rng = np.random.default_rng(21)
    q0, v0 = robot.random_configuration(rng), 0.5 * rng.normal(size=robot.nv)
    traj = simulate(robot, q0, v0, 5.0, 1e-3)
    assert traj.q.shape == (5001, robot.nq)
    E = traj.energy
    assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])
    h = robot.spatial_momentum(traj.q, traj.qd)
    assert np.abs(h - h[0]).max() <= 1e-8 * np.abs(h[0]).max()
    assert np.abs(traj.qd[-1, 6:] - v0[6:]).max() > 1e-2  # the limbs did move


def test_a_defective_base_inertia_is_part_of_the_free_base(tmp_path):
    """The loader's warning says where a defective inertia goes: on a floating robot the root link is the free
    base, which enters every term (on a fixed one it never does)."""
    path = tmp_path / "flat_base.urdf"
    path.write_text(
        '<robot name="f"><link name="base"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
        'iyz="0"/></inertial></link><joint name="j" type="continuous"><parent link="base"/>'
        '<child link="a"/><axis xyz="0 0 1"/></joint></robot>'
    )
    with pytest.warns(UserWarning, match="triangle inequality.*part of the free base; used as written"):
        Robot.from_urdf(path, floating=True)
    with pytest.warns(UserWarning, match="welded to the fixed base, it never enters M, C or N"):
        Robot.from_urdf(path)
