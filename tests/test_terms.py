"""The table of terms (:data:`liescrew.algorithms.terms.TERMS`) agrees, row by row, with every table of today that it
restates — the Robot methods themselves, ``codegen/compiled.py``'s ``KERNELS``, ``METHODS``, ``TERM_KERNELS``,
``ESTIMATE``, ``ROWS_LINES_PER_BODY``, ``MAX_ROWS_OPS``, ``out_shape``, ``_checks_source``, ``TASK_KINDS`` and the
standalone module, ``api/mimic.py``'s ``RULES``, the JAX functions, the sweeps' ``TERMS`` / ``NEEDS`` and
``validate``'s ``TERMS`` — and every public method of ``Robot`` that computes a quantity from states has a row.
Each assertion names the table it compares with."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.algorithms import contacts as contact
from liescrew.algorithms import taskspace
from liescrew.algorithms.terms import BY_METHOD, KINDS, TERMS, shape
from liescrew.api import _kernels, mimic
from liescrew.codegen import compiled, jaxgen
from liescrew.multibody import random_robot, space
from liescrew.tools import sweep, validate

SRC = Path(__file__).resolve().parents[1] / "src" / "liescrew"
# the state-taking methods that are not quantities: the configuration group's operations (multibody/space.py)
GROUP = {"integrate", "difference"}


def state_methods() -> dict[str, inspect.Signature]:
    """Robot's public methods that the state policy governs (``__states__``), by name, with their signatures."""
    out = {}
    for name in dir(Robot):
        fn = inspect.getattr_static(Robot, name)
        if not name.startswith("_") and getattr(fn, "__states__", None):
            out[name] = inspect.signature(fn)
    return out


@pytest.fixture(scope="module")
def fixed():
    return Robot.from_urdf_string(random_robot.random_urdf(5, seed=3, tree=False), backend="generic")


@pytest.fixture(scope="module")
def floating():
    urdf = random_robot.random_urdf(3, seed=5, base_inertial=True)
    return Robot.from_urdf_string(urdf, floating=True, backend="generic")


def link_of(robot) -> str:
    return sorted(robot.frames)[-1]


def call(robot, term, seed: int = 0):
    """``robot.<term.method>`` on one ordinary configuration (positional states, then what the options need)."""
    rng = np.random.default_rng(seed)
    values = {"q": robot.random_configuration(rng), **{s: rng.normal(size=robot.nv) for s in ("qd", "qdd", "tau")}}
    kw = {"link": link_of(robot), "links": [link_of(robot)], "contacts": [(link_of(robot), "point", "world")]}
    kw["damping"] = 0.1  # a 6-row task on fewer joints: the damped inverse
    args = [values[s.name] for s in term.states]
    return getattr(robot, term.method)(*args, **{k: v for k, v in kw.items() if k in term.options})


def shapes(out):
    return tuple(shapes(o) for o in out) if isinstance(out, tuple) else np.shape(out)


# ------------------------------------------------------------------------------------------- Robot (api/robot.py)
def test_every_quantity_method_of_robot_has_a_row_and_every_row_a_method():
    assert len(BY_METHOD) == len(TERMS), "terms.TERMS: a method has two rows"
    methods = set(state_methods())
    assert GROUP <= methods, "Robot: the configuration group's methods are found"
    assert methods - GROUP - set(BY_METHOD) == set(), "Robot's state-taking methods without a row in terms.TERMS"
    assert set(BY_METHOD) - methods == set(), "rows of terms.TERMS that are not state-taking methods of Robot"


@pytest.mark.parametrize("term", TERMS, ids=lambda t: t.method)
def test_states_and_options_are_the_methods_arguments(term):
    params = list(state_methods()[term.method].parameters)[1:]
    got = [p for p in params if p in space.STATES]
    assert [s.name for s in term.states] == got, f"Robot.{term.method} (api/robot.py): its state arguments"
    assert params[: len(got)] == got, f"Robot.{term.method}: the states come first"
    assert list(term.options) == params[len(got) :], f"Robot.{term.method} (api/robot.py): its other arguments"
    for s in term.states:
        kind = "configuration" if s.name in space.CONFIGURATIONS else "force" if s.name == "tau" else "velocity"
        assert s.kind == kind, f"multibody/space.py CONFIGURATIONS / VELOCITIES: the kind of {term.method}'s {s.name}"


@pytest.mark.parametrize("which", ["fixed", "floating"])
def test_shapes_are_the_methods_outputs(which, request):
    robot = request.getfixturevalue(which)
    sizes = dict(nv=robot.nv, m=3, k=1, p=robot.inertial_parameters().size)
    for term in TERMS:
        got = shapes(call(robot, term))
        assert got == shape(term, **sizes), f"Robot.{term.method} (api/robot.py) on the {which} robot: output shape"


# ------------------------------------------------------------------------------------- codegen/compiled.py
KERNEL_ROWS = [t for t in TERMS if t.kernel]
TASK_ROWS = [t for t in TERMS if t.task]


def test_the_kernels_are_compiled_kernels():
    assert {t.kernel for t in KERNEL_ROWS} == set(compiled.KERNELS), "compiled.KERNELS: the kernels"
    for t in KERNEL_ROWS:
        fn, args = compiled.KERNELS[t.kernel]
        assert t.function is fn, f"compiled.KERNELS[{t.kernel!r}]: the function of {t.method}"
        assert tuple(s.name for s in t.states) == args, f"compiled.KERNELS[{t.kernel!r}]: the arguments"
        assert t.estimate == compiled.ESTIMATE[t.kernel], f"compiled.ESTIMATE[{t.kernel!r}]"
        assert t.rows_lines == compiled.ROWS_LINES_PER_BODY[t.kernel], f"compiled.ROWS_LINES_PER_BODY[{t.kernel!r}]"
        assert t.rows_limit == compiled.MAX_ROWS_OPS.get(t.kernel), f"compiled.MAX_ROWS_OPS[{t.kernel!r}]"
        assert compiled.TERM_KERNELS[t.symbol] == t.kernel, f"compiled.TERM_KERNELS[{t.symbol!r}]"
    assert set(compiled.ESTIMATE) == set(compiled.ROWS_LINES_PER_BODY) == set(compiled.KERNELS), "compiled.ESTIMATE"
    assert set(compiled.TERM_KERNELS) == {t.symbol for t in KERNEL_ROWS}, "compiled.TERM_KERNELS: the terms"
    shortcuts = {t.method: t.kernel for t in KERNEL_ROWS if t.shortcut}
    assert shortcuts == compiled.METHODS, "compiled.METHODS: the methods whose kernel has a shortcut"


def test_kernel_shapes_and_argument_sizes(floating):
    nv = floating.nv
    for t in KERNEL_ROWS:
        for s in t.states:
            size = floating.nq if s.kind == "configuration" else nv
            assert compiled.arg_size(floating, t.kernel, s.name) == size, f"compiled.arg_size: {t.kernel}'s {s.name}"
        if t.shortcut:  # out_shape is read by the shortcuts' kernels only
            want = shape(t, nv, which=t.kernel_shape or t.shape)
            assert compiled.out_shape(floating, t.kernel) == want, f"compiled.out_shape({t.kernel!r})"


def test_task_rows_are_task_kinds():
    assert set(KINDS) == set(compiled.TASK_KINDS), "compiled.TASK_KINDS: the kinds"
    for name, kind in KINDS.items():
        fn, _, _, per_body, _ = compiled.TASK_KINDS[name]
        assert kind.function is fn, f"compiled.TASK_KINDS[{name!r}]: the function"
        assert kind.estimate == (per_body, 0), f"compiled.TASK_KINDS[{name!r}]: the estimate per body"
        assert kind.rows_lines == compiled.TASK_ROWS_LINES_PER_BODY, "compiled.TASK_ROWS_LINES_PER_BODY"
    for t in TASK_ROWS:
        assert t.task[0] in KINDS, f"{t.method}: a task kind of compiled.TASK_KINDS"
        fields = (t.kernel, t.function, t.kernel_shape, t.checks, t.estimate, t.rows_lines, t.symbol)
        assert fields == (None, None, None, (), None, None, None), f"{t.method}: a task kernel's row has the kind's"
    assert {t.task[0] for t in TASK_ROWS} == set(KINDS), "terms.KINDS: a kind no row uses"


@pytest.fixture
def spied(fixed, monkeypatch):
    """The kernels each method runs on its full path: ``_kernels.run``'s ``(kernel, tail)``, the task kernels'
    ``(kind, key)`` of ``kernel_rows`` (on the generic backend both go on to the generic path)."""
    seen: list = []
    run, rows = _kernels.run, taskspace.kernel_rows

    def spy_run(robot, name, tail, matrix, **arrays):
        seen.append(("kernel", name, tail))
        return run(robot, name, tail, matrix, **arrays)

    def spy_rows(robot, kind, spec, xs):
        seen.append(("task", kind, spec, len(xs)))
        return rows(robot, kind, spec, xs)

    monkeypatch.setattr(_kernels, "run", spy_run)
    monkeypatch.setattr(taskspace, "kernel_rows", spy_rows)
    monkeypatch.setattr(contact, "kernel_rows", spy_rows)
    return fixed, seen


def test_each_method_runs_the_kernel_of_its_row(spied):
    robot, seen = spied
    for t in TERMS:
        seen.clear()
        call(robot, t)
        if t.kernel:
            tail = shape(t, robot.nv, which=t.kernel_shape or t.shape)
            assert ("kernel", t.kernel, tail) in seen, f"api/robot.py: Robot.{t.method} runs _kernels.run({t.kernel})"
        if t.task:
            kinds = [(s[1], s[2]) for s in seen if s[0] == "task"]
            assert kinds and kinds[0][0] == t.task[0], f"Robot.{t.method} runs a task kernel of kind {t.task[0]}"
            spec = kinds[0][1]
            if t.task[1] is not None:
                assert spec[0] == t.task[1], f"Robot.{t.method}: the term of its task kernel's key"
            name = compiled.task_name(t.task[0], spec)
            args = compiled.TASK_KERNELS[name][1]
            assert args == tuple(s.name for s in t.states), f"compiled.TASK_KINDS[{t.task[0]!r}]: the arguments"


# the lines of compiled._checks_source that make each check, recognised by their tolerance
CHECKS = {
    "articulated pivots": lambda lines, nv: all(line in lines for line in space.pivots_source(nv, "o")),
    "mass pivots": lambda lines, nv: any(f"> {taskspace.MASS_PIVOT_RTOL!r} * o[" in line for line in lines),
    "task regular": lambda lines, nv: any(f"< {1.0 / taskspace.SINGULAR_RTOL!r}:" in line for line in lines),
    "contacts regular": lambda lines, nv: any(re.search(r"> rtol \* o\[\d+ \+ k\]", line) for line in lines),
}


def test_checks_are_the_shortcuts_checks(spied):
    robot, seen = spied
    for t in KERNEL_ROWS + TASK_ROWS:
        if t.kernel:
            name = t.kernel
        else:
            seen.clear()
            call(robot, t)
            spec = next(s[2] for s in seen if s[0] == "task")
            name = compiled.task_name(t.task[0], spec)
        lines = compiled._checks_source(robot, name, "o")
        checks = KINDS[t.task[0]].checks if t.task else t.checks
        assert bool(lines) == bool(checks), f"compiled._checks_source({name!r}) of {t.method}: any checks"
        for check, made in CHECKS.items():
            assert made(lines, robot.nv) == (check in checks), f"compiled._checks_source of {t.method}: {check}"
    known = {c for t in TERMS for c in t.checks} | {c for k in KINDS.values() for c in k.checks}
    assert known <= set(CHECKS), "terms: a check this test does not know"


def test_shortcuts_are_the_policys(fixed):
    for t in TERMS:
        fn = inspect.unwrap(inspect.getattr_static(Robot, t.method))
        recipe = getattr(fn, "__shortcut__", None)
        has = t.method in compiled.METHODS or recipe is not None
        assert t.shortcut == has, f"compiled.METHODS / taskspace.shortcut: whether {t.method} has a shortcut"
        if recipe is None:
            continue
        opts = {"link": link_of(fixed), "links": [link_of(fixed)], "contacts": [(link_of(fixed), "point", "world")]}
        cut = recipe(fixed, **{k: v for k, v in opts.items() if k in t.options})
        assert cut.kind == t.task[0], f"taskspace.shortcut of {t.method}: its kernel's kind"
        assert t.task[1] is None or cut.spec[0] == t.task[1], f"taskspace.shortcut of {t.method}: its key's term"


def test_standalone_module_has_the_standalone_terms():
    src = compiled.standalone_module(Robot.from_urdf(robots.find("3r"), backend="compiled"))
    defined = set(re.findall(r"^def (\w+)\(", src, flags=re.M))
    for t in TERMS:
        assert (t.method in defined) == t.standalone, f"compiled.standalone_module: a function {t.method}"
        if t.kernel:
            has = f"{t.kernel}_tuple" in defined
            assert has == t.standalone, f"compiled.standalone_module: the kernel {t.kernel} of {t.method}"


# ------------------------------------------------------------------------------------- the other tables
def test_mimic_rules():
    for t in TERMS:
        if t.method in mimic.RULES:
            want = mimic.RULES[t.method]
        elif t.method in mimic.SAME_DEFINITION:
            want = "definition"
        elif t.method in vars(mimic.MimicRobot):
            want = "own"
        else:
            want = "refused"
        assert t.mimic == want, f"mimic.RULES / SAME_DEFINITION / MimicRobot: {t.method}"
    assert set(mimic.RULES) <= set(BY_METHOD), "mimic.RULES: a rule for a method without a row"


def test_sweep_terms_and_needs():
    rows = [t for t in TERMS if t.sweep]
    assert tuple(t.symbol for t in rows) == sweep.TERMS, "sweep.TERMS (in its order)"
    for t in rows:
        assert sweep.NEEDS[t.symbol] == tuple(s.name for s in t.states), f"sweep.NEEDS[{t.symbol!r}]"

    class Calls:  # records which Robot method sweep._terms calls for each term
        def __getattr__(self, name):
            return lambda *states: name

    st = {s: np.zeros(1) for s in sweep.STATES}
    called = sweep._terms(Calls(), sweep.TERMS, st)  # type: ignore[arg-type]
    for t in rows:
        assert called[t.symbol] == t.method, f"sweep._terms: the method of {t.symbol!r}"


def test_validate_terms():
    rows = [t for t in TERMS if t.validate]
    assert {t.validate for t in rows} == set(validate.TERMS) - {"qdd_residual"}, "validate.TERMS"
    src = inspect.getsource(validate._terms)  # the terms validate.compare computes with liescrew
    called = dict(re.findall(r'"(\w+)"\]? ?[:=] robot\.(\w+)\(', src))
    for t in rows:
        assert called.get(t.validate) == t.method, f"validate._terms: the method of {t.validate!r}"


def test_jax_functions():
    tree = ast.parse((SRC / "codegen" / "jax.py").read_text())
    build = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "_build")
    fs = next(n.value for n in ast.walk(build) if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "fs")
    names = {k.arg for k in fs.keywords} - GROUP  # integrate: the group's
    assert names == {t.method for t in TERMS if t.jax}, "codegen/jax.py: the functions of jax.functions"
    kernels = {
        n.args[0].value
        for n in ast.walk(build)
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "kernel" and isinstance(n.args[0], ast.Constant)
    }
    assert kernels == {t.kernel for t in TERMS if t.jax and t.kernel}, "codegen/jax.py: the kernels it runs"
    assert "potential_energy" in names and jaxgen.POTENTIAL not in compiled.KERNELS, "jaxgen.POTENTIAL: P's own kernel"
