"""The compiled backends: tracing, constant folding, the three ways the generated code runs, and the cache.

Every backend must give the generic kernels' numbers (1e-12 relative), single and batched; the comparisons
with Pinocchio on every backend are in test_pinocchio.py.
"""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import numba  # noqa: F401  (part of the test extra: a missing numba is an install error, never a skip)

from liescrew import Robot, robots

from liescrew.codegen import tracer as codegen, compiled

from liescrew.multibody import random_robot
from liescrew.errors import CacheWarning

BACKENDS = ("generic", "compiled", "numba")


@pytest.fixture(autouse=True)
def cache():
    """The suite's cache (tests/conftest.py: inside the checkout, never the user's), shared with the other
    modules, so that numba compiles each small robot once."""
    return Path(os.environ["LIESCREW_CACHE_DIR"])


def terms(robot: Robot, q, qd, qdd):
    return {
        "M": robot.mass_matrix(q),
        "C": robot.coriolis_matrix(q, qd),
        "N": robot.gravity_vector(q),
        "tau": robot.inverse_dynamics(q, qd, qdd),
        "qdd": robot.forward_dynamics(q, qd, qdd),
    }


def rel(a, b) -> float:
    return float(np.abs(a - b).max(initial=0.0) / max(1.0, np.abs(b).max(initial=0.0)))


# ------------------------------------------------------------------ the tracer
def test_folding_removes_what_constants_cancel():
    p = codegen.Program()
    x, y = p.input("q", 0), p.input("q", 1)
    assert 0.0 * x == 0.0 and (0.0 + x).i == x.i and (0 + x).i == x.i
    assert (1.0 * x).i == x.i and (x * 1).i == x.i and (x - 0.0).i == x.i
    assert (-(-x)).i == x.i and (x - x) == 0.0
    assert (2.0 * (3.0 * x)).i == (6.0 * x).i  # constants are multiplied once
    assert (x * y).i == (y * x).i and (x + y).i == (y + x).i  # commutative: recorded once
    assert p.count([x * y + 2.0 * x]) == 3
    with pytest.raises(TypeError, match="straight-line"):
        bool(x)


def test_zero_components_vanish(random_files):
    """An axis along z and origins with zeros give far fewer operations than a general robot of the same size."""
    aligned = Robot.from_urdf(random_files(6, 11, aligned=True), backend="compiled")
    general = Robot.from_urdf(random_files(6, 11), backend="compiled")
    for name in ("rnea", "crba"):
        pa, oa = compiled.trace(aligned, name)
        pg, og = compiled.trace(general, name)
        assert pa.count(oa) < 0.8 * pg.count(og), name


@pytest.mark.parametrize("name", ["rnea", "aba", "crba", "coriolis"])
def test_the_rows_order_is_topological_and_the_tightest_tried(random_files, name):
    """The rows form writes every node after its operands, each node once, and needs no more registers than the
    order the kernel ran in; run, it gives the scalar program's numbers."""
    robot = Robot.from_urdf(random_files(7, 5, tree=True), backend="compiled")
    p, outs = compiled.trace(robot, name)
    order, names, nreg = p._schedule(outs)
    live = p._live(outs)
    assert sorted(order) == sorted(live)
    at = {i: k for k, i in enumerate(order)}
    assert all(at[a] < at[i] for i in order if p.ops[i][0] != "in" for a in p.ops[i][1:] if type(a) is int)
    assert nreg <= min(p._registers(o, outs)[1] for o in (sorted(live), p._walk(outs)))
    args = list(compiled.KERNELS[name][1])
    rows, _ = p.rows_source("k_rows", args, outs)
    ns: dict = {}
    exec(
        "from math import sin, cos, sqrt\n" + compiled.ROWS_IMPORTS + p.source("k_tuple", args, outs) + rows,
        ns,
    )
    rng = np.random.default_rng(3)
    xs = [rng.standard_normal((robot.nq if a == "q" else robot.nv, 4)) for a in args]
    got = ns["k_rows"](*xs, np.empty((len(outs), 4)))
    want = np.array([ns["k_tuple"](*(x[:, b].tolist() for x in xs)) for b in range(4)]).T
    assert rel(got, want) < 1e-12


def test_the_llvm_form_computes_what_the_python_form_does():
    """Every operation of the tracer, written as LLVM IR and run from numba, gives the Python form's numbers; a
    constant output and a repeated output are written too; a division by zero gives IEEE's inf, as NumPy does."""
    from liescrew.codegen import llvm

    p = codegen.Program()
    x, y = p.input("q", 0), p.input("qd", 1)
    outs = [x + y, x - y, x * y, x / y, -x, x.sin(), y.cos(), (x * x + 1.0).sqrt(), 0.25, x + y, 1.0 / (x - x + y)]
    ns: dict = {}
    exec("from math import sin, cos, sqrt\n" + p.source("k", ["q", "qd"], outs), ns)
    run = llvm.kernel(llvm.ir_source(p, "liescrew_test_kernel", ["q", "qd"], outs), "liescrew_test_kernel", 2)

    @numba.njit
    def loop(q, qd, out):
        for b in range(q.shape[0]):
            run(q[b], qd[b], out[b])
        return out

    rng = np.random.default_rng(5)
    q, qd = rng.normal(size=(2, 50, 2))
    got = loop(q, qd, np.empty((50, len(outs))))
    want = np.array([ns["k"](a.tolist(), b.tolist()) for a, b in zip(q, qd)])
    assert rel(got, want) < 1e-15 and (got[:, 8] == 0.25).all()
    qd[:, 1] = 0.0
    zero = loop(q, qd, np.empty((50, len(outs))))
    with np.errstate(divide="ignore"):
        assert np.array_equal(zero[:, 3], q[:, 0] / 0.0) and np.isinf(zero[:, 10]).all()
    # a kernel's symbol names its IR: the same program the same name, another program another name
    a, ir_a = llvm.named_ir(p, "k", ["q", "qd"], outs)
    assert llvm.named_ir(p, "k", ["q", "qd"], outs) == (a, ir_a) and f"@{a}(" in ir_a
    assert llvm.named_ir(p, "k", ["q", "qd"], outs[:-1])[0] != a


# what each operation of a program computes, written here by hand: the reference of every emitter
OPERATION_VALUES = {
    "add": lambda x, y: x + y,
    "sub": lambda x, y: x - y,
    "mul": lambda x, y: x * y,
    "div": lambda x, y: x / y,
    "neg": lambda x: -x,
    "sin": math.sin,
    "cos": math.cos,
    "sqrt": math.sqrt,
}


def test_every_emitter_covers_every_operation_of_the_table():
    """Each operation of the one table, :data:`liescrew.codegen.tracer.OPERATIONS`, with its arity, in every
    emitter that reads it: the Python form (on math's floats), the rows form (NumPy's ufuncs), the LLVM IR (run
    from numba), the array-namespace form of :mod:`liescrew.codegen.jaxgen` (on NumPy here: no JAX compile) and
    the SymPy forms of :mod:`liescrew.tools.symbolic`, each giving the operation's value; an operation the table lists and an emitter cannot spell fails here."""
    from liescrew.codegen import jaxgen, llvm

    assert set(codegen.OPERATIONS) == set(OPERATION_VALUES), "an operation of the table without its reference"
    p = codegen.Program()
    x, y = p.input("q", 0), p.input("q", 1)
    outs = [p._new((name, *(s.i for s in (x, y)[: o.arity]))) for name, o in codegen.OPERATIONS.items()]
    assert [p.ops[o.i][0] for o in outs] == list(codegen.OPERATIONS)  # each its own node, none folded
    q = np.random.default_rng(7).uniform(0.2, 2.0, size=(2, 6))  # in every operation's domain
    want = np.array([[OPERATION_VALUES[n](*q[: o.arity, b]) for b in range(6)] for n, o in codegen.OPERATIONS.items()])
    ns: dict = {}
    exec(
        compiled.MATH_IMPORTS
        + compiled.ROWS_IMPORTS
        + p.source("k", ["q"], outs)
        + p.rows_source("k_rows", ["q"], outs)[0],
        ns,
    )
    assert rel(np.array([ns["k"](q[:, b].tolist()) for b in range(6)]).T, want) < 1e-15, "Python form"
    assert rel(ns["k_rows"](q, np.empty((len(outs), 6))), want) < 1e-15, "rows form"
    code = ns["k"].__code__
    assert set(code.co_names) <= jaxgen.NAMES, "a global the array-namespace form does not bind"
    assert rel(np.array(jaxgen.bind(code, np)(q)), want) < 1e-15, "array-namespace (JAX) form"
    run = llvm.kernel(llvm.ir_source(p, "liescrew_test_ops", ["q"], outs), "liescrew_test_ops", 1)

    @numba.njit
    def loop(q, out):
        for b in range(q.shape[0]):
            run(q[b], out[b])
        return out

    assert rel(loop(np.ascontiguousarray(q.T), np.empty((6, len(outs)))).T, want) < 1e-15, "LLVM form"
    import sympy as sp

    from liescrew.tools import symbolic

    for form in ("_OPS", "_UNEVALUATED"):  # the SymPy forms (liescrew.tools.symbolic), evaluated exactly
        ops = getattr(symbolic, form)
        got = [
            [float(ops[n](*map(sp.Float, q[: o.arity, b]))) for b in range(6)] for n, o in codegen.OPERATIONS.items()
        ]
        assert rel(np.array(got), want) < 1e-15, f"symbolic.{form}"


def test_generated_source_is_plain_python(arm3r):
    src, ops, n_out = compiled.module_source(arm3r, "crba")
    assert n_out == 9 and ops > 0
    assert "import numpy" not in src.split("def ")[0].replace("from numpy import", "")  # only sin/cos/sqrt
    ns: dict = {}
    exec(compile(src, "crba", "exec"), ns)
    q = [0.3, -0.5, 0.8]
    M = np.array(ns["crba_tuple"](q)).reshape(3, 3)
    assert rel(M, arm3r.with_backend("generic").mass_matrix(np.array(q))) < 1e-12


# ------------------------------------------------------------------ every backend gives the generic numbers
# numba compiles 0.2-1 ms per generated line: it takes the tree (branches, and every joint kind), "compiled" both
@pytest.mark.parametrize("backend,kind", [("compiled", "chain"), ("compiled", "tree"), ("numba", "tree")])
def test_backends_agree_with_generic(random_files, backend, kind, monkeypatch):
    path = random_files(5, 39 if kind == "chain" else 30, tree=kind == "tree", massless_fraction=0.25)
    ref = Robot.from_urdf(path, backend="generic")
    if backend == "compiled":  # batches on the NumPy rows whatever their size, in chunks of 7 (the last one short)
        monkeypatch.setattr(compiled, "ROWS_LINES_PER_BODY", dict.fromkeys(compiled.KERNELS, np.inf))
        monkeypatch.setattr(compiled, "ROWS_CHUNK", 7)
    if backend == "numba":  # the batches of six split over three threads, two slices in the pool's
        monkeypatch.setattr(compiled, "PARALLEL_MIN", 5)
        monkeypatch.setattr(numba, "get_num_threads", lambda: 3)
        monkeypatch.setattr(compiled, "_POOL", [])
    robot = Robot.from_urdf(path, backend=backend)
    assert {"prismatic", "continuous", "revolute"} <= set(robot.joint_types) and "fixed" in open(path).read()
    rng = np.random.default_rng(4)
    q, qd, qdd = (rng.normal(size=(2, 30, robot.dof)) for _ in range(3))
    if backend == "compiled":
        for name in ("crba", "coriolis", "aba", "rnea", "gravity", "rnea_derivatives"):
            assert robot._kernel(name).runs_batch(60) and robot._kernel(name).chunk == 7, name
    want = terms(ref, q, qd, qdd)
    got = terms(robot, q, qd, qdd)  # batched, leading axes (2, 3)
    want["dtau"] = np.stack(ref.inverse_dynamics_derivatives(q, qd, qdd))
    got["dtau"] = np.stack(robot.inverse_dynamics_derivatives(q, qd, qdd))
    for k in want:
        assert got[k].shape == want[k].shape, k
        assert rel(got[k], want[k]) < 1e-12, k
    if backend == "numba":
        assert compiled._POOL and compiled._POOL[0]._max_workers == 2
    one = terms(robot, q[1, 2], qd[1, 2], qdd[1, 2])  # one configuration: the single path
    one["dtau"] = np.stack(robot.inverse_dynamics_derivatives(q[1, 2], qd[1, 2], qdd[1, 2]))
    want["dtau"] = want["dtau"][:, :, :, None]  # (2, 2, 3, n, n): put the state axes where the others have them
    for k in want:
        w = want[k][:, 1, 2, 0] if k == "dtau" else want[k][1, 2]
        assert one[k].shape == w.shape, k
        assert rel(one[k], w) < 1e-12, k
    # broadcasting: one q against many q̇
    assert rel(robot.coriolis_matrix(q[0, 0], qd), ref.coriolis_matrix(q[0, 0], qd)) < 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
def test_shape_errors_are_the_same_on_every_backend(arm3r, backend):
    robot = arm3r.with_backend(backend)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 3\)"):
        robot.mass_matrix(np.zeros(4))
    with pytest.raises(ValueError, match="leading batch axes disagree"):
        robot.inverse_dynamics(np.zeros((2, 3)), np.zeros((5, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="tau must have shape"):
        robot.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(2))


@pytest.mark.parametrize("backend", BACKENDS)
def test_singular_mass_matrix_names_the_joint_on_every_backend(tmp_path, backend):
    urdf = random_robot.random_urdf(3, 5, massless_fraction=0.0, name="tip_massless")
    path = tmp_path / "tip.urdf"
    path.write_text(urdf)
    base = Robot.from_urdf(path)
    from dataclasses import replace

    inertia = np.array(base.inertia)
    inertia[-1] = 0.0  # the last body moves no mass
    robot = replace(base, inertia=inertia, backend=backend)
    for q in (np.zeros(3), np.zeros((4, 3))):
        with pytest.raises(np.linalg.LinAlgError, match=f"joint '{robot.joint_names[-1]}' moves no mass"):
            robot.forward_dynamics(q, q, q)


def test_too_large_robots_use_the_generic_kernels(random_files, monkeypatch):
    robot = Robot.from_urdf(random_files(6, 12), backend="compiled")
    monkeypatch.setattr(compiled, "MAX_OPS", 50)
    assert robot._kernel("crba") is None
    q = np.linspace(-1, 1, 6)
    assert rel(robot.mass_matrix(q), robot.with_backend("generic").mass_matrix(q)) < 1e-15


def test_a_robot_pickles_without_its_compiled_functions(arm3r):
    robot = arm3r.with_backend("compiled")
    q = np.array([0.1, 0.2, 0.3])
    M = robot.mass_matrix(q)
    other = pickle.loads(pickle.dumps(robot))
    assert other._compiled is not robot._compiled and rel(other.mass_matrix(q), M) < 1e-15


def test_the_standalone_module_runs_with_numpy_alone(arm3r, tmp_path):
    out = tmp_path / "arm.py"
    out.write_text(compiled.standalone_module(arm3r))
    ns: dict = {}
    exec(compile(out.read_text(), str(out), "exec"), ns)
    rng = np.random.default_rng(2)
    q, qd, qdd = rng.normal(size=(3, 3))
    ref = arm3r.with_backend("generic")
    assert rel(ns["mass_matrix"](q.tolist()), ref.mass_matrix(q)) < 1e-12
    assert rel(ns["coriolis_matrix"](q.tolist(), qd.tolist()), ref.coriolis_matrix(q, qd)) < 1e-12
    assert rel(ns["gravity_vector"](q.tolist()), ref.gravity_vector(q)) < 1e-12
    assert rel(ns["inverse_dynamics"](q, qd, qdd), ref.inverse_dynamics(q, qd, qdd)) < 1e-12
    assert rel(ns["forward_dynamics"](q, qd, qdd), ref.forward_dynamics(q, qd, qdd)) < 1e-12


# ------------------------------------------------------------------ the cache
def _run(code: str, cache) -> str:
    env = dict(os.environ, LIESCREW_CACHE_DIR=str(cache))
    res = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_a_second_process_loads_without_regenerating(tmp_path):
    cache = tmp_path / "cache"
    path = robots.find("3r")
    first = _run(
        f"""
        from liescrew import Robot
        r = Robot.from_urdf({str(path)!r}, backend="compiled")
        print(r.mass_matrix([0.1, 0.2, 0.3]).sum())
    """,
        cache,
    )
    files = sorted(cache.rglob("crba.py"))
    assert len(files) == 1
    stamp = files[0].stat().st_mtime_ns
    second = _run(
        f"""
        from liescrew import Robot
        from liescrew.codegen import compiled
        def refuse(*a, **k):
            raise AssertionError("regenerated")
        compiled.module_source = refuse
        r = Robot.from_urdf({str(path)!r}, backend="compiled")
        print(r.mass_matrix([0.1, 0.2, 0.3]).sum())
    """,
        cache,
    )
    assert first == second and files[0].stat().st_mtime_ns == stamp


def test_a_corrupt_cache_file_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    q = np.array([0.4, -0.2, 1.0])
    want = Robot.from_urdf(robots.find("3r"), backend="generic").mass_matrix(q)
    Robot.from_urdf(robots.find("3r"), backend="compiled").mass_matrix(q)
    (f,) = tmp_path.rglob("crba.py")
    good = f.read_text()
    f.write_text(good.replace("+", "-", 5))  # a damaged body: its hash no longer matches
    monkeypatch.setattr(compiled, "_WARNED", set())
    with pytest.warns(CacheWarning, match="discarded a damaged cache file"):
        assert rel(Robot.from_urdf(robots.find("3r"), backend="compiled").mass_matrix(q), want) < 1e-12
    assert f.read_text() == good
    f.write_text("garbage")
    monkeypatch.setattr(compiled, "_WARNED", set())
    with pytest.warns(CacheWarning, match="discarded a damaged cache file"):
        assert rel(Robot.from_urdf(robots.find("3r"), backend="compiled").mass_matrix(q), want) < 1e-12


def test_the_rows_module_is_made_at_the_first_batch_and_kept(tmp_path, monkeypatch):
    """One configuration reads the kernel's module alone; the first batch makes the rows module beside it
    (``crba_rows.py``), which later robots read from the cache, and a damaged one is rebuilt with a warning."""
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    q = np.random.default_rng(0).normal(size=(4, 3))
    want = Robot.from_urdf(robots.find("3r"), backend="generic").mass_matrix(q)
    r = Robot.from_urdf(robots.find("3r"), backend="compiled")
    r.mass_matrix(q[0])
    assert [f.name for f in tmp_path.rglob("crba*.py")] == ["crba.py"]
    assert rel(r.mass_matrix(q), want) < 1e-12
    (rows,) = tmp_path.rglob("crba_rows.py")
    good = rows.read_text()
    assert "def crba_rows(q, out, regs=None):" in good and "def crba_tuple" not in good
    assert not list(tmp_path.rglob("crba_llvm.py"))  # numba's LLVM IR: made by numba's first compile alone
    monkeypatch.setattr(compiled, "rows_module_source", lambda *a: pytest.fail("regenerated"))
    assert rel(Robot.from_urdf(robots.find("3r"), backend="compiled").mass_matrix(q), want) < 1e-12
    monkeypatch.undo()
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    rows.write_text(good.replace("mul(", "add(", 3))  # its hash no longer matches
    monkeypatch.setattr(compiled, "_WARNED", set())
    with pytest.warns(CacheWarning, match="discarded a damaged cache file"):
        assert rel(Robot.from_urdf(robots.find("3r"), backend="compiled").mass_matrix(q), want) < 1e-12
    assert rows.read_text() == good


def test_generated_modules_have_no_file_but_their_functions_do(tmp_path, monkeypatch):
    """A generated module is a cache entry, not a module of the program: no ``__file__`` (tools that scan
    ``sys.modules`` for the program's files, as hypothesis does for constants, leave it alone); its functions
    keep their file for tracebacks and ``inspect``."""
    import inspect
    import sys

    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    r = Robot.from_urdf(robots.find("3r"), backend="compiled")
    r.mass_matrix(np.zeros((4, 3)))
    (path,) = tmp_path.rglob("crba.py")
    mods = [
        m
        for k, m in list(sys.modules.items())
        if k.startswith("liescrew_generated_") and path.parent.name.replace("-", "_") in k
    ]
    assert {m.__name__.rsplit("_", 1)[-1] for m in mods} >= {"crba", "rows"}, [m.__name__ for m in mods]
    assert all(getattr(m, "__file__", None) is None for m in mods)
    crba = next(m for m in mods if m.__name__.endswith("_crba"))
    assert inspect.getsourcefile(crba.crba_tuple) == str(path) and "def crba_tuple" in inspect.getsource(
        crba.crba_tuple
    )


def test_a_part_made_right_after_its_module_is_not_traced_again(arm3r, monkeypatch):
    """The last program traced is kept (one): numba's LLVM IR made right after the kernel's module reads it; a
    program above KEEP_TRACE nodes is not kept, and another kernel's trace replaces it."""
    made = []
    real = compiled.tracer.Program

    class Counted(real):
        def __init__(self, *a, **k):
            made.append(1)
            super().__init__(*a, **k)

    monkeypatch.setattr(compiled.tracer, "Program", Counted)
    monkeypatch.setattr(compiled, "_LAST_TRACE", {})
    compiled.module_source(arm3r, "crba")
    compiled.llvm_module_source(arm3r, "crba")
    assert len(made) == 1
    compiled.module_source(arm3r, "gravity")
    compiled.llvm_module_source(arm3r, "crba")
    assert len(made) == 3
    monkeypatch.setattr(compiled, "KEEP_TRACE", 10)
    compiled.module_source(arm3r, "rnea")
    assert not compiled._LAST_TRACE


def test_a_changed_robot_gets_new_code(tmp_path, monkeypatch):
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path / "cache"))
    text = open(robots.find("3r")).read()
    a, b = tmp_path / "a.urdf", tmp_path / "b.urdf"
    a.write_text(text)
    heavier = text.replace('<mass value="', '<mass value="2', 1)
    assert heavier != text
    b.write_text(heavier)
    q = np.array([0.4, -0.2, 1.0])
    ra, rb = Robot.from_urdf(a, backend="compiled"), Robot.from_urdf(b, backend="compiled")
    assert compiled.model_hash(ra) != compiled.model_hash(rb)
    assert rel(rb.mass_matrix(q), rb.with_backend("generic").mass_matrix(q)) < 1e-12
    assert rel(ra.mass_matrix(q), rb.mass_matrix(q)) > 1e-6
    assert len(list((tmp_path / "cache").rglob("crba.py"))) == 2
    # gravity is folded into the code too
    assert compiled.model_hash(ra) != compiled.model_hash(ra.with_gravity([0, 0, -1.62]))


def test_backend_selection(monkeypatch, arm3r):
    monkeypatch.setenv("LIESCREW_BACKEND", "generic")
    assert Robot.from_urdf(robots.find("3r")).backend == "generic"
    monkeypatch.delenv("LIESCREW_BACKEND")
    assert Robot.from_urdf(robots.find("3r")).backend == "numba"  # numba is installed by the test extra
    with pytest.raises(ValueError, match="backend must be one of"):
        Robot.from_urdf(robots.find("3r"), backend="fast")
    monkeypatch.setenv("LIESCREW_BACKEND", "gpu")
    with pytest.raises(ValueError, match="LIESCREW_BACKEND must be one of"):
        Robot.from_urdf(robots.find("3r"))


# ------------------------------------------------------------------ the one-configuration shortcut (Robot._fast)
# A call with the states alone, positional, goes first to compiled.Kernel.fast: the generated code straight on one
# finite float64 C-contiguous configuration. Everything else must decline it and behave as the full path does.
FAST_BACKENDS = ("compiled", "numba")


def five(robot: Robot, q, qd, x):
    """The five methods with a shortcut, called the way the shortcut takes them (positional states only)."""
    return {
        "crba": robot.mass_matrix(q),
        "coriolis": robot.coriolis_matrix(q, qd),
        "gravity": robot.gravity_vector(q),
        "rnea": robot.inverse_dynamics(q, qd, x),
        "aba": robot.forward_dynamics(q, qd, x),
    }


@pytest.fixture(scope="module")
def tip_massless(tmp_path_factory):
    """A 3-joint chain whose last body moves no mass: its q̈ and τ enter no output of the generated code."""
    path = tmp_path_factory.mktemp("tip") / "tip.urdf"
    path.write_text(random_robot.random_urdf(3, 5, massless_fraction=0.0, name="tip_massless"))
    from dataclasses import replace

    base = Robot.from_urdf(path, backend="generic")
    inertia = np.array(base.inertia)
    inertia[-1] = 0.0
    return replace(base, inertia=inertia)


@pytest.mark.parametrize("backend", FAST_BACKENDS)
def test_the_shortcut_answers_one_finite_configuration(arm3r, backend):
    robot, ref = arm3r.with_backend(backend), arm3r.with_backend("generic")
    q, qd, x = np.random.default_rng(7).normal(size=(3, 3))
    got, want = five(robot, q, qd, x), five(ref, q, qd, x)
    for name in got:
        assert (
            robot._compiled.fast[name](
                *((q,) if name in ("crba", "gravity") else (q, qd) if name == "coriolis" else (q, qd, x))
            )
            is not None
        ), name  # it took the shortcut
        assert got[name].shape == want[name].shape and got[name].dtype == np.float64, name
        assert rel(got[name], want[name]) < 1e-12, name
    again = robot.mass_matrix(q)
    assert again is not got["crba"] and again.flags.writeable
    again[:] = 0.0  # each call its own array
    assert rel(robot.mass_matrix(q), want["crba"]) < 1e-12


@pytest.mark.parametrize("backend", FAST_BACKENDS)
def test_the_shortcut_declines_other_inputs_with_the_same_numbers(arm3r, backend):
    robot, ref = arm3r.with_backend(backend), arm3r.with_backend("generic")
    q, qd, x = np.random.default_rng(8).normal(size=(3, 3))
    want = five(ref, q, qd, x)
    wide = np.zeros((3, 2))
    wide[:, 0] = q
    others = {
        "list": (q.tolist(), qd.tolist(), x.tolist()),
        "strided": (wide[:, 0], qd, x),  # shape (3,), not contiguous
        "float32": (q.astype(np.float32), qd.astype(np.float32), x.astype(np.float32)),
        "big-endian": (q.astype(">f8"), qd.astype(">f8"), x.astype(">f8")),
    }
    for what, (a, b, c) in others.items():
        assert robot._kernel("crba").fast(a) is None, what  # declined: the full path converts it
        got = five(robot, a, b, c)
        ref_ = five(ref, np.asarray(a, dtype=float), np.asarray(b, dtype=float), np.asarray(c, dtype=float))
        for name in got:
            assert rel(got[name], ref_[name]) < 1e-12, (what, name)
    frozen = q.copy()
    frozen.setflags(write=False)  # read-only: taken as it is (the kernels only read)
    assert rel(robot.mass_matrix(frozen), want["crba"]) < 1e-12
    ints = np.array([1, -2, 0])
    assert rel(robot.mass_matrix(ints), ref.mass_matrix(ints.astype(float))) < 1e-12
    assert robot._compiled.fast["crba"](ints) is None
    # one configuration with a batch axis is a batch
    assert robot.mass_matrix(q[None]).shape == (1, 3, 3) and rel(robot.mass_matrix(q[None])[0], want["crba"]) < 1e-12
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 3\)"):
        robot.mass_matrix(np.zeros(4))
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 3\)"):
        robot.coriolis_matrix(q, np.zeros(2))
    with pytest.raises(ValueError, match="tau must have shape"):
        robot.forward_dynamics(q, qd, np.zeros(4))
    with pytest.raises(ValueError):
        robot.gravity_vector(np.float64(1.0))


@pytest.mark.parametrize("backend", FAST_BACKENDS)
def test_a_non_finite_state_gives_nan_rows_on_the_shortcut(arm3r, tip_massless, backend):
    robot = arm3r.with_backend(backend)
    q, qd, x = np.random.default_rng(9).normal(size=(3, 3))
    assert all(np.all(np.isfinite(out)) for out in five(robot, q, qd, x).values())
    for k, bad in ((0, np.nan), (2, np.inf), (2, -np.inf)):
        for which in range(3):
            s = [q.copy(), qd.copy(), x.copy()]
            s[which][k] = bad
            got = five(robot, *s)
            for name, out in got.items():
                uses = {"crba": (0,), "gravity": (0,), "coriolis": (0, 1)}.get(name, (0, 1, 2))
                if which in uses:
                    assert out.shape == (3, 3) if name in ("crba", "coriolis") else out.shape == (3,)
                    assert np.all(np.isnan(out)), (name, which, k, bad)
    # the last body moves no mass: q̈ of its joint multiplies nothing in τ, yet NaN there is a NaN row
    tip = tip_massless.with_backend(backend)
    assert np.all(np.isfinite(tip.inverse_dynamics(q, qd, x)))
    assert np.all(np.isnan(tip.inverse_dynamics(q, qd, np.array([0.1, 0.2, np.nan]))))


def test_the_generated_code_drops_a_massless_tip_s_acceleration(tip_massless):
    """What the previous test relies on: the shortcut checks the inputs, the outputs would not show the NaN."""
    src, _, _ = compiled.module_source(tip_massless, "rnea")
    body = src.split("def rnea_tuple", 1)[1].split("def rnea_out", 1)[0]
    assert "qdd[2]" not in body and "qdd2" not in body


@pytest.mark.parametrize("backend", FAST_BACKENDS)
def test_the_shortcut_leaves_singular_pivots_to_forward_dynamics(arm3r, backend, monkeypatch):
    """(A body that moves no mass at all is a constant zero pivot: no generated code, see the test above with
    every backend.) Every pivot counts as singular when the tolerance is above any pivot's share of its scale."""
    from liescrew.multibody import space

    robot = arm3r.with_backend(backend)
    q = np.array([0.3, -0.2, 0.5])
    assert robot._kernel("aba").fast(q, q, q) is not None
    monkeypatch.setattr(space, "PIVOT_RTOL", 2.0)  # the one constant the shortcut, the kernels and the full path read
    assert robot._kernel("aba").fast(q, q, q) is None
    with pytest.raises(np.linalg.LinAlgError, match=f"joint '{robot.joint_names[-1]}' moves no mass"):
        robot.forward_dynamics(q, q, q)


@pytest.mark.parametrize("backend", FAST_BACKENDS)
def test_the_shortcut_checks_a_floating_base_s_quaternion(arm3r, backend):
    from liescrew.multibody import floating

    robot = Robot.from_urdf(robots.find("quadrotor_base"), floating=True, backend=backend)  # a free body
    ref = robot.with_backend("generic")
    rng = np.random.default_rng(10)
    q = robot.random_configuration(rng)
    qd, x = rng.normal(size=(2, robot.nv))
    got, want = five(robot, q, qd, x), five(ref, q, qd, x)
    for name in got:
        assert rel(got[name], want[name]) < 1e-12, name
    assert robot._compiled.fast["crba"](q) is not None
    tol = floating.QUATERNION_TOLERANCE
    for scale in (1 + 0.9 * tol, 1 - 0.9 * tol):  # accepted by the check, computed by the full path
        near = q.copy()
        near[3:7] *= scale
        assert rel(robot.mass_matrix(near), ref.mass_matrix(near)) < 1e-12
        assert rel(robot.forward_dynamics(near, qd, x), ref.forward_dynamics(near, qd, x)) < 1e-12
    far = q.copy()
    far[3:7] *= 1 + 3 * tol
    assert robot._compiled.fast["crba"](far) is None
    for f in (
        lambda: robot.mass_matrix(far),
        lambda: robot.gravity_vector(far),
        lambda: robot.inverse_dynamics(far, qd, x),
        lambda: robot.forward_dynamics(far, qd, x),
    ):
        with pytest.raises(ValueError, match="base quaternion"):
            f()


@pytest.mark.parametrize("backend", FAST_BACKENDS)
def test_an_armature_robot_keeps_the_shortcut(arm3r, backend):
    """The armature is in the generated kernels (CRBA's diagonal, RNEA, ABA's pivots): same numbers as the
    generic kernels, and the one-configuration shortcut still answers."""
    robot = arm3r.with_backend(backend).with_armature([0.1, 0.2, 0.3])
    ref = robot.with_backend("generic")
    q, qd, x = np.random.default_rng(11).normal(size=(3, 3))
    got, want = five(robot, q, qd, x), five(ref, q, qd, x)
    for name in got:
        assert rel(got[name], want[name]) < 1e-12, name
    for kernel, xs in (("crba", (q,)), ("rnea", (q, qd, x)), ("aba", (q, qd, x))):
        assert robot._fast(kernel)(*xs) is not None, kernel


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_scalar_state_is_refused_on_every_backend(backend):
    """A 0-d state is not one configuration of a 1-dof robot: every backend names the shape (no backend may turn it
    into ``(1,)`` on its way to the generated code)."""
    one = (
        '<robot name="one"><link name="b"/><link name="a"><inertial><mass value="1"/><origin xyz="0.3 0 0"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="continuous"><parent link="b"/><child link="a"/><axis xyz="0 1 0"/></joint></robot>'
    )
    robot = Robot.from_urdf_string(one, backend=backend)
    for call in (
        lambda: robot.mass_matrix(0.3),
        lambda: robot.gravity_vector(0.3),
        lambda: robot.inverse_dynamics(0.3, 0.1, 0.2),
        lambda: robot.forward_dynamics(0.3, 0.1, 0.2),
        lambda: robot.inverse_dynamics_derivatives(0.3, 0.1, 0.2),
    ):
        with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 1\)"):
            call()
    assert robot.mass_matrix(np.array([0.3])).shape == (1, 1)


# ------------------------------------------------------------------ huge robots: estimated before tracing
def test_the_size_estimate_is_below_every_program(random_files):
    cases = [Robot.from_urdf(robots.find(n), backend="compiled") for n in ("3r", "ur5_robot")]
    cases.append(Robot.from_urdf(random_files(8, 11), backend="compiled"))
    cases.append(Robot.from_urdf(random_files(6, 12, tree=True, base_inertial=True), floating=True, backend="compiled"))
    for robot in cases:
        for name in compiled.KERNELS:
            p, outs = compiled.trace(robot, name)
            assert 0 < compiled.estimate_ops(robot, name) <= p.count(outs), (robot.name, name)


def test_a_kernel_above_the_limit_is_not_traced(tmp_path, monkeypatch):
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    robot = Robot.from_urdf(robots.find("ur5_robot"), backend="compiled")
    assert compiled.estimate_ops(robot, "coriolis") > 600
    monkeypatch.setattr(compiled, "MAX_OPS", 600)

    def refuse(*a, **k):
        raise AssertionError("traced")

    monkeypatch.setattr(compiled, "trace", refuse)
    q, qd = robot.neutral() + 0.2, np.full(robot.nv, 0.3)
    assert robot._kernel("coriolis") is None  # straight to the generic kernels
    assert rel(robot.coriolis_matrix(q, qd), robot.with_backend("generic").coriolis_matrix(q, qd)) < 1e-12


def test_tracing_stops_once_the_program_is_surely_too_large(tmp_path, monkeypatch):
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    robot = Robot.from_urdf(robots.find("ur5_robot"), backend="compiled")
    p, outs = compiled.trace(robot, "coriolis")
    limit = compiled.estimate_ops(robot, "coriolis") + 10  # the estimate passes, the program (2,417) does not
    assert p.count(outs) > compiled.TRACE_FACTOR * limit
    monkeypatch.setattr(compiled, "MAX_OPS", limit)
    recorded = []
    real = codegen.Program._new

    def counting(self, key):
        recorded.append(len(self.ops))  # the nodes recorded so far
        return real(self, key)

    monkeypatch.setattr(codegen.Program, "_new", counting)
    assert robot._kernel("coriolis") is None
    assert max(recorded) <= compiled.TRACE_FACTOR * limit < len(p.ops)  # stopped part way
    # said in the cache: another robot object (another process) does not trace it again
    monkeypatch.setattr(compiled, "trace", lambda *a, **k: (_ for _ in ()).throw(AssertionError("traced")))
    assert Robot.from_urdf(robots.find("ur5_robot"), backend="compiled")._kernel("coriolis") is None


def test_compile_shows_each_kernel_and_takes_floating_and_mimic(tmp_path):
    env = dict(os.environ, LIESCREW_CACHE_DIR=str(tmp_path))
    res = subprocess.run(
        [sys.executable, "-m", "liescrew", "compile", str(robots.find("3r")), "--backend", "compiled", "--floating"],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0] == "3r: 3 dof, floating base, backend 'compiled', 6 kernels"
    assert [ln.split()[:2] for ln in lines[1:]] == [[f"[{i}/6]", k] for i, k in enumerate(compiled.KERNELS, 1)]
    assert all("operations, python" in ln for ln in lines[1:])
    made = {f.name for f in tmp_path.rglob("*.py")}  # ahead of time: the batches' modules too
    assert {f"{k}.py" for k in compiled.KERNELS} | {f"{k}_rows.py" for k in compiled.KERNELS} <= made, made
    res = subprocess.run(
        [sys.executable, "-m", "liescrew", "compile", str(robots.find("3r")), "--backend", "compiled", "--mimic"],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0 and res.stdout.startswith("3r: 3 dof, backend 'compiled'"), res.stderr
