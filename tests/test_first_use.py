"""First use that stays fast: the compiled tier serves as soon as it is generated, numba is built by a detached
process that outlives the script that asked for it (so that the script's second run is served by numba from its
first call), `Robot.backend_status()` and `liescrew cache` say what serves what, one INFO line per change of tier,
and a detached build that fails leaves a clean cache and a recorded failure.

Each case runs fresh processes with a cache of its own; none measures time (benchmarks/first_use.py does): they
check the tiers through `backend_status` and the files of the cache. Waiting is bounded polling, never a sleep
that would hide a race.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from liescrew import Robot, robots
from liescrew.codegen import _detached, compiled

SRC = Path(__file__).resolve().parents[1] / "src"
ARM = str(robots.find("3r"))
BUILT = ("crba", "rnea", "aba")  # the kernels of the README's ten lines: M, τ (RNEA), q̈ (ABA)


def fresh(code: str, cache, env: dict | None = None) -> subprocess.CompletedProcess:
    """``code`` in a fresh process as a user's: no backend chosen, no wait asked for, its own cache."""
    e = {
        k: v
        for k, v in os.environ.items()
        if k not in ("LIESCREW_BACKEND", "LIESCREW_WAIT_FOR_NUMBA", "LIESCREW_BUILD_MEMORY", "LIESCREW_BUILD_SECONDS")
    }
    e.update(LIESCREW_CACHE_DIR=str(cache), PYTHONPATH=f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    e.update(env or {})
    res = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=e, capture_output=True, text=True, timeout=1800
    )
    assert res.returncode == 0, res.stderr
    return res


# the README's ten lines, with the status after the first call of M, and (`settle`) a bounded wait for the
# compiled tier before the script ends; the last line of output is JSON
README = """
import json, logging, sys, time
import numpy as np
from liescrew import Robot
logging.basicConfig(stream=sys.stderr, level=logging.INFO, format="LOG %(name)s %(levelname)s %(message)s")
arm = Robot.from_urdf({arm!r})
q, qd, qdd = np.array([0.3, -0.5, 0.8]), np.array([0.5, -1.0, 2.0]), np.array([1.0, 0.0, -1.0])
M = arm.mass_matrix(q)
first = arm.backend_status()
tau = arm.inverse_dynamics(q, qd, qdd)
qdd2 = arm.forward_dynamics(q, qd, tau)
Mb = arm.mass_matrix(np.random.default_rng(0).uniform(-1, 1, (1000, 3)))
end = time.monotonic() + 300
while {settle} and arm.backend_status()["terms"]["M"] == "generic" and time.monotonic() < end:
    time.sleep(0.05)
print(json.dumps(dict(first=first, last=arm.backend_status(), M=M.tolist(), qdd=qdd2.tolist(), Mb=Mb[:3].tolist())))
"""


def readme(cache, settle: bool = False, env: dict | None = None) -> tuple[dict, str]:
    res = fresh(README.format(arm=ARM, settle=settle), cache, env)
    return json.loads(res.stdout.strip().splitlines()[-1]), res.stderr


def check_numbers(got: dict) -> None:
    r = Robot.from_urdf(ARM, backend="generic")
    q = np.array([0.3, -0.5, 0.8])
    assert np.abs(np.array(got["M"]) - r.mass_matrix(q)).max() < 1e-12
    assert np.abs(np.array(got["qdd"]) - [1.0, 0.0, -1.0]).max() < 1e-10
    Q = np.random.default_rng(0).uniform(-1, 1, (1000, 3))[:3]
    assert np.abs(np.array(got["Mb"]) - r.mass_matrix(Q)).max() < 1e-12


def robot_folder(cache: Path) -> Path:
    folders = [d for d in cache.iterdir() if d.is_dir() and d.name.startswith("3r-")]
    assert len(folders) == 1, folders
    return folders[0]


def wait_for_the_detached_build(folder: Path, names=BUILT, timeout: float = 1500.0) -> None:
    """Polls the cache until each kernel is marked whole in numba's cache and the build has released the
    folder's lock; fails at once on a recorded failure, and when no build holds the lock for a while although
    kernels are missing."""
    end, idle_since = time.monotonic() + timeout, None
    while True:
        missing = [n for n in names if not (folder / f"{n}.numba").exists()]
        if not missing and not _detached.locked(folder):
            return
        failed = sorted(folder.glob("*.numba-failed"))
        assert not failed, [f.read_text() for f in failed]
        if _detached.locked(folder):
            idle_since = None
        else:
            idle_since = idle_since or time.monotonic()
            # the detached build starts within moments of its parent's exit (a Python start-up at low priority)
            assert time.monotonic() - idle_since < 120, f"no build runs and {missing} are not built"
        assert time.monotonic() < end, f"the detached build did not finish in {timeout} s: {missing}"
        time.sleep(0.2)


@pytest.mark.slow
def test_the_second_run_of_the_readme_is_served_by_numba_from_its_first_call(tmp_path):
    got, err = readme(tmp_path, settle=True)
    check_numbers(got)
    assert got["first"]["terms"]["M"] == "generic"  # an empty cache: nothing waited
    assert got["first"]["building"] == ["M"]
    assert got["last"]["terms"]["M"] == "compiled"  # generated in the background while the script ran
    # the script has ended: its detached build goes on, and finishes numba in the cache
    folder = robot_folder(tmp_path)
    assert Path(got["last"]["cache"]) == folder
    wait_for_the_detached_build(folder)
    assert not _detached.locked(folder)
    got, err = readme(tmp_path)
    check_numbers(got)
    assert got["first"]["terms"]["M"] == "numba", got["first"]  # the first call of the second run
    assert got["first"]["building"] == [] and got["last"]["building"] == []
    assert {got["last"]["terms"][t] for t in ("M", "ID", "FD")} == {"numba"}
    assert got["last"]["cached"] == dict(M="numba", C="none", N="none", ID="numba", FD="numba", dID="none")
    assert "Warning" not in err, err


@pytest.mark.slow
def test_one_info_line_when_a_term_changes_tier(tmp_path):
    code = README.format(arm=ARM, settle=True) + textwrap.dedent("""
        from liescrew.codegen import compiled
        assert compiled.wait_for_numba(arm, timeout=1500)
        print(json.dumps(arm.backend_status()))
    """)
    res = fresh(code, tmp_path)
    logs = [line for line in res.stderr.splitlines() if line.startswith("LOG liescrew")]
    changes = [line for line in logs if "now served by" in line]
    for term in ("M", "ID", "FD"):
        mine = [line for line in changes if line.startswith(f"LOG liescrew INFO {term} of 3r:")]
        assert mine == [
            f"LOG liescrew INFO {term} of 3r: now served by compiled (was generic)",
            f"LOG liescrew INFO {term} of 3r: now served by numba (was compiled)",
        ], logs
    assert len(changes) == 6, logs
    assert json.loads(res.stdout.strip().splitlines()[-1])["terms"]["M"] == "numba"


@pytest.mark.slow
def test_a_failing_detached_build_leaves_a_clean_cache_and_a_recorded_failure(tmp_path):
    # the builder gets 60 MB of address space: Python cannot even import NumPy in it
    wait = textwrap.dedent("""
        from liescrew.codegen import compiled
        assert compiled.wait_for_numba(arm, timeout=1500)
        print(json.dumps(arm.backend_status()))
    """)
    res = fresh(README.format(arm=ARM, settle=False) + wait, tmp_path, env={"LIESCREW_BUILD_MEMORY": "60000000"})
    status = json.loads(res.stdout.strip().splitlines()[-1])
    assert status["terms"]["M"] == "compiled" and status["building"] == []
    assert "numba failed to build kernel crba of 3r" in res.stderr and "LIESCREW_BUILD_MEMORY" in res.stderr
    folder = robot_folder(tmp_path)
    assert not _detached.locked(folder)  # the lock is released
    for name in BUILT:
        record = json.loads(compiled._read(folder / f"{name}.numba-failed").strip())
        assert "57 MiB" in record["error"], record
    assert not list(folder.rglob("*.numba")) and not list(folder.rglob("*.nb[ic]"))  # nothing half-made
    assert not _detached.temporary_files(folder)
    assert sorted(status["failed"]) == ["FD", "ID", "M"] and status["cached"]["M"] == "failed"
    # the next run (no bound now) does not try again: the compiled code from its first call, no build
    got, err = readme(tmp_path)
    check_numbers(got)
    assert got["first"]["terms"]["M"] == "compiled" and got["first"]["building"] == []
    assert got["last"]["building"] == [] and not got["last"]["build_running"]
    assert "in an earlier run" in err and "liescrew cache 3r --clear" in err, err
    assert not list(folder.rglob("*.numba"))


def test_backend_status_says_what_serves_each_term(tmp_path):
    r = Robot.from_urdf(ARM, backend="compiled")
    status = r.backend_status()
    assert set(status) == {
        "backend",
        "terms",
        "building",
        "cache",
        "cache_writable",
        "cached",
        "failed",
        "build_running",
    }
    assert status["backend"] == "compiled"
    assert status["terms"] == dict.fromkeys(("M", "C", "N", "ID", "FD", "dID"), "unused")
    assert Path(status["cache"]) == compiled.robot_folder(r)
    r.mass_matrix(np.zeros(3))
    status = r.backend_status()
    assert status["terms"]["M"] == "compiled" and status["terms"]["C"] == "unused"
    assert status["cached"]["M"] in ("compiled", "numba") and status["building"] == []
    assert json.loads(json.dumps(status)) == status  # plain data
    assert status["cache_writable"] is True
    g = r.with_backend("generic")
    g.mass_matrix(np.zeros(3))
    assert set(g.backend_status()["terms"].values()) == {"generic"}


def test_backend_status_of_a_default_robot_names_the_term_being_built(tmp_path):
    code = f"""
        import json
        import numpy as np
        from liescrew import Robot
        from liescrew.codegen import compiled
        compiled.BACKGROUND_DELAY = 3600.0  # the background waits: what is queued stays visible
        r = Robot.from_urdf({ARM!r})
        r.gravity_vector(np.zeros(3))
        print(json.dumps(r.backend_status()))
        compiled._start_no_builds()  # and starts nothing at exit
    """
    status = json.loads(fresh(code, tmp_path).stdout.strip().splitlines()[-1])
    assert status["backend"] == "numba" and status["terms"]["N"] == "generic" and status["building"] == ["N"]
    assert status["cache"].startswith(str(tmp_path)) and status["cache_writable"] is True
    assert status["cached"]["N"] == "none" and status["failed"] == {} and status["build_running"] is False


def cli(cache, *args: str) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, LIESCREW_CACHE_DIR=str(cache), PYTHONPATH=f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    )
    return subprocess.run(
        [sys.executable, "-m", "liescrew", "cache", *args], capture_output=True, text=True, env=env, timeout=600
    )


def test_the_cache_command_shows_and_clears_a_robot_s_cache(tmp_path):
    fresh(f"from liescrew import Robot\nRobot.from_urdf({ARM!r}, backend='compiled').mass_matrix([0, 0, 0])", tmp_path)
    folder = robot_folder(tmp_path)
    res = cli(tmp_path, ARM)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith(f"cache {tmp_path} (LIESCREW_CACHE_DIR): ") and "1 robot folders" in lines[0]
    assert lines[1].startswith(f"3r: {folder} (") and "numba build is not running" in lines[2]
    held = {line.split()[0]: line.split()[1] for line in lines[4:]}
    assert held == dict(M="compiled", C="none", N="none", ID="none", FD="none", dID="none"), res.stdout
    res = cli(tmp_path, ARM, "--clear")
    assert res.returncode == 0 and f"removed {folder}" in res.stdout, res.stdout
    assert not folder.exists()
    assert "0 robot folders" in cli(tmp_path).stdout
    (tmp_path / "a-file").write_text("not a folder")
    res = cli(tmp_path / "a-file", ARM)
    assert res.returncode == 0 and "cannot be written: generated code lives in memory only" in res.stdout, res.stdout
    res = cli(tmp_path, "no_such_robot_here")
    assert res.returncode == 2 and res.stderr.startswith("liescrew cache: no "), res.stderr


@pytest.mark.slow
def test_a_script_with_two_robots_leaves_numba_for_both(tmp_path, monkeypatch):
    """The builds a script wanted and had not started at its exit (here: all of them) are one detached build
    for every robot, each robot's folder under its own lock."""
    code = f"""
        import numpy as np
        from liescrew import Robot
        from liescrew.codegen import compiled
        compiled.BACKGROUND_DELAY = 3600.0  # nothing starts before the exit
        a = Robot.from_urdf({ARM!r})
        b = a.with_gravity([0.0, -9.81, 0.0])
        a.gravity_vector(np.zeros(3)), b.gravity_vector(np.zeros(3))
    """
    fresh(code, tmp_path)
    folders = sorted(d for d in tmp_path.iterdir() if d.is_dir())
    assert len(folders) == 2, folders  # two models, two folders
    for folder in folders:
        wait_for_the_detached_build(folder, names=("gravity",))
    monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path))
    for g in ([0.0, 0.0, -9.81], [0.0, -9.81, 0.0]):
        r = Robot.from_urdf(ARM).with_gravity(g)
        assert compiled.on_disk(r, "gravity") == "numba"


def test_a_builder_is_stopped_at_its_time_bound_and_its_temporary_files_removed(tmp_path, monkeypatch):
    """The bounds and the clean-up of :mod:`liescrew.codegen._detached` on their own: a builder past its time
    is killed and said to be; the temporary files written since it started (liescrew's and numba's names) go,
    older ones and whole files stay."""
    monkeypatch.setenv("LIESCREW_BUILD_SECONDS", "1")
    out, err, why = _detached.run_bounded("import sys, time; sys.stdin.read(); time.sleep(120)", b"")
    assert why == "stopped after 1 s (LIESCREW_BUILD_SECONDS)"
    out, err, why = _detached.run_bounded("import sys; sys.stdin.read(); sys.exit('no (simulated)')", b"")
    assert why.startswith("no (simulated) (the build is bounded to 1 s and ") and "LIESCREW_BUILD_MEMORY" in why
    (tmp_path / "__pycache__").mkdir()
    old = tmp_path / ".crba-old.tmp"
    old.write_text("left by a build long ago")
    os.utime(old, (1.0, 1.0))
    since = time.time()
    new = [tmp_path / ".crba-x1y2.tmp", tmp_path / "__pycache__" / "crba.crba_loop-1.py311.nbi.tmp.0a1b2c"]
    for f in new:
        f.write_text("half")
    whole = tmp_path / "crba.py"
    whole.write_text("whole")
    gone = _detached.clean(tmp_path, since, settle=0.0)
    assert sorted(gone) == sorted(new) and old.exists() and whole.exists()
