"""Shared fixtures: the robots the tests use, real and random (random ones are written as URDF files)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

# The suite runs the "compiled" backend unless told otherwise (LIESCREW_BACKEND): numba compiles each robot's
# kernels at 0.2-1 ms per generated line, so the numba tests name it explicitly, on small robots. Generated code
# goes to a cache inside the checkout (never the user's), kept between runs like pytest's own.
os.environ.setdefault("LIESCREW_BACKEND", "compiled")
os.environ.setdefault("LIESCREW_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".pytest_cache" / "liescrew"))

from liescrew import Robot, robots

# Pinocchio is part of the test extra: a missing one is an install error, never a skip.

from liescrew.multibody import random_robot
import pinocchio  # noqa: F401
import numba  # noqa: F401  (the numba backend is tested too: part of the test extra)

STANDARD = dict(robots.STANDARD)  # label -> lookup name

# No test depends on the machine's speed: hypothesis has no deadline and no health check for slow examples (a
# loaded 2-core machine is slow; only benchmarks/ measure time).
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("liescrew", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("liescrew")

# `pytest -m "not slow"` is the inner loop. Slow, besides the tests marked so by hand: what compiles with numba
# (a test or parameter named for it: 0.2-1 ms per generated line, seconds for a small robot's kernels on a loaded
# machine), what starts a Dask cluster (the fixtures below), and `validate --all` (every robot of
# example-robot-data in a subprocess).
SLOW_FIXTURES = {"client1", "client2"}
SLOW_NAMES = ("numba", "validate_all")
# and the tests that took more than 5 s in `pytest --durations` (2026-12-17, a loaded 2-core AMD EPYC): each runs
# the command line in subprocesses over several robots, or pytest itself
SLOW_TESTS = {
    "test_the_test_suite_writes_a_validation_report",  # 88 s: runs pytest in a subprocess
    "test_validate_standard_robots",  # 63 s
    "test_dzhanibekov_measures_the_flip_and_plots",  # 29 s
    "test_help_documents_validate",  # 22 s
    "test_dynamics_tables_and_json",  # 13 s
    "test_simulate_prints_energy_and_plots",  # 9 s
    "test_simulate_rejects_bad_states",  # 5 s
    "test_a_kernel_numba_fails_to_compile_runs_on_compiled",  # 15 s
}


# and, by node id, every other test that took 1 s or more from an empty cache (tests/slow_tests.txt)
SLOW_IDS = {
    line.split()[0]
    for line in (Path(__file__).parent / "slow_tests.txt").read_text().splitlines()
    if line.strip() and not line.startswith("#")
}


# The modules whose tests take longest (pytest --durations, 2026-12-24, from an empty cache), run first: with
# work stealing (-n 2 --dist worksteal) a run then ends on short tests, not on one long test while the other
# worker idles. Within a module the order is the file's (its module-scoped fixtures are made once).
FIRST = ("test_queries.py", "test_jax.py", "test_readme.py", "test_floating.py", "test_identify.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: k for k, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(Path(str(item.fspath)).name, len(FIRST)))  # stable: the rest as collected
    for item in items:
        name = item.name.split("[")[0]
        if (
            SLOW_FIXTURES & set(getattr(item, "fixturenames", ()))
            or any(w in item.name for w in SLOW_NAMES)
            or name in SLOW_TESTS
            or item.nodeid in SLOW_IDS
        ):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def random_files(tmp_path_factory):
    """``make(n, seed, tree=False, **kw) -> path`` writes a random robot's URDF once per session."""
    folder = tmp_path_factory.mktemp("random_robots")
    cache: dict = {}

    def make(n: int, seed: int, tree: bool = False, **kw) -> str:
        key = (n, seed, tree, tuple(sorted(kw.items())))
        if key not in cache:
            path = folder / f"{'tree' if tree else 'chain'}_{n}_{seed}_{len(cache)}.urdf"
            path.write_text(random_robot.random_urdf(n, seed, tree=tree, **kw))
            cache[key] = str(path)
        return cache[key]

    return make


@pytest.fixture(scope="session")
def arm3r() -> Robot:
    return Robot.from_urdf(robots.find("3r"))


def central(f, x, h=1e-6):
    """``∂f/∂x`` by central differences over the last axis, ``(..., n)`` → ``(..., m, n)`` (tests only: the
    library never differentiates numerically)."""
    cols = []
    for k in range(x.shape[-1]):
        e = np.zeros(x.shape[-1])
        e[k] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def on_the_group(robot: Robot, f, q, h=1e-6):
    """``∂f(q ⊕ δ)/∂δ`` at ``δ = 0`` by central differences, ``(..., nq)`` → ``(..., m, nv)``: ``q ⊕ δ`` is
    ``Robot.integrate`` (a floating base moves along its body twist; joints plainly)."""
    cols = []
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        cols.append((f(robot.integrate(q, e)) - f(robot.integrate(q, -e))) / (2 * h))
    return np.stack(cols, axis=-1)


def states(robot: Robot, batch: tuple[int, ...] = (), seed: int = 0):
    rng = np.random.default_rng(seed)
    shape = batch + (robot.dof,)
    return rng.uniform(-np.pi, np.pi, shape), rng.normal(size=shape), rng.normal(size=shape)


# ---------------------------------------------------------------------------- the validation report
# The Pinocchio comparisons record each Report here before asserting on it; at the end of the session the
# same reports are written to reports/ (or $LIESCREW_REPORT_DIR) and summarised in the terminal.
def pytest_configure(config):
    config._liescrew_reports = []


@pytest.fixture(scope="session")
def validation_log(request):
    return request.config._liescrew_reports


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """pytest-xdist (`-n 2`): the controller gathers each worker's reports, written once at its session's end."""
    from liescrew.tools import validate

    out = getattr(node, "workeroutput", {})  # none when the worker crashed (its error is reported by xdist)
    node.config._liescrew_reports += [validate.Report(**d) for d in out.get("liescrew_reports", ())]


def pytest_sessionfinish(session, exitstatus):
    import dataclasses
    import json
    import os
    from pathlib import Path

    from liescrew.tools import validate

    reports = getattr(session.config, "_liescrew_reports", [])
    if hasattr(session.config, "workeroutput"):  # a pytest-xdist worker: its controller writes the report
        # plain Python values only (execnet cannot send a NumPy scalar): through JSON, NumPy's .tolist() for the rest
        session.config.workeroutput["liescrew_reports"] = [
            json.loads(json.dumps(dataclasses.asdict(r), default=lambda x: x.tolist())) for r in reports
        ]
        return
    if not reports:
        return
    out = Path(os.environ.get("LIESCREW_REPORT_DIR", Path(__file__).resolve().parents[1] / "reports"))
    out.mkdir(parents=True, exist_ok=True)
    env = validate.environment()
    (out / "validation.md").write_text(validate.markdown(reports, env, title="liescrew validation report (pytest)"))
    (out / "validation.json").write_text(
        json.dumps({"environment": env, "robots": [r.as_dict() for r in reports]}, indent=1)
    )
    validate.figure(reports, out / "validation.png")
    session.config._liescrew_report_dir = out


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    reports = getattr(config, "_liescrew_reports", [])
    if not reports:
        return
    tr = terminalreporter
    tr.section("liescrew vs Pinocchio")
    tr.write_line(f"{'robot':<28} {'dof':>4} {'worst term':<14} {'error':>9} {'states':>6}  verdict")
    for r in reports:
        if r.reason is not None:
            tr.write_line(f"{r.name:<28} {r.dof:>4} {'—':<14} {'—':>9} {0:>6}  not checked: {r.reason}")
            continue
        term, err = max(r.errors.items(), key=lambda kv: kv[1])
        tr.write_line(
            f"{r.name:<28} {r.dof:>4} {term:<14} {err:>9.1e} {r.samples:>6}  "
            f"{'pass' if r.passed else 'FAIL'} (tolerance {r.tolerance:g})"
        )
    where = getattr(config, "_liescrew_report_dir", None)
    if where is not None:
        tr.write_line(f"report: {where}/validation.md, validation.json, validation.png")
