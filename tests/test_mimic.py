"""Mimic joints (``Robot.from_urdf(path, mimic=True)``) against Pinocchio.

Pinocchio 4.1's ``buildModelFromUrdf(path, mimic=True)`` gives M, N and RNEA for Panda (its ``aba``,
``computeKineticEnergy`` refuse mimic joints, and its ``computeCoriolisMatrix`` with a mimic joint does not meet its
own RNEA: ``C q̇ ≠ b − N`` by 9e-3 on Panda), and refuses Talos ("the parent joint of the mimic joint is not in the
kinematic tree"). So: M, N, τ against the mimic model where Pinocchio builds one, and every term against
Pinocchio's full model projected by a ``G`` built here from the URDF's ``<mimic>`` tags (``Gᵀ M G`` …).
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from liescrew import Robot, URDFError, robots
from liescrew.api.mimic import MimicRobot
from liescrew.tools import validate

TOL = validate.TOLERANCE


def mimic_map(path, full_names, names):
    """``G`` and ``b`` with ``q_full = G q + b``, read straight from the XML."""
    rules = {}
    for j in ET.parse(path).getroot().iter("joint"):
        m = j.find("mimic")
        if m is not None:
            rules[j.get("name")] = (m.get("joint"), float(m.get("multiplier", 1)), float(m.get("offset", 0)))
    G, b = np.zeros((len(full_names), len(names))), np.zeros(len(full_names))
    for i, n in enumerate(full_names):
        of, k, c = rules.get(n, (n, 1.0, 0.0))
        G[i, names.index(of)], b[i] = k, c
    return G, b


def pin_full_terms(path, full_names, qf, vf, af):
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    ids = [model.getJointId(n) for n in full_names]
    iv = np.array([model.joints[i].idx_v for i in ids])
    pq = np.zeros(model.nq)
    for k, i in enumerate(ids):
        j = model.joints[i]
        if j.nq == 2:
            pq[j.idx_q], pq[j.idx_q + 1] = np.cos(qf[k]), np.sin(qf[k])
        else:
            pq[j.idx_q] = qf[k]
    v, a = np.zeros(model.nv), np.zeros(model.nv)
    v[iv], a[iv] = vf, af
    M = pin.crba(model, data, pq).copy()
    M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(iv, iv)]
    C = pin.computeCoriolisMatrix(model, data, pq, v).copy()[np.ix_(iv, iv)]
    N = pin.computeGeneralizedGravity(model, data, pq).copy()[iv]
    tau = pin.rnea(model, data, pq, v, a).copy()[iv]
    K = pin.computeKineticEnergy(model, data, pq, v)
    return M, C, N, tau, K


@pytest.mark.parametrize("name", ["panda", "talos_full_v2"])
def test_mimic_terms_against_pinocchio_full_model_projected(name):
    path = robots.find(name)
    r = Robot.from_urdf(path, mimic=True)
    full = Robot.from_urdf(path)
    assert isinstance(r, MimicRobot) and r.dof == full.dof - len(full.mimic_joints)
    G, b = mimic_map(path, full.joint_names, list(r.joint_names))
    q, qd, qdd = validate.random_states(r, 3, seed=11)
    for s in range(3):
        qf, vf, af = G @ q[s] + b, G @ qd[s], G @ qdd[s]
        M, C, N, tau, K = pin_full_terms(path, full.joint_names, qf, vf, af)
        assert validate.relative_error(r.mass_matrix(q[s]), G.T @ M @ G) <= TOL
        assert validate.relative_error(r.coriolis_matrix(q[s], qd[s]), G.T @ C @ G) <= TOL
        assert validate.relative_error(r.gravity_vector(q[s]), G.T @ N) <= TOL
        assert validate.relative_error(r.inverse_dynamics(q[s], qd[s], qdd[s]), G.T @ tau) <= TOL
        assert validate.relative_error(r.kinetic_energy(q[s], qd[s]), K) <= TOL
        back = r.forward_dynamics(q[s], qd[s], G.T @ tau)
        assert validate.relative_error(back, qdd[s]) <= 1e-8
    # the Lagrangian path agrees
    np.testing.assert_allclose(r.mass_matrix(q, method="lagrange"), r.mass_matrix(q), atol=1e-10)


def test_panda_against_pinocchio_mimic_model():
    path = str(robots.find("panda"))
    r = Robot.from_urdf(path, mimic=True)
    model = pin.buildModelFromUrdf(path, mimic=True)
    data = model.createData()
    assert model.nv == r.dof == 8
    iq = [model.joints[model.getJointId(n)].idx_q for n in r.joint_names]
    iv = [model.joints[model.getJointId(n)].idx_v for n in r.joint_names]
    q, qd, qdd = validate.random_states(r, 4, seed=3)
    for s in range(4):
        pq, v, a = np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv)
        pq[iq], v[iv], a[iv] = q[s], qd[s], qdd[s]
        M = pin.crba(model, data, pq).copy()
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(iv, iv)]
        assert validate.relative_error(r.mass_matrix(q[s]), M) <= TOL
        assert (
            validate.relative_error(r.gravity_vector(q[s]), pin.computeGeneralizedGravity(model, data, pq)[iv]) <= TOL
        )
        tau = pin.rnea(model, data, pq, v, a).copy()[iv]
        assert validate.relative_error(r.inverse_dynamics(q[s], qd[s], qdd[s]), tau) <= TOL
        bias = pin.rnea(model, data, pq, v, np.zeros(model.nv)).copy()[iv]
        assert validate.relative_error(r.forward_dynamics(q[s], qd[s], tau), np.linalg.solve(M, tau - bias)) <= 1e-9
        # C q̇ = b − N, and Ṁ − 2C is skew (by a central difference of M along q̇)
        N = pin.computeGeneralizedGravity(model, data, pq)[iv]
        C = r.coriolis_matrix(q[s], qd[s])
        assert np.abs(C @ qd[s] - (bias - N)).max() <= 1e-9 * max(1.0, np.abs(bias).max())
        h = 1e-6
        Md = (r.mass_matrix(q[s] + h * qd[s]) - r.mass_matrix(q[s] - h * qd[s])) / (2 * h)
        S = Md - 2 * C
        assert np.abs(S + S.T).max() <= 1e-6


def urdf_with_mimic(mimic_b: str, mimic_c: str = "", type_a: str = "revolute") -> str:
    inert = (
        '<inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" '
        'iyz="0" izz="0.01"/></inertial>'
    )
    lim = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
    return f"""<robot name="m"><link name="base"/><link name="a">{inert}</link><link name="b">{inert}</link>
      <link name="c">{inert}</link>
      <joint name="ja" type="{type_a}"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>{lim}</joint>
      <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
        {lim}{mimic_b}</joint>
      <joint name="jc" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>
        {lim}{mimic_c}</joint></robot>"""


def test_mimic_chain_unknown_and_fixed_are_refused():
    with pytest.raises(URDFError, match="'jc' mimics 'jb', which itself mimics 'ja' \\(a mimic chain\\)"):
        Robot.from_urdf_string(urdf_with_mimic('<mimic joint="ja"/>', '<mimic joint="jb"/>'), mimic=True)
    with pytest.raises(URDFError, match="'jb' mimics 'jz', which does not exist"):
        Robot.from_urdf_string(urdf_with_mimic('<mimic joint="jz"/>'), mimic=True)
    with pytest.raises(URDFError, match="'jb' mimics 'ja', which is a fixed joint"):
        Robot.from_urdf_string(urdf_with_mimic('<mimic joint="ja"/>', type_a="fixed"), mimic=True)
    # without mimic=True the tags are ignored, as Pinocchio's default
    assert Robot.from_urdf_string(urdf_with_mimic('<mimic joint="jz"/>')).dof == 3


def test_mimic_multiplier_offset_and_states_policy():
    r = Robot.from_urdf_string(urdf_with_mimic('<mimic joint="ja" multiplier="-2" offset="0.1"/>'), mimic=True)
    assert r.joint_names == ("ja", "jc") and r.mimic_joints == ("jb",)
    np.testing.assert_allclose(r.full_q([0.3, 0.05]), [0.3, -0.5, 0.05])
    q = np.array([[0.3, 0.05], [np.nan, 0.0], [-0.2, 0.1]])
    z = np.zeros_like(q)
    out = r.forward_dynamics(q, z, z)
    assert np.isnan(out[1]).all() and np.isfinite(out[[0, 2]]).all()
    np.testing.assert_allclose(out[[0, 2]], r.forward_dynamics(q[[0, 2]], z[:2], z[:2]), rtol=1e-13)
    # energy is kept in a simulation of the constrained robot
    from liescrew.tools.simulate import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = simulate(r, np.array([0.3, 0.05]), np.array([1.0, -0.5]), 0.2, 1e-3)
    E = tr.energy
    assert np.abs(E - E[0]).max() / max(1.0, abs(E[0])) < 1e-9


# ------------------------------------------------------------------------------ task space in mimic coordinates
PIN_FRAMES = {"world": pin.WORLD, "local": pin.LOCAL, "local_world_aligned": pin.LOCAL_WORLD_ALIGNED}


def motion(m):
    return np.concatenate([m.angular, m.linear])


def swap_rows(x):
    return np.concatenate([x[3:], x[:3]])


@pytest.fixture(scope="module")
def panda_mimic():
    """Panda with its second finger following the first (generic kernels: the projection is the point), the
    tree's Pinocchio model without mimic, and ``G``, ``b`` read from the URDF here."""
    path = robots.find("panda")
    r = Robot.from_urdf(path, mimic=True, backend="generic")
    full = Robot.from_urdf(path, backend="generic")
    G, b = mimic_map(path, full.joint_names, list(r.joint_names))
    return r, validate.PinocchioModel(full, path), G, b


@pytest.mark.parametrize("frame", list(PIN_FRAMES))
def test_mimic_task_space_against_pinocchio_full_model_projected(panda_mimic, frame):
    """Frame velocity and accelerations, ``J̇`` and ``J̇ q̇`` of the hand and the right finger (moved by the mimic
    joint), ``M⁻¹``, and ``Λ``, ``J̄``, ``μ``, ``p`` of the finger's 6-D task and of both stacked (12 rows for 8
    coordinates: damped) against Pinocchio's tree at ``(G q + b, G q̇, G q̈)`` projected: ``J_r = J G``,
    ``M_r = Gᵀ M G``, ``J̇_r = J̇ G``, ``Λ = (J_r M_r⁻¹ J_rᵀ + ε 1)⁻¹`` …"""
    r, ref, G, b = panda_mimic
    model, data = ref.model, ref.data
    q, qd, qdd = validate.random_states(r, 2, seed=13)
    links = ["panda_rightfinger", "panda_hand"]
    tasks = [(links[:1], 0.0), (links, 1e-3)]
    rf = PIN_FRAMES[frame]
    iv = ref.idx_v
    Minv = r.inverse_mass_matrix(q)
    terms = {
        (tuple(k), eps): (
            r.operational_space_inertia(q, k, frame, damping=eps),
            r.dynamically_consistent_inverse(q, k, frame, damping=eps),
            r.operational_space_bias(q, qd, k, frame, damping=eps),
            r.operational_space_gravity(q, k, frame, damping=eps),
        )
        for k, eps in tasks
    }
    for s in range(2):
        pq, pv, pa = ref.q(G @ q[s] + b), ref.v(G @ qd[s]), ref.v(G @ qdd[s])
        pin.forwardKinematics(model, data, pq, pv, pa)
        pin.computeJointJacobians(model, data, pq)
        pin.computeJointJacobiansTimeVariation(model, data, pq, pv)
        pin.updateFramePlacements(model, data)
        Js, dJs = [], []
        for link in links:
            fid = model.getFrameId(link)
            V = motion(pin.getFrameVelocity(model, data, fid, rf))
            A = motion(pin.getFrameAcceleration(model, data, fid, rf))
            Ac = motion(pin.getFrameClassicalAcceleration(model, data, fid, rf))
            J = swap_rows(pin.getFrameJacobian(model, data, fid, rf))[:, iv] @ G
            dJ = swap_rows(pin.getFrameJacobianTimeVariation(model, data, fid, rf))[:, iv] @ G
            assert validate.relative_error(r.frame_velocity(q[s], qd[s], link, frame), V) <= TOL
            assert validate.relative_error(r.frame_acceleration(q[s], qd[s], qdd[s], link, frame), A) <= TOL
            Acl = r.frame_acceleration(q[s], qd[s], qdd[s], link, frame, kind="classical")
            assert validate.relative_error(Acl, Ac) <= TOL
            assert validate.relative_error(r.jacobian_derivative(q[s], qd[s], link, frame), dJ) <= TOL
            assert validate.relative_error(r.frame_bias_acceleration(q[s], qd[s], link, frame), dJ @ qd[s]) <= TOL
            Js.append(J), dJs.append(dJ)
        M = pin.crba(model, data, pq)
        M = G.T @ (np.triu(M) + np.triu(M, 1).T)[np.ix_(iv, iv)] @ G
        N = G.T @ pin.computeGeneralizedGravity(model, data, pq)[iv]
        Cv = G.T @ pin.nonLinearEffects(model, data, pq, pv)[iv] - N
        Mi = np.linalg.inv(M)
        assert validate.relative_error(Minv[s], Mi) <= TOL
        for k, eps in tasks:
            J, dJ = np.concatenate(Js[: len(k)]), np.concatenate(dJs[: len(k)])
            Lp = np.linalg.inv(J @ Mi @ J.T + eps * np.eye(len(J)))
            Jbp = Mi @ J.T @ Lp
            Lam, Jbar, mu, p = (x[s] for x in terms[tuple(k), eps])
            assert validate.relative_error(Lam, Lp) <= TOL, (k, frame)
            assert validate.relative_error(Jbar, Jbp) <= TOL
            assert validate.relative_error(mu, Jbp.T @ Cv - Lp @ dJ @ qd[s]) <= TOL
            assert validate.relative_error(p, Jbp.T @ N) <= TOL


def test_mimic_operational_space_control_step_and_its_edges(panda_mimic):
    """In mimic coordinates ``τ = J_rᵀ (Λ ẍ* + μ + p)`` gives ``J_r q̈ + J̇_r q̇ = ẍ*`` under the mimic robot's own
    forward dynamics; ``M_r⁻¹ M_r = 1``; an empty batch gives empty terms; a singular task is named by its
    configuration in the batch, and damping gives the damped inverse."""
    r, _, _, _ = panda_mimic
    q, qd, _ = validate.random_states(r, 3, seed=17)
    link, frame = "panda_rightfinger", "local_world_aligned"
    xdd = np.random.default_rng(5).normal(size=(3, 6))
    J = r.jacobian(q, link, frame)
    F = np.einsum("bij,bj->bi", r.operational_space_inertia(q, link, frame), xdd)
    F += r.operational_space_bias(q, qd, link, frame) + r.operational_space_gravity(q, link, frame)
    qdd = r.forward_dynamics(q, qd, np.einsum("bji,bj->bi", J, F))
    got = np.einsum("bij,bj->bi", J, qdd) + r.frame_bias_acceleration(q, qd, link, frame)
    assert np.abs(got - xdd).max() <= 1e-8
    np.testing.assert_allclose(
        r.inverse_mass_matrix(q) @ r.mass_matrix(q), np.broadcast_to(np.eye(8), (3, 8, 8)), atol=1e-9
    )
    empty = np.zeros((0, 8))
    assert r.inverse_mass_matrix(empty).shape == (0, 8, 8)
    assert r.frame_velocity(empty, empty, link).shape == (0, 6)
    assert r.jacobian_derivative(empty, empty, link).shape == (0, 6, 8)
    assert r.operational_space_bias(empty, empty, [link, "panda_hand"]).shape == (0, 12)
    # the hand's and the finger's 12 rows: at most 8 independent directions
    qs = np.stack([q[0]] * 5)
    with pytest.raises(np.linalg.LinAlgError, match=r"singular at configuration \(0, 0\) of the batch"):
        r.operational_space_inertia(qs.reshape(1, 5, 8), ["panda_hand", "panda_link5"])
    Lam = r.operational_space_inertia(q[0], ["panda_hand", "panda_link5"], damping=1e-3)
    Jt = np.concatenate([r.jacobian(q[0], k) for k in ("panda_hand", "panda_link5")])
    Gt = Jt @ np.linalg.inv(r.mass_matrix(q[0])) @ Jt.T
    np.testing.assert_allclose(Lam, np.linalg.inv(Gt + 1e-3 * np.eye(12)), rtol=1e-8, atol=1e-8 * np.abs(Lam).max())


@pytest.mark.parametrize(
    "contacts",
    [[("panda_rightfinger", "point", "local")], [("panda_hand", "frame", "world")]],
    ids=["finger_point_local", "hand_weld_world"],
)
def test_mimic_contacts_against_the_kkt_system_from_pinocchio(panda_mimic, contacts):
    """Constrained forward dynamics and impacts in mimic coordinates: the KKT systems
    ``[M_r J_rᵀ; J_r 0][q̈; −λ] = [τ − Gᵀ h; −J̇ q̇ − kd J q̇]`` and ``[M_r J_rᵀ; J_r 0][q̇⁺; −Π] = [M_r q̇⁻; −e J_r q̇⁻]``
    built from Pinocchio's tree (``M``, ``h``, the contact rows ``J`` and drift at ``(G q + b, G q̇)``) and solved
    by NumPy."""
    r, ref, G, b = panda_mimic
    model, data = ref.model, ref.data
    q, qd, tau = validate.random_states(r, 2, seed=19)
    kd, e = 4.0, 0.3
    qdd, lam = r.constrained_forward_dynamics(q, qd, tau, contacts, baumgarte=(0.0, kd))
    vp, imp = r.impulse_dynamics(q, qd, contacts, restitution=e)
    link, kind, frame = contacts[0]
    rf = PIN_FRAMES[frame]
    iv = ref.idx_v
    for s in range(2):
        pq, pv = ref.q(G @ q[s] + b), ref.v(G @ qd[s])
        pin.forwardKinematics(model, data, pq, pv, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, pq)
        pin.computeJointJacobiansTimeVariation(model, data, pq, pv)
        pin.updateFramePlacements(model, data)
        fid = model.getFrameId(link)
        J = swap_rows(pin.getFrameJacobian(model, data, fid, rf))[:, iv] @ G
        if kind == "point":
            J, gamma = J[3:], pin.getFrameClassicalAcceleration(model, data, fid, rf).linear
        else:
            gamma = swap_rows(pin.getFrameJacobianTimeVariation(model, data, fid, rf))[:, iv] @ G @ qd[s]
        M = pin.crba(model, data, pq)
        M = G.T @ (np.triu(M) + np.triu(M, 1).T)[np.ix_(iv, iv)] @ G
        h = G.T @ pin.nonLinearEffects(model, data, pq, pv)[iv]
        m = len(J)
        K = np.block([[M, J.T], [J, np.zeros((m, m))]])
        x = np.linalg.solve(K, np.concatenate([tau[s] - h, -gamma - kd * J @ qd[s]]))
        assert validate.relative_error(qdd[s], x[:8]) <= 1e-9
        assert validate.relative_error(lam[s], -x[8:]) <= 1e-9
        y = np.linalg.solve(K, np.concatenate([M @ qd[s], -e * J @ qd[s]]))
        assert validate.relative_error(vp[s], y[:8]) <= 1e-9
        assert validate.relative_error(imp[s], -y[8:]) <= 1e-9


def test_mimic_task_space_with_a_multiplier_and_an_offset():
    """``q_jb = −2 q_ja + 0.1``: the frame terms are the tree's at ``(G q + b, G q̇, G q̈)``, ``J̇_r = J̇ G`` and the
    time derivative of ``J_r`` along the motion, ``M_r⁻¹ = (Gᵀ M G)⁻¹``, ``Λ = (J_r M_r⁻¹ J_rᵀ + ε 1)⁻¹``."""
    urdf = urdf_with_mimic('<mimic joint="ja" multiplier="-2" offset="0.1"/>')
    r = Robot.from_urdf_string(urdf, mimic=True, backend="generic")
    full = r.full
    G, b = r.G, r.offset
    np.testing.assert_array_equal(G, [[1, 0], [-2, 0], [0, 1]])
    q, qd, qdd = validate.random_states(r, 3, seed=23)
    qf, vf, af = q @ G.T + b, qd @ G.T, qdd @ G.T
    for frame in ("world", "local", "local_world_aligned"):
        np.testing.assert_allclose(r.frame_velocity(q, qd, "c", frame), full.frame_velocity(qf, vf, "c", frame))
        A = r.frame_acceleration(q, qd, qdd, "c", frame, "classical")
        np.testing.assert_allclose(A, full.frame_acceleration(qf, vf, af, "c", frame, "classical"))
        dJ = r.jacobian_derivative(q, qd, "c", frame)
        np.testing.assert_allclose(dJ, full.jacobian_derivative(qf, vf, "c", frame) @ G, atol=1e-14)
        h = 1e-6  # J_r along q + t q̇
        dJ_fd = (r.jacobian(q[0] + h * qd[0], "c", frame) - r.jacobian(q[0] - h * qd[0], "c", frame)) / (2 * h)
        assert np.abs(dJ[0] - dJ_fd).max() <= 1e-7 * max(1.0, np.abs(dJ).max())
    M = G.T @ full.mass_matrix(qf) @ G
    Minv = r.inverse_mass_matrix(q)
    np.testing.assert_allclose(Minv, np.linalg.inv(M), rtol=1e-10)
    Lam = r.operational_space_inertia(q, "c", "local", damping=1e-2)
    Jc = r.jacobian(q, "c", "local")
    np.testing.assert_allclose(Lam, np.linalg.inv(Jc @ Minv @ np.swapaxes(Jc, 1, 2) + 1e-2 * np.eye(6)), rtol=1e-9)


@pytest.mark.parametrize(
    "contacts",
    [[("panda_hand", "frame", "world")], [("panda_rightfinger", "point", "local")]],
    ids=["hand_weld_world", "finger_point_local"],
)
def test_simulate_a_mimic_robot_holding_a_contact(panda_mimic, contacts):
    """``simulate(..., contacts=...)`` on Panda with its mimic finger: the contacts are solved on the tree at
    ``(G q + b, G q̇)`` in the independent coordinates. Two initial states (a velocity projected on the contact by
    the mimic robot's inelastic impact), 100 RK4 steps under gravity: the contact link stays where it started in
    the full tree's configuration (whose mimic finger follows its leader), the drift is small, and ``q̈``, ``λ`` of
    the trajectory are the mimic robot's own ``constrained_forward_dynamics`` at its states."""
    from liescrew.tools.simulate import BAUMGARTE, simulate

    r = panda_mimic[0]
    link, kind, frame = contacts[0]
    rng = np.random.default_rng(29)
    q0 = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8, 0.02]) + rng.uniform(-0.2, 0.2, (2, 8)) * (np.arange(8) < 7)
    v0, _ = r.impulse_dynamics(q0, rng.normal(size=(2, 8)), contacts)
    rows = slice(0, 6) if kind == "frame" else slice(3, 6)
    assert np.abs(np.einsum("bij,bj->bi", r.jacobian(q0, link, frame)[:, rows], v0)).max() <= 1e-12
    traj = simulate(r, q0, v0, 0.1, 1e-3, contacts=contacts, limits="ignore")
    m = 6 if kind == "frame" else 3
    assert traj.q.shape == (101, 2, 8)
    assert traj.contact_forces.shape == traj.constraint_error.shape == (101, 2, m)
    assert np.abs(traj.qd).max() > 1e-2  # the robot moves
    assert traj.drift.max() <= 1e-8
    # the full tree's configuration: the mimic finger follows its leader, the contact link stays put
    full = r.full
    Qf = r.full_q(traj.q)
    f1, f2 = full.joint_names.index("panda_finger_joint1"), full.joint_names.index("panda_finger_joint2")
    np.testing.assert_array_equal(Qf[..., f2], Qf[..., f1])
    assert np.abs(traj.q[..., 7] - traj.q[0, :, 7]).max() > 1e-6  # the fingers move
    H = full.link_pose(Qf, link)
    moved = H - H[0] if kind == "frame" else H[..., :3, 3] - H[0, :, :3, 3]
    assert np.abs(moved).max() <= 1e-8
    if kind == "point":  # a "local" point's error: Rᵀ (p − p_ref), from the tree's pose
        e = np.einsum("...ji,...j->...i", H[..., :3, :3], H[..., :3, 3] - H[0, :, :3, 3])
        np.testing.assert_allclose(traj.constraint_error, e, rtol=0, atol=1e-14)
    # the trajectory's q̈ and λ are the mimic robot's constrained dynamics at its states (held at the start)
    for k in (0, 60):
        for s in range(2):
            ref = H[0, s] if kind == "frame" else H[0, s, :3, 3]
            a, lam = r.constrained_forward_dynamics(
                traj.q[k, s], traj.qd[k, s], traj.tau[k, s], [(link, kind, frame, ref)], baumgarte=BAUMGARTE
            )
            np.testing.assert_allclose(traj.qdd[k, s], a, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(traj.contact_forces[k, s], lam, rtol=1e-9, atol=1e-9)


def test_with_inertia_is_named_like_the_other_copies_and_the_old_name_warns():
    """``with_inertia`` (as ``with_gravity``, ``with_armature`` …) on a robot and on its mimic form; the old name
    ``inertia_with`` still works this release, with a ``DeprecationWarning`` at the caller's line naming the new one."""
    path = robots.find("panda")
    for robot, owner in ((Robot.from_urdf(path), "Robot"), (Robot.from_urdf(path, mimic=True), "MimicRobot")):
        heavier = robot.with_inertia(2.0 * robot.inertia)
        assert type(heavier) is type(robot)
        np.testing.assert_allclose(heavier.inertial_parameters(), 2.0 * robot.inertial_parameters(), rtol=1e-12)
        with pytest.warns(
            DeprecationWarning, match=rf"{owner}\.inertia_with is deprecated .* {owner}\.with_inertia"
        ) as w:
            old = robot.inertia_with(2.0 * robot.inertia)
        assert len(w) == 1 and w[0].filename == __file__
        np.testing.assert_array_equal(old.inertia, heavier.inertia)


def test_the_inverse_mass_matrix_is_one_factorisation(panda_mimic, monkeypatch):
    """``M⁻¹`` is formed one way, the ``Lᵀ D L`` of :func:`liescrew.algorithms.taskspace.minv_factors` (never a
    dense inverse): ``forward_dynamics_derivatives``' ``M⁻¹`` is ``inverse_mass_matrix``'s, on a tree robot and a
    mimic robot (dense ``M_r``), and a coordinate that moves no mass is named alike by both."""
    r = panda_mimic[0]
    tree = Robot.from_urdf(robots.find("panda"), backend="generic")

    def dense(*args, **kw):
        raise AssertionError("np.linalg.inv called: M⁻¹ has one home, taskspace.minv_factors")

    monkeypatch.setattr(np.linalg, "inv", dense)
    inertia = np.array(tree.inertia)
    inertia[-2:] = 0.0  # both fingers: no mass
    for robot in (tree, r):
        q, qd, tau = validate.random_states(robot, 3, seed=2)
        Minv = robot.forward_dynamics_derivatives(q, qd, tau)[2]
        assert np.array_equal(Minv, robot.inverse_mass_matrix(q)), type(robot).__name__
        with pytest.raises(np.linalg.LinAlgError, match=r"joint 'panda_finger_joint\d' moves no mass \(LᵀDL pivot 0 "):
            robot.with_inertia(inertia).inverse_mass_matrix(q)
