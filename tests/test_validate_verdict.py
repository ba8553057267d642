"""The verdict of the comparison with Pinocchio (liescrew.tools.validate): a robot passes only if every term agrees,
and of the two paths of every backend (the whole batch, one configuration at a time) the worse is reported.

Each test puts one error of a known size into one term (of a report, or of the robot's methods on one of the two
paths) and checks that the verdict fails and names that term with that error."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.tools import validate

OFF = 1e-6  # an error far above the tolerance (1e-9) and far below any term's size on the 3R arm


@pytest.mark.parametrize("bad", validate.TERMS)
def test_a_report_fails_when_any_one_term_disagrees(bad):
    """Every term but one at zero error: the report still fails, and the one term is the one above its bound."""
    report = validate.Report("r", "r.urdf", 3, 5, errors={t: 0.0 for t in validate.TERMS})
    assert report.status == "PASS"
    report.errors[bad] = 10 * report.tolerance
    assert report.status == "FAIL" and not report.passed
    assert [t for t, e in report.errors.items() if e > report.tolerance_of(t)] == [bad]
    # within its own wider bound (term_tolerance: q̈ of an ill-conditioned M) the term passes again
    report.term_tolerance[bad] = 100 * report.tolerance
    assert report.status == "PASS"


def _offset(monkeypatch, method: str, one_configuration: bool) -> None:
    """``Robot.<method>`` off by ``OFF`` in every entry on one path only: one configuration (``q`` of shape
    ``(nq,)``) or the batch (``q`` of shape ``(B, nq)``)."""
    original = getattr(Robot, method)

    def off(self, q, *args, **kwargs):
        out = original(self, q, *args, **kwargs)
        return out + OFF if (np.ndim(q) == 1) == one_configuration else out

    monkeypatch.setattr(Robot, method, off)


def _compare() -> validate.Report:
    return validate.compare(robots.find("3r"), samples=4, methods=("recursive",), backend="generic")


@pytest.mark.parametrize("method, term", [("gravity_vector", "N"), ("coriolis_matrix", "C")])
@pytest.mark.parametrize("one_configuration", [True, False], ids=["one-configuration", "batch"])
def test_the_worse_of_the_two_paths_is_reported(monkeypatch, method, term, one_configuration):
    """One term off on one of the two paths (the other right): the report keeps the wrong one, fails, and names
    that term with the error put in; the others pass."""
    expected = _expected(method)
    _offset(monkeypatch, method, one_configuration)
    report = _compare()
    assert report.status == "FAIL"
    failing = {t: e for t, e in report.errors.items() if e > report.tolerance_of(t)}
    assert set(failing) == {term}
    assert failing[term] == pytest.approx(expected, rel=1e-9)


def _expected(method: str) -> float:
    """The relative error ``OFF`` makes: ``max_s OFF / max(1, max|term_s|)`` over the comparison's states."""
    robot = Robot.from_urdf(robots.find("3r"), backend="generic")
    q, qd, _ = validate.random_states(robot, 4, seed=0)
    f = getattr(robot, method)
    ref = f(q) if method == "gravity_vector" else f(q, qd)  # the batch path: right in either case
    return max(OFF / max(1.0, float(np.abs(r).max())) for r in ref)


def test_a_robot_that_agrees_passes():
    """The control: nothing put off, the same comparison passes (so the failures above are the offsets')."""
    assert _compare().status == "PASS"
