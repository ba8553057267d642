"""The task-space and contact terms on the generated kernels: traced once per robot and key (link and frame, stacked
task, contact set) from the functions the generic path runs, they agree with it on every backend, single call and
batch, and their checks (a singular task, redundant contacts, a singular M) still decide as on the generic path.
Tests whose name says numba compile (slow, on the 3R arm)."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.codegen import compiled

FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
LWA = "local_world_aligned"
CASES = {
    "panda": (False, "panda_hand", [("panda_hand", "frame", "local")]),
    "solo12": (True, "FL_FOOT", [(f, "point", "local") for f in FEET]),
}
B = 600  # at least compiled.ROWS_MIN_CHUNK: the batch runs the generated rows


def rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def terms(link, contacts):
    """Every task term as f(robot, q, qd, qdd) -> array, with the kernel kind it is served by."""
    return {
        "velocity world": lambda r, q, v, a: r.frame_velocity(q, v, link, "world"),
        "acceleration local classical": lambda r, q, v, a: r.frame_acceleration(q, v, a, link, "local", "classical"),
        "acceleration aligned spatial": lambda r, q, v, a: r.frame_acceleration(q, v, a, link, LWA),
        "J̇ local": lambda r, q, v, a: r.jacobian_derivative(q, v, link, "local"),
        "J̇ q̇ aligned": lambda r, q, v, a: r.frame_bias_acceleration(q, v, link, LWA),
        "J̇ q̇ world": lambda r, q, v, a: r.frame_bias_acceleration(q, v, link, "world"),
        "Λ": lambda r, q, v, a: r.operational_space_inertia(q, link, LWA),
        "Λ damped": lambda r, q, v, a: r.operational_space_inertia(q, link, "local", damping=1e-3),
        "J̄": lambda r, q, v, a: r.dynamically_consistent_inverse(q, link, "world"),
        "μ": lambda r, q, v, a: r.operational_space_bias(q, v, link, LWA),
        "p": lambda r, q, v, a: r.operational_space_gravity(q, link, LWA),
        "constrained FD": lambda r, q, v, a: np.concatenate(r.constrained_forward_dynamics(q, v, a, contacts), -1),
        "constrained FD, kd": lambda r, q, v, a: np.concatenate(
            r.constrained_forward_dynamics(q, v, a, contacts, baumgarte=(0.0, 20.0)), -1
        ),
        "impulse": lambda r, q, v, a: np.concatenate(r.impulse_dynamics(q, v, contacts, 0.5), -1),
    }


@pytest.fixture(scope="module", params=list(CASES))
def pair(request):
    floating, link, contacts = CASES[request.param]
    path = robots.find(request.param)
    g = Robot.from_urdf(path, floating=floating, backend="generic")
    c = Robot.from_urdf(path, floating=floating, backend="compiled")
    rng = np.random.default_rng(3)
    q = np.stack([g.random_configuration(int(s)) for s in rng.integers(0, 10**6, B)])
    v, a = rng.normal(size=(B, g.nv)), rng.normal(size=(B, g.nv))
    return g, c, link, contacts, (q, v, a)


def test_every_term_agrees_between_generic_and_compiled_single_and_batch(pair):
    g, c, link, contacts, (q, v, a) = pair
    for what, f in terms(link, contacts).items():
        ref = f(g, q, v, a)
        assert rel(f(c, q, v, a), ref) <= 1e-9, what  # the generated rows, B = 600
        for k in (0, 1):
            assert rel(f(c, q[k], v[k], a[k]), ref[k]) <= 1e-9, what  # the single call


def test_the_terms_are_served_by_generated_kernels_keyed_by_link_and_contacts(pair):
    g, c, link, contacts, (q, v, a) = pair
    c.frame_bias_acceleration(q[0], v[0], link, LWA)
    c.operational_space_inertia(q[0], link, LWA)
    c.constrained_forward_dynamics(q[0], v[0], a[0], contacts)
    served = {n: k for (n, backend), k in c._compiled._kernels.items() if n in compiled.TASK_SPECS and k is not None}
    kinds = {compiled.TASK_SPECS[n][0] for n in served}
    assert {"link", "operational", "constrained"} <= kinds
    for n, k in served.items():
        assert k.how == "python" and k.path is not None and k.path.is_file()
        assert k.path.parent == compiled.robot_folder(c) and k.path.stem == n  # the robot's folder, by key
    # another link, another frame: another kernel; the same key: the same one
    other = c.body_names[0]
    assert (
        compiled.task_name("link", ("bias", other, LWA, "spatial"))
        != compiled.task_name("link", ("bias", link, LWA, "spatial"))
        != compiled.task_name("link", ("bias", link, "world", "spatial"))
    )
    k1 = c._compiled.task(c, "link", ("bias", link, LWA, "spatial"))
    assert k1 is c._compiled.task(c, "link", ("bias", link, LWA, "spatial")) and k1.ops > 0
    # the generic backend has no kernels: the same functions run on NumPy arrays
    from liescrew.algorithms.taskspace import kernel_rows

    assert kernel_rows(g, "link", ("bias", link, LWA, "spatial"), [q[:1], v[:1]]) is None


def test_generated_kernel_is_the_traced_algorithm(pair):
    """The kernel's flat rows equal the algorithm function run on NumPy arrays (the same code, traced)."""
    from liescrew.algorithms import contacts as ct
    from liescrew.algorithms import taskspace as ts

    g, c, link, contacts, (q, v, a) = pair
    cs = ct.parse(c, contacts)
    for kind, spec, xs, fn in (
        ("link", ("bias", link, LWA, "spatial"), [q, v], ts.link_kernel),
        ("operational", ("inertia", (link,), LWA, 0.0), [q], ts.operational_kernel),
        ("constrained", ct.kernel_spec(cs, 0.0, 5.0), [q, v, a], ct.constrained_kernel),
    ):
        k = c._compiled.task(c, kind, spec)
        want = fn(g, *(x.T for x in xs), spec=spec).T
        assert rel(k.batch(*xs), want) <= 1e-9, kind
        assert rel(k.single(*(x[2] for x in xs)), want[2]) <= 1e-9, kind


def test_checks_still_decide_on_the_compiled_backend(arm3r):
    """A singular task raises (or is damped), redundant contacts get the rank-revealing minimum-norm answer: the
    kernel's pivots send those configurations to the eigen-decomposition, as on the generic path."""
    c = arm3r.with_backend("compiled")
    g = arm3r.with_backend("generic")
    q = np.zeros(3)  # the stretched-out arm: the tool's 6-D Jacobian has rank ≤ 3
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        c.operational_space_inertia(q, c.body_names[-1], "world")
    damped = c.operational_space_inertia(q, c.body_names[-1], "world", damping=1e-6)
    assert rel(damped, g.operational_space_inertia(q, g.body_names[-1], "world", damping=1e-6)) <= 1e-9
    # the tip held twice (a redundant pair): the same motion as held once, forces split by minimum norm
    tip = c.body_names[-1]
    qs, vs = np.array([0.3, -0.4, 0.5]), np.array([0.2, 0.1, -0.3])
    once = c.constrained_forward_dynamics(qs, vs, np.zeros(3), [(tip, "point", "world")])
    twice = c.constrained_forward_dynamics(qs, vs, np.zeros(3), [(tip, "point", "world")] * 2)
    ref = g.constrained_forward_dynamics(qs, vs, np.zeros(3), [(tip, "point", "world")] * 2)
    assert rel(twice[0], once[0]) <= 1e-9 and rel(twice[0], ref[0]) <= 1e-9 and rel(twice[1], ref[1]) <= 1e-9
    assert rel(twice[1][:3] + twice[1][3:], once[1]) <= 1e-9


def test_baumgarte_position_term_on_the_kernel(pair):
    """kp > 0 with point contacts: the references are an input of the kernel (a frame contact's position term,
    a logarithm, stays on NumPy)."""
    g, c, link, contacts, (q, v, a) = pair
    from liescrew.algorithms import contacts as ct

    held = [(l, "point", LWA, np.array([0.1, -0.2, 0.3])) for l, _, _ in contacts]
    cs = ct.parse(c, held)
    assert ct.kernel_spec(cs, 100.0, 20.0) is not None
    framed = ct.parse(c, [(link, "frame", "local", np.eye(4))])
    assert ct.kernel_spec(framed, 100.0, 20.0) is None
    for x in (slice(None), 0):
        ours = c.constrained_forward_dynamics(q[x], v[x], a[x], held, baumgarte=(100.0, 20.0))
        ref = g.constrained_forward_dynamics(q[x], v[x], a[x], held, baumgarte=(100.0, 20.0))
        assert rel(ours[0], ref[0]) <= 1e-9 and rel(ours[1], ref[1]) <= 1e-9


def test_task_kernels_on_numba_agree(arm3r):
    r = arm3r.with_backend("numba")
    g = arm3r.with_backend("generic")
    tip = r.body_names[-1]
    rng = np.random.default_rng(1)
    q, v, a = rng.normal(size=(50, 3)), rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    for what, f in terms(tip, [(tip, "point", "world")]).items():
        if what == "Λ" or what.startswith(("J̄", "μ", "p")):
            f = {"Λ": lambda r_, q_, v_, a_: r_.operational_space_inertia(q_, tip, "local", damping=1e-3)}.get(what, f)
            if what != "Λ":
                continue  # the 3R arm's 6-D task is singular: Λ damped stands for the operational terms
        ref = f(g, q, v, a)
        assert rel(f(r, q, v, a), ref) <= 1e-9, what
        assert rel(f(r, q[0], v[0], a[0]), ref[0]) <= 1e-9, what
    served = [k for (n, backend), k in r._compiled._kernels.items() if n in compiled.TASK_SPECS and k is not None]
    assert served and all(k.how == "numba" for k in served)


def test_default_numba_compiles_task_kernels_in_the_background(arm3r, monkeypatch):
    """The default backend: the first calls are served without waiting; the background process (which is given
    the kernel's key) compiles it, and the robot then runs numba."""
    monkeypatch.delenv("LIESCREW_WAIT_FOR_NUMBA", raising=False)
    r = arm3r.with_backend(compiled._Default("numba"))
    assert compiled.implicit(r.backend)
    tip = r.body_names[-1]
    q, v = np.array([0.1, 0.2, 0.3]), np.array([0.3, -0.2, 0.1])
    first = r.frame_bias_acceleration(q, v, tip, LWA)
    assert compiled.wait_for_numba(r, timeout=600)
    spec = ("bias", tip, LWA, "spatial")
    k = r._compiled.task(r, "link", spec)
    assert k is not None and k.how == "numba"
    assert rel(r.frame_bias_acceleration(q, v, tip, LWA), first) <= 1e-12


def test_a_moved_tool_frame_is_a_new_model_for_the_cache(tmp_path, monkeypatch):
    """Two URDFs that differ only in where a massless welded link (a tool frame) sits have the same joints and
    inertias but not the same task kernels: the cache must not hand the first one's to the second (each robot
    loaded fresh, as a second process would, from one cache folder)."""
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path / "cache"))
    text = robots.find("3r").read_text()
    rng = np.random.default_rng(5)
    q, qd = rng.normal(size=3), rng.normal(size=3)
    got = []
    for x in (0.1, 0.9):
        sensor = (
            f'<link name="sensor"/><joint name="sensor_joint" type="fixed"><parent link="link3"/>'
            f'<child link="sensor"/><origin xyz="{x} 0 0" rpy="0 0 0"/></joint></robot>'
        )
        path = tmp_path / f"arm_{x}.urdf"
        path.write_text(text.replace("</robot>", sensor))
        fast, ref = (Robot.from_urdf(path, backend=b) for b in ("compiled", "generic"))
        assert compiled.model_hash(fast) != (got[0][0] if got else None)
        v = fast.frame_velocity(q, qd, "sensor", "local_world_aligned")
        assert fast._compiled.task(fast, "link", ("velocity", "sensor", "local_world_aligned", "spatial"))
        np.testing.assert_allclose(v, ref.frame_velocity(q, qd, "sensor", "local_world_aligned"), atol=1e-12)
        got.append((compiled.model_hash(fast), v))
    assert np.abs(got[0][1] - got[1][1]).max() > 1e-3  # the two frames do move differently
