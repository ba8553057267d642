"""Constrained dynamics and impacts against Pinocchio 4.1: ``forwardDynamics(model, data, q, v, tau, J, γ)`` with
Pinocchio's own contact Jacobians and drifts, ``constraintDynamics`` with ``RigidConstraintModel`` (CONTACT_3D,
CONTACT_6D), and ``impulseDynamics``; redundant contacts through the rank-revealing solve."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from liescrew import Robot, robots
from liescrew.algorithms.contacts import Contact, constraint_bias, constraint_jacobian, parse
from liescrew.algorithms.taskspace import tree
from liescrew.tools import validate

TOL = validate.TOLERANCE
PIN_FRAMES = {"world": pin.WORLD, "local": pin.LOCAL, "local_world_aligned": pin.LOCAL_WORLD_ALIGNED}
SOLO_FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
TALOS_SOLES = ["left_sole_link", "right_sole_link"]
ANYMAL_FEET = ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"]

CASES = {  # name: (urdf, floating, contacts)
    "panda_weld_local": ("panda", False, [("panda_hand", "frame", "local")]),
    "panda_weld_world": ("panda", False, [("panda_hand", "frame", "world")]),
    "ur5_point": ("ur5_robot", False, [("tool0", "point", "local_world_aligned")]),
    "solo_feet": ("solo12", True, [(f, "point", "local_world_aligned") for f in SOLO_FEET]),
    "solo_feet_local": ("solo12", True, [(f, "point", "local") for f in SOLO_FEET]),
    "anymal_feet": ("anymal", True, [(f, "point", "local_world_aligned") for f in ANYMAL_FEET]),
    "talos_soles": ("talos_full_v2", True, [(f, "frame", "local") for f in TALOS_SOLES]),
    "talos_soles_aligned": ("talos_full_v2", True, [(f, "frame", "local_world_aligned") for f in TALOS_SOLES]),
}
_loaded: dict = {}


def load(name):
    path, floating, contacts = CASES[name]
    key = (path, floating)
    if key not in _loaded:
        import warnings

        with warnings.catch_warnings():  # ANYmal's massless base link warns about its inertia (used as written)
            warnings.simplefilter("ignore")
            robot = Robot.from_urdf(robots.find(path), floating=floating)
        _loaded[key] = robot, validate.PinocchioModel(robot, robots.find(path))
    return _loaded[key] + (contacts,)


def pin_rows(ref, pq, pv, contacts):
    """Pinocchio's constraint Jacobian and drift ``J̇ v`` for our contacts (rows linear first), and the
    permutation from its rows to ours."""
    model, data = ref.model, ref.data
    pin.computeJointJacobians(model, data, pq)
    pin.forwardKinematics(model, data, pq, pv, np.zeros(model.nv))
    pin.computeJointJacobiansTimeVariation(model, data, pq, pv)
    pin.updateFramePlacements(model, data)
    Js, gs, perm, o = [], [], [], 0
    for link, kind, frame in contacts:
        fid = model.getFrameId(link)
        if kind == "point":
            rf = pin.LOCAL if frame == "local" else pin.LOCAL_WORLD_ALIGNED
            Js.append(pin.getFrameJacobian(model, data, fid, rf)[:3])
            gs.append(pin.getFrameClassicalAcceleration(model, data, fid, rf).linear)
            perm += [o, o + 1, o + 2]
            o += 3
        else:
            rf = PIN_FRAMES[frame]
            Js.append(pin.getFrameJacobian(model, data, fid, rf))
            gs.append(pin.getFrameJacobianTimeVariation(model, data, fid, rf) @ pv)
            perm += [o + 3, o + 4, o + 5, o, o + 1, o + 2]
            o += 6
    return np.concatenate(Js), np.concatenate(gs), np.array(perm)


@pytest.mark.parametrize("name", list(CASES))
def test_constrained_forward_dynamics_against_pinocchio(name):
    robot, ref, contacts = load(name)
    q, qd, tau = validate.random_states(robot, 2, seed=21)
    qdd, lam = robot.constrained_forward_dynamics(q, qd, tau, contacts)
    assert qdd.shape == (2, robot.nv) and lam.shape == (2, sum(3 if k == "point" else 6 for _, k, _ in contacts))
    for s in range(2):
        pq, pv = ref.q(q[s]), ref.v(qd[s])
        J, gamma, perm = pin_rows(ref, pq, pv, contacts)
        a = pin.forwardDynamics(ref.model, ref.data, pq, pv, ref.v(tau[s]), J, gamma)
        assert validate.relative_error(qdd[s], ref.back(a)) <= TOL, name
        assert validate.relative_error(lam[s], ref.data.lambda_c[perm]) <= TOL, name


@pytest.mark.parametrize("name", ["solo_feet_local", "panda_weld_local", "talos_soles"])
def test_constraint_dynamics_with_rigid_constraint_models(name):
    """``constraintDynamics`` (Pinocchio's newer API: contacts as ``RigidConstraintModel`` on the frames' joints),
    with Baumgarte's velocity term ``kd`` (Pinocchio's Baumgarte ``Kd``)."""
    robot, ref, contacts = load(name)
    model = ref.model
    q, qd, tau = validate.random_states(robot, 1, seed=22)
    kd = 7.0
    qdd, lam = robot.constrained_forward_dynamics(q[0], qd[0], tau[0], contacts, baumgarte=(0.0, kd))
    cms = pin.StdVec_RigidConstraintModel()
    for link, kind, frame in contacts:
        f = model.frames[model.getFrameId(link)]
        ct = pin.ContactType.CONTACT_3D if kind == "point" else pin.ContactType.CONTACT_6D
        cm = pin.RigidConstraintModel(ct, model, f.parentJoint, f.placement, PIN_FRAMES[frame])
        bp = cm.m_baumgarte_parameters
        bp.Kd = kd
        cm.setBaumgarteCorrectorParameters(bp)
        cms.append(cm)
    data = model.createData()
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(model, data, cms, cds)
    prox = pin.ProximalSettings(1e-14, 0.0, 1)
    a = pin.constraintDynamics(model, data, ref.q(q[0]), ref.v(qd[0]), ref.v(tau[0]), cms, cds, prox)
    assert validate.relative_error(qdd, ref.back(a)) <= TOL
    forces = []
    for cd, (_, kind, _) in zip(cds, contacts):
        F = cd.contact_force
        forces.append(F.linear if kind == "point" else np.concatenate([F.angular, F.linear]))
    assert validate.relative_error(lam, np.concatenate(forces)) <= TOL


@pytest.mark.parametrize("name", ["panda_weld_local", "solo_feet", "talos_soles_aligned"])
@pytest.mark.parametrize("e", [0.0, 0.4])
def test_impulse_dynamics_against_pinocchio(name, e):
    robot, ref, contacts = load(name)
    q, qd, _ = validate.random_states(robot, 2, seed=23)
    v_plus, imp = robot.impulse_dynamics(q, qd, contacts, restitution=e)
    for s in range(2):
        pq, pv = ref.q(q[s]), ref.v(qd[s])
        J, _, perm = pin_rows(ref, pq, pv, contacts)
        vp = pin.impulseDynamics(ref.model, ref.data, pq, pv, J, e)
        assert validate.relative_error(v_plus[s], ref.back(vp)) <= TOL
        assert validate.relative_error(imp[s], ref.data.impulse_c[perm]) <= TOL
        assert np.abs(J @ ref.v(v_plus[s]) + e * J @ pv).max() <= 1e-9 * max(1, np.abs(J @ pv).max())


def test_redundant_contacts_give_the_same_motion_and_minimum_norm_forces():
    """The hand welded twice (its own frame and link 8's, one rigid body), and Solo's base welded on top of its
    four feet (18 rows for 18 coordinates, rank 12 + 6 = ... dependent): J M⁻¹ Jᵀ is singular, the rank-revealing
    solve keeps the motion unique and the forces minimum-norm."""
    robot, ref, _ = load("panda_weld_local")
    q, qd, tau = validate.random_states(robot, 3, seed=24)
    one = [("panda_hand", "frame", "local")]
    two = one + [("panda_link8", "frame", "local")]
    a1, l1 = robot.constrained_forward_dynamics(q, qd, tau, one)
    a2, l2 = robot.constrained_forward_dynamics(q, qd, tau, two)
    assert np.abs(a2 - a1).max() <= 1e-9 * max(1.0, np.abs(a1).max())
    # the same generalized force, Jᵀ λ, shared between the two welds with the smallest |λ|
    tr = tree(robot, q, qd)
    J2 = constraint_jacobian(robot, tr, parse(robot, two))
    J1 = constraint_jacobian(robot, tr, parse(robot, one))
    f1 = np.einsum("bji,bj->bi", J1, l1)
    assert np.abs(np.einsum("bji,bj->bi", J2, l2) - f1).max() <= 1e-8 * max(1.0, np.abs(f1).max())
    lmin = np.stack([np.linalg.lstsq(J2[s].T, f1[s], rcond=None)[0] for s in range(3)])  # minimum-norm λ
    assert np.abs(l2 - lmin).max() <= 1e-7 * max(1.0, np.abs(lmin).max())
    # a redundant set on a floating base: Solo's four feet and a weld of its base
    solo, _, feet = load("solo_feet")
    q, qd, tau = validate.random_states(solo, 2, seed=25)
    a, lam = solo.constrained_forward_dynamics(q, qd, tau, feet + [("base_link", "frame", "local")])
    tr = tree(solo, q, qd)
    J = constraint_jacobian(solo, tr, parse(solo, feet + [("base_link", "frame", "local")]))
    gamma = constraint_bias(solo, tr, parse(solo, feet + [("base_link", "frame", "local")]))
    assert np.abs(np.einsum("bij,bj->bi", J, a) + gamma).max() <= 1e-8 * max(1.0, np.abs(gamma).max())
    # M q̈ + h = τ + Jᵀ λ
    lhs = np.einsum("bij,bj->bi", solo.mass_matrix(q), a) + solo.inverse_dynamics(q, qd, np.zeros_like(qd))
    assert np.abs(lhs - tau - np.einsum("bji,bj->bi", J, lam)).max() <= 1e-8 * max(1.0, np.abs(lhs).max())


def test_baumgarte_position_term_needs_a_reference_and_pulls_back():
    robot, _, _ = load("ur5_point")
    q, qd, tau = validate.random_states(robot, 1, seed=26)
    with pytest.raises(ValueError, match="reference.*'tool0'"):
        robot.constrained_forward_dynamics(q, qd, tau, [("tool0", "point", "local_world_aligned")], baumgarte=(10, 1))
    p = robot.link_pose(q[0], "tool0")[:3, 3]
    c = Contact("tool0", "point", "local_world_aligned", p + np.array([0.0, 0.0, 0.01]))  # held 1 cm higher
    qdd, _ = robot.constrained_forward_dynamics(q[0], np.zeros(6), tau[0], [c], baumgarte=(100.0, 0.0))
    acc = robot.frame_acceleration(q[0], np.zeros(6), qdd, "tool0", "local_world_aligned", "classical")
    np.testing.assert_allclose(acc[3:], [0.0, 0.0, 1.0], atol=1e-9)  # p̈ = −kp e = 100 · 0.01 upwards


def test_bad_contacts_are_named(arm3r):
    q = np.zeros(3)
    with pytest.raises(ValueError, match="kind must be 'point' or 'frame'"):
        arm3r.constrained_forward_dynamics(q, q, q, [("tool", "line", "local")])
    with pytest.raises(ValueError, match="no link named 'tol'"):
        arm3r.constrained_forward_dynamics(q, q, q, [("tol", "point", "local")])
    with pytest.raises(ValueError, match="frame must be one of"):
        arm3r.constrained_forward_dynamics(q, q, q, [("tool", "point", "globl")])
    with pytest.raises(ValueError, match="contacts is empty"):
        arm3r.constrained_forward_dynamics(q, q, q, [])
    with pytest.raises(ValueError, match="baumgarte gains"):
        arm3r.constrained_forward_dynamics(q, q, q, [("tool", "point", "local")], baumgarte=(-1, 0))
    with pytest.raises(ValueError, match="restitution"):
        arm3r.impulse_dynamics(q, q, [("tool", "point", "local")], restitution=2.0)


@pytest.mark.slow
def test_solo12_stands_on_four_feet_with_the_drift_bound_per_second():
    """Solo-12 standing under gravity (docs/contacts.md's torques), 0.2 s at dt = 1e-3: the issue's bound of 1e-6 m of
    base height over 5 s, as a rate (≤ 2e-7 m/s), over a run the suite can afford (seconds on the compiled kernels;
    the 5 s run is benchmarks/taskspace.py's, the same function, see benchmarks/TASKSPACE.md)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "taskspace.py"
    spec = importlib.util.spec_from_file_location("benchmark_taskspace", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    seconds = 0.2
    traj, q0, _ = bench.standing_run(seconds)
    solo = Robot.from_urdf(robots.find("solo12"), floating=True)
    assert traj.q.shape == (201, solo.nq)
    assert np.abs(traj.q[:, 2] - q0[2]).max() <= 1e-6 / 5.0 * seconds
    assert float(traj.drift.max()) <= 1e-9
    weight = traj.contact_forces[:, 2::3].sum(axis=1)  # the feet carry the robot: Σ f_z = m g
    assert np.allclose(weight, solo.total_mass * 9.81, rtol=1e-6)


def test_each_contact_form_means_its_contact_and_a_mapping_is_refused():
    """docs/contacts.md's forms: a tuple or list ``(link[, kind[, frame[, reference]]])``, a ``Contact``, a link's
    name alone (a point in world axes), one of them or a sequence; each gives the same (q̈, λ) as the ``Contact``
    it means. A mapping (``{link: kind}`` iterates over its links only: the kind was dropped, a point contact
    made) and a set (no order for λ's rows) are refused, naming the form to write."""
    robot = Robot.from_urdf(robots.find("3r"), backend="generic")
    q, qd, tau = validate.random_states(robot, 1, seed=27)
    q, qd, tau = q[0], qd[0], tau[0]
    ref = robot.link_pose(q, "tool")[:3, 3] + 0.01
    forms = [  # (the contact, the forms that mean it)
        (
            Contact("tool", "point", "local"),
            [
                ("tool", "point", "local"),
                [("tool", "point", "local")],
                [["tool", "point", "local"]],
                [Contact("tool", "point", "local")],
            ],
        ),
        (Contact("tool", "frame", "world"), [("tool", "frame", "world"), [("tool", "frame", "world")]]),
        (
            Contact("tool"),
            ["tool", ["tool"], [("tool",)], ("tool", "point"), [("tool", "point", "local_world_aligned")]],
        ),
        (Contact("tool", "point", "local", ref), [("tool", "point", "local", ref), [["tool", "point", "local", ref]]]),
    ]
    for contact, given in forms:
        gains = (10.0, 2.0) if contact.reference is not None else (0.0, 2.0)
        want = robot.constrained_forward_dynamics(q, qd, tau, [contact], baumgarte=gains)
        assert want[1].shape == (3 if contact.kind == "point" else 6,)
        for c in given:
            got = robot.constrained_forward_dynamics(q, qd, tau, c, baumgarte=gains)
            for a, b in zip(got, want):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=repr(c))
        np.testing.assert_allclose(
            robot.impulse_dynamics(q, qd, given[0])[0], robot.impulse_dynamics(q, qd, contact)[0]
        )
    for bad, what in [
        ({"tool": "frame"}, r"got a dict: a mapping gives its keys only.*\[\(link, kind, frame\), \.\.\.\]"),
        ({"tool": ("frame", "local")}, "got a dict"),
        ({("tool", "point", "local")}, "got a set: a set has no order"),
        ([{"link": "tool", "kind": "frame"}], r"contacts\[0\] must be .*got a dict.*Contact\(\*\*contact\)"),
    ]:
        with pytest.raises(TypeError, match=what):
            robot.constrained_forward_dynamics(q, qd, tau, bad)
        with pytest.raises(TypeError, match=what):
            robot.impulse_dynamics(q, qd, bad)


def test_a_local_point_contact_measures_its_position_error_in_link_axes():
    """Baumgarte's ``e(q)`` is in the rows' coordinates: for a ``"local"`` point contact ``Rᵀ (p − p_ref)``. The
    same physical constraint, ``p̈ = −kd ṗ − kp (p − p_ref)``, then holds whichever axes the rows use: ``q̈`` the
    same in ``"local"`` and ``"local_world_aligned"``, ``λ_local = Rᵀ λ_world``, and ``p̈`` (world axes) as the
    formula says, at a configuration where the tool's axes are far from the world's."""
    robot = Robot.from_urdf(robots.find("ur5_robot"), backend="generic")
    q, qd, tau = (x[0] for x in validate.random_states(robot, 1, seed=28))
    H = robot.link_pose(q, "tool0")
    R, p = H[:3, :3], H[:3, 3]
    assert np.abs(R - np.eye(3)).max() > 0.5
    ref = p + np.array([0.02, -0.01, 0.03])
    kp, kd = 100.0, 10.0
    out = {}
    for frame in ("local", "local_world_aligned"):
        c = Contact("tool0", "point", frame, ref)
        out[frame] = robot.constrained_forward_dynamics(q, qd, tau, [c], baumgarte=(kp, kd))
    (a_l, lam_l), (a_w, lam_w) = out["local"], out["local_world_aligned"]
    np.testing.assert_allclose(a_l, a_w, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(a_w).max()))
    np.testing.assert_allclose(lam_l, R.T @ lam_w, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(lam_w).max()))
    pdot = robot.frame_velocity(q, qd, "tool0", "local_world_aligned")[3:]
    pdd = robot.frame_acceleration(q, qd, a_l, "tool0", "local_world_aligned", "classical")[3:]
    np.testing.assert_allclose(pdd, -kd * pdot - kp * (p - ref), rtol=1e-9, atol=1e-9 * max(1.0, np.abs(pdd).max()))
