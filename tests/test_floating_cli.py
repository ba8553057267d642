"""`--floating` on the command line: validate, info, dynamics, simulate (in-process, through ``cli.main``)."""

from __future__ import annotations

import json

import numpy as np

from liescrew import Robot, cli, robots

SOLO = str(robots.find("solo12"))


def run(capsys, *args) -> tuple[int, str, str]:
    rc = cli.main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_validate_floating(capsys):
    rc, out, _ = run(capsys, "validate", "--floating", SOLO, "--samples", "2")
    assert rc == 0, out
    assert "floating base (Pinocchio's JointModelFreeFlyer)" in out and "(18 dof, solo12.urdf)  PASS" in out


def test_info_floating(capsys):
    rc, out, _ = run(capsys, "info", SOLO, "--floating")
    assert rc == 0
    assert "floating base: the root link 'base_link' is a free body" in out and "7 + 12 = 19" in out


def test_dynamics_floating_matches_the_library(capsys):
    pose = "0.1,0.2,0.3,0.7071067811865476,0,0.7071067811865476,0"
    rc, out, err = run(
        capsys,
        "dynamics",
        SOLO,
        "--floating",
        "--base-pose",
        pose,
        "--base-twist",
        "0.1,0,0.2,0,0.3,0",
        "--q",
        "FL_KFE=0.5",
        "--json",
    )
    assert rc == 0, err
    res = json.loads(out)
    robot = Robot.from_urdf(SOLO, floating=True)
    q = np.concatenate([[0.1, 0.2, 0.3, 0.7071067811865476, 0, 0.7071067811865476, 0], np.zeros(12)])
    q[7 + robot.joint_names.index("FL_KFE")] = 0.5
    v = np.concatenate([[0.1, 0, 0.2, 0, 0.3, 0], np.zeros(12)])
    assert res["joint_names"][:6] == list(cli.BASE_NAMES) and len(res["M"]) == 18
    np.testing.assert_allclose(res["tau"], robot.inverse_dynamics(q, v, np.zeros(18)), atol=1e-12)
    rc, out, err = run(
        capsys, "dynamics", SOLO, "--floating", "--tau", ",".join(["0"] * 12), "--base-wrench", "0,0,0,0,0,30", "--json"
    )
    assert rc == 0, err
    tau = np.concatenate([[0, 0, 0, 0, 0, 30.0], np.zeros(12)])
    np.testing.assert_allclose(
        json.loads(out)["qdd"], robot.forward_dynamics(robot.neutral(), np.zeros(18), tau), atol=1e-12
    )


def test_floating_errors_are_clear(capsys):
    rc, _, err = run(capsys, "dynamics", SOLO, "--base-pose", "0,0,0,1,0,0,0")
    assert rc == 2 and "--base-pose needs --floating" in err
    rc, _, err = run(capsys, "dynamics", SOLO, "--floating", "--base-pose", "0,0,0,2,0,0,0")
    assert rc == 2 and "must have norm 1" in err
    rc, _, err = run(capsys, "dynamics", SOLO, "--floating", "--base-pose", "0,0,0,1")
    assert rc == 2 and "--base-pose (x,y,z,qw,qx,qy,qz): expected 7 comma-separated values, got 4" in err


def test_simulate_floating_in_free_flight(capsys, tmp_path):
    rc, out, err = run(
        capsys,
        "simulate",
        SOLO,
        "--floating",
        "--gravity",
        "0,0,0",
        "--t",
        "0.02",
        "--quiet",
        "--base-twist",
        "0,1,0,0,0,0",
        "--qd0",
        "FL_HFE=2",
        "--plot",
        str(tmp_path / "f.png"),
    )
    assert rc == 0, err
    assert "floating base, 20 steps" in out and "spatial momentum about the world origin" in out
    assert "quaternion (w, x, y, z)" in out and (tmp_path / "f.png").stat().st_size > 1000
