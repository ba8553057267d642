"""Bad arguments on the newer surfaces (issue 24): one check per concept (``liescrew.multibody.checks``), the conversions to
and from Pinocchio, validate's ERROR against FAIL, sweeps against peers that are not Dask schedulers and
non-finite rows, identification's ranges, sample counts and model hashes."""

from __future__ import annotations

import json
import re
import socket
import threading
import warnings

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.multibody import checks
from liescrew.tools import identify
from liescrew.tools import validate as V
from liescrew.tools.sweep import MAX_TASKS, SweepError, sweep

R3 = str(robots.find("3r"))


# ---------------------------------------------------------------------------------------------- checks
@pytest.mark.parametrize(
    "value, kind, fragment",
    [
        (None, TypeError, "must be a number"),
        (True, TypeError, "must be a number"),
        ("1", TypeError, "number"),
        (float("nan"), ValueError, "finite"),
        (float("inf"), ValueError, "finite"),
        ([1.0], TypeError, "number"),
    ],
)
def test_number_refuses_what_is_not_a_finite_number(value, kind, fragment):
    with pytest.raises(kind, match=f"^rate .*{fragment}"):
        checks.number(value, "rate")


def test_number_ranges_and_integer_counts():
    assert checks.number(np.float32(2.5), "x") == 2.5 and isinstance(checks.number(3, "x"), float)
    with pytest.raises(ValueError, match="x must be > 0, got 0"):
        checks.number(0, "x", positive=True)
    with pytest.raises(ValueError, match="x must be ≥ 0, got -1"):
        checks.number(-1, "x", nonnegative=True)
    with pytest.raises(ValueError, match=r"x must be ≤ 1, got 2"):
        checks.number(2, "x", high=1)
    assert checks.count(1e6, "samples") == 1_000_000 and isinstance(checks.count(np.int64(5), "n"), int)
    for bad, kind in (
        (0, ValueError),
        (-3, ValueError),
        (2.5, ValueError),
        (True, TypeError),
        ("10", TypeError),
        (float("nan"), ValueError),
        (10**13, ValueError),
    ):
        with pytest.raises(kind, match="^samples must be"):
            checks.count(bad, "samples")
    assert checks.seed(0) == 0
    with pytest.raises(ValueError, match="seed must be a non-negative whole number, got -1"):
        checks.seed(-1)
    with pytest.raises(ValueError, match="seed must be at most"):
        checks.seed(2**64)
    with pytest.raises(ValueError, match="tolerance must be ≤ 1"):
        checks.tolerance(2.0)
    with pytest.raises(ValueError, match="tolerance must be > 0"):
        checks.tolerance(-1e-9)
    with pytest.raises(ValueError, match="order must be at least 2, got 1"):
        checks.order(1, minimum=2)


def test_vector_size_mapping_wrenches_and_per_joint():
    np.testing.assert_array_equal(checks.vector([1, 2, 3], (3,), "gravity"), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"gravity must have shape \(3,\), got \(2,\)"):
        checks.vector([1, 2], (3,), "gravity")
    with pytest.raises(TypeError, match="gravity must be an array"):
        checks.vector("abc", (3,), "gravity")
    with pytest.raises(ValueError, match="v must have 6 values on its last axis"):
        checks.size(np.zeros(1), 6, "v")  # never broadcast
    assert checks.size(np.zeros((4, 6)), 6, "v").shape == (4, 6)
    with pytest.raises(TypeError, match=r"wrenches must be a mapping .* \(a list of pairs\? use dict"):
        checks.wrenches([("link3", np.zeros(6))], ("link3",))
    with pytest.raises(ValueError, match="wrenches: no link named 'lnk3'; did you mean 'link3'"):
        checks.wrenches({"lnk3": np.zeros(6)}, ("link1", "link3"))
    with pytest.raises(ValueError, match=r"wrenches\['link3'\] must be finite"):
        checks.wrenches({"link3": [0, 0, 0, 0, 0, np.nan]}, ("link3",))
    with pytest.raises(ValueError, match=r"wrenches\['link3'\] must broadcast to \(4, 6\)"):
        checks.wrenches({"link3": np.zeros((3, 6))}, ("link3",), lead=(4,))
    names = ("j1", "j2")
    np.testing.assert_array_equal(checks.per_joint(names, np.zeros(2), {"j2": 1.5}, "damping"), [0, 1.5])
    with pytest.raises(ValueError, match="damping: the robot has no moving joint named 'j3'; did you mean 'j2', 'j1'"):
        checks.per_joint(names, np.zeros(2), {"j3": 1.0}, "damping")
    with pytest.raises(ValueError, match="damping must be ≥ 0: joint 'j1' has -1"):
        checks.per_joint(names, np.zeros(2), [-1, 0], "damping", nonnegative=True)
    with pytest.raises(ValueError, match="mode must be one of 'clamp', 'error', got 'clmp'; did you mean 'clamp'"):
        checks.choice("clmp", ("clamp", "error"), "mode")


def test_checks_say_what_model_py_says(arm3r):
    # the checks keep the signatures and words of model.py's own helpers, so that model.py can switch to them
    with pytest.raises(ValueError) as ours:
        checks.per_joint(arm3r, arm3r.damping, {"joint9": 0.5}, "damping", nonnegative=True)
    with pytest.raises(ValueError) as theirs:
        arm3r.with_friction(damping={"joint9": 0.5})
    assert str(ours.value) == str(theirs.value)
    for bad in ((0, 0, np.nan), (1.0, 2.0)):
        with pytest.raises(ValueError) as ours:
            checks.vector(bad, (3,), "gravity")
        with pytest.raises(ValueError) as theirs:
            arm3r.with_gravity(bad)
        assert str(ours.value) == str(theirs.value)


def test_writable_and_memory(tmp_path, monkeypatch):
    assert checks.writable(None, "--out") is None and checks.writable(tmp_path / "a.csv", "--out") == tmp_path / "a.csv"
    with pytest.raises(ValueError, match="--out: .* is a folder"):
        checks.writable(tmp_path, "--out")
    with pytest.raises(ValueError, match="--out: the folder .*/missing does not exist"):
        checks.writable(tmp_path / "missing" / "a.csv", "--out")
    with pytest.raises(TypeError, match="--out must be a file name"):
        checks.writable(3, "--out")
    checks.memory(2**20, "samples", "states")
    with pytest.raises(ValueError, match=r"samples: states would need about 1 TB \(more than 8 GB\)"):
        checks.memory(2**40, "samples", "states")
    monkeypatch.setenv("LIESCREW_MAX_BYTES", "0")
    checks.memory(2**60, "samples", "states")  # no limit
    monkeypatch.setenv("LIESCREW_MAX_BYTES", "lots")
    with pytest.raises(ValueError, match="LIESCREW_MAX_BYTES must be a number"):
        checks.memory(1, "samples", "states")


# ---------------------------------------------------------------------------------------------- Pinocchio sides
@pytest.fixture(scope="module")
def continuous(tmp_path_factory):
    path = tmp_path_factory.mktemp("cont") / "c.urdf"
    path.write_text("""<robot name="c"><link name="base"/><link name="a"><inertial><origin xyz="0.1 0 0"/>
      <mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0"
      iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <joint name="j1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
      <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>""")
    return Robot.from_urdf(path)


def test_to_and_from_pinocchio_check_both_sides_sizes(continuous):
    r = continuous  # nq = nv = 2 here; Pinocchio's nq = 3 (the continuous joint is cos, sin)
    q, v = np.array([0.3, -0.2]), np.array([1.0, 2.0])
    qp, vp = V.to_pinocchio(r, q, v)
    assert qp.shape == (3,) and vp.shape == (2,)
    qb, vb = V.from_pinocchio(r, qp, vp)
    np.testing.assert_allclose(qb, q, atol=1e-15)
    np.testing.assert_allclose(vb, v, atol=1e-15)
    with pytest.raises(ValueError, match=r"^v must have 2 values .*got shape \(1,\)"):
        V.to_pinocchio(r, q, [1.0])  # once broadcast to every coordinate
    with pytest.raises(ValueError, match=r"^v must have 2 values .*got shape \(3,\)"):
        V.to_pinocchio(r, q, [1.0, 2.0, 3.0])  # once the extra value was dropped
    with pytest.raises(ValueError, match=r"^q must have 2 values .*Pinocchio's has nq = 3.*: that is Pinocchio's size"):
        V.to_pinocchio(r, qp)
    with pytest.raises(ValueError, match=r"^q_pin must have 3 values .*liescrew's has nq = 2.*that is liescrew's"):
        V.from_pinocchio(r, q)  # once an IndexError
    with pytest.raises(ValueError, match=r"^v_pin must have 2 values"):
        V.from_pinocchio(r, qp, np.zeros(4))
    with pytest.raises(TypeError, match="q must be an array of numbers"):
        V.to_pinocchio(r, "0,0")
    assert V.to_pinocchio(r, np.zeros((5, 2)), np.zeros((5, 2)))[0].shape == (5, 3)  # batches are kept


# ---------------------------------------------------------------------------------------------- validate
def test_validate_separates_error_from_fail(monkeypatch):
    rep = V.check("3r", R3, samples=2, tolerance=1e-30)
    assert rep.status == "FAIL" and not rep.passed and rep.error is None
    assert rep.as_dict()["status"] == "FAIL"

    def no_memory(*a, **k):
        raise MemoryError()

    monkeypatch.setattr(V, "compare", no_memory)
    rep = V.check("3r", R3, samples=5)
    assert rep.status == "ERROR" and "out of memory" in rep.error and "MemoryError" in rep.error
    assert rep.as_dict()["status"] == "ERROR" and rep.as_dict()["passed"] is False
    text = V.markdown([rep], env={"x": "y"})
    assert "ERROR: out of memory" in text and "FAIL" not in text and "0 fail, 1 error" in text


def test_validate_refuses_samples_against_the_estimate():
    with pytest.raises(ValueError, match="samples: 1000000000 states would need about 1.86 TB"):
        V.compare(R3, samples=10**9)
    with pytest.raises(ValueError, match="samples must be a positive whole number"):
        V.compare(R3, samples=0)
    assert V.state_bytes(6, lagrange=False) == 2048 + 8 * (6 * 36 + 16 * 6)


def test_cli_validate_error_has_its_own_exit_status_and_json(monkeypatch, capsys):
    from liescrew import cli

    def broken(*a, **k):
        raise PermissionError(13, "Permission denied", "/no/cache")

    monkeypatch.setattr(V, "compare", broken)
    assert cli.main(["validate", R3, "--samples", "2"]) == V.EXIT_ERROR == 3
    out = capsys.readouterr().out
    assert "3r: ERROR — could not run: PermissionError" in out and "FAIL" not in out
    assert "1 robots: 0 pass, 0 fail, 1 error, 0 not checked" in out
    assert cli.main(["validate", R3, "--samples", "2", "--json"]) == 3
    (d,) = json.loads(capsys.readouterr().out)
    assert d["status"] == "ERROR" and "PermissionError" in d["error"]
    assert cli.main(["validate", R3, "--samples", "1000000000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--samples" in err and "LIESCREW_MAX_BYTES" in err


# ---------------------------------------------------------------------------------------------- sweeps
class _Peer:
    """A TCP server on 127.0.0.1 that is not a Dask scheduler: it accepts, optionally sends ``banner``, then
    stays silent until closed."""

    def __init__(self, banner: bytes = b"") -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.banner, self.open = banner, []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.open.append(conn)
            if self.banner:
                conn.sendall(self.banner)

    def close(self) -> None:
        self.sock.close()
        for c in self.open:
            c.close()


def _in_thread(fn, limit: float = 120.0):
    """Runs ``fn`` in a thread; returns its exception, failing the test if it does not end within ``limit``
    seconds (a hang, not a slow machine: the sweep's own timeout is 1 s)."""
    box: dict = {}

    def run():
        try:
            fn()
        except BaseException as e:  # noqa: BLE001
            box["e"] = e

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(limit)
    assert not t.is_alive(), "the sweep hung on a peer that is not a Dask scheduler"
    return box.get("e")


@pytest.mark.parametrize("banner", [b"", b"SSH-2.0-OpenSSH_9.6\r\n", b"HTTP/1.1 200 OK\r\n\r\n", b"hi"])
def test_a_peer_that_is_not_a_dask_scheduler_is_a_connection_error(arm3r, banner, tmp_path):
    peer = _Peer(banner)
    try:
        address = f"tcp://127.0.0.1:{peer.port}"
        e = _in_thread(
            lambda: sweep(arm3r, 10, terms=("M",), scheduler=address, connect_timeout=1, out=tmp_path / "never.zarr")
        )
    finally:
        peer.close()
    assert isinstance(e, ConnectionError), repr(e)
    assert address in str(e) and "not a Dask scheduler" in str(e)
    assert ("said nothing" in str(e)) == (banner == b"")
    assert not (tmp_path / "never.zarr").exists()


def test_sweep_arguments_are_checked_before_anything_is_submitted(arm3r):
    for kw, fragment in [
        (dict(samples=10**13), "samples must be at most"),
        (dict(samples=10**12), f"more than {MAX_TASKS:,}"),
        (dict(samples=100, seed=-1), "seed must be a non-negative whole number, got -1"),
        (dict(samples=100, seed=1.5), "seed must be a whole number"),
        (dict(samples=10**9, chunk=10**9), "chunk=1000000000: one task would hold about"),
        (dict(samples=100, connect_timeout=0), "connect_timeout must be > 0"),
        (dict(samples=100, chunk=2.0), "chunk must be a positive number"),
    ]:
        samples = kw.pop("samples")
        with pytest.raises(SweepError, match=re.escape(fragment)):
            sweep(arm3r, samples, terms=("ID", "M"), reduce=("max_abs_tau",), scheduler="synchronous", **kw)


def test_reductions_skip_and_count_non_finite_rows(arm3r):
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-1, 1, (40, 3)), rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    q[5] = np.nan
    qd[17, 2] = np.inf
    res = sweep(
        arm3r,
        {"q": q, "qd": qd, "qdd": qdd},
        terms=("ID", "M"),
        chunk=16,
        scheduler="synchronous",
        reduce=("max_abs_tau", "quantiles", "cond_M"),
    )
    red = res.reductions
    tau = arm3r.inverse_dynamics(q, qd, qdd)
    ok = np.isfinite(tau).all(axis=1)
    assert ok.sum() == 38
    np.testing.assert_array_equal(red["max_abs_tau"]["value"], np.abs(tau[ok]).max(axis=0))
    assert red["max_abs_tau"]["skipped"] == 2 and red["quantiles"]["skipped"] == 2
    assert np.all(np.isfinite(red["quantiles"]["tau"]))
    M = arm3r.mass_matrix(q)
    okM = np.isfinite(M).all(axis=(1, 2))
    ev = np.linalg.eigvalsh(M[okM])
    assert red["cond_M"]["skipped"] == 1 and red["cond_M"]["value"] == pytest.approx((ev[:, -1] / ev[:, 0]).max())
    # every row non-finite: no extreme (NaN, index -1), never a made-up number
    q[:] = np.nan
    red = sweep(
        arm3r,
        {"q": q, "qd": qd, "qdd": qdd},
        terms=("ID", "M"),
        chunk=16,
        scheduler="synchronous",
        reduce=("max_abs_tau", "quantiles", "cond_M"),
    ).reductions
    assert np.all(np.isnan(red["max_abs_tau"]["value"])) and np.all(red["max_abs_tau"]["index"] == -1)
    assert np.isnan(red["cond_M"]["value"]) and red["cond_M"]["index"] == -1 and red["cond_M"]["skipped"] == 40
    assert np.all(np.isnan(red["quantiles"]["tau"]))


def test_cli_sweep_json_is_strict_with_non_finite_reductions(monkeypatch, capsys, arm3r):
    from liescrew import cli
    from liescrew.tools import reductions

    real = reductions.summary

    def with_inf(*a, **k):
        out = real(*a, **k)
        out["cond_M"]["value"] = float("inf")  # a singular M somewhere: its condition number is inf
        return out

    monkeypatch.setattr(reductions, "summary", with_inf)
    assert (
        cli.main(
            [
                "sweep",
                R3,
                "--samples",
                "50",
                "--terms",
                "M",
                "--reduce",
                "cond_M",
                "--chunk",
                "25",
                "--scheduler",
                "synchronous",
                "--json",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    d = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
    assert d["reductions"]["cond_M"]["value"] is None and "written as null" in d["note"]


def test_cli_sweep_floating_sets_base_ranges(capsys):
    from liescrew import cli

    assert (
        cli.main(
            [
                "sweep",
                "3r",
                "--floating",
                "--samples",
                "40",
                "--chunk",
                "20",
                "--terms",
                "ID",
                "--reduce",
                "max_abs_tau",
                "--range",
                "base_position=5:6",
                "--range",
                "qd=0.25",
                "--scheduler",
                "synchronous",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    q = np.array(d["reductions"]["max_abs_tau"]["q"])
    qd = np.array(d["reductions"]["max_abs_tau"]["qd"])
    assert np.all((q[:, :3] >= 5) & (q[:, :3] <= 6)) and np.all(np.abs(qd) <= 0.25)
    assert cli.main(["sweep", "3r", "--samples", "40", "--reduce", "max_abs_tau", "--range", "base_position=1"]) == 2
    assert "base_position" in capsys.readouterr().err
    assert cli.main(["sweep", "3r", "--samples", "40", "--reduce", "max_abs_tau", "--range", "qd"]) == 2
    assert "expected NAME=A or NAME=LOW:HIGH" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- identification
def test_base_parameters_refuse_too_few_samples_and_bad_tolerances(arm3r):
    with pytest.raises(
        ValueError,
        match=r"samples must be at least 10 for '3r' \(9 × 3 joints = 27 equations for "
        r"the regressor's 30 columns",
    ):
        identify.base_parameters(arm3r, samples=9)
    assert identify.base_parameters(arm3r, samples=10).count == 15  # enough rows: the same 15 as the default
    for tol, fragment in (
        (-1e-9, "tolerance must be > 0"),
        (float("nan"), "tolerance must be finite"),
        (2.0, "tolerance must be ≤ 1"),
    ):
        with pytest.raises(ValueError, match=fragment):
            identify.base_parameters(arm3r, tolerance=tol)
    with pytest.raises(ValueError, match="seed must be a non-negative"):
        identify.base_parameters(arm3r, seed=-2)


def test_a_base_set_or_fit_of_another_robot_is_refused_by_its_hash(arm3r):
    other = Robot.from_urdf(robots.find("double_pendulum"))
    data = identify.simulate(arm3r, noise=0.0, duration=4)
    base = identify.base_parameters(arm3r)
    heavier = arm3r.with_inertial_parameters(arm3r.inertial_parameters() * 1.1)
    identify.fit(heavier, data.q, data.qd, data.qdd, data.tau, base=base)  # same model, other inertias: fine
    with pytest.raises(ValueError, match="the base parameters were computed for another robot .* than '3r'"):
        identify.fit(arm3r.with_gravity((0, 0, -1.62)), data.q, data.qd, data.qdd, data.tau, base=base)
    with pytest.raises(TypeError, match="base must be identify.BaseParameters"):
        identify.fit(arm3r, data.q, data.qd, data.qdd, data.tau, base=base.matrix)
    f = identify.fit(arm3r, data.q, data.qd, data.qdd, data.tau)
    f.check(heavier)
    with pytest.raises(ValueError, match="this fit's parameters were computed for another robot .* than '2dof_planar'"):
        f.check(other)
    np.testing.assert_allclose(f.predict(data.q[:5], data.qd[:5], data.qdd[:5]), data.tau[:5], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "call, fragment",
    [
        (lambda r: identify.simulate(r, noise=-1), "noise must be ≥ 0"),
        (lambda r: identify.simulate(r, noise=float("nan")), "noise must be finite"),
        (lambda r: identify.excitation(r, rate=0), "rate must be > 0"),
        (lambda r: identify.excitation(r, duration=-1), "duration must be > 0"),
        (lambda r: identify.excitation(r, duration=1e6, rate=1e6), "duration × rate must be at most"),
        (lambda r: identify.excitation(r, harmonics=0), "harmonics must be a positive"),
        (lambda r: identify.excitation(r, seed=-1), "seed must be a non-negative"),
        (lambda r: identify.differentiate(np.arange(20.0), np.zeros((20, 3)), order=-1), "order must be at least 2"),
        (lambda r: identify.differentiate(np.arange(20.0), np.zeros((20, 3)), window=4), "window must be odd"),
        (lambda r: identify.differentiate(np.arange(20.0), np.zeros((19, 3))), r"q must have shape \(20, n\)"),
        (lambda r: identify.fit(r, *([np.zeros((40, 3))] * 4), prior_weight=-1), "prior_weight must be > 0"),
    ],
)
def test_identification_arguments_are_range_checked_by_name(arm3r, call, fragment):
    with pytest.raises((TypeError, ValueError), match=fragment):
        call(arm3r)


def _heavier_urdf(tmp_path):
    """The 3R arm with heavier links 2 and 3 and a three times heavier tool: physically valid, unlike its URDF."""
    text = open(R3).read()
    for link, f in (("link2", 1.3), ("link3", 1.6), ("tool", 3.0)):
        i = text.index(f'<link name="{link}">')
        j = text.index("</link>", i)
        block = re.sub(
            r'(value|ixx|ixy|ixz|iyy|iyz|izz)="([-0-9.e]+)"',
            lambda m: f'{m.group(1)}="{float(m.group(2)) * f!r}"',
            text[i:j],
        )
        text = text[:i] + block + text[j:]
    path = tmp_path / "heavy.urdf"
    path.write_text(text)
    return path


def test_a_consistent_full_parameter_set_is_found_and_physical_recovers_the_torques(arm3r, tmp_path):
    truth = Robot.from_urdf(_heavier_urdf(tmp_path))
    data = identify.simulate(truth, noise=0.0, duration=8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing leaks from inside (overflow in exp, invalid values, …)
        plain = identify.fit(arm3r, data.q, data.qd, data.qdd, data.tau)
        physical = identify.fit(arm3r, data.q, data.qd, data.qdd, data.tau, physical=True)
    # the URDF's dependent parameters would make bodies 2 and 3 inconsistent: another choice is found
    assert plain.physical and plain.completed and plain.problems == ()
    assert identify._problems(arm3r, identify._distribute(plain.base, plain.estimate, arm3r.inertial_parameters()))
    rel = lambda tau: float(np.linalg.norm(tau - data.tau) / np.linalg.norm(data.tau))  # noqa: E731
    assert rel(plain.robot().inverse_dynamics(data.q, data.qd, data.qdd)) < 1e-9
    assert rel(physical.robot().inverse_dynamics(data.q, data.qd, data.qdd)) < 1e-6  # once 5e-4 (the prior's pull)
    np.testing.assert_allclose(plain.base.of(plain.pi), plain.estimate, rtol=1e-9, atol=1e-12)


def test_cli_identify_writes_the_consistent_urdf(tmp_path, capsys):
    from liescrew import cli

    heavy = _heavier_urdf(tmp_path)
    csv_path, out = tmp_path / "d.csv", tmp_path / "id.urdf"
    assert (
        cli.main(
            ["identify", str(heavy), "--simulate", "--noise", "0", "--duration", "6", "--write-csv", str(csv_path)]
        )
        == 0
    )
    capsys.readouterr()
    assert cli.main(["identify", R3, str(csv_path), "--write-urdf", str(out)]) == 0
    text = capsys.readouterr()
    assert "were chosen for it" in text.out and text.err.count("Warning") == 0
    rel = float(text.out.split("predicts the measured torques with relative error ")[1].split()[0])
    assert rel < 1e-6  # per cent


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("--noise", "-1"), "--noise must be ≥ 0"),
        (("--rate", "0"), "--rate must be > 0"),
        (("--order", "-1"), "--order must be at least 2"),
        (("--window", "4"), "--window must be odd"),
        (("--duration", "nan"), "--duration must be finite"),
        (("--seed", "-1"), "--seed must be a non-negative"),
        (("--rate", "1e9"), "--duration × --rate must be at most"),
        (("--write-urdf", "/no/such/dir/x.urdf"), "--write-urdf: the folder /no/such/dir does not exist"),
    ],
)
def test_cli_identify_arguments(args, fragment, capsys):
    from liescrew import cli

    assert cli.main(["identify", R3, "--simulate", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err


# ---------------------------------------------------------------------------------------------- docs/errors.md
def test_docs_errors_page_has_its_blocks():
    """The page's blocks run with every docs page's, in tests/test_readme.py; here: that it has them."""
    import test_readme as TR

    found = TR.BLOCKS["docs/errors.md"]
    assert sum(b.lang == "python" for b in found) >= 4 and sum(b.lang == "bash" for b in found) >= 2


# ------------------------------------------------------------------- arrays, seeds, shapes and numbers (issue 30)
@pytest.mark.parametrize(
    "value, kind, fragment",
    [
        (np.array([0.1, None, 0.2], dtype=object), TypeError, r"x must be numbers: entry 1 is None"),
        ([[0.1, 0.2], [0.3, None]], TypeError, r"x must be numbers: entry \(1, 1\) is None"),
        ([0.1, "a"], TypeError, r"x must be numbers \(real numbers\), got <U32 values"),
        ([[0.1, 0.2], [0.3]], ValueError, r"x must be numbers: a ragged sequence"),
        ([1 + 2j], TypeError, r"x must be numbers \(real numbers\), got complex numbers"),
        (None, TypeError, r"x must be numbers, got None"),
    ],
)
def test_real_array_refuses_what_numpy_would_take_its_own_way(value, kind, fragment):
    with pytest.raises(kind, match=fragment):
        checks.real_array(value, "x", "numbers")
    with pytest.raises(kind, match=fragment):
        checks.floats(value, "x", "numbers")
    # numbers in an object array are numbers
    np.testing.assert_array_equal(checks.real_array(np.array([1, 2.5], dtype=object), "x", "numbers"), [1.0, 2.5])


@pytest.mark.parametrize(
    "kwargs, kind, fragment",
    [
        (dict(rng="a"), TypeError, r"rng must be a numpy.random.Generator, a seed .* got 'a'"),
        (dict(rng=-1), ValueError, r"rng must be a numpy.random.Generator, a seed .* got -1"),
        (dict(rng=2.5), ValueError, r"rng must be .* got 2.5"),
        (dict(rng=0, shape=-1), ValueError, r"shape\[0\] must be a non-negative whole number, got -1"),
        (dict(rng=0, shape="ab"), TypeError, r"shape must be a tuple of whole numbers"),
        (dict(rng=0, shape=(2, None)), TypeError, r"shape\[1\] must be a whole number, got None"),
        (dict(rng=0, shape=(10**6, 10**6)), ValueError, r"shape: 1e\+12 configurations .* would need about"),
        (dict(rng=0, position_range="x"), TypeError, r"position_range must be a number, got 'x'"),
        (dict(rng=0, position_range=-1.0), ValueError, r"position_range must be ≥ 0"),
        (dict(rng=0, position_range=np.inf), ValueError, r"position_range must be finite"),
    ],
)
def test_random_configuration_names_its_bad_argument(arm3r, kwargs, kind, fragment):
    floating = Robot.from_urdf(R3, floating=True)
    for r in (arm3r, floating):
        with pytest.raises(kind, match=fragment):
            r.random_configuration(**kwargs)


def test_random_configuration_takes_a_generator_a_seed_none_and_a_count(arm3r):
    a = arm3r.random_configuration(np.random.default_rng(4), (2,))
    np.testing.assert_array_equal(a, arm3r.random_configuration(4, 2))  # one whole number k is the shape (k,)
    assert arm3r.random_configuration(None).shape == (3,) and arm3r.random_configuration(0, (0,)).shape == (0, 3)


def test_integrate_refuses_a_dt_that_does_not_fit_the_states(arm3r):
    q, v = np.zeros((4, 3)), np.ones((4, 3))
    with pytest.raises(
        ValueError,
        match=r"dt must be a number or broadcast to \(4,\) \(the leading axes of q and v\), got shape \(3,\)",
    ):
        arm3r.integrate(q, v, np.ones(3))
    with pytest.raises(TypeError, match=r"dt must be .*entry 1 is None"):
        arm3r.integrate(q, v, np.array([0.1, None, 0.1, 0.1], dtype=object))
    np.testing.assert_allclose(arm3r.integrate(q, v, np.arange(4.0)), np.arange(4.0)[:, None] * v)


@pytest.mark.parametrize(
    "call, kind, fragment",
    [
        (
            lambda r, q: r.impulse_dynamics(q, q, [("tool", "point", "world")], restitution="a"),
            TypeError,
            r"restitution must be a number, got 'a'",
        ),
        (
            lambda r, q: r.impulse_dynamics(q, q, [("tool", "point", "world")], restitution=[0.5]),
            TypeError,
            r"restitution must be a number",
        ),
        (
            lambda r, q: r.constrained_forward_dynamics(q, q, q, [("tool", "point", "world")], rtol="1e-3"),
            TypeError,
            r"rtol must be a number, got '1e-3'",
        ),
        (
            lambda r, q: r.constrained_forward_dynamics(q, q, q, [("tool", "point", "world")], rtol=np.zeros(2)),
            TypeError,
            r"rtol must be a number",
        ),
        (
            lambda r, q: r.operational_space_inertia(q, "tool", damping="0.1"),
            TypeError,
            r"damping must be a number, got '0.1'",
        ),
    ],
)
def test_restitution_rtol_and_damping_of_the_wrong_type_are_named(arm3r, call, kind, fragment):
    """A string or an array where a number belongs: named (NumPy's or Python's words before, and a damping given
    as the string "0.1" was taken)."""
    q = np.array([0.3, 0.8, -0.5])
    with pytest.raises(kind, match=fragment):
        call(arm3r, q)
    with pytest.raises(kind, match=fragment):
        call(arm3r, np.stack([q, q]))
