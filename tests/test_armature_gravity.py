"""Rotor inertia (armature) and a user's gravity, each against Pinocchio given its own independent input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from liescrew import Robot, robots
from liescrew.tools import validate

TOL = validate.TOLERANCE


def pinocchio_terms(path, names, q, qd, qdd, armature=None, gravity=(0.0, 0.0, -9.81)):
    """M, N, τ, q̈(τ) straight from Pinocchio, set up here without any liescrew model."""
    model = pin.buildModelFromUrdf(str(path))
    model.gravity.linear = np.asarray(gravity, dtype=float)
    iv = np.array([model.joints[model.getJointId(n)].idx_v for n in names])
    iq = [model.joints[model.getJointId(n)].idx_q for n in names]
    cont = [model.joints[model.getJointId(n)].nq == 2 for n in names]
    if armature is not None:
        model.armature[iv] = armature
    data = model.createData()
    out = []
    for s in range(len(q)):
        pq = np.zeros(model.nq)
        for k, (i, c) in enumerate(zip(iq, cont)):
            if c:
                pq[i], pq[i + 1] = np.cos(q[s, k]), np.sin(q[s, k])
            else:
                pq[i] = q[s, k]
        v, a = np.zeros(model.nv), np.zeros(model.nv)
        v[iv], a[iv] = qd[s], qdd[s]
        M = pin.crba(model, data, pq).copy()
        M = np.triu(M) + np.triu(M, 1).T
        tau = pin.rnea(model, data, pq, v, a).copy()
        N = pin.computeGeneralizedGravity(model, data, pq).copy()
        qdd_back = pin.aba(model, data, pq, v, tau).copy()
        out.append((M[np.ix_(iv, iv)], N[iv], tau[iv], qdd_back[iv]))
    return [np.array(x) for x in zip(*out)]


@pytest.mark.parametrize("name", ["ur5_robot", "panda", "kinova"])
def test_armature_against_pinocchio(name):
    path = robots.find(name)
    base = Robot.from_urdf(path)
    rng = np.random.default_rng(4)
    arm = rng.uniform(0.01, 0.5, base.dof)
    r = base.with_armature(arm)
    q, qd, qdd = validate.random_states(r, 4, seed=5)
    M, N, tau, qdd_pin = pinocchio_terms(path, r.joint_names, q, qd, qdd, armature=arm)
    assert validate.relative_error(r.mass_matrix(q), M) <= TOL
    assert validate.relative_error(r.mass_matrix(q, method="lagrange"), M) <= TOL
    for method in ("recursive", "lagrange"):
        assert validate.relative_error(r.inverse_dynamics(q, qd, qdd, method=method), tau) <= TOL
        assert validate.relative_error(r.forward_dynamics(q, qd, tau, method=method), qdd_pin) <= 1e-8
    assert validate.relative_error(base.inverse_dynamics(q, qd, qdd), tau) > 1e-3  # the armature matters here
    np.testing.assert_allclose(r.gravity_vector(q), N, atol=1e-9)  # N does not change


def test_with_armature_by_name_and_checks(arm3r):
    r = arm3r.with_armature({"joint2": 0.1})
    assert r.armature.tolist() == [0.0, 0.1, 0.0] and not arm3r.has_armature and r.has_armature
    q = np.array([0.2, -0.4, 0.9])
    np.testing.assert_allclose(r.mass_matrix(q) - arm3r.mass_matrix(q), np.diag([0, 0.1, 0]), atol=1e-15)
    with pytest.raises(ValueError, match="armature.*≥ 0"):
        arm3r.with_armature({"joint2": -1.0})
    with pytest.raises(ValueError, match="did you mean 'joint2'"):
        arm3r.with_armature({"joint_2": 1.0})
    with pytest.raises(ValueError, match=r"armature must have shape \(3,\)"):
        arm3r.with_armature([1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        arm3r.with_armature([0.0, np.nan, 0.0])
    with pytest.raises(ValueError):
        r.armature[0] = 1.0  # read-only


def test_simulation_uses_the_armature(arm3r):
    from liescrew.tools.simulate import simulate

    q0, qd0 = np.array([0.0, 0.5, -0.3]), np.zeros(3)
    a = simulate(arm3r, q0, qd0, 0.2, 1e-3)
    b = simulate(arm3r.with_armature([0.5, 0.5, 0.5]), q0, qd0, 0.2, 1e-3)
    assert np.abs(a.q[-1] - b.q[-1]).max() > 1e-3  # heavier rotors move less under the same gravity
    E = b.energy
    assert np.abs(E - E[0]).max() / max(1.0, abs(E[0])) < 1e-8  # and the energy with K = ½ q̇ᵀ(M + A)q̇ is kept


@pytest.mark.parametrize("g", [(1.0, 2.0, -3.0), (0.0, 0.0, 0.0), (0.0, -9.81, 0.0)])
def test_from_urdf_gravity_against_pinocchio_with_its_own_gravity(g):
    # Pinocchio is given g directly, not the robot's gravity: a from_urdf that ignored g fails here
    path = robots.find("ur5_robot")
    r = Robot.from_urdf(path, gravity=g)
    np.testing.assert_array_equal(r.gravity, g)
    q, qd, qdd = validate.random_states(r, 3, seed=9)
    M, N, tau, _ = pinocchio_terms(path, r.joint_names, q, qd, qdd, gravity=g)
    assert validate.relative_error(r.gravity_vector(q), N) <= TOL
    assert validate.relative_error(r.inverse_dynamics(q, qd, qdd), tau) <= TOL
    assert validate.relative_error(Robot.from_urdf(path).with_gravity(g).gravity_vector(q), N) <= TOL
    rep = validate.compare(path, samples=2, gravity=g, methods=("recursive",))
    assert rep.passed and rep.errors["N"] <= TOL


@pytest.mark.parametrize("backend", ["generic", "compiled", "numba"])
def test_forward_dynamics_with_armature_is_aba_on_every_backend(backend, monkeypatch):
    """The armature is part of ABA's pivots (as Pinocchio's): forward dynamics stays ABA, single and batched,
    with the single-call shortcut, and equals Pinocchio's ``aba`` with ``model.armature`` set."""
    from liescrew.algorithms import taskspace
    from liescrew.api import _kernels
    from liescrew.codegen import compiled

    # numba compiles 0.2-1 ms per generated line: it takes the 3R arm, with the armature test_compiled.py compiles too
    path = robots.find("3r" if backend == "numba" else "ur5_robot")
    arm = np.array([0.1, 0.2, 0.3]) if backend == "numba" else np.random.default_rng(7).uniform(0.01, 0.5, 6)
    r = Robot.from_urdf(path, backend=backend).with_armature(arm)
    q, qd, qdd = validate.random_states(r, 3, seed=8)
    M, N, tau, qdd_pin = pinocchio_terms(path, r.joint_names, q, qd, qdd, armature=arm)
    calls = []
    aba = compiled.KERNELS["aba"]
    monkeypatch.setitem(compiled.KERNELS, "aba", (lambda *a: calls.append(1) or aba[0](*a), aba[1]))

    def no_cholesky(*a):
        raise AssertionError("forward dynamics with an armature left ABA for the Lagrangian terms' Lᵀ D L solve")

    monkeypatch.setattr(taskspace, "mass_solve", no_cholesky)
    assert (
        validate.relative_error(r.forward_dynamics(q, qd, tau), qdd_pin) <= 1e-9
    )  # batched: ABA, generic or generated
    assert calls or backend != "generic"  # the generic path ran ABA itself
    calls.clear()
    for s in range(3):
        assert validate.relative_error(r.forward_dynamics(q[s], qd[s], tau[s]), qdd_pin[s]) <= 1e-9
    if backend != "generic":
        compiled.wait_for_numba(r)  # the default robot may serve its first calls while numba compiles
        assert r._kernel("aba") is not None and r._fast("aba") is not _kernels.declines  # the generated ABA
        assert r._compiled.fast["aba"](q[0], qd[0], tau[0]) is not None  # and its shortcut answers
        assert not calls  # single calls ran the generated code, not the generic kernel


# ------------------------------------------------------------------ every term with armature, fixed and floating
@pytest.fixture(scope="module", params=["fixed", "floating"])
def rotor_robot(request, random_files):
    """A random tree (revolute, continuous, prismatic, fixed joints) with a rotor on every second joint, fixed and
    floating; the armature array is handed to Pinocchio by the test itself (not read back from the robot)."""
    path = random_files(5, 1207, tree=True, base_inertial=True)
    r = Robot.from_urdf(path, floating=request.param == "floating")
    arm = np.where(np.arange(r.dof) % 2 == 0, np.random.default_rng(3).uniform(0.05, 0.5, r.dof), 0.0)
    return r, r.with_armature(arm), arm


def test_every_term_with_armature_against_pinocchio(rotor_robot):
    """M, C, N, τ, q̈, K, P, both derivatives and the regressor of a robot with rotors, against Pinocchio with
    ``model.armature`` set on the joints only (a floating base's six coordinates have none)."""
    plain, r, arm = rotor_robot
    ref = validate.PinocchioModel(plain)  # the robot without armature: Pinocchio gets ours from the test alone
    ref.model.armature[:] = 0.0
    ref.model.armature[ref.idx_v[r.nv - r.dof :]] = arm
    ref.data = ref.model.createData()
    pin, iv = ref.pin, ref.idx_v
    q, qd, qdd = validate.random_states(r, 3, seed=12)
    tau = r.inverse_dynamics(q, qd, qdd)
    dq, dv = r.inverse_dynamics_derivatives(q, qd, qdd)
    ddq, ddv, Minv = r.forward_dynamics_derivatives(q, qd, tau)
    Y, pi = r.regressor(q, qd, qdd), r.inertial_parameters()
    assert pi.shape == (10 * len(r.parameter_bodies) + int(np.count_nonzero(arm)),)
    np.testing.assert_array_equal(pi[10 * len(r.parameter_bodies) :], arm[arm > 0])  # the rotors, joint order
    for s in range(len(q)):
        want = ref.terms(q[s], qd[s], qdd[s], tau[s])
        for method in ("recursive", "lagrange"):
            assert validate.relative_error(r.mass_matrix(q[s], method=method), want["M"]) <= TOL, method
            assert validate.relative_error(r.inverse_dynamics(q[s], qd[s], qdd[s], method=method), want["tau"]) <= TOL
            assert validate.relative_error(r.forward_dynamics(q[s], qd[s], tau[s], method=method), qdd[s]) <= 1e-8
        assert validate.relative_error(r.coriolis_matrix(q[s], qd[s]), want["C"]) <= TOL
        assert validate.relative_error(r.gravity_vector(q[s]), want["N"]) <= TOL
        # Pinocchio's computeKineticEnergy sums the links' energies (no rotors): K = ½ q̇ᵀ M q̇ with its M
        assert validate.relative_error(r.kinetic_energy(q[s], qd[s]), 0.5 * qd[s] @ want["M"] @ qd[s]) <= TOL
        assert validate.relative_error(r.potential_energy(q[s]), want["P"]) <= TOL
        assert validate.relative_error(Y[s] @ pi, want["tau"]) <= TOL  # τ = Y π with the rotors' columns
        pin.computeRNEADerivatives(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s]))
        assert validate.relative_error(dq[s], ref.data.dtau_dq[np.ix_(iv, iv)]) <= TOL
        assert validate.relative_error(dv[s], ref.data.dtau_dv[np.ix_(iv, iv)]) <= TOL
        pin.computeABADerivatives(ref.model, ref.data, ref.q(q[s]), ref.v(qd[s]), ref.v(tau[s]))
        Mp = np.triu(ref.data.Minv)
        Mp = (Mp + np.triu(Mp, 1).T)[np.ix_(iv, iv)]
        tol = max(1e-9, r.nv * np.linalg.cond(Mp) * np.finfo(float).eps)
        assert validate.relative_error(Minv[s], Mp) <= tol
        assert validate.relative_error(ddq[s], ref.data.ddq_dq[np.ix_(iv, iv)]) <= tol
        assert validate.relative_error(ddv[s], ref.data.ddq_dv[np.ix_(iv, iv)]) <= tol
    # the rotors change M's joint diagonal only: a floating base's 6x6 block and every off-diagonal entry stay
    dM = r.mass_matrix(q) - plain.mass_matrix(q)
    np.testing.assert_allclose(dM, np.broadcast_to(np.diag(r._armature_v), dM.shape), atol=1e-12)
    if r.floating:
        assert np.abs(dM[:, :6, :]).max() <= 1e-12 and np.abs(dM[:, :, :6]).max() <= 1e-12


def test_the_regressor_of_a_rotor_is_its_joint_acceleration(rotor_robot):
    """One column per joint with armature: ``q̈_j`` on joint ``j``'s row, nothing on another row (a floating base's
    rows included); ``with_inertial_parameters`` reads the rotors back (and refuses a negative one by name)."""
    plain, r, arm = rotor_robot
    q, qd, qdd = validate.random_states(r, 4, seed=13)
    Y, Y0 = r.regressor(q, qd, qdd), plain.regressor(q, qd, qdd)
    p0, joints = Y0.shape[-1], np.flatnonzero(arm)
    assert Y.shape == Y0.shape[:-1] + (p0 + len(joints),)
    np.testing.assert_array_equal(Y[..., :p0], Y0)
    o = r.nv - r.dof
    want = np.zeros(Y.shape[:-1] + (len(joints),))
    for c, j in enumerate(joints):
        want[:, o + j, c] = qdd[:, o + j]
    np.testing.assert_array_equal(Y[..., p0:], want)
    pi = r.inertial_parameters(friction=True)
    new = pi.copy()
    new[p0 : p0 + len(joints)] *= 2.0
    np.testing.assert_allclose(r.with_inertial_parameters(new).armature, 2.0 * arm)
    new[p0] = -1.0
    with pytest.raises(ValueError, match=rf"armature\['{r.joint_names[joints[0]]}'\] must be ≥ 0"):
        r.with_inertial_parameters(new)
    with pytest.raises(ValueError, match=r"then the armature of"):
        r.with_inertial_parameters(pi[: p0 - 10])
