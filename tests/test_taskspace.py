"""Task space against Pinocchio 4.1 (the generic kernels; the generated ones are held to them in
test_taskspace_kernels.py): frame velocities and accelerations (spatial, classical), ``J̇`` and ``J̇ q̇``,
``M⁻¹``, and the operational-space terms ``Λ``, ``J̄``, ``μ``, ``p`` (built from Pinocchio's own ``M``, ``J``,
``J̇``, ``C q̇`` and ``N``), in the three frames, fixed and floating base; central differences on the group as an
independent check of ``J̇`` and the bias."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import on_the_group

from liescrew import Robot, robots
from liescrew.tools import validate

TOL = validate.TOLERANCE
PIN_FRAMES = {"world": pin.WORLD, "local": pin.LOCAL, "local_world_aligned": pin.LOCAL_WORLD_ALIGNED}


def swap(x):
    """Pinocchio's (linear, angular) rows <-> our (angular, linear)."""
    x = np.asarray(x)
    return np.concatenate([x[3:], x[:3]])


def motion(m):
    return np.concatenate([m.angular, m.linear])


CASES = {  # name: (loader, floating)
    "ur5": ("ur5_robot", False),
    "panda": ("panda", False),
    "tree": (None, False),
    "solo12": ("solo12", True),
    "talos": ("talos_full_v2", True),
    "floating_tree": (None, True),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, random_files):
    name, floating = CASES[request.param]
    path = (
        random_files(9, 4242 if floating else 4241, tree=True, base_inertial=floating)
        if name is None
        else robots.find(name)
    )
    # The generic kernels, the definition the generated task code is traced from: here they are held to
    # Pinocchio; the generated kernels are held to them, term by term, single and batch, on Panda and Solo-12
    # (test_taskspace_kernels.py), and run Talos' contacts in test_contacts.py. On the compiled backend this file
    # traced a kernel per link, frame and term (five links, three frames: 35 s of its 36 s, from an empty cache)
    robot = Robot.from_urdf(path, floating=floating, backend="generic")
    return robot, validate.PinocchioModel(robot, path)


def some_links(robot, k=3):
    names = sorted(robot.frames)
    rng = np.random.default_rng(1)
    return list(rng.choice(names, size=min(k, len(names)), replace=False)) + [robot.root, robot.body_names[-1]]


@pytest.mark.parametrize("frame", list(PIN_FRAMES))
def test_frame_kinematics_against_pinocchio(case, frame):
    robot, ref = case
    q, qd, qdd = validate.random_states(robot, 2, seed=5)
    model, data = ref.model, ref.data
    for link in some_links(robot):
        fid = model.getFrameId(link)
        V = robot.frame_velocity(q, qd, link, frame)
        A = robot.frame_acceleration(q, qd, qdd, link, frame)
        Ac = robot.frame_acceleration(q, qd, qdd, link, frame, kind="classical")
        dJ = robot.jacobian_derivative(q, qd, link, frame)
        bias = robot.frame_bias_acceleration(q, qd, link, frame)
        assert V.shape == (2, 6) and dJ.shape == (2, 6, robot.nv)
        for s in range(2):
            pq, pv, pa = ref.q(q[s]), ref.v(qd[s]), ref.v(qdd[s])
            pin.forwardKinematics(model, data, pq, pv, pa)
            pin.updateFramePlacements(model, data)
            rf = PIN_FRAMES[frame]
            assert validate.relative_error(V[s], motion(pin.getFrameVelocity(model, data, fid, rf))) <= TOL
            assert validate.relative_error(A[s], motion(pin.getFrameAcceleration(model, data, fid, rf))) <= TOL
            Acp = motion(pin.getFrameClassicalAcceleration(model, data, fid, rf))
            assert validate.relative_error(Ac[s], Acp) <= TOL, (link, frame)
            pin.computeJointJacobiansTimeVariation(model, data, pq, pv)
            pin.updateFramePlacements(model, data)
            dJp = swap(pin.getFrameJacobianTimeVariation(model, data, fid, rf))[:, ref.idx_v]
            assert validate.relative_error(dJ[s], dJp) <= TOL, (link, frame)
            assert validate.relative_error(bias[s], dJp @ qd[s]) <= TOL, (link, frame)
        np.testing.assert_allclose(np.einsum("bij,bj->bi", dJ, qd), bias, rtol=0, atol=1e-12 * max(1, abs(bias).max()))


@pytest.mark.parametrize("frame", list(PIN_FRAMES))
def test_jacobian_derivative_by_central_differences_on_the_group(case, frame):
    """``J̇ = Σ_k ∂J/∂q_k q̇_k`` along ``q ⊕ t q̇`` (``Robot.integrate``), and the acceleration is the derivative of
    the frame's velocity ``J q̇`` along the motion with ``q̈``."""
    robot, _ = case
    q, qd, qdd = validate.random_states(robot, 1, seed=7)
    q, qd, qdd = q[0], qd[0], qdd[0]
    link = robot.body_names[-1]
    h = 1e-6
    J = lambda t: robot.jacobian(robot.integrate(q, qd * t), link, frame)  # noqa: E731
    dJ_fd = (J(h) - J(-h)) / (2 * h)
    dJ = robot.jacobian_derivative(q, qd, link, frame)
    assert np.abs(dJ - dJ_fd).max() <= 1e-6 * max(1.0, np.abs(dJ).max())
    # d/dt (J q̇) along (q ⊕ t q̇, q̇ + t q̈): J q̈ + J̇ q̇ (the rate of the frame's velocity)
    Jq = lambda t: robot.jacobian(robot.integrate(q, qd * t), link, frame) @ (qd + t * qdd)  # noqa: E731
    rate = (Jq(h) - Jq(-h)) / (2 * h)
    ours = robot.jacobian(q, link, frame) @ qdd + robot.frame_bias_acceleration(q, qd, link, frame)
    assert np.abs(ours - rate).max() <= 1e-6 * max(1.0, np.abs(rate).max())
    kind = "classical" if frame == "local_world_aligned" else "spatial"  # the rate of (ω, ṗ) is classical
    assert np.abs(robot.frame_acceleration(q, qd, qdd, link, frame, kind) - rate).max() <= 1e-6 * max(
        1, abs(rate).max()
    )


def test_on_the_group_helper_agrees_for_the_jacobian(case):
    """The column-wise group derivative ``∂J/∂δ_k`` contracted with ``q̇`` is ``J̇`` (every column on its own)."""
    robot, _ = case
    q, qd, _ = validate.random_states(robot, 1, seed=9)
    link = robot.body_names[len(robot.body_names) // 2]
    dJdq = on_the_group(robot, lambda x: robot.jacobian(x, link, "world"), q[0])  # (6, nv, nv)
    # along q ⊕ t q̇ the group increment is q̇ itself (left-invariant on a free base: ∂/∂δ at δ = t q̇, t → 0)
    assert np.abs(dJdq @ qd[0] - robot.jacobian_derivative(q[0], qd[0], link, "world")).max() <= 1e-6 * max(
        1.0, np.abs(dJdq).max()
    )


def test_inverse_mass_matrix_against_pinocchio(case):
    robot, ref = case
    q, _, _ = validate.random_states(robot, 3, seed=2)
    Minv = robot.inverse_mass_matrix(q)
    assert Minv.shape == (3, robot.nv, robot.nv)
    for s in range(3):
        P = pin.computeMinverse(ref.model, ref.data, ref.q(q[s]))
        P = np.triu(P) + np.triu(P, 1).T  # upper triangle only
        iv = ref.idx_v
        assert validate.relative_error(Minv[s], P[np.ix_(iv, iv)]) <= TOL
    np.testing.assert_allclose(Minv @ robot.mass_matrix(q), np.broadcast_to(np.eye(robot.nv), Minv.shape), atol=1e-8)


@pytest.mark.parametrize("frame", list(PIN_FRAMES))
def test_operational_space_terms_from_pinocchio(case, frame):
    """Λ, J̄, μ, p for one link and for two stacked links, from Pinocchio's M, J, J̇, nonLinearEffects and
    generalized gravity (inverted here with NumPy: no Pinocchio function needed)."""
    robot, ref = case
    model, data = ref.model, ref.data
    q, qd, _ = validate.random_states(robot, 2, seed=3)
    depth = [len(robot.ancestors[i]) for i in range(robot.dof)]
    first = int(np.argmax(depth))
    # the second task link: the deepest of another branch (none of the first one's joints moves it)
    other = [i for i in range(robot.dof) if not (robot.ancestor[:, i] & robot.ancestor[:, first]).any()]
    names = [robot.body_names[first]] + ([robot.body_names[max(other, key=lambda i: depth[i])]] if other else [])
    for links in ([names[0]], names):
        # a task the robot cannot move in every direction (J M⁻¹ Jᵀ singular, seen on Pinocchio's side): damped
        Jp = np.concatenate([pin.computeFrameJacobian(model, data, ref.q(q[0]), model.getFrameId(k)) for k in links])
        eps = 0.0 if np.linalg.matrix_rank(Jp, tol=1e-8) == len(Jp) else 1e-3
        Lam = robot.operational_space_inertia(q, links, frame, damping=eps)
        Jbar = robot.dynamically_consistent_inverse(q, links, frame, damping=eps)
        mu = robot.operational_space_bias(q, qd, links, frame, damping=eps)
        p = robot.operational_space_gravity(q, links, frame, damping=eps)
        for s in range(2):
            pq, pv = ref.q(q[s]), ref.v(qd[s])
            M = pin.crba(model, data, pq)
            M = np.triu(M) + np.triu(M, 1).T
            pin.computeJointJacobians(model, data, pq)
            pin.computeJointJacobiansTimeVariation(model, data, pq, pv)
            pin.updateFramePlacements(model, data)
            J = np.concatenate(
                [pin.getFrameJacobian(model, data, model.getFrameId(k), PIN_FRAMES[frame]) for k in links]
            )
            dJ = np.concatenate(
                [pin.getFrameJacobianTimeVariation(model, data, model.getFrameId(k), PIN_FRAMES[frame]) for k in links]
            )
            Minv = np.linalg.inv(M)
            Lp = np.linalg.inv(J @ Minv @ J.T + eps * np.eye(len(J)))
            Jbp = Minv @ J.T @ Lp
            N = pin.computeGeneralizedGravity(model, data, pq)
            Cv = pin.nonLinearEffects(model, data, pq, pv) - N
            mup = Jbp.T @ Cv - Lp @ dJ @ pv
            pp = Jbp.T @ N
            perm = np.concatenate([np.r_[6 * k + 3 : 6 * k + 6, 6 * k : 6 * k + 3] for k in range(len(links))])
            assert validate.relative_error(Lam[s], Lp[np.ix_(perm, perm)]) <= TOL, (links, frame)
            assert validate.relative_error(Jbar[s], Jbp[np.ix_(ref.idx_v, perm)]) <= TOL
            assert validate.relative_error(mu[s], mup[perm]) <= TOL
            assert validate.relative_error(p[s], pp[perm]) <= TOL


def test_operational_space_singular_task_and_its_damping():
    """A 3R planar arm cannot move its tool in 6 dimensions: Λ of the full frame is refused, named; damping
    gives (J M⁻¹ Jᵀ + ε 1)⁻¹ exactly."""
    robot = Robot.from_urdf(robots.find("3r"))
    q = np.array([0.3, -0.4, 0.8])
    with pytest.raises(np.linalg.LinAlgError, match=r"singular at configuration 0.*damping"):
        robot.operational_space_inertia(q, "tool")
    eps = 1e-3
    Lam = robot.operational_space_inertia(q, "tool", damping=eps)
    J = robot.jacobian(q, "tool")
    G = J @ np.linalg.inv(robot.mass_matrix(q)) @ J.T
    np.testing.assert_allclose(Lam, np.linalg.inv(G + eps * np.eye(6)), rtol=1e-9)
    for bad in (-1.0, np.nan):
        with pytest.raises(ValueError, match="damping"):
            robot.operational_space_inertia(q, "tool", damping=bad)


def test_leading_batch_axes_and_bad_input(arm3r):
    q = np.zeros((2, 3, 3))
    assert arm3r.frame_velocity(q, q, "tool").shape == (2, 3, 6)
    assert arm3r.jacobian_derivative(q, q, "tool", "local").shape == (2, 3, 6, 3)
    assert arm3r.inverse_mass_matrix(q).shape == (2, 3, 3, 3)
    assert arm3r.operational_space_inertia(q[0], ["tool", "link2"], "local", damping=1e-6).shape == (3, 12, 12)
    with pytest.raises(ValueError, match="frame must be one of.*'local'"):
        arm3r.frame_velocity(q, q, "tool", "locall")
    with pytest.raises(ValueError, match="kind must be one of"):
        arm3r.frame_acceleration(q, q, q, "tool", kind="ordinary")
    with pytest.raises(ValueError, match="no link named 'tol'"):
        arm3r.jacobian_derivative(q, q, "tol")
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 3\)"):
        arm3r.frame_velocity(q, np.zeros(4), "tool")


def test_operational_space_control_step_tracks_the_commanded_acceleration():
    """τ = Jᵀ (Λ ẍ* + μ + p) gives exactly ẍ* (Panda, hand frame, 6-D): forward dynamics of that τ."""
    robot = Robot.from_urdf(robots.find("panda"))
    rng = np.random.default_rng(4)
    q, qd = validate.random_states(robot, 4, seed=11)[:2]
    link, frame = "panda_hand", "local_world_aligned"
    xdd = rng.normal(size=(4, 6))
    J = robot.jacobian(q, link, frame)
    F = np.einsum("bij,bj->bi", robot.operational_space_inertia(q, link, frame), xdd)
    F += robot.operational_space_bias(q, qd, link, frame) + robot.operational_space_gravity(q, link, frame)
    tau = np.einsum("bji,bj->bi", J, F)
    qdd = robot.forward_dynamics(q, qd, tau)
    got = np.einsum("bij,bj->bi", J, qdd) + robot.frame_bias_acceleration(q, qd, link, frame)
    assert np.abs(got - xdd).max() <= 1e-8


# ------------------------------------------------------------------------------ the docs' examples run as written
DOCS = ["taskspace.md", "contacts.md"]


def doc_blocks():
    from pathlib import Path

    from test_readme import Block

    out = []
    for name in DOCS:
        lines = (Path(__file__).resolve().parents[1] / "docs" / name).read_text().splitlines()
        i = 0
        while i < len(lines):
            if lines[i].strip() == "```python":
                j = i + 1
                while not lines[j].startswith("```"):
                    j += 1
                out.append(
                    pytest.param(Block("python", "\n".join(lines[i + 1 : j]), i + 1, None), id=f"{name}@L{i + 1}")
                )
                i = j
            i += 1
    return out


@pytest.mark.parametrize("block", doc_blocks())
def test_docs_block(block):
    """Each ```python block of docs/taskspace.md and docs/contacts.md runs, and its ``# -> value`` and
    ``# (shape)`` comments are checked (tests/test_readme.py's conventions and checker)."""
    from test_readme import run_python

    assert "# ->" in block.text or "# (" in block.text  # every example shows something that is checked
    run_python(block)


# ------------------------------------------------------------------------------ edges of the batch (issue 30)
FRAME_TERMS = {  # name: (call, shape of one configuration's output)
    "frame_velocity": (lambda r, q: r.frame_velocity(q, q, "tool"), (6,)),
    "frame_acceleration": (lambda r, q: r.frame_acceleration(q, q, q, "tool", "local", "classical"), (6,)),
    "jacobian_derivative": (lambda r, q: r.jacobian_derivative(q, q, "tool", "local_world_aligned"), (6, 3)),
    "frame_bias_acceleration": (lambda r, q: r.frame_bias_acceleration(q, q, "tool"), (6,)),
}


@pytest.mark.parametrize("term", list(FRAME_TERMS))
@pytest.mark.parametrize("lead", [(0,), (2, 0), (0, 3)])
def test_an_empty_batch_gives_empty_frame_terms(term, lead):
    """B = 0 (any leading axis of length 0): an empty array of the right shape, as every other method returns."""
    robot = Robot.from_urdf(robots.find("3r"), backend="generic")
    call, tail = FRAME_TERMS[term]
    out = call(robot, np.zeros(lead + (3,)))
    assert out.shape == lead + tail and out.dtype == float


def test_a_singular_configuration_is_named_by_its_index_in_the_whole_batch(monkeypatch):
    """UR5's tool frame (6-D) is singular with the elbow straight: one such configuration among regular ones is
    named by its index in the batch the caller gave, in a batch run in chunks (here of 4) and through the
    eigen-decomposition that takes the chunk's doubtful configurations again; on leading axes, by ``(i, j)``."""
    from liescrew.algorithms.taskspace import TaskSpaceMethods

    robot = Robot.from_urdf(robots.find("ur5_robot"), backend="generic")
    q = validate.random_states(robot, 12, seed=31)[0]
    q[:, 2] = 0.7  # the elbow bent: regular
    q[9, 2] = 0.0  # straight: the tool cannot move along the arm
    monkeypatch.setattr(TaskSpaceMethods, "_task_chunk", lambda self, kind=None, spec=None: 4)
    with pytest.raises(np.linalg.LinAlgError, match=r"singular at configuration 9 of the batch"):
        robot.operational_space_inertia(q, "tool0")
    with pytest.raises(np.linalg.LinAlgError, match=r"singular at configuration \(2, 1\) of the batch"):
        robot.operational_space_inertia(q.reshape(3, 4, 6), "tool0")
    assert robot.operational_space_inertia(q, "tool0", damping=1e-6).shape == (12, 6, 6)


def test_a_massless_last_body_is_named_not_its_ancestors():
    """``M = Lᵀ D L`` runs from the leaves: a body that moves no mass makes its own pivot 0 and its ancestors'
    NaN; the joint named is the one that moves no mass, with its pivot (as forward_dynamics names it)."""
    base = Robot.from_urdf(robots.find("3r"), backend="generic")
    inertia = np.array(base.inertia)
    inertia[-1] = 0.0
    robot = base.with_inertia(inertia)
    last = robot.joint_names[-1]
    with pytest.raises(np.linalg.LinAlgError, match=rf"joint '{last}' moves no mass"):
        robot.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(3))
    for q in (np.zeros(3), np.zeros((5, 3))):
        with pytest.raises(
            np.linalg.LinAlgError,
            match=rf"configuration 0 of the batch: joint '{last}' moves no "
            r"mass \(LᵀDL pivot 0 ",
        ):
            robot.inverse_mass_matrix(q)


def test_every_factorisation_of_m_names_the_same_joint():
    """Two bodies that move no mass, the elbow's and the tip's: every solve and inverse of ``M`` (ABA, the
    Lagrangian terms' ``Lᵀ D L``, ``inverse_mass_matrix``, the derivatives' ``M⁻¹``) names the deepest joint, the
    tip's, whose pivot the elbow's inherits, never the elbow's (a factorisation from the root would)."""
    base = Robot.from_urdf(robots.find("3r"), backend="generic")
    inertia = np.array(base.inertia)
    inertia[1:] = 0.0
    robot = base.with_inertia(inertia)
    z = np.zeros((2, 3))
    calls = {
        "recursive": lambda: robot.forward_dynamics(z, z, z),
        "lagrange": lambda: robot.forward_dynamics(z, z, z, method="lagrange"),
        "inverse": lambda: robot.inverse_mass_matrix(z),
        "derivatives": lambda: robot.forward_dynamics_derivatives(z, z, z),
    }
    for what, call in calls.items():
        with pytest.raises(np.linalg.LinAlgError, match=rf"joint '{robot.joint_names[-1]}' moves no mass") as e:
            call()
        assert str(e.value).startswith("M(q) is singular at configuration 0 of the batch"), what


@pytest.mark.parametrize("eps", [1e-11, 1e-12])
def test_a_tiny_damping_is_still_the_damped_inverse(eps):
    """``damping = ε > 0`` is ``(J M⁻¹ Jᵀ + ε 1)⁻¹`` for every ε, never the pseudo-inverse: the 3R arm's 6-D task
    has three directions it cannot move, where Λ is ``1/ε`` (the pseudo-inverse has 0 there)."""
    robot = Robot.from_urdf(robots.find("3r"), backend="generic")
    q = np.array([0.3, -0.4, 0.8])
    Lam = robot.operational_space_inertia(q, "tool", damping=eps)
    J = robot.jacobian(q, "tool")
    G = J @ np.linalg.inv(robot.mass_matrix(q)) @ J.T
    assert abs(np.linalg.eigvalsh(Lam).max() * eps - 1.0) <= 1e-2
    assert np.abs((G + eps * np.eye(6)) @ Lam - np.eye(6)).max() <= 1e-2  # rounding of G times 1/ε
    batch = robot.operational_space_inertia(np.stack([q, q]), "tool", damping=eps)
    np.testing.assert_allclose(batch, np.stack([Lam, Lam]), rtol=1e-9)
