"""`liescrew info`, `liescrew dynamics`, `liescrew validate --all/--json/--markdown`, and the pytest report,
driven as a user would (subprocess)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from liescrew import Robot, robots
from liescrew.multibody import random_robot

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str, rc: int = 0, env=None) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-m", "liescrew", *args], capture_output=True, text=True, timeout=3600, env=env)
    assert p.returncode == rc, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    return p


def test_info_lists_joints_links_and_masses():
    out = run("info", str(robots.find("3r"))).stdout
    assert "3r: 3 dof" in out and "root link 'base'" in out
    assert "joint2" in out and "revolute" in out and "(0, 1, 0)" in out and "tool_joint" in out and "fixed" in out
    assert "link2" in out and "total mass 6.5 kg" in out
    assert "0.1" in out  # damping


def test_info_on_a_tree_and_a_mimic_joint(tmp_path):
    tree = tmp_path / "tree.urdf"
    tree.write_text(random_robot.random_urdf(5, 3, tree=True))
    assert "5 dof" in run("info", str(tree)).stdout
    arm = tmp_path / "mimic.urdf"
    text = (ROOT / "robots" / "3r.urdf").read_text()
    arm.write_text(
        text.replace(
            '<dynamics damping="0.05" friction="0.02"/>',
            '<dynamics damping="0.05" friction="0.02"/><mimic joint="joint2" multiplier="-1"/>',
        )
    )
    out = run("info", str(arm)).stdout
    assert "revolute mimic" in out and "joint3 are independent coordinates" in out


def test_dynamics_tables_and_json():
    urdf = str(robots.find("3r"))
    out = run("dynamics", urdf, "--q", "0.1,0.2,0.3", "--qd", "joint3=1").stdout
    for label in ("M(q)", "C(q, q̇)", "N(q)", "τ = M q̈ + C q̇ + N", "joint1", "joint3"):
        assert label in out
    data = json.loads(run("dynamics", urdf, "--q", "0.1,0.2,0.3", "--qd", "joint3=1", "--json").stdout)
    robot = Robot.from_urdf(urdf)
    q, qd = np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, 1.0])
    assert data["joint_names"] == list(robot.joint_names)
    np.testing.assert_allclose(data["M"], robot.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(data["C"], robot.coriolis_matrix(q, qd), atol=1e-12)
    np.testing.assert_allclose(data["N"], robot.gravity_vector(q), atol=1e-12)
    np.testing.assert_allclose(data["tau"], robot.inverse_dynamics(q, qd, np.zeros(3)), atol=1e-12)
    assert "qdd" not in data


def test_dynamics_forward_in_degrees():
    urdf = str(robots.find("3r"))
    data = json.loads(run("dynamics", urdf, "--q", "10,20,30", "--deg", "--tau", "joint2=5", "--json").stdout)
    robot = Robot.from_urdf(urdf)
    q = np.radians([10, 20, 30])
    np.testing.assert_allclose(data["qdd"], robot.forward_dynamics(q, np.zeros(3), [0, 5, 0]), atol=1e-10)
    assert "q̈ = M⁻¹" in run("dynamics", urdf, "--q", "0,0,0", "--tau", "0,0,0").stdout


def test_dynamics_errors():
    urdf = str(robots.find("3r"))
    assert "expected 3 values" in run("dynamics", urdf, "--q", "1,2", rc=2).stderr
    assert "no moving joint named 'wrist'" in run("dynamics", urdf, "--q", "wrist=1", rc=2).stderr
    assert "not both" in run("dynamics", urdf, "--qdd", "0,0,0", "--tau", "0,0,0", rc=2).stderr
    assert "not found" in run("dynamics", "missing.urdf", rc=2).stderr


def test_validate_json_and_markdown(tmp_path):
    md = tmp_path / "report.md"
    p = run("validate", str(robots.find("3r")), "--samples", "2", "--json", "--markdown", str(md))
    data = json.loads(p.stdout)
    assert len(data) == 1 and data[0]["name"] == "3r" and data[0]["dof"] == 3 and data[0]["passed"] is True
    assert set(data[0]["errors"]) >= {"M", "C", "N", "K", "P", "tau", "qdd", "qdd_residual", "M:lagrange"}
    text = md.read_text()
    assert "| 3r | 3 |" in text and "pass" in text and "numpy" in text


def test_validate_all_lists_every_robot_and_never_crashes():
    p = run("validate", "--all", "--samples", "2", "--json")
    data = json.loads(p.stdout)
    names = {r["name"] for r in data}
    assert len(data) == len(robots.example_robots()) >= 50
    assert {"panda", "talos_full_v2", "ur5_robot", "solo"} <= names
    by = {r["name"]: r for r in data}
    assert by["panda"]["passed"] and by["talos_full_v2"]["passed"]
    # exactly these files cannot be checked, each for its own reason (ur3 has no links; the two drones have no
    # moving joint, so nothing would be compared); tiago's non-PSD antenna (welded to the base) and
    # romeo_laas_small load with a warning and are checked
    not_checked = {r["name"]: r["reason"] for r in data if "reason" in r}
    assert set(not_checked) == {"ur3", "quadrotor_base", "iris_simple"}, not_checked
    assert "has no links" in not_checked["ur3"]
    assert all(not_checked[n] == "no moving joint: nothing to compare" for n in ("quadrotor_base", "iris_simple"))
    assert sum(r["passed"] for r in data) == len(data) - 3
    for name in ("tiago", "tiago_dual", "tiago_no_hand", "romeo_laas_small"):
        assert by[name]["passed"] and by[name]["dof"] > 0, by[name]
    assert all(("reason" in r) != bool(r["errors"]) for r in data)
    failed = [r["name"] for r in data if "reason" not in r and not r["passed"]]
    assert not failed, failed
    # ill-conditioned robots: q̈ within n κ(M) ε, and Pinocchio's own equation of motion met to 1e-9
    assert "qdd" in by["icub"]["term_tolerance"] and by["icub"]["errors"]["qdd_residual"] <= 1e-9
    # a joint that moves no mass: everything but q̈ compared
    assert "RThumb3" in by["romeo"]["note"] and "qdd" not in by["romeo"]["errors"] and by["romeo"]["passed"]


def test_validate_all_summary_and_progress():
    # the generic kernels: the compiled code of every robot is held to Pinocchio by the test above (this one is
    # about the summary and the progress; it took 73 s on the compiled backend, even with its code cached)
    p = run("validate", "--all", "--samples", "1", "--backend", "generic")
    assert "68 robots: 65 pass, 0 fail, 3 not checked" in p.stdout
    assert "\r" not in p.stderr and "validating" not in p.stderr  # not a terminal: no progress frames


def test_progress_bar_on_a_terminal(monkeypatch):
    import io
    import sys

    from liescrew.tools.simulate import _Progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    bar = _Progress(50, True, "simulating")
    for k in range(1, 51):
        bar(k)
    assert "simulating" in err.getvalue() and "100%" in err.getvalue()
    quiet = Tty()
    monkeypatch.setattr(sys, "stderr", quiet)
    _Progress(50, False)(50)
    assert quiet.getvalue() == ""


def test_the_test_suite_writes_a_validation_report(tmp_path):
    env = dict(os.environ, LIESCREW_REPORT_DIR=str(tmp_path))
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            str(ROOT / "tests" / "test_pinocchio.py"),
            "-k",
            "standard_robots",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "liescrew vs Pinocchio" in p.stdout and "double_pendulum" in p.stdout  # the terminal summary
    report = json.loads((tmp_path / "validation.json").read_text())
    assert {"liescrew", "pinocchio", "numpy", "machine", "date"} <= set(report["environment"])
    names = [r["name"] for r in report["robots"]]
    assert [x for x in names if "[" not in x] == ["3r", "ur5", "kinova", "double_pendulum"]  # the compiled backend
    assert {"3r [generic]", "3r [numba]", "double_pendulum [numba]", "kinova [generic]"} <= set(names)
    assert all(r["passed"] and r["samples"] == 10 and r["tolerance"] == 1e-9 for r in report["robots"])
    assert "| ur5 | 6 |" in (tmp_path / "validation.md").read_text()
    assert (tmp_path / "validation.png").read_bytes()[:4] == b"\x89PNG"


def test_degrees_leave_prismatic_joints_in_metres(tmp_path):
    path = tmp_path / "mixed.urdf"
    path.write_text(random_robot.random_urdf(3, 9, kinds=("revolute", "prismatic"), fixed_fraction=0.0))
    robot = Robot.from_urdf(path)
    assert "prismatic" in robot.joint_types and "revolute" in robot.joint_types
    data = json.loads(run("dynamics", str(path), "--q", "30,0.2,45", "--deg", "--json").stdout)
    q = np.array([30.0, 0.2, 45.0])
    q = np.where([t != "prismatic" for t in robot.joint_types], np.radians(q), q)
    np.testing.assert_allclose(data["N"], robot.gravity_vector(q), atol=1e-12)
