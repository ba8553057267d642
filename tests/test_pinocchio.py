"""Layer 3: every term against Pinocchio, on the standard robots, real trees and random chains and trees.

Relative error per term: ``max|ours − pin| / max(1, max|pin|) ≤ 1e-9``, for the recursive (default) and
the Lagrangian methods. The comparison itself is :func:`liescrew.tools.validate.compare`, the same code that
``liescrew validate`` runs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from liescrew import Robot, robots
from liescrew.tools import validate

TOL = validate.TOLERANCE
# The comparisons run on each backend. numba (installed by the test extra) compiles each robot's kernels at
# 0.2-1 ms per generated line (seconds per robot and kernel on a loaded 2-core machine), so it takes the two
# smallest standard robots here; it runs the very source that "compiled" runs, which every robot below checks,
# and test_compiled.py holds it to the generic kernels on random chains and trees, single and batched.
BACKENDS = ["generic", "compiled"]


def backends(label: str) -> list[str]:
    return BACKENDS + (["numba"] if label in ("3r", "double_pendulum") else [])


def check(report: validate.Report, log: list, expect_terms: int = 15) -> None:
    log.append(report)  # the validation report shows exactly what is asserted here
    # every term is held to 1e-9 here, even q̈ where the validator would allow n κ(M) ε (Talos: 1e-8)
    bad = {k: v for k, v in report.errors.items() if not v <= TOL}
    assert not bad, f"{report.name}: terms off against Pinocchio: {bad}"
    assert len(report.errors) == expect_terms  # every term of both methods was compared
    assert report.passed


def named(label: str, backend: str) -> str:
    return label if backend == "compiled" else f"{label} [{backend}]"


@pytest.mark.parametrize("label,backend", [(label, b) for label, _ in robots.STANDARD for b in backends(label)])
def test_standard_robots(label, backend, validation_log):
    rep = validate.compare(
        robots.find(dict(robots.STANDARD)[label]), samples=10, seed=1, name=named(label, backend), backend=backend
    )
    check(rep, validation_log)


@pytest.mark.parametrize("backend", ["generic", "compiled"])
@pytest.mark.parametrize("name", ["panda", "talos_full_v2"])
def test_trees(name, backend, validation_log):
    methods = ("recursive", "lagrange") if name == "panda" and backend == "compiled" else ("recursive",)
    rep = validate.compare(
        robots.find(name), samples=4, seed=2, methods=methods, name=named(name, backend), backend=backend
    )
    check(rep, validation_log, expect_terms=15 if len(methods) == 2 else 8)


@pytest.mark.parametrize("backend", ["generic", "compiled"])
@pytest.mark.parametrize("seed", range(6))
def test_random_chains(random_files, seed, backend, validation_log):
    n = [3, 6, 10, 15, 8, 20][seed]
    check(validate.compare(random_files(n, 100 + seed), samples=4, seed=seed, backend=backend), validation_log)


def test_random_aligned_chain(random_files, validation_log):
    check(validate.compare(random_files(8, 7, aligned=True), samples=4), validation_log)


@pytest.mark.parametrize("backend", ["generic", "compiled"])
@pytest.mark.parametrize("seed", range(6))
def test_random_trees(random_files, seed, backend, validation_log):
    n = [4, 7, 12, 16, 9, 25][seed]
    check(
        validate.compare(random_files(n, 200 + seed, tree=True), samples=4, seed=seed, backend=backend), validation_log
    )


def test_gravity_vector_is_passed_on(random_files, validation_log):
    rep = validate.compare(random_files(6, 300), samples=3, gravity=(1.0, 2.0, -3.0), name="random_chain_6 g=(1,2,-3)")
    check(rep, validation_log)


def test_joint_order_matches_pinocchio(random_files):
    for seed in range(5):
        path = random_files(14, 400 + seed, tree=True)
        assert list(Robot.from_urdf(path).joint_names) == list(pin.buildModelFromUrdf(path).names[1:])


@pytest.mark.parametrize("which", ["3r", "kinova", "random"])
def test_mass_matrix_derivative_against_finite_differences_of_pinocchio_crba(which, random_files):
    path = random_files(7, 500, tree=True) if which == "random" else robots.find(dict(robots.STANDARD)[which])
    robot = Robot.from_urdf(path)
    ref = validate.PinocchioModel(robot, path)
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, robot.dof)
    n, h = robot.dof, 1e-6

    def M_pin(x):
        M = pin.crba(ref.model, ref.data, ref.q(x)).copy()
        M = np.triu(M) + np.triu(M, 1).T
        return M[np.ix_(ref.idx_v, ref.idx_v)]

    dM = np.stack([(M_pin(q + h * e) - M_pin(q - h * e)) / (2 * h) for e in np.eye(n)], axis=-1)
    assert validate.relative_error(robot.mass_matrix_derivative(q), dM) < 1e-7
    G = 0.5 * (dM + np.swapaxes(dM, 1, 2) - np.transpose(dM, (2, 0, 1)))
    assert validate.relative_error(robot.christoffel_symbols(q), G) < 1e-7


def test_a_wrong_model_is_caught(tmp_path):
    """The comparison can fail: a robot whose inertia differs from its URDF is reported off."""
    path = robots.find("3r")
    robot = Robot.from_urdf(path)
    ref = validate.PinocchioModel(robot, path)
    from dataclasses import replace

    heavier = replace(robot, inertia=robot.inertia * 1.001)
    q = np.array([0.1, 0.2, 0.3])
    M_pin = ref.terms(q, q, q, q)["M"]
    assert validate.relative_error(robot.mass_matrix(q), M_pin) < TOL
    assert validate.relative_error(heavier.mass_matrix(q), M_pin) > TOL
