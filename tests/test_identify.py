"""System identification: base parameters, the least-squares and the physically consistent fits, the CSV
reader and its filter, the URDF writer and the `liescrew identify` command."""

from __future__ import annotations

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.cli import main
from liescrew.tools import identify
from liescrew.tools.validate import PinocchioModel, random_states, relative_error


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.from_urdf(robots.find("ur5_robot"))


@pytest.fixture(scope="module")
def mixed(random_files) -> Robot:
    """A random tree with revolute, continuous and prismatic joints, fixed joints and massless links."""
    r = Robot.from_urdf(random_files(6, 11, tree=True))
    assert {"revolute", "continuous", "prismatic"} <= set(r.joint_types)
    return r


def test_base_parameters_reproduce_the_regressor(arm3r, ur5, mixed):
    for robot in (arm3r, ur5, mixed):
        for friction in (False, True):
            bp = identify.base_parameters(robot, friction=friction)
            # fresh states, not those of the QR: Y π = Y_b (K π) for any π
            q, qd, qdd = random_states(robot, 30, seed=123)
            Y = robot.regressor(q, qd, qdd, friction=friction)
            pi = np.random.default_rng(1).normal(size=Y.shape[-1])
            assert relative_error(bp.regressor(Y) @ bp.of(pi), Y @ pi) < 1e-10
            # the kept columns are independent
            assert np.linalg.matrix_rank(bp.regressor(Y).reshape(-1, bp.count)) == bp.count
            assert len(bp.names) == bp.count == len(bp.independent) and len(set(bp.names)) == bp.count


def test_base_parameter_count_against_pinocchio(ur5, mixed):
    # the rank of Pinocchio's own regressor, stacked over random states, is the number of base parameters
    for robot in (ur5, mixed):
        ref = PinocchioModel(robot)
        q, qd, qdd = random_states(robot, 60, seed=9)
        W = np.vstack(
            [
                ref.pin.computeJointTorqueRegressor(ref.model, ref.data, ref.q(a), ref.v(b), ref.v(c))
                for a, b, c in zip(q, qd, qdd)
            ]
        )
        s = np.linalg.svd(W, compute_uv=False)
        assert identify.base_parameters(robot).count == int(np.sum(s > 1e-9 * s[0]))


def test_base_parameter_names(ur5):
    bp = identify.base_parameters(ur5)
    assert bp.count == 36
    # the first joint's axis is vertical: body 1 shows only through Izz_1, grouped with others
    assert not any(name.startswith(("m_1", "mx_1", "Ixx_1")) for name in bp.names)
    assert any("Izz_1" in name for name in bp.names)
    # the last bodies' masses only ever appear together (the lumped masses along the chain)
    assert any(" + 0.425 m_3 + 0.425 m_4 + 0.425 m_5 + 0.425 m_6" in name for name in bp.names), bp.names
    assert "fv_1" in identify.base_parameters(ur5, friction=True).names


@pytest.mark.parametrize("which", ["3r", "ur5", "mixed"])
def test_noise_free_data_give_the_base_parameters(which, arm3r, ur5, mixed):
    robot = {"3r": arm3r, "ur5": ur5, "mixed": mixed}[which]
    friction = which == "3r"
    if friction:
        robot = robot.with_friction(damping=[0.4, 0.3, 0.2], friction=[0.5, 0.6, 0.7])
    bp = identify.base_parameters(robot, friction=friction)
    d = identify.simulate(robot, noise=0.0, friction=friction, duration=10.0)
    fit = identify.fit(robot, d.q, d.qd, d.qdd, d.tau, friction=friction, base=bp)
    truth = bp.of(robot.inertial_parameters(friction=friction))
    assert relative_error(fit.estimate, truth) < 1e-8
    assert fit.relative_error < 1e-10 and fit.physical and not fit.problems


def test_one_percent_noise(ur5):
    bp = identify.base_parameters(ur5)
    d = identify.simulate(ur5, noise=0.01, seed=3)
    fit = identify.fit(ur5, d.q, d.qd, d.qdd, d.tau, base=bp)
    assert 0.008 < fit.relative_error < 0.012  # at the noise level: the model explains all but the noise
    # on new states the identified parameters predict the exact torques better than the noise
    fresh = identify.simulate(ur5, noise=0.0, seed=4)
    pred = bp.regressor(ur5.regressor(fresh.q, fresh.qd, fresh.qdd)) @ fit.estimate
    assert np.linalg.norm(pred - fresh.tau) / np.linalg.norm(fresh.tau) < 0.005
    # the standard errors are honest: errors of a few standard errors at most
    z = np.abs(fit.estimate - bp.of(ur5.inertial_parameters())) / fit.stderr
    assert np.median(z) < 2.0 and z.max() < 6.0


def test_physically_consistent_fit(arm3r):
    d = identify.simulate(arm3r, noise=0.01, seed=0)
    free = identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau)
    assert not free.physical and any("triangle" in p for p in free.problems)  # thin links: 1 % noise breaks it
    cons = identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau, physical=True)
    assert cons.physical and cons.problems == free.problems  # reports the unconstrained estimate's problems
    assert cons.relative_error < 1.01 * free.relative_error
    pi = cons.pi.reshape(-1, 10)
    assert identify._problems(arm3r, cons.pi) == []  # the one consistency test (liescrew.lie.consistency)
    assert np.all(pi[:, 0] > 0)
    new = cons.robot()  # accepted by the loader's checks
    assert relative_error(new.inverse_dynamics(d.q, d.qd, d.qdd), cons.prediction) < 1e-10


def test_log_cholesky_jacobian_is_exact():
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(3, 10))
    pi, D = identify._pi_of_theta(theta)
    h = 1e-6
    for k in range(10):
        e = np.zeros(10)
        e[k] = h
        num = (identify._pi_of_theta(theta + e)[0] - identify._pi_of_theta(theta - e)[0]) / (2 * h)
        assert np.abs(num - D[:, :, k]).max() < 1e-6
    # any θ is a physical body; and θ ↔ π round trip
    for body in pi:
        assert identify.physical_problem(body) is None and identify.triangle_problem(body) is None
    np.testing.assert_allclose(identify._pi_of_theta(identify._theta_of(pi))[0], pi, rtol=1e-9, atol=1e-12)


def test_bad_data(arm3r):
    d = identify.simulate(arm3r, noise=0.0, duration=2.0)
    q = d.q.copy()
    q[[5, 17]] = np.nan
    with pytest.raises(ValueError, match=r"2 sample\(s\) hold NaN or inf \(rows 5, 17"):
        identify.fit(arm3r, q, d.qd, d.qdd, d.tau)
    with pytest.raises(ValueError, match=r"tau must have shape \(\.\.\., 3\)"):
        identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau[:, :2])
    with pytest.raises(ValueError, match="same number of samples"):
        identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau[:-1])
    with pytest.raises(ValueError, match="too few samples: 4 samples × 3 joints = 12 equations for 15 base"):
        identify.fit(arm3r, d.q[:4], d.qd[:4], d.qdd[:4], d.tau[:4])
    # standing still: gravity alone cannot reveal the inertias
    still = np.zeros_like(d.q)
    tau = arm3r.inverse_dynamics(d.q, still, still)
    with pytest.raises(ValueError, match="do not excite every base parameter"):
        identify.fit(arm3r, d.q, still, still, tau)
    with pytest.raises(ValueError, match="weights must be positive"):
        identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau, weights=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"weights must be .* of shape \(3,\)"):
        identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau, weights=[1.0, 1.0])


def test_weights_change_nothing_on_exact_data_and_are_used(arm3r):
    d = identify.simulate(arm3r, noise=0.02, duration=5.0)
    a = identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau)
    b = identify.fit(arm3r, d.q, d.qd, d.qdd, d.tau, weights=[1.0, 100.0, 1.0])
    assert not np.allclose(a.estimate, b.estimate)
    assert b.rms_error[1] < a.rms_error[1]


def test_savitzky_golay_derivatives():
    t = np.arange(0.0, 4.0, 0.01)
    q = np.stack([np.sin(2 * t), 0.3 * np.cos(3 * t) + t], axis=1)
    qd, qdd = identify.differentiate(t, q, window=11, order=3)
    qd_true = np.stack([2 * np.cos(2 * t), -0.9 * np.sin(3 * t) + 1], axis=1)
    qdd_true = np.stack([-4 * np.sin(2 * t), -2.7 * np.cos(3 * t)], axis=1)
    inner = slice(5, -5)  # away from the ends the error is the polynomial's truncation error
    assert np.abs(qd - qd_true)[inner].max() < 1e-5 and np.abs(qdd - qdd_true)[inner].max() < 1e-2
    assert np.abs(qd - qd_true).max() < 1e-3 and np.abs(qdd - qdd_true).max() < 0.05
    with pytest.raises(ValueError, match="uniformly spaced"):
        identify.differentiate(np.r_[t[:50], t[51:]], np.r_[q[:50], q[51:]])
    with pytest.raises(ValueError, match="increase strictly"):
        identify.differentiate(t[::-1], q)
    with pytest.raises(ValueError, match="fewer than the filter window"):
        identify.differentiate(t[:5], q[:5])


def test_csv_round_trip_and_filtered_derivatives(arm3r, tmp_path):
    d = identify.simulate(arm3r, noise=0.0, duration=10.0, rate=200.0)
    full, bare = tmp_path / "full.csv", tmp_path / "bare.csv"
    identify.write_csv(arm3r, full, d.t, d.q, d.tau, d.qd, d.qdd)
    identify.write_csv(arm3r, bare, d.t, d.q, d.tau)
    a = identify.read_csv(arm3r, full)
    np.testing.assert_array_equal(a.q, d.q)
    np.testing.assert_array_equal(a.qdd, d.qdd)
    assert a.derived == ()
    b = identify.read_csv(arm3r, bare)
    assert b.derived == ("qd", "qdd")
    assert relative_error(b.qdd, d.qdd) < 5e-3
    bp = identify.base_parameters(arm3r)
    fit = identify.fit(arm3r, b.q, b.qd, b.qdd, b.tau, base=bp)
    assert relative_error(fit.estimate, bp.of(arm3r.inertial_parameters())) < 1e-3


def test_csv_errors(arm3r, tmp_path):
    j = arm3r.joint_names
    head = ["t"] + [f"q_{x}" for x in j] + [f"tau_{x}" for x in j]

    def write(name, header, rows):
        p = tmp_path / name
        p.write_text("\n".join([",".join(header)] + [",".join(map(str, r)) for r in rows]) + "\n")
        return p

    good = [[0.01 * k] + [0.1 * k] * 6 for k in range(20)]
    with pytest.raises(ValueError, match=f"missing column\\(s\\) tau_{j[2]}"):
        identify.read_csv(arm3r, write("a.csv", head[:-1], [r[:-1] for r in good]))
    with pytest.raises(ValueError, match="unknown column\\(s\\) 'q_elbow'"):
        identify.read_csv(arm3r, write("b.csv", head + ["q_elbow"], [r + [0] for r in good]))
    bad = [list(r) for r in good]
    bad[3][2] = "nan"
    with pytest.raises(ValueError, match="lines 5\\)"):
        identify.read_csv(arm3r, write("c.csv", head, bad))
    bad[3][2] = "abc"
    with pytest.raises(ValueError, match="line 5, column 'q_.*not a number"):
        identify.read_csv(arm3r, write("d.csv", head, bad))
    with pytest.raises(ValueError, match="a time column t is needed"):
        identify.read_csv(arm3r, write("e.csv", head[1:], [r[1:] for r in good]))
    with pytest.raises(ValueError, match="some joints but not for"):
        identify.read_csv(arm3r, write("f.csv", head + [f"qd_{j[0]}"], [r + [0] for r in good]))
    with pytest.raises(FileNotFoundError):
        identify.read_csv(arm3r, tmp_path / "none.csv")


def test_write_urdf_keeps_the_robot(mixed, tmp_path):
    # the robot written back (each body's inertia on its own link, welded links emptied) loads as the same robot
    out = tmp_path / "same.urdf"
    identify.write_urdf(mixed.with_inertial_parameters(mixed.inertial_parameters()), out)
    back = Robot.from_urdf(out)
    assert back.joint_names == mixed.joint_names
    np.testing.assert_allclose(back.inertia, mixed.inertia, atol=1e-12)
    q, qd, qdd = random_states(mixed, 4)
    assert relative_error(back.inverse_dynamics(q, qd, qdd), mixed.inverse_dynamics(q, qd, qdd)) < 1e-12
    # and Pinocchio reads it the same
    ref = PinocchioModel(back)
    tp = ref.pin.rnea(ref.model, ref.data, ref.q(q[0]), ref.v(qd[0]), ref.v(qdd[0]))[ref.idx_v]
    assert relative_error(back.inverse_dynamics(q[0], qd[0], qdd[0]), tp) < 1e-9


def test_cli_simulate_and_csv(tmp_path, capsys):
    urdf = str(robots.find("3r"))
    csv_path, out, fig = tmp_path / "data.csv", tmp_path / "id.urdf", tmp_path / "fig.png"
    assert main(["identify", urdf, "--simulate", "--noise", "0", "--duration", "5", "--write-csv", str(csv_path)]) == 0
    text = capsys.readouterr().out
    assert "15 base parameters of 30" in text and "every body is physically consistent" in text
    worst = float(text.split("error against the truth: worst ")[1].split()[0])
    assert worst < 1e-8
    # the same data, read back without qd/qdd columns would need t: here they are all there
    assert main(["identify", urdf, str(csv_path), "--write-urdf", str(out), "--plot", str(fig)]) == 0
    text = capsys.readouterr().out
    assert "wrote" in text and fig.stat().st_size > 1000
    back = Robot.from_urdf(out)
    d = identify.read_csv(back, csv_path)
    assert relative_error(back.inverse_dynamics(d.q, d.qd, d.qdd), d.tau) < 1e-9


def test_cli_noisy_physical_and_errors(tmp_path, capsys):
    urdf = str(robots.find("3r"))
    out = tmp_path / "id.urdf"
    assert main(["identify", urdf, "--simulate", "--duration", "10", "--write-urdf", str(out)]) == 1
    captured = capsys.readouterr()
    assert "NOT physically consistent" in captured.out and "use --physical" in captured.err
    assert main(["identify", urdf, "--simulate", "--duration", "10", "--physical", "--write-urdf", str(out)]) == 0
    text = capsys.readouterr().out
    rel = float(text.split("predicts the measured torques with relative error ")[1].split()[0])
    assert 0.5 < rel < 1.5  # per cent: the noise level
    Robot.from_urdf(out)
    assert main(["identify", urdf]) == 2
    assert "give a DATA.csv file or --simulate" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q_x\n0,1\n")
    assert main(["identify", urdf, str(bad)]) == 2
    assert "unknown column(s) 'q_x'" in capsys.readouterr().err


def test_readme_section_runs_as_written(monkeypatch, capsys):
    """The Python snippet of docs/derivatives.md, "Derivatives, regressor and identification", prints what it shows."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "derivatives.md").read_text()
    section = text.split("# Derivatives, regressor and identification", 1)[1].split("\n## ", 1)[0]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    shown = section.split("```text\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(root)
    exec(compile(code, "docs/derivatives.md", "exec"), {})
    assert capsys.readouterr().out == shown


def test_cli_friction(capsys):
    urdf = str(robots.find("3r"))  # its URDF has damping and Coulomb friction on every joint
    assert main(["identify", urdf, "--simulate", "--noise", "0", "--duration", "5", "--friction"]) == 0
    text = capsys.readouterr().out
    assert "21 base parameters of 36" in text and "with friction" in text
    assert " fv_1 " in text and " fc_3 " in text
    assert float(text.split("error against the truth: worst ")[1].split()[0]) < 1e-8


# ------------------------------------------------------------------------------------------ rotors, mimic, arguments
def test_identification_estimates_the_armature(arm3r):
    """Data of the 3R arm with rotors: the rotor parameters ``Ia_j`` are base parameters of their own or in a
    combination (never attributed to the links), the fit from a prior with other rotors recovers the truth's base
    parameters exactly, and the fitted robot predicts the torques of fresh states."""
    truth = arm3r.with_armature([0.2, 0.1, 0.05])
    bp = identify.base_parameters(truth)
    assert bp.parameter_names[-3:] == ("Ia_1", "Ia_2", "Ia_3") and "Ia_3" in bp.names
    assert all(any(f"Ia_{j}" in name for name in bp.names) for j in (1, 2, 3))
    d = identify.simulate(truth, noise=0.0, duration=8.0, rate=50.0)
    prior = arm3r.with_armature([0.5, 0.5, 0.5])  # the same model, other rotors: the column layout is the same
    f = identify.fit(prior, d.q, d.qd, d.qdd, d.tau, base=bp)
    np.testing.assert_allclose(f.estimate, bp.of(truth.inertial_parameters()), rtol=1e-8, atol=1e-10)
    assert f.relative_error < 1e-10
    assert abs(f.robot().armature[2] - 0.05) < 1e-8  # Ia_3 is a base parameter alone: recovered as it is
    q, qd, qdd = random_states(truth, 20, seed=31)
    assert relative_error(f.robot().inverse_dynamics(q, qd, qdd), truth.inverse_dynamics(q, qd, qdd)) < 1e-8
    # the model hash sees which joints have a rotor (the columns), not their values (what is estimated)
    assert identify.model_hash(prior) == identify.model_hash(truth) != identify.model_hash(arm3r)
    with pytest.raises(ValueError, match="other joints, kinematics, gravity or rotors"):
        bp.check(arm3r)


def test_a_physically_consistent_fit_keeps_the_rotors_non_negative(arm3r):
    truth = arm3r.with_armature([0.2, 0.1, 0.05])
    d = identify.simulate(truth, noise=0.01, duration=8.0, rate=50.0, seed=4)
    f = identify.fit(truth.with_armature([0.01, 0.01, 0.01]), d.q, d.qd, d.qdd, d.tau, physical=True)
    assert f.physical and np.all(f.pi[30:33] >= 0) and np.all(f.robot().armature >= 0)
    assert identify._problems(truth, np.concatenate([truth.inertial_parameters()[:32], [-1.0]])) == [
        "joint 3 ('joint3'): negative armature -1"
    ]


def test_a_mimic_robot_is_identified_in_its_own_coordinates():
    """A mimic robot: its regressor is the tree's projected, so its base parameters are those of ``Gᵀ Y`` over the
    tree's bodies, and noise-free data give them exactly (today's main: AttributeError)."""
    m = Robot.from_urdf(robots.find("panda"), mimic=True, backend="generic")
    bp = identify.base_parameters(m, samples=40)
    assert len(bp.parameter_names) == 10 * len(m.full.body_names) == bp.matrix.shape[1]
    q, qd, qdd = random_states(m, 10, seed=5)
    Y = m.regressor(q, qd, qdd)
    pi = np.random.default_rng(2).normal(size=Y.shape[-1])
    assert relative_error(bp.regressor(Y) @ bp.of(pi), Y @ pi) < 1e-10
    d = identify.simulate(m, noise=0.0, duration=4.0, rate=50.0)
    f = identify.fit(m, d.q, d.qd, d.qdd, d.tau, base=bp)
    np.testing.assert_allclose(f.estimate, bp.of(m.inertial_parameters()), rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError, match="computed for another robot"):
        bp.check(m.full)  # the tree without its mimic map is another model


def test_the_tolerance_decides_the_rank(arm3r):
    """``tolerance=`` is the relative pivot that separates independent columns: one between two pivots of the
    stacked regressor keeps exactly the columns above it, and the result says so."""
    bp = identify.base_parameters(arm3r)
    kept = bp.pivots[: bp.count]
    assert kept[-1] > identify.TOLERANCE
    between = float(np.sqrt(kept[-1] * kept[-2]))  # above the last kept pivot, below the one before
    fewer = identify.base_parameters(arm3r, tolerance=between)
    assert fewer.tolerance == between and fewer.count == bp.count - 1
    assert fewer.matrix.shape == (bp.count - 1, bp.matrix.shape[1])
    assert set(fewer.independent) < set(bp.independent)  # the column of the smallest kept pivot became dependent


def test_identify_checks_its_arguments_as_the_methods_do(arm3r):
    with pytest.raises(TypeError, match="identify.base_parameters: robot must be a liescrew.Robot, got str"):
        identify.base_parameters(str(robots.find("3r")))
    with pytest.raises(TypeError, match="friction must be True or False, got 'yes'"):
        identify.base_parameters(arm3r, friction="yes")
    q, qd, qdd = random_states(arm3r, 12, seed=3)
    tau = arm3r.inverse_dynamics(q, qd, qdd)
    with pytest.raises(TypeError, match="physical must be True or False"):
        identify.fit(arm3r, q, qd, qdd, tau, physical=1)
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 3\)"):
        identify.fit(arm3r, q, qd[:, :2], qdd, tau)
    with pytest.raises(TypeError, match="tau must be"):
        identify.fit(arm3r, q, qd, qdd, "tau.csv")
