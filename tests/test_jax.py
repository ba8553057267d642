"""The JAX backend (liescrew.codegen.jaxgen, liescrew.codegen.jax, Robot(backend="jax")): the generated kernels on jax.numpy.

Every term against the generic NumPy kernels (relative error ``max|jax − generic| / max(1, max|generic|)``):
float64 to 1e-12, float32 to ``F32`` (measured worst ~1e-6; the bound leaves a margin). JAX compiles each kernel
for each shape it sees (XLA: seconds for a few thousand generated lines), so the large kernels are checked on
the small robots and the large robots on their smaller kernels: the 3R arm and random trees (fixed and floating)
every term; UR5 every term but C; Panda M, N, τ; floating Solo-12 M, N, τ, P, K and the group step.
JAX is part of the test extra: a missing JAX is an install error, not a skip.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import liescrew.codegen.jax as ljax
from liescrew import Robot, robots
from liescrew.codegen import compiled, jaxgen
from liescrew.tools.simulate import simulate

F64, F32 = 1e-12, 1e-4


def plain_jit(f, source):
    """jaxgen's ``jit(f, source)`` as plain ``jax.jit`` (no disk cache)."""
    return jax.jit(f)


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@pytest.fixture(autouse=True)
def x64():
    """float64 unless a test says otherwise (the test sets JAX's flag in this scope only)."""
    with jax.enable_x64(True):
        yield


def load(name: str, floating: bool = False) -> Robot:
    return Robot.from_urdf(robots.find(name), floating=floating, backend="generic")


@pytest.fixture(scope="module")
def solo():
    return load("solo12", True)


@pytest.fixture(scope="module")
def tree(random_files):
    return Robot.from_urdf(random_files(4, 3, tree=True), backend="generic")


@pytest.fixture(scope="module")
def floating_tree(random_files):
    """A free base (with its own inertia) and one revolute joint: a floating robot's kernels are large (the base's
    quaternion), and XLA's compile time grows with them."""
    return Robot.from_urdf(
        random_files(1, 2, base_inertial=True, kinds=("revolute",)), floating=True, backend="generic"
    )


@pytest.fixture(scope="module")
def free_body():
    """A free rigid body and no joint (the quadrotor base): the smallest floating robot."""
    return load("quadrotor_base", True)


def state(robot: Robot, shape=(), seed=0):
    rng = np.random.default_rng(seed)
    return (
        robot.random_configuration(rng, shape),
        rng.normal(size=shape + (robot.nv,)),
        rng.normal(size=shape + (robot.nv,)),
    )


ALL = (
    "mass_matrix",
    "coriolis_matrix",
    "gravity_vector",
    "inverse_dynamics",
    "forward_dynamics",
    "kinetic_energy",
    "potential_energy",
    "integrate",
)
ARGS = {"mass_matrix": 1, "gravity_vector": 1, "potential_energy": 1, "coriolis_matrix": 2, "kinetic_energy": 2}


def check_terms(robot: Robot, names, shapes, tol=F64):
    f = ljax.functions(robot)
    for shape in shapes:
        q, v, a = state(robot, shape, seed=len(shape))
        for name in names:
            args = (q, v, a)[: ARGS.get(name, 3)]
            if name == "integrate":
                args = (q, v, 0.01)
            out = getattr(f, name)(*args)
            assert isinstance(out, jax.Array)
            assert out.dtype == (jnp.float64 if tol == F64 else jnp.float32), (name, out.dtype)
            err = rel(out, getattr(robot, name)(*args))
            assert err <= tol, f"{robot.name} {name} {shape}: {err:.2e}"


def test_every_term_small_robots():
    check_terms(load("double_pendulum"), ALL, [(2, 3)])  # two batch axes
    check_terms(load("3r"), ALL, [()])  # one configuration


def test_every_term_random_trees(tree, floating_tree):
    check_terms(tree, ("mass_matrix", "gravity_vector", "inverse_dynamics", "forward_dynamics"), [(3,)])
    check_terms(floating_tree, [n for n in ALL if n != "coriolis_matrix"], [(3,)])


def test_ur5_panda():
    check_terms(load("ur5_robot"), ("mass_matrix", "gravity_vector", "inverse_dynamics", "potential_energy"), [(3,)])
    check_terms(load("panda"), ("mass_matrix", "inverse_dynamics"), [(3,)])


def test_solo12_floating(solo):
    check_terms(solo, ("mass_matrix", "gravity_vector", "inverse_dynamics", "integrate"), [(3,)])


def test_the_armature_is_counted_once(floating_tree):
    """A robot with rotors: every JAX term equals the NumPy methods (the armature is in the generated kernels, so
    adding it again would put it twice on M's diagonal, in τ, q̈ and K); fixed (every term, the derivatives too)
    and floating (the terms it changes: M, τ, q̈, K; its base coordinates have no rotor)."""
    arm3r = load("3r").with_armature([0.4, 0.0, 0.25])
    check_terms(arm3r, ALL, [(2,)])
    f = ljax.functions(arm3r)
    q, v, a = state(arm3r, (2,), seed=5)
    for got, want in zip(f.inverse_dynamics_derivatives(q, v, a), arm3r.inverse_dynamics_derivatives(q, v, a)):
        assert rel(got, want) <= F64
    heavy = floating_tree.with_armature([0.3])
    check_terms(heavy, ("mass_matrix", "inverse_dynamics", "forward_dynamics", "kinetic_energy"), [(2,)])
    q, v, _ = state(heavy, (2,), seed=6)
    dM = np.asarray(ljax.functions(heavy).mass_matrix(q)) - floating_tree.mass_matrix(q)
    np.testing.assert_allclose(dM, np.broadcast_to(np.diag([0.0] * 6 + [0.3]), dM.shape), atol=1e-12)


def test_float32_without_x64():
    with jax.enable_x64(False):
        check_terms(
            load("3r"),
            ("mass_matrix", "gravity_vector", "inverse_dynamics", "forward_dynamics", "potential_energy"),
            [(4,)],
            tol=F32,
        )


# ---------------------------------------------------------------------------------- derivatives
def tangent_jacobians(f, fun, q, x, y):
    """``∂fun/∂q`` along ``q ⊕ δ`` (f.integrate), ``∂fun/∂x``, ``∂fun/∂y`` at one configuration, by one
    jax.jacfwd over the three (one trace and one XLA compile)."""
    nv = x.shape[-1]
    return jax.jacfwd(lambda d, x_, y_: fun(f.integrate(q, d), x_, y_), argnums=(0, 1, 2))(
        jnp.zeros(nv), jnp.asarray(x), jnp.asarray(y)
    )


@pytest.mark.parametrize(
    "term, which", [("ID", "3r"), ("ID", "floating_tree"), ("FD", "double_pendulum"), ("FD", "free_body")]
)
def test_jacfwd_is_the_analytic_derivative(term, which, request):
    """jax.jacfwd of τ (of q̈) along (q ⊕ δ, q̇, q̈) (along (q ⊕ δ, q̇, τ)) equals Robot.inverse_dynamics_derivatives
    and M (Robot.forward_dynamics_derivatives), the analytic recursions."""
    robot = request.getfixturevalue(which) if which in ("floating_tree", "free_body") else load(which)
    f = ljax.functions(robot)
    q, x, y = state(robot, seed=7)
    if term == "ID":
        got = tangent_jacobians(f, f.inverse_dynamics, q, x, y)
        want = (*robot.inverse_dynamics_derivatives(q, x, y), robot.mass_matrix(q))
        gq, gv = f.inverse_dynamics_derivatives(q, x, y)  # the generated derivative kernel itself
        assert rel(gq, want[0]) <= F64 and rel(gv, want[1]) <= F64
    else:
        got = tangent_jacobians(f, f.forward_dynamics, q, x, y)
        want = robot.forward_dynamics_derivatives(q, x, y)
    for g, w in zip(got, want):
        assert rel(g, w) <= 1e-10


def test_grad_of_the_energy_is_the_gravity_vector(floating_tree):
    """jax.grad through the potential kernel equals N (on the tangent), which comes from another kernel."""
    f = ljax.functions(floating_tree)
    q, _, _ = state(floating_tree, seed=2)
    g = jax.grad(lambda d: f.potential_energy(f.integrate(q, d)))(jnp.zeros(floating_tree.nv))
    assert rel(g, floating_tree.gravity_vector(q)) <= 1e-10


# ---------------------------------------------------------------------------------- transformations
def test_jit_vmap_equals_the_batch():
    robot = load("double_pendulum")
    f = ljax.functions(robot)
    q, v, a = state(robot, (6,), seed=3)
    fd = jax.jit(jax.vmap(f.forward_dynamics))(q, v, a)
    M = jax.jit(jax.vmap(f.mass_matrix))(q)
    assert fd.shape == (6, 2) and M.shape == (6, 2, 2)
    assert rel(fd, robot.forward_dynamics(q, v, a)) <= F64 and rel(M, robot.mass_matrix(q)) <= F64


def rk4_rollout(f, q, qd, tau, h, steps):
    """Classical RK4 on (q, q̇) in jax.lax.scan: the stages of liescrew.tools.simulate.integrate (fixed base)."""

    def step(carry, _):
        q, qd = carry
        a1 = f.forward_dynamics(q, qd, tau)
        v2 = qd + 0.5 * h * a1
        a2 = f.forward_dynamics(q + 0.5 * h * qd, v2, tau)
        v3 = qd + 0.5 * h * a2
        a3 = f.forward_dynamics(q + 0.5 * h * v2, v3, tau)
        v4 = qd + h * a3
        a4 = f.forward_dynamics(q + h * v3, v4, tau)
        q = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
        qd = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return (q, qd), q

    return jax.lax.scan(step, (q, qd), None, length=steps)


def test_scan_rk4_rollout_equals_simulate():
    robot = load("double_pendulum")
    f = ljax.functions(robot)
    q0, qd0, tau = state(robot, seed=4)
    (q, qd), Q = jax.jit(rk4_rollout, static_argnums=(0, 4, 5))(f, q0, qd0, tau, 0.01, 100)  # f: hashable
    traj = simulate(robot, q0, qd0, 1.0, 0.01, torque=tau, method="rk4")
    assert Q.shape == (100, 2)
    assert rel(Q, traj.q[1:]) <= 1e-10 and rel(qd, traj.qd[-1]) <= 1e-10


def test_scan_floating_rollout_equals_simulate(floating_tree):
    """Symplectic Euler with the base on SE(3) (f.integrate), as simulate's group step."""
    robot = floating_tree
    f = ljax.functions(robot)
    q0, qd0, tau = state(robot, seed=6)
    h = 0.005

    def step(carry, _):
        q, qd = carry
        qd = qd + h * f.forward_dynamics(q, qd, tau)
        q = f.integrate(q, h * qd)
        return (q, qd), q

    (q, qd), Q = jax.jit(lambda q, qd: jax.lax.scan(step, (q, qd), None, length=100))(q0, qd0)
    traj = simulate(robot, q0, qd0, 100 * h, h, torque=tau, method="symplectic_euler")
    assert rel(Q, traj.q[1:]) <= 1e-10 and rel(qd, traj.qd[-1]) <= 1e-10


def test_gradient_through_a_rollout_matches_central_differences():
    """The final state's gradient w.r.t. the torques (reverse mode through scan) vs differences of simulate
    (symplectic Euler: docs/jax.md differentiates the RK4 rollout)."""
    robot = load("double_pendulum")
    f = ljax.functions(robot)
    q0, qd0, tau = state(robot, seed=5)
    h = 0.01

    def final(tau):
        def step(x, _):
            q, qd = x
            qd = qd + h * f.forward_dynamics(q, qd, tau)
            return (q + h * qd, qd), None

        return jnp.sum(jax.lax.scan(step, (q0, qd0), None, length=20)[0][0])

    g = jax.jit(jax.grad(final))(jnp.asarray(tau))
    e = 1e-6
    fd = [
        (
            simulate(robot, q0, qd0, 0.2, h, torque=tau + e * u, method="symplectic_euler").q[-1].sum()
            - simulate(robot, q0, qd0, 0.2, h, torque=tau - e * u, method="symplectic_euler").q[-1].sum()
        )
        / (2 * e)
        for u in np.eye(2)
    ]
    assert rel(g, fd) <= 1e-6


# ---------------------------------------------------------------------------------- Robot(backend="jax")
def test_robot_backend_jax():
    robot = load("double_pendulum")
    rj = robot.with_backend("jax")
    assert "jax" in compiled.BACKENDS and rj.backend == "jax"
    q, v, a = state(robot, (5,), seed=9)
    for name, args in (
        ("mass_matrix", (q,)),
        ("coriolis_matrix", (q, v)),
        ("gravity_vector", (q,)),
        ("inverse_dynamics", (q, v, a)),
        ("forward_dynamics", (q, v, a)),
    ):
        for xs in (args, tuple(x[0] for x in args), tuple(jnp.asarray(x) for x in args)):
            out = getattr(rj, name)(*xs)
            assert isinstance(out, np.ndarray) and out.dtype == np.float64
            assert rel(out, getattr(robot, name)(*xs)) <= F64, name
    for got, ref in zip(rj.inverse_dynamics_derivatives(q, v, a), robot.inverse_dynamics_derivatives(q, v, a)):
        assert rel(got, ref) <= F64
    k = rj._kernel("rnea")
    assert k.how == "jax" and k.runs_batch(5)
    # the states policy stays outside the compiled function: a NaN row gives a NaN row, the others are exact
    q[2, 1] = np.nan
    out = rj.inverse_dynamics(q, v, a)
    assert np.isnan(out[2]).all() and rel(np.delete(out, 2, 0), np.delete(robot.inverse_dynamics(q, v, a), 2, 0)) <= F64
    with pytest.raises(ValueError, match="one value per joint"):
        rj.mass_matrix(np.zeros(3))


def test_floating_robot_backend_jax_checks_the_quaternion(floating_tree):
    rj = floating_tree.with_backend("jax")
    q, v, a = state(floating_tree, (3,), seed=1)
    assert rel(rj.inverse_dynamics(q, v, a), floating_tree.inverse_dynamics(q, v, a)) <= F64
    q[0, 3:7] *= 1.1  # the state policy: that row is NaN, the others computed; one such configuration, an error
    out = rj.inverse_dynamics(q, v, a)
    assert np.isnan(out[0]).all() and rel(out[1:], floating_tree.inverse_dynamics(q[1:], v[1:], a[1:])) <= F64
    with pytest.raises(ValueError, match="quaternion"):
        rj.inverse_dynamics(q[0], v[0], a[0])


def test_bucketed_batch_sizes():
    assert [jaxgen.bucket(B) for B in (1, 64, 65, 1000)] == [64, 64, 128, 1024]


# ---------------------------------------------------------------------------------- the contract of the code
def test_the_generated_code_reads_only_its_inputs_and_three_functions(floating_tree):
    for name in (*compiled.KERNELS, jaxgen.POTENTIAL):
        code, args, n_out = jaxgen.program(floating_tree, name)
        assert set(code.co_names) <= jaxgen.NAMES and n_out > 0
    # the traced computation is pure array arithmetic: no callback to the host in it
    f = ljax.functions(floating_tree)
    q, v, a = state(floating_tree, seed=0)
    seen: set = set()

    def walk(jaxpr):
        for e in jaxpr.eqns:
            seen.add(e.primitive.name)
            for p in e.params.values():
                if hasattr(p, "jaxpr"):
                    walk(p.jaxpr)

    walk(jax.make_jaxpr(f.forward_dynamics)(q, v, a).jaxpr)
    assert not {p for p in seen if "callback" in p}, seen
    assert {"sin", "cos", "mul", "add", "div"} <= seen


@pytest.mark.parametrize(
    "which,kernel,ops", [("floating_tree", "crba", 20), ("3r", "aba", 150), ("3r", "rnea_derivatives", 200)]
)
def test_stages_compute_what_one_computation_does(which, kernel, ops, request):
    """jaxgen.staged cuts the straight-line code into stages (here of ``ops`` operations: more than five stages
    of a small robot's kernel — each stage is an XLA compile) and gives every output, in order and with the
    folded constants, as one jitted computation of the whole code does."""
    robot = request.getfixturevalue(which) if which == "floating_tree" else load(which)
    code, args, n_out = jaxgen.program(robot, kernel)
    rng = np.random.default_rng(4)
    xs = [jnp.asarray(robot.random_configuration(rng, (5,)).T)] + [
        jnp.asarray(rng.normal(size=(robot.nv, 5))) for _ in args[1:]
    ]
    whole = jax.jit(jaxgen.on_rows(code, jnp))(*xs)
    staged = jaxgen.staged(code, jnp, plain_jit, stage_ops=ops)
    assert staged.stages > 5, staged.stages
    out = staged(*xs)
    assert len(out) == n_out == len(whole)
    assert all(o.shape == (5,) and o.dtype == jnp.float64 for o in out)
    assert rel(jnp.stack(out), jnp.stack(whole)) <= F64
    first = jaxgen.staged(code, jnp, plain_jit, k=3, stage_ops=10**9)  # one stage, the first three outputs
    assert first.stages == 1 and rel(jnp.stack(first(*xs)), jnp.stack(whole[:3])) <= F64


def test_floating_integrate_is_one_definition_on_numpy_and_jax(floating_tree):
    """floating.integrate_on is the group step of both: NumPy's floating.integrate and the JAX functions'
    integrate agree to rounding, from angles of 1e-9 rad (the series) to 3 rad, with a batch of dt, and both equal
    the step computed on the matrices, H_b exp(T̂ dt) by se3.exp (an independent route)."""
    from liescrew.lie import se3
    from liescrew.multibody import floating

    f = ljax.functions(floating_tree)
    rng = np.random.default_rng(5)
    q = floating_tree.random_configuration(rng, (40,))
    v = rng.normal(size=(40, floating_tree.nv)) * np.logspace(-9, 0.5, 40)[:, None]
    dt = rng.uniform(0.1, 1.0, size=(3, 40))
    ours = floating.integrate(q, v, dt)
    assert ours.shape == (3, 40, floating_tree.nq)
    assert rel(f.integrate(jnp.asarray(q), jnp.asarray(v), jnp.asarray(dt)), ours) <= F64
    H = floating.base_pose(q[..., :7]) @ se3.exp(v[..., :6] * dt[..., None])
    assert rel(ours[..., :7], floating.pose_coordinates(H)) <= F64
    assert np.allclose(np.linalg.norm(ours[..., 3:7], axis=-1), 1.0, atol=1e-15) and np.all(ours[..., 3] >= 0.0)


def test_functions_are_cached_per_robot():
    robot = load("double_pendulum")
    assert ljax.functions(robot) is ljax.functions(load("double_pendulum"))
    assert ljax.functions(robot) is not ljax.functions(robot.with_gravity([0, 0, -1.0]))


def test_array_api_strict():
    """The same generated source on a strict Array API namespace (what torch or CuPy would run through
    array-api-compat): M, C, N, τ of the double pendulum, batch first."""
    import array_api_strict as xp

    robot = load("double_pendulum")
    q, v, a = state(robot, (4,), seed=2)
    for name, kernel, args, tail in (
        ("mass_matrix", "crba", (q,), (2, 2)),
        ("gravity_vector", "gravity", (q,), (2,)),
        ("coriolis_matrix", "coriolis", (q, v), (2, 2)),
        ("inverse_dynamics", "rnea", (q, v, a), (2,)),
    ):
        code, _, _ = jaxgen.program(robot, kernel)
        out = jaxgen.on_arrays(code, xp, tail)(*(xp.asarray(x) for x in args))
        assert rel(np.asarray(out), getattr(robot, name)(*args)) <= F64, name


def test_docs_page_runs():
    """docs/jax.md's python blocks run as written (tests/test_readme.py's conventions)."""
    import test_readme

    page = Path(__file__).resolve().parents[1] / "docs" / "jax.md"
    saved = test_readme.README
    try:
        test_readme.README = page
        found = [b for b in test_readme.blocks() if b.lang == "python"]
    finally:
        test_readme.README = saved
    assert found
    for b in found:
        test_readme.run_python(b)


def test_executables_are_cached_on_disk_and_not_traced_again(tmp_path, monkeypatch):
    """jaxcache.jit writes each executable to liescrew's cache; a new wrapper (as in a new process) with the same
    source and signature loads it: the function is not traced again, and the result is the same."""
    from liescrew.codegen import jaxcache

    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    traced = []

    def make():  # a new function object each time, as in a new process (JAX's in-memory caches do not know it)
        def f(x, y):
            traced.append(1)  # runs only while JAX traces f
            return (jnp.sin(x) * y + 1.0, x - y)

        return f

    x, y = jnp.linspace(0.0, 1.0, 7), jnp.linspace(1.0, 2.0, 7)
    first = jaxcache.jit(make(), "test source 1")(x, y)
    assert len(traced) == 1
    assert len(list((tmp_path / jaxcache.FOLDER).glob("*.xla"))) == 1
    again = jaxcache.jit(make(), "test source 1")(x, y)
    assert len(traced) == 1  # loaded, not traced
    assert all(bool(jnp.all(a == b)) for a, b in zip(first, again))
    jaxcache.jit(make(), "test source 2")(x, y)  # another source: another executable
    jaxcache.jit(make(), "test source 1")(x[:3], y[:3])  # another shape: another executable
    assert len(traced) == 3 and len(list((tmp_path / jaxcache.FOLDER).glob("*.xla"))) == 3
    # under a caller's jit the function is traced into the caller's computation (no executable of its own)
    g = jaxcache.jit(make(), "test source 1")
    assert float(jax.jit(lambda x, y: g(x, y)[0].sum())(x, y)) == pytest.approx(float(first[0].sum()), rel=1e-15)
    assert len(traced) == 4


def test_a_damaged_executable_is_discarded_with_a_warning(tmp_path, monkeypatch):
    from liescrew.codegen import jaxcache
    from liescrew.errors import CacheWarning

    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    traced = []

    def make():
        def f(x):
            traced.append(1)
            return (2.0 * x,)

        return f

    x = jnp.arange(4.0)
    jaxcache.jit(make(), "damaged")(x)
    (path,) = (tmp_path / jaxcache.FOLDER).glob("*.xla")
    path.write_bytes(path.read_bytes()[:-10] + b"0123456789")
    with pytest.warns(CacheWarning, match="damaged"):
        out = jaxcache.jit(make(), "damaged")(x)
    assert len(traced) == 2 and bool(jnp.all(out[0] == 2.0 * x))
    assert path.exists()  # compiled again and written again


def test_an_executable_is_served_only_for_its_dtypes(tmp_path, monkeypatch):
    """The cache key holds each input's dtype and JAX's x64 flag: an executable compiled for float64 inputs is not
    served for float32 ones of the same shape (in this process nor from disk), and without x64 — where JAX turns a
    float64 array into float32 — the float32 executable compiled under x64 is not served either."""
    from liescrew.codegen import jaxcache

    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    traced = []

    def make():
        def f(x):
            traced.append(x.dtype)
            return (jnp.sin(x) * 2.0,)

        return f

    x64 = np.linspace(0.0, 1.0, 5)
    g = jaxcache.jit(make(), "dtypes")
    assert g(jnp.asarray(x64))[0].dtype == jnp.float64
    out = g(jnp.asarray(x64, dtype=jnp.float32))[0]  # the same wrapper: its in-memory executables
    assert out.dtype == jnp.float32 and traced == [jnp.float64, jnp.float32]
    out = jaxcache.jit(make(), "dtypes")(jnp.asarray(x64, dtype=jnp.float32))[0]  # a new wrapper: from disk
    assert out.dtype == jnp.float32 and len(traced) == 2  # loaded, not traced
    assert len(list((tmp_path / jaxcache.FOLDER).glob("*.xla"))) == 2
    with jax.enable_x64(False):
        out = jaxcache.jit(make(), "dtypes")(x64)[0]  # a NumPy float64 array: float32 without x64
    assert out.dtype == jnp.float32 and len(traced) == 3
    assert np.allclose(np.asarray(out), 2.0 * np.sin(x64), rtol=1e-6)
    assert len(list((tmp_path / jaxcache.FOLDER).glob("*.xla"))) == 3
