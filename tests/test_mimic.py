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
