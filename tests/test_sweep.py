"""liescrew.tools.sweep on Dask: the same arrays on 1 worker, 2 workers and in memory, equal to direct batched calls;
a worker killed mid-sweep; an interrupted sweep resumed; bad input. Real distributed.LocalClusters on the
loopback address, started and stopped here."""

from __future__ import annotations

import json
import os
import signal
import socket
import sys
import time

import numpy as np
import pytest
import zarr
from distributed import Client, LocalCluster

import liescrew
from liescrew import Robot, cli, robots
from liescrew.tools.sweep import SweepError, robot_hash, sweep

ALL = ("M", "C", "N", "ID", "FD", "K", "P")
REDUCE = ("max_abs_tau", "quantiles", "cond_M")


def _cluster(n_workers: int, processes: bool = False) -> LocalCluster:
    return LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=processes,
        host="127.0.0.1",
        protocol="tcp",
        dashboard_address=":0",
        worker_dashboard_address=":0",
    )


@pytest.fixture(scope="module")
def client1():
    with _cluster(1) as cluster, Client(cluster, set_as_default=False) as client:
        yield client


@pytest.fixture(scope="module")
def client2():
    with _cluster(2) as cluster, Client(cluster, set_as_default=False) as client:
        yield client


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Robot:
    """A random 5-joint tree with prismatic joints (not a robot the code was written against)."""
    from liescrew.multibody import random_robot

    path = tmp_path_factory.mktemp("sweep") / "tree.urdf"
    path.write_text(random_robot.random_urdf(5, 11, tree=True))
    return Robot.from_urdf(path)


def direct(robot: Robot, v: dict) -> dict:
    """The terms by direct calls of the batched API on all the states at once."""
    q, qd, qdd, tau = v["q"], v["qd"], v["qdd"], v["tau"]
    return {
        "M": robot.mass_matrix(q),
        "C": robot.coriolis_matrix(q, qd),
        "N": robot.gravity_vector(q),
        "ID": robot.inverse_dynamics(q, qd, qdd),
        "FD": robot.forward_dynamics(q, qd, tau),
        "K": robot.kinetic_energy(q, qd),
        "P": robot.potential_energy(q),
    }


def read(path) -> dict:
    g = zarr.open_group(str(path), mode="r")
    return {name: g[name][:] for name in g.array_keys()}


def test_one_worker_two_workers_and_memory_agree_with_direct_calls(tree, client1, client2, tmp_path):
    assert len(client1.scheduler_info()["workers"]) == 1 and len(client2.scheduler_info()["workers"]) == 2
    kw = dict(terms=ALL, chunk=300, seed=7, reduce=REDUCE)
    mem = sweep(tree, 2000, scheduler="threads", **kw)  # 7 chunks, the last one short
    v = mem.compute()
    one = sweep(tree, 2000, out=tmp_path / "one.zarr", scheduler=client1, **kw)
    two = sweep(tree, 2000, out=tmp_path / "two.zarr", scheduler=client2, **kw)
    two_mem = sweep(tree, 2000, scheduler=client2, **kw).compute()
    a, b = read(tmp_path / "one.zarr"), read(tmp_path / "two.zarr")
    assert set(v) == set(two_mem) == set(ALL) | {"q", "qd", "qdd", "tau"} == set(a) == set(b)
    for name in v:
        assert v[name].shape[0] == 2000 and np.all(np.isfinite(v[name])), name
        assert np.array_equal(v[name], a[name]) and np.array_equal(v[name], b[name]), name
        assert np.array_equal(v[name], two_mem[name]), name
    ref = direct(tree, v)
    for name in ALL:
        np.testing.assert_allclose(v[name], ref[name], rtol=1e-13, atol=1e-12, err_msg=name)
    # the states: chunk k from the k-th child of SeedSequence(seed).spawn, q within the joint limits
    children = np.random.SeedSequence(7).spawn(one.chunks)
    lo = np.where(np.isfinite(tree.lower), tree.lower, -np.pi)
    hi = np.where(np.isfinite(tree.upper), tree.upper, np.pi)
    for k in (0, 3, one.chunks - 1):
        s, e = k * 300, min(2000, (k + 1) * 300)
        rng = np.random.default_rng(children[k])
        assert np.array_equal(v["q"][s:e], rng.uniform(lo, hi, (e - s, tree.dof)))
    assert np.all(v["q"] >= lo) and np.all(v["q"] <= hi)
    # reductions: the same on every scheduler, equal to what the full arrays give
    for res in (one, two):
        for name in REDUCE:
            for key, x in mem.reductions[name].items():
                assert np.array_equal(np.asarray(x), np.asarray(res.reductions[name][key])), (name, key)
    m = mem.reductions["max_abs_tau"]
    absid = np.abs(v["ID"])
    assert np.array_equal(m["value"], absid.max(axis=0))
    assert np.array_equal(m["index"], absid.argmax(axis=0))
    assert np.array_equal(m["q"], v["q"][absid.argmax(axis=0)])
    ev = np.linalg.eigvalsh(v["M"])
    assert mem.reductions["cond_M"]["value"] == pytest.approx((ev[:, -1] / ev[:, 0]).max(), rel=1e-12)
    assert np.array_equal(mem.reductions["cond_M"]["q"], v["q"][(ev[:, -1] / ev[:, 0]).argmax()])
    qs = mem.reductions["quantiles"]
    exact = np.quantile(v["ID"], qs["levels"], axis=0, method="lower")
    big = np.abs(exact) > 1e-6
    assert np.all(np.abs(qs["tau"] - exact)[big] <= qs["relative_accuracy"] * np.abs(exact)[big] * (1 + 1e-9))
    # attributes of the store
    attrs = dict(zarr.open_group(str(tmp_path / "one.zarr"), mode="r").attrs)
    assert attrs["joint_names"] == list(tree.joint_names)
    assert attrs["robot_hash"] == robot_hash(tree) and attrs["liescrew_version"] == liescrew.__version__


def test_robot_hash_is_stable_and_sees_the_model():
    path = robots.find("3r")
    a, b = Robot.from_urdf(path), Robot.from_urdf(path)
    assert robot_hash(a) == robot_hash(b) and len(robot_hash(a)) == 64
    assert robot_hash(a.with_gravity((0, 0, -9.8))) != robot_hash(a)
    assert robot_hash(a.with_friction(damping=[0.1, 0, 0])) != robot_hash(a)
    # every inertial field and the armature: each changes the terms, so each changes the hash
    I = np.array(a.inertia)
    I[2, 5, 5] *= 1.01
    for other in (
        a.with_armature({"joint2": 0.1}),
        a.with_inertia(I),
        a.with_inertial_parameters(1.1 * a.inertial_parameters()),
    ):
        assert robot_hash(other) != robot_hash(a)
    f = Robot.from_urdf(path, floating=True)
    Ib = np.array(f.base_inertia)
    Ib[5, 5] += 0.5
    assert robot_hash(f.with_inertia(f.inertia, Ib)) != robot_hash(f) != robot_hash(a)
    assert robot_hash(a.with_backend("generic")) == robot_hash(a)  # the same numbers from another backend
    import pickle

    c = pickle.loads(pickle.dumps(a))
    assert robot_hash(c) == robot_hash(a)
    q = np.random.default_rng(0).uniform(-1, 1, (5, 3))
    assert np.array_equal(c.mass_matrix(q), a.mass_matrix(q))


def test_one_fingerprint_of_every_field_behind_every_robot_hash():
    """:mod:`liescrew.multibody.fingerprint`: "all" is every field of Robot, each named set leaves out only fields
    that exist (with a reason), and the sweep's, the generated code's and identification's hashes are its sets:
    the armature is in the first two, which joints have one in the third."""
    import dataclasses

    from liescrew.codegen import compiled
    from liescrew.multibody import fingerprint as fp
    from liescrew.tools import identify

    a = Robot.from_urdf(robots.find("3r"))
    every = tuple(f.name for f in dataclasses.fields(Robot) if f.init)
    assert fp.members(a, "all") == every and "armature" in every and "base_inertia" in every
    for which in fp.SETS:
        assert set(fp.EXCLUDED[which]) <= set(every), which  # no stale name: a renamed field is not left out
        assert set(fp.members(a, which)) | set(fp.EXCLUDED[which]) >= set(every)
    assert robot_hash(a) == fp.fingerprint(a, "sweep")
    rotor = a.with_armature({"joint3": 0.2})
    assert len({fp.fingerprint(rotor, w) for w in fp.SETS} | {fp.fingerprint(a, w) for w in fp.SETS}) == 8
    assert compiled.model_hash(rotor) != compiled.model_hash(a)
    assert identify.model_hash(rotor) != identify.model_hash(a)  # a new column
    assert identify.model_hash(rotor) == identify.model_hash(rotor.with_armature({"joint3": 0.4}))  # its value
    panda = robots.find("panda")
    m = Robot.from_urdf(panda, mimic=True)
    assert fp.fingerprint(m, "identification") != fp.fingerprint(m.full, "identification")
    with pytest.raises(ValueError, match="unknown field set 'sweeps'"):
        fp.fingerprint(a, "sweeps")


def test_given_states_that_differ_inside_are_not_taken_for_each_other(client1):
    robot = Robot.from_urdf(robots.find("3r"))
    a = np.random.default_rng(4).uniform(-1, 1, (64, 3))
    b = a.copy()
    b[30] += 0.5  # same first and last rows, same shape: only the content tells them apart
    ra = sweep(robot, {"q": a}, terms=("M",), chunk=64, scheduler=client1)
    rb = sweep(robot, {"q": b}, terms=("M",), chunk=64, scheduler=client1)
    ma, mb = client1.compute([ra["M"], rb["M"]], sync=True)
    assert np.array_equal(ma, robot.mass_matrix(a)) and np.array_equal(mb, robot.mass_matrix(b))


def test_given_states_numpy_and_zarr(tmp_path):
    robot = Robot.from_urdf(robots.find("3r"))
    rng = np.random.default_rng(3)
    given = {"q": rng.uniform(-2, 2, (700, 3)), "qd": rng.normal(size=(700, 3)), "qdd": rng.normal(size=(700, 3))}
    res = sweep(robot, given, terms=("ID", "K"), chunk=256, out=tmp_path / "g.zarr", scheduler="synchronous")
    v = read(tmp_path / "g.zarr")
    assert np.array_equal(v["q"], given["q"]) and "tau" not in v  # only the states the terms use
    np.testing.assert_allclose(v["ID"], robot.inverse_dynamics(given["q"], given["qd"], given["qdd"]), rtol=1e-13)
    assert res.chunks == 3
    again = sweep(robot, str(tmp_path / "g.zarr"), terms=("M",), chunk=100, scheduler="synchronous").compute()
    np.testing.assert_allclose(again["M"], robot.mass_matrix(given["q"]), rtol=1e-13)


def test_a_worker_killed_mid_sweep_still_completes(tmp_path):
    robot = Robot.from_urdf(robots.find("panda"))
    chunks, size = 12, 1500
    ref = sweep(robot, chunks * size, terms=("M", "ID"), chunk=size, scheduler="synchronous", reduce=("max_abs_tau",))
    seen = []
    with _cluster(2, processes=True) as cluster, Client(cluster, set_as_default=False) as client:
        pids = client.run(os.getpid)
        killed = []

        def on_progress(done, total):
            seen.append(done)
            if done == 2 and not killed:
                pid = next(iter(pids.values()))
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        res = sweep(
            robot,
            chunks * size,
            terms=("M", "ID"),
            chunk=size,
            out=tmp_path / "k.zarr",
            scheduler=client,
            reduce=("max_abs_tau",),
            progress=on_progress,
        )
        assert killed
        assert killed[0] not in client.run(os.getpid).values()  # that process is gone (the nanny made another)
    assert seen == list(range(1, chunks + 1))  # each chunk counted once
    assert res.computed == chunks and res.skipped == 0
    done = zarr.open_group(str(tmp_path / "k.zarr"), mode="r")["_sweep"]["done"][:]
    assert np.all(done == 1)
    v, want = read(tmp_path / "k.zarr"), ref.compute()
    for name in ("q", "qd", "qdd", "M", "ID"):
        assert np.array_equal(v[name], want[name]), name  # nothing missing (NaN), nothing out of place
    assert len(np.unique(v["q"], axis=0)) == chunks * size
    assert np.array_equal(res.reductions["max_abs_tau"]["value"], ref.reductions["max_abs_tau"]["value"])


def test_an_interrupted_sweep_resumes_only_the_missing_chunks(client1, tmp_path):
    """Interrupted after its third chunk (the synchronous scheduler runs one chunk at a time, so exactly three are
    finished: no timing), then resumed on a cluster: only the seven missing chunks are computed, the finished ones
    are not written again, and the store equals a sweep that was never interrupted."""
    robot = Robot.from_urdf(robots.find("3r"))
    out = tmp_path / "r.zarr"
    kw = dict(terms=("M", "ID"), chunk=200, seed=1, reduce=("max_abs_tau", "quantiles"), out=out)

    class Stop(Exception):
        pass

    def stop_after_3(done, total):
        if done == 3:
            raise Stop

    with pytest.raises(Stop):
        sweep(robot, 2000, scheduler="synchronous", progress=stop_after_3, **kw)
    before = zarr.open_group(str(out), mode="r")["_sweep"]["done"][:]
    finished, missing = np.nonzero(before)[0], np.nonzero(before == 0)[0]
    assert len(finished) == 3 and len(missing) == 7
    # a chunk half written (its data, not its flag) is not taken for a finished one
    g = zarr.open_group(str(out), mode="r+")
    half = missing[0]
    g["M"][half * 200 : half * 200 + 50] = 123.0
    stamps = {k: os.stat(out / "M" / "c" / str(k) / "0" / "0").st_mtime_ns for k in finished}
    res = sweep(robot, 2000, scheduler=client1, **kw)
    assert (res.skipped, res.computed) == (3, 7)
    for k in finished:  # finished chunks were not written again
        assert os.stat(out / "M" / "c" / str(k) / "0" / "0").st_mtime_ns == stamps[k]
    fresh = sweep(
        robot, 2000, terms=("M", "ID"), chunk=200, seed=1, reduce=("max_abs_tau", "quantiles"), scheduler="synchronous"
    )
    v, want = read(out), fresh.compute()
    for name in ("q", "qd", "qdd", "M", "ID"):
        assert np.array_equal(v[name], want[name]), name
    for name in ("max_abs_tau", "quantiles"):
        for key, x in fresh.reductions[name].items():
            assert np.array_equal(np.asarray(x), np.asarray(res.reductions[name][key])), (name, key)
    # and a third run has nothing left to do
    again = sweep(robot, 2000, scheduler=client1, **kw)
    assert again.computed == 0 and again.skipped == 10


def test_a_chunk_whose_write_fails_is_not_flagged_done(tmp_path, monkeypatch):
    """The completion flag is written after the chunk's data: a write of chunk 2's ``ID`` that fails (a full disk)
    leaves chunk 2 unflagged, and the resumed sweep computes it again (and only the chunks not finished)."""
    robot = Robot.from_urdf(robots.find("3r"))
    out = tmp_path / "w.zarr"
    kw = dict(terms=("M", "ID"), chunk=100, seed=3, reduce=("max_abs_tau",), out=out, scheduler="synchronous")
    write = zarr.Array.__setitem__

    def full_disk(self, key, value):
        if self.path.endswith("ID") and isinstance(key, slice) and key.start == 200:
            raise OSError(28, "No space left on device")
        return write(self, key, value)

    monkeypatch.setattr(zarr.Array, "__setitem__", full_disk)
    with pytest.raises(OSError, match="No space left"):
        sweep(robot, 500, **kw)
    monkeypatch.undo()
    done = zarr.open_group(str(out), mode="r")["_sweep"]["done"][:]
    assert done[2] == 0  # its ID never reached the store: not finished
    assert np.all(np.isnan(read(out)["ID"][200:300]))
    res = sweep(robot, 500, **kw)
    assert res.computed == 5 - int(done.sum()) and res.skipped == int(done.sum())
    fresh = sweep(robot, 500, terms=("M", "ID"), chunk=100, seed=3, scheduler="synchronous").compute()
    v = read(out)
    for name in ("q", "M", "ID"):
        assert np.array_equal(v[name], fresh[name]), name


def test_a_chunk_larger_than_the_sweep_allocates_the_sweep_only(tmp_path):
    """``chunk=10**12`` for 100 states is one chunk of 100 states (in memory and in the store's layout: no
    buffer of 10¹² rows); a chunk whose task would need more memory than the bound is refused before anything is
    laid out, with the estimate and what to change."""
    robot = Robot.from_urdf(robots.find("3r"))
    out = tmp_path / "big.zarr"
    res = sweep(robot, 100, terms=("M",), chunk=10**12, out=out, scheduler="synchronous")
    assert res.chunks == 1 and res.attrs["liescrew_sweep"]["chunk"] == 100
    g = zarr.open_group(str(out), mode="r")
    assert g["M"].chunks == (100, 3, 3) and g["q"].chunks == (100, 3)
    np.testing.assert_allclose(g["M"][:], robot.mass_matrix(g["q"][:]), rtol=1e-13)
    given = sweep(robot, {"q": g["q"][:]}, terms=("M",), chunk=10**12, scheduler="synchronous")
    assert given.chunks == 1 and np.array_equal(given.compute()["M"], g["M"][:])
    with pytest.raises(SweepError, match=r"chunk=1000000000: one task would hold about .*GB.*smaller chunk"):
        sweep(robot, 10**9, terms=("M",), chunk=10**9, out=tmp_path / "never.zarr", scheduler="synchronous")
    assert not (tmp_path / "never.zarr").exists()


def test_a_store_of_a_robot_is_refused_for_it_with_rotors(tmp_path):
    robot = Robot.from_urdf(robots.find("3r"))
    out = tmp_path / "a.zarr"
    sweep(robot, 200, terms=("M",), chunk=100, out=out, scheduler="synchronous")
    with pytest.raises(SweepError, match="another robot.*refusing to mix"):
        sweep(robot.with_armature([0.1, 0.2, 0.3]), 200, terms=("M",), chunk=100, out=out, scheduler="synchronous")


def test_bad_input_is_refused_with_a_message(tmp_path, monkeypatch):
    robot = Robot.from_urdf(robots.find("3r"))
    with pytest.raises(SweepError, match="unknown term.*'X'.*M, C, N, ID, FD, K, P"):
        sweep(robot, 10, terms=("M", "X"))
    for bad in (0, -5, 2.5, True):
        with pytest.raises(SweepError, match="samples must be a positive"):
            sweep(robot, bad, terms=("M",))
    for bad in (0, -1, 1.5):
        with pytest.raises(SweepError, match="chunk must be a positive"):
            sweep(robot, 10, terms=("M",), chunk=bad)
    with pytest.raises(SweepError, match="reduction 'cond_M' needs the term 'M'"):
        sweep(robot, 10, terms=("ID",), reduce=("cond_M",))
    with pytest.raises(SweepError, match="unknown reduction"):
        sweep(robot, 10, terms=("ID",), reduce=("mean",))
    with pytest.raises(SweepError, match=r"ranges\['qd'\]"):
        sweep(robot, 10, terms=("ID",), ranges={"qd": (1.0, -1.0)})
    with pytest.raises(SweepError, match="need the state.*qdd"):
        sweep(robot, {"q": np.zeros((4, 3)), "qd": np.zeros((4, 3))}, terms=("ID",))
    with pytest.raises(SweepError, match=r"samples\['q'\] must have shape \(B, 3\)"):
        sweep(robot, {"q": np.zeros((4, 2))}, terms=("M",))
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(SweepError, match="not writable"):
        sweep(robot, 10, terms=("M",), out=blocker / "data.zarr", scheduler="synchronous")
    with pytest.raises(SweepError, match="is a file"):
        sweep(robot, 10, terms=("M",), out=blocker, scheduler="synchronous")
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="not a Zarr store"):
        sweep(robot, 10, terms=("M",), out=other, scheduler="synchronous")
    # a store written for another robot, another version or other arguments: refused, left as it was
    out = tmp_path / "s.zarr"
    sweep(robot, 300, terms=("M",), chunk=100, out=out, scheduler="synchronous")
    before = read(out)
    with pytest.raises(SweepError, match="another robot.*refusing to mix"):
        sweep(robot.with_gravity((0, 0, -1.62)), 300, terms=("M",), chunk=100, out=out, scheduler="synchronous")
    with pytest.raises(SweepError, match="other arguments.*seed"):
        sweep(robot, 300, terms=("M",), chunk=100, out=out, seed=5, scheduler="synchronous")
    monkeypatch.setattr(liescrew._version, "__version__", "99.0")  # where the version lives
    with pytest.raises(SweepError, match="written by liescrew 0.1.0, this is 99.0"):
        sweep(robot, 300, terms=("M",), chunk=100, out=out, scheduler="synchronous")
    monkeypatch.undo()
    after = read(out)
    assert all(np.array_equal(before[k], after[k]) for k in before)
    # an unreachable scheduler: a clear error within seconds
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    with pytest.raises(ConnectionError, match=f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}"):
        sweep(
            robot, 10, terms=("M",), scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=2, out=tmp_path / "never.zarr"
        )
    assert time.perf_counter() - t0 < 120  # not a hang (a loaded machine is slow: no tighter bound)
    assert not (tmp_path / "never.zarr").exists()  # no store is laid out for a sweep that cannot run
    with pytest.raises(SweepError, match="scheduler must be"):
        sweep(robot, 10, terms=("M",), scheduler=42)


def test_cli_sweep_on_a_cluster_and_its_errors(client2, tmp_path, capsys):
    path = str(robots.find("3r"))
    out = tmp_path / "cli.zarr"
    address = client2.scheduler.address
    rc = cli.main(
        [
            "sweep",
            path,
            "--samples",
            "900",
            "--terms",
            "ID,M",
            "--out",
            str(out),
            "--chunk",
            "200",
            "--scheduler",
            address,
            "--reduce",
            "max_abs_tau,quantiles,cond_M",
        ]
    )
    text = capsys.readouterr()
    assert rc == 0, text.err
    assert "900 states" in text.out and "5 chunks of 200 (5 computed, 0 already in the store)" in text.out
    assert "max |τ| per joint" in text.out and "worst condition number of M" in text.out
    assert "\r" not in text.err  # the progress bar is drawn on a terminal only, never as frames in a log
    ref = sweep(Robot.from_urdf(path), 900, terms=("ID", "M"), chunk=200, scheduler="synchronous").compute()
    v = read(out)
    assert np.array_equal(v["ID"], ref["ID"]) and np.array_equal(v["M"], ref["M"])
    rc = cli.main(
        [
            "sweep",
            path,
            "--samples",
            "900",
            "--terms",
            "ID,M",
            "--out",
            str(out),
            "--chunk",
            "200",
            "--scheduler",
            address,
            "--quiet",
        ]
    )
    assert rc == 2 and "other arguments (reduce differ)" in capsys.readouterr().err
    assert cli.main(["sweep", path, "--samples", "10", "--terms", "ID,Q", "--out", str(tmp_path / "x.zarr")]) == 2
    assert "unknown term(s) 'Q'" in capsys.readouterr().err
    assert (
        cli.main(
            [
                "sweep",
                path,
                "--samples",
                "500",
                "--terms",
                "M",
                "--reduce",
                "cond_M",
                "--chunk",
                "100",
                "--scheduler",
                "synchronous",
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    direct_M = sweep(Robot.from_urdf(path), 500, terms=("M",), chunk=100, scheduler="synchronous").compute()["M"]
    ev = np.linalg.eigvalsh(direct_M)
    assert data["chunks"] == 5 and data["out"] is None
    assert data["reductions"]["cond_M"]["value"] == pytest.approx((ev[:, -1] / ev[:, 0]).max(), rel=1e-12)
    assert cli.main(["sweep", path, "--samples", "10", "--terms", "ID"]) == 2
    assert "give --out" in capsys.readouterr().err
    assert cli.main(["sweep", path, "--samples", "0", "--out", str(tmp_path / "y.zarr")]) == 2
    assert "samples must be a positive whole number of states" in capsys.readouterr().err


def test_a_missing_dask_or_zarr_is_named(monkeypatch):
    robot = Robot.from_urdf(robots.find("3r"))
    monkeypatch.setitem(sys.modules, "zarr", None)  # import zarr now raises ImportError
    with pytest.raises(ImportError, match=r'zarr is missing\): pip install -e "\.\[sweep\]"'):
        sweep(robot, 10, terms=("M",))


def test_reductions_merge_in_any_order_to_the_same_result():
    from liescrew.tools import reductions as R

    rng = np.random.default_rng(8)
    n, red = 4, ("max_abs_tau", "quantiles", "cond_M")
    parts = []
    for k in range(6):
        st = {s: rng.normal(size=(50, n)) for s in ("q", "qd", "qdd")}
        tau = np.clip(rng.standard_cauchy((50, n)) * 10.0 ** rng.integers(-3, 4, (50, n)), -1e5, 1e5)  # magnitudes
        tau[7] = 5.0 if k in (1, 4) else tau[7]  # a tie candidate
        A = rng.normal(size=(50, n, n))
        parts.append((st, {"ID": tau, "M": A @ np.swapaxes(A, 1, 2) + np.eye(n)}, 50 * k))
    shares = [R.shares(red, start, st, res) for st, res, start in parts]
    levels = (0.0, 0.1, 0.5, 0.9, 1.0)
    results = []
    for order in (range(6), (5, 2, 0, 4, 1, 3)):
        acc = None
        for i in order:
            acc = R.merge(acc, shares[i])
        results.append(R.summary(red, acc, levels, [f"j{i}" for i in range(n)]))
    for name in red:
        for key in results[0][name]:
            assert np.array_equal(np.asarray(results[0][name][key]), np.asarray(results[1][name][key])), (name, key)
    tau = np.concatenate([res["ID"] for _, res, _ in parts])
    exact = np.quantile(tau, levels, axis=0, method="lower")
    got = results[0]["quantiles"]["tau"]
    big = np.abs(exact) > 1e-6
    assert np.all(np.abs(got - exact)[big] <= R.QUANTILE_ACCURACY * np.abs(exact)[big] * (1 + 1e-9))
    m = results[0]["max_abs_tau"]
    assert np.array_equal(m["value"], np.abs(tau).max(axis=0)) and np.array_equal(
        m["index"], np.abs(tau).argmax(axis=0)
    )


# ---------------------------------------------------------------------------------------------- floating robots
@pytest.fixture(scope="module")
def flyer_path(tmp_path_factory) -> str:
    """A random 4-joint floating tree (continuous, revolute and prismatic joints) with a massive base."""
    from liescrew.multibody import random_robot

    path = tmp_path_factory.mktemp("sweep_floating") / "flyer.urdf"
    path.write_text(random_robot.random_urdf(4, 31, tree=True, base_inertial=True))
    return str(path)


@pytest.fixture(scope="module")
def flyer(flyer_path) -> Robot:
    robot = Robot.from_urdf(flyer_path, floating=True)
    assert robot.nq == 11 and robot.nv == 10 and set(robot.joint_types) >= {"continuous", "prismatic"}
    return robot


def test_a_floating_sweep_in_memory_and_on_a_cluster_equals_direct_calls(flyer, client2, tmp_path):
    from liescrew.multibody import floating

    kw = dict(terms=ALL, chunk=200, seed=3, reduce=REDUCE)
    mem = sweep(flyer, 700, scheduler="threads", **kw)  # 4 chunks, the last one short
    v = mem.compute()
    two = sweep(flyer, 700, out=tmp_path / "f.zarr", scheduler=client2, **kw)
    a = read(tmp_path / "f.zarr")
    nq, nv = flyer.nq, flyer.nv
    shapes = {"q": (700, nq), "M": (700, nv, nv), "C": (700, nv, nv), "K": (700,), "P": (700,)}
    for name in set(ALL) | {"q", "qd", "qdd", "tau"}:
        assert v[name].shape == shapes.get(name, (700, nv)) == mem[name].shape == a[name].shape, name
        assert np.all(np.isfinite(v[name])) and np.array_equal(v[name], a[name]), name
    ref = direct(flyer, v)
    for name in ALL:
        np.testing.assert_allclose(v[name], ref[name], rtol=1e-12, atol=1e-11, err_msg=name)
    # q: chunk k is Robot.random_configuration on the k-th child seed, then qd, qdd, tau from the same stream
    children = np.random.SeedSequence(3).spawn(two.chunks)
    vel = np.r_[np.full(6, np.pi), np.where(np.isfinite(flyer.velocity_limit), flyer.velocity_limit, np.pi)]
    for k in range(two.chunks):
        s, e = k * 200, min(700, (k + 1) * 200)
        rng = np.random.default_rng(children[k])
        assert np.array_equal(v["q"][s:e], flyer.random_configuration(rng, (e - s,)))
        assert np.array_equal(v["qd"][s:e], rng.uniform(-vel, vel, (e - s, nv)))
    np.testing.assert_allclose(np.linalg.norm(v["q"][:, 3:7], axis=1), 1.0, rtol=1e-14)
    assert np.all(np.abs(v["q"][:, :3]) <= 1.0) and np.abs(v["q"][:, :3]).max() > 0.95
    assert np.all(np.abs(v["qd"][:, :6]) <= np.pi) and np.all(np.abs(v["qdd"]) <= 10.0)
    assert np.all(np.abs(v["tau"][:, :6]) <= 10.0) and np.abs(v["tau"][:, 6:]).max() > 10.0  # effort limits 100
    # reductions: the same on both schedulers, nv rows, q of size nq, equal to NumPy on the full arrays
    for name in REDUCE:
        for key, x in mem.reductions[name].items():
            assert np.array_equal(np.asarray(x), np.asarray(two.reductions[name][key])), (name, key)
    m = mem.reductions["max_abs_tau"]
    absid, i = np.abs(v["ID"]), np.abs(v["ID"]).argmax(axis=0)
    assert m["coordinates"] == list(floating.velocity_names(flyer)) and m["coordinates"][0] == "base.ωx"
    assert m["joint_names"] == m["coordinates"]  # the key's name before floating robots swept, kept
    assert m["value"].shape == (nv,) and m["q"].shape == (nv, nq) and m["qd"].shape == (nv, nv)
    assert np.array_equal(m["value"], absid.max(axis=0)) and np.array_equal(m["index"], i)
    assert np.array_equal(m["tau"], v["ID"][i, np.arange(nv)])
    assert np.array_equal(m["q"], v["q"][i]) and np.array_equal(m["qdd"], v["qdd"][i])
    ev = np.linalg.eigvalsh(v["M"])
    worst = (ev[:, -1] / ev[:, 0]).argmax()
    assert mem.reductions["cond_M"]["value"] == pytest.approx(ev[worst, -1] / ev[worst, 0], rel=1e-12)
    assert mem.reductions["cond_M"]["index"] == worst and np.array_equal(mem.reductions["cond_M"]["q"], v["q"][worst])
    qs = mem.reductions["quantiles"]
    exact = np.quantile(v["ID"], qs["levels"], axis=0, method="lower")
    assert qs["tau"].shape == (len(qs["levels"]), nv)
    big = np.abs(exact) > 1e-6
    assert np.all(np.abs(qs["tau"] - exact)[big] <= qs["relative_accuracy"] * np.abs(exact)[big] * (1 + 1e-9))
    # the store says what its columns are
    g = zarr.open_group(str(tmp_path / "f.zarr"), mode="r")
    attrs = dict(g.attrs)
    assert attrs["floating"] is True and attrs["robot_hash"] == robot_hash(flyer)
    assert attrs["q_names"] == [
        "base.x",
        "base.y",
        "base.z",
        "base.qw",
        "base.qx",
        "base.qy",
        "base.qz",
        *flyer.joint_names,
    ]
    assert attrs["coordinate_names"] == [*floating.BASE_VELOCITY_NAMES, *flyer.joint_names]
    assert attrs["liescrew_sweep"]["ranges"]["base_position"] == [[-1.0] * 3, [1.0] * 3]
    assert g["q"].chunks == (200, nq) and g["M"].chunks == (200, nv, nv)


def test_floating_given_states_are_checked_for_size_and_unit_quaternions(flyer, tmp_path):
    import dask.array as da

    rng = np.random.default_rng(5)
    q = flyer.random_configuration(rng, (300,))
    qd, qdd = rng.normal(size=(300, flyer.nv)), rng.normal(size=(300, flyer.nv))
    res = sweep(
        flyer, {"q": q, "qd": qd, "qdd": qdd}, terms=("ID", "M"), chunk=128, scheduler="synchronous", reduce=("cond_M",)
    ).compute()
    assert np.array_equal(res["ID"], flyer.inverse_dynamics(q, qd, qdd)) and res["M"].shape == (300, 10, 10)
    kw = dict(terms=("ID",), chunk=128, scheduler="synchronous")
    with pytest.raises(
        SweepError,
        match=r"samples\['q'\] must have shape \(B, 11\) \(7 base coordinates \(p, "
        r"quaternion wxyz\) \+ 4 joints, floating base\), got \(300, 10\)",
    ):
        sweep(flyer, {"q": q[:, 1:], "qd": qd, "qdd": qdd}, **kw)
    with pytest.raises(
        SweepError,
        match=r"samples\['qdd'\] must have shape \(B, 10\) \(6 base components \(ω, v\) "
        r"\+ 4 joints, floating base\), got \(300, 4\)",
    ):
        sweep(flyer, {"q": q, "qd": qd, "qdd": qdd[:, 6:]}, **kw)
    with pytest.raises(SweepError, match=r"samples\['qd'\] must be an array of numbers \(B, 10\)"):
        sweep(flyer, {"q": q, "qd": [["fast"] * 10] * 300, "qdd": qdd}, **kw)
    fixed = Robot.from_urdf(robots.find("3r"))
    with pytest.raises(SweepError, match=r"samples\['q'\] must be an array of numbers \(B, 3\)"):
        sweep(fixed, {"q": np.array([["a", "b", "c"]] * 5)}, terms=("M",))  # a NumPy array of text, not at compute
    with pytest.raises(
        SweepError,
        match=r"samples\['q'\] must have shape \(B, 3\) .*fixed base; a floating base "
        r"would make it 7 \+ 3 = 10",
    ):
        sweep(fixed, {"q": np.zeros((5, 10))}, terms=("M",))
    nan = q.copy()
    nan[5, 4] = np.nan  # a NaN row is a NaN row of the result, as in every call, not a bad quaternion
    res = sweep(flyer, {"q": nan, "qd": qd, "qdd": qdd}, **kw).compute()
    assert np.isnan(res["ID"][5]).all() and not np.isnan(np.delete(res["ID"], 5, 0)).any()
    assert np.array_equal(res["ID"], flyer.inverse_dynamics(nan, qd, qdd), equal_nan=True)
    bad = q.copy()
    bad[17, 3:7] *= 1.01
    with pytest.raises(
        SweepError,
        match=r"samples\['q'\]\[\.\.\., 3:7\] is the base quaternion .*norm 1\.01.*"
        r"the robot is floating",
    ):
        sweep(flyer, {"q": bad, "qd": qd, "qdd": qdd}, **kw)
    # lazily given (Dask, Zarr): the chunk that holds it says so, with its rows
    bad[17, 3:7] /= 1.01
    bad[200, 3:7] = 0.0
    with pytest.raises(SweepError, match=r"samples\['q'\] \(rows 128 to 255\)\[\.\.\., 3:7\] .*got norm 0"):
        sweep(flyer, {"q": da.from_array(bad, chunks=100), "qd": qd, "qdd": qdd}, reduce=("max_abs_tau",), **kw)
    z = zarr.open_group(str(tmp_path / "given.zarr"), mode="w")
    for name, x in (("q", bad), ("qd", qd), ("qdd", qdd)):
        z.create_array(name, shape=x.shape, dtype="f8")[:] = x
    with pytest.raises(SweepError, match=r"rows 128 to 255"):
        sweep(flyer, str(tmp_path / "given.zarr"), out=tmp_path / "never_done.zarr", **kw)
    # ranges: the joints of q, the base position, nv values for the rest
    small = sweep(
        flyer, 50, terms=("M",), scheduler="synchronous", ranges={"base_position": 0.1, "qd": 0.5}, chunk=50
    ).compute()
    assert np.all(np.abs(small["q"][:, :3]) <= 0.1)
    with pytest.raises(
        SweepError,
        match=r"ranges\['qd'\] must be .* 10 values \(6 for the base \(ω, v\) then one "
        r"per joint\)",
    ):
        sweep(flyer, 50, terms=("C",), ranges={"qd": ([0.0] * 4, [1.0] * 4)})
    with pytest.raises(SweepError, match=r"ranges\['q'\] .* 4 values \(one per joint: the base's orientation"):
        sweep(flyer, 50, terms=("M",), ranges={"q": ([0.0] * 11, [1.0] * 11)})
    with pytest.raises(SweepError, match=r"unknown state 'base_position'.*for a floating robot only"):
        sweep(fixed, 50, terms=("M",), ranges={"base_position": 0.1})


def test_a_floating_sweep_resumes_and_refuses_a_fixed_robots_store(flyer, flyer_path, client1, tmp_path):
    out = tmp_path / "resume.zarr"
    kw = dict(terms=("M", "ID"), chunk=100, seed=2, reduce=("max_abs_tau", "cond_M"), out=out)
    first = sweep(flyer, 500, scheduler=client1, **kw)
    assert first.computed == 5
    want = read(out)
    # chunks 1 and 3 as if interrupted: their flag not set, their data half written
    g = zarr.open_group(str(out), mode="r+")
    g["_sweep"]["done"][1] = 0
    g["_sweep"]["done"][3] = 0
    g["ID"][100:150] = 7.0
    g["q"][300:400] = np.nan
    res = sweep(flyer, 500, scheduler=client1, **kw)
    assert (res.computed, res.skipped) == (2, 3)
    got = read(out)
    for name in ("q", "qd", "qdd", "M", "ID"):
        assert np.array_equal(got[name], want[name]), name
    for name in ("max_abs_tau", "cond_M"):
        for key, x in first.reductions[name].items():
            assert np.array_equal(np.asarray(x), np.asarray(res.reductions[name][key])), (name, key)
    # the same URDF fixed: another robot, named as such, both ways round
    fixed = Robot.from_urdf(flyer_path)
    assert robot_hash(fixed) != robot_hash(flyer)
    with pytest.raises(
        SweepError,
        match=r"another robot \('random_tree_4_31', floating base.*\(fixed base.*\(a "
        r"floating base there, a fixed base here: q has 4 values here, 11 there\)",
    ):
        sweep(fixed, 500, scheduler="synchronous", **kw)
    fixed_out = tmp_path / "fixed.zarr"
    sweep(fixed, 200, terms=("M",), chunk=100, out=fixed_out, scheduler="synchronous")
    with pytest.raises(
        SweepError,
        match=r"\(a fixed base there, a floating base here: q has 11 values here, 4 "
        r"there\): refusing to mix",
    ):
        sweep(flyer, 200, terms=("M",), chunk=100, out=fixed_out, scheduler="synchronous")
    assert read(out)["ID"].shape == (500, 10)  # neither store was touched


def test_cli_sweep_floating(flyer, flyer_path, tmp_path, capsys):
    out = tmp_path / "cli_f.zarr"
    rc = cli.main(
        [
            "sweep",
            flyer_path,
            "--floating",
            "--samples",
            "400",
            "--terms",
            "ID,M",
            "--chunk",
            "200",
            "--out",
            str(out),
            "--scheduler",
            "synchronous",
            "--reduce",
            "max_abs_tau,quantiles,cond_M",
        ]
    )
    text = capsys.readouterr()
    assert rc == 0, text.err
    assert "random_tree_4_31, floating base: 400 states" in text.out
    assert "q: base.x, base.y, base.z, base.qw, base.qx, base.qy, base.qz, then the 4 joints" in text.out
    assert "q(400, 11), qd(400, 10), qdd(400, 10), M(400, 10, 10), ID(400, 10)" in text.out
    assert "max |τ| per coordinate" in text.out and "quantiles of τ per coordinate" in text.out
    rows = [line.split() for line in text.out.splitlines() if line.startswith("  base.")]
    assert [r[0] for r in rows[:6]] == ["base.ωx", "base.ωy", "base.ωz", "base.vx", "base.vy", "base.vz"]
    assert all("(free base)" in " ".join(r) for r in rows[:6])
    ref = sweep(flyer, 400, terms=("ID", "M"), chunk=200, scheduler="synchronous", reduce=("max_abs_tau",))
    v = read(out)
    assert np.array_equal(v["ID"], ref.compute()["ID"])
    assert f"{ref.reductions['max_abs_tau']['value'][0]:>11.5g}" in text.out
    assert (
        cli.main(
            [
                "sweep",
                flyer_path,
                "--floating",
                "--samples",
                "400",
                "--terms",
                "ID",
                "--chunk",
                "200",
                "--scheduler",
                "synchronous",
                "--reduce",
                "max_abs_tau",
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert data["floating"] is True and data["coordinate_names"][:6] == list(cli.BASE_NAMES)
    assert data["reductions"]["max_abs_tau"]["value"] == ref.reductions["max_abs_tau"]["value"].tolist()
    assert len(data["reductions"]["max_abs_tau"]["q"][0]) == 11
    # the fixed store refused for --floating, in one line
    fixed_out = tmp_path / "cli_fixed.zarr"
    assert (
        cli.main(
            [
                "sweep",
                flyer_path,
                "--samples",
                "200",
                "--terms",
                "M",
                "--chunk",
                "100",
                "--out",
                str(fixed_out),
                "--scheduler",
                "synchronous",
                "--quiet",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        cli.main(
            [
                "sweep",
                flyer_path,
                "--floating",
                "--samples",
                "200",
                "--terms",
                "M",
                "--chunk",
                "100",
                "--out",
                str(fixed_out),
                "--scheduler",
                "synchronous",
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a fixed base there, a floating base here" in err
