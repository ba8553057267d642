"""Fault injection: the code cache and the backends. The cache is never needed for a correct answer, and a
numba that cannot run leaves the robot on ``compiled``.

Each case runs in a fresh process (the faults are per process: a folder, numba's import) and compares its
numbers with the generic backend, computed here, and checks the warning it gives (once, naming the folder
and ``LIESCREW_CACHE_DIR``, or saying why numba is not used).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from liescrew import Robot, robots

ARM = str(robots.find("3r"))
Q = [0.4, -0.2, 1.0]
QD = [0.3, 0.1, -0.5]
TAU = [1.0, -2.0, 0.5]
SRC = str(Path(__file__).resolve().parents[1] / "src")

# prints the five terms (and a batch of M) as JSON on its last line, after whatever `setup` does
TERMS = """
import json, warnings
import numpy as np
from liescrew import Robot
{setup}
r = Robot.from_urdf({arm!r}{backend})
q, qd, tau = np.array({q}), np.array({qd}), np.array({tau})
terms = dict(M=lambda: r.mass_matrix(q), C=lambda: r.coriolis_matrix(q, qd), N=lambda: r.gravity_vector(q),
             ID=lambda: r.inverse_dynamics(q, qd, tau), FD=lambda: r.forward_dynamics(q, qd, tau),
             Mb=lambda: r.mass_matrix(np.stack([q, 2 * q, -q])))
out = {{k: f() for k, f in terms.items() if k in {only!r}}}
{after}
print(json.dumps({{k: np.asarray(v).tolist() for k, v in out.items()}}))
"""


def expected() -> dict:
    r = Robot.from_urdf(ARM, backend="generic")
    q, qd, tau = np.array(Q), np.array(QD), np.array(TAU)
    return dict(
        M=r.mass_matrix(q),
        C=r.coriolis_matrix(q, qd),
        N=r.gravity_vector(q),
        ID=r.inverse_dynamics(q, qd, tau),
        FD=r.forward_dynamics(q, qd, tau),
        Mb=r.mass_matrix(np.stack([q, 2 * q, -q])),
    )


ALL = ("M", "C", "N", "ID", "FD", "Mb")
MASS = ("M", "Mb")  # numba's cases: one kernel, single and batched (numba compiles 0.2-1 ms per generated line)


def code_of(backend: str | None, setup: str = "", after: str = "", only=ALL) -> str:
    return TERMS.format(
        setup=textwrap.dedent(setup),
        arm=ARM,
        q=Q,
        qd=QD,
        tau=TAU,
        after=textwrap.dedent(after),
        backend="" if backend is None else f", backend={backend!r}",
        only=tuple(only),
    )


def run(
    cache,
    backend: str | None = "compiled",
    setup: str = "",
    after: str = "",
    env: dict | None = None,
    check: bool = True,
    only=ALL,
):
    """Runs the terms in a fresh process: ``(numbers, stderr)``; ``backend=None`` is the default one."""
    code = code_of(backend, setup, after, only)
    # a user's process: no backend chosen, Python writes its bytecode (.pyc) beside the generated modules
    e = {
        k: v
        for k, v in os.environ.items()
        if k not in ("LIESCREW_BACKEND", "LIESCREW_WAIT_FOR_NUMBA", "PYTHONDONTWRITEBYTECODE")
    }
    e.update(
        LIESCREW_CACHE_DIR=str(cache),
        PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
        PYTHONWARNINGS="default",
    )
    e.update(env or {})
    res = subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, text=True, timeout=1800)
    if not check:
        return res
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1]), res.stderr


def assert_right(got: dict) -> None:
    want = expected()
    assert got
    for k, v in want.items():
        if k not in got:
            continue
        err = np.abs(np.array(got[k]) - v).max() / max(1.0, np.abs(v).max())
        assert err < 1e-12, (k, err)


def warned(stderr: str, *words: str) -> int:
    """How many warnings lines of stderr hold every one of ``words``."""
    return sum(all(w in line for w in words) for line in stderr.splitlines() if "Warning" in line)


# ------------------------------------------------------------------ liescrew's own folder and files
def test_an_unwritable_cache_folder_is_worked_around_in_memory(tmp_path):
    folder = tmp_path / "readonly"
    folder.mkdir()
    # root writes anywhere a mode forbids: for root the folder is made immutable instead (chattr +i, ext4)
    root = os.geteuid() == 0
    if root:
        subprocess.run(["chattr", "+i", str(folder)], check=True)
    else:
        folder.chmod(0o555)
    try:
        got, err = run(folder)
        assert_right(got)
        assert warned(err, "CacheWarning", str(folder), "cannot be written", "LIESCREW_CACHE_DIR") == 1, err
        assert not list(folder.iterdir())
    finally:
        if root:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        else:
            folder.chmod(0o755)


def test_a_cache_path_that_is_a_file(tmp_path):
    path = tmp_path / "cache"
    path.write_text("not a folder")
    got, err = run(path)
    assert_right(got)
    assert warned(err, "CacheWarning", str(path), "LIESCREW_CACHE_DIR") == 1, err
    assert path.read_text() == "not a folder"


@pytest.mark.parametrize("damage", ["truncated", "garbage", "binary"])
def test_a_damaged_liescrew_file_is_discarded_and_rebuilt(tmp_path, damage):
    run(tmp_path)  # fills the cache
    (f,) = tmp_path.rglob("crba.py")
    good = f.read_text()
    f.write_bytes(
        {
            "truncated": good[: len(good) // 2].encode(),
            "garbage": b"# sha256 0\nprint('boo')\n",
            "binary": b"\xff\xfe\x00garbage",
        }[damage]
    )
    got, err = run(tmp_path)
    assert_right(got)
    assert warned(err, "CacheWarning", "discarded a damaged cache file", str(f), "LIESCREW_CACHE_DIR") == 1, err
    assert f.read_text() == good  # rebuilt
    got, err = run(tmp_path)  # and trusted again, silently
    assert_right(got)
    assert "Warning" not in err, err


def test_a_damaged_bytecode_file_is_discarded(tmp_path):
    run(tmp_path)
    (pyc,) = tmp_path.rglob("__pycache__/crba.*.pyc")
    data = pyc.read_bytes()
    pyc.write_bytes(data[:16] + b"\x00garbage" * 8)  # a valid header (so it is read), a body that is not code
    got, err = run(tmp_path)
    assert_right(got)
    assert warned(err, "CacheWarning", "discarded a damaged cache file") == 1, err


def test_the_bytecode_is_kept_where_python_would_not_write_it(tmp_path):
    """Under ``PYTHONDONTWRITEBYTECODE`` (Docker images set it) the cache still keeps each generated module's
    bytecode, checked by the source's hash, so that a later process does not compile the module again."""
    got, err = run(tmp_path, env={"PYTHONDONTWRITEBYTECODE": "1"})
    assert_right(got)
    (pyc,) = tmp_path.rglob("__pycache__/crba.*.pyc")
    assert int.from_bytes(pyc.read_bytes()[4:8], "little") == 0b11  # checked against the source's hash
    stamp = pyc.stat().st_mtime_ns
    got, err = run(tmp_path, env={"PYTHONDONTWRITEBYTECODE": "1"})
    assert_right(got)
    assert pyc.stat().st_mtime_ns == stamp and "Warning" not in err, err


# ------------------------------------------------------------------ numba's files
@pytest.fixture(scope="module")
def numba_cache(tmp_path_factory):
    """The 3R arm's M compiled by numba (single and batch), in the suite's cache: copied by each case."""
    shared = Path(os.environ["LIESCREW_CACHE_DIR"])
    run(shared, backend="numba", only=MASS)  # compiles, or finds it compiled by an earlier test or run
    folder = tmp_path_factory.mktemp("numba-cache")
    for d in shared.glob("3r-*"):
        shutil.copytree(d, folder / d.name)
    assert list(folder.rglob("crba.*.nbi")) and list(folder.rglob("crba.*.nbc")) and list(folder.rglob("crba_llvm.py"))
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("kind,damage", [("nbi", "truncated"), ("nbc", "garbage")])
def test_damaged_numba_files_are_discarded_and_rebuilt(numba_cache, tmp_path, kind, damage):
    cache = tmp_path / "cache"
    shutil.copytree(numba_cache, cache)
    files = sorted(cache.rglob(f"crba.*.{kind}"))
    assert files
    for f in files:
        data = f.read_bytes()
        f.write_bytes(data[: len(data) // 3] if damage == "truncated" else b"\x80\x05garbage" + os.urandom(64))
    got, err = run(cache, backend="numba", only=MASS)
    assert_right(got)
    assert warned(err, "CacheWarning", "numba's damaged cache files", "crba.py") >= 1, err
    got, err = run(cache, backend="numba", only=MASS)  # rebuilt: read again without a word
    assert_right(got)
    assert "Warning" not in err, err


# ------------------------------------------------------------------ a numba that cannot run
@pytest.fixture
def broken_numba(tmp_path):
    """A folder that, first on the path, makes ``import numba`` fail as a numba built for another NumPy does."""
    fake = tmp_path / "fake" / "numba"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('numba 0.0 needs NumPy < 1.0 (simulated)')\n")
    return {"PYTHONPATH": f"{fake.parent}{os.pathsep}{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def test_a_numba_that_fails_to_import_leaves_the_default_on_compiled(tmp_path, broken_numba):
    after = """
        from liescrew.codegen import compiled
        assert compiled.wait_for_numba(r, timeout=600)
        print("tier", r._compiled.tier("crba"), r.backend)
        r2 = Robot.from_urdf({arm!r})
        print("new robot", r2.backend)
    """.replace("{arm!r}", repr(ARM))
    got, err = run(tmp_path / "c1", backend=None, env=broken_numba, after=after)
    assert_right(got)
    assert warned(err, "BackendWarning", "numba is installed but cannot be imported", "simulated", "'compiled'") == 1, (
        err
    )
    res = run(tmp_path / "c1", backend=None, env=broken_numba, after=after, check=False)
    assert "tier compiled numba" in res.stdout and "new robot compiled" in res.stdout, res.stdout
    # waiting for numba at the first call: the same, from the process itself
    got, err = run(tmp_path / "c2", backend=None, env=dict(broken_numba, LIESCREW_WAIT_FOR_NUMBA="1"))
    assert_right(got)
    assert warned(err, "BackendWarning", "cannot be imported", "simulated") == 1, err


def test_numba_asked_for_by_name_raises_a_clear_error(tmp_path, broken_numba):
    res = run(tmp_path, backend="numba", env=broken_numba, check=False)
    assert res.returncode == 1
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith(
        'liescrew.errors.BackendError: backend="numba": numba is installed but cannot be '
        "imported (ImportError: numba 0.0 needs NumPy < 1.0 (simulated))"
    ), last
    res = run(tmp_path, backend="numba", env=dict(broken_numba, LIESCREW_BACKEND="numba"), check=False)
    assert 'BackendError: backend="numba"' in res.stderr  # the argument wins over the environment
    res = run(tmp_path, backend=None, env=dict(broken_numba, LIESCREW_BACKEND="numba"), check=False)
    assert 'BackendError: LIESCREW_BACKEND="numba": numba is installed but cannot be imported' in res.stderr


FAILING_COMPILE = """
from liescrew.codegen import compiled
def _numba(*args, **kwargs):
    raise RuntimeError("LLVM ERROR: out of registers (simulated)")
compiled._numba = _numba
"""


def test_a_kernel_numba_fails_to_compile_runs_on_compiled(tmp_path):
    after = "print('tier', r._compiled.tier('crba'))"
    res = run(
        tmp_path, backend=None, setup=FAILING_COMPILE, after=after, env={"LIESCREW_WAIT_FOR_NUMBA": "1"}, check=False
    )
    got, err = json.loads(res.stdout.strip().splitlines()[-1]), res.stderr
    assert_right(got)
    assert "tier compiled" in res.stdout
    assert warned(err, "BackendWarning", "numba failed to compile kernel crba of 3r", "simulated") == 1, err
    res = run(tmp_path, backend="numba", setup=FAILING_COMPILE, check=False)
    assert res.returncode == 1
    assert "BackendError: numba failed to compile kernel" in res.stderr and "simulated" in res.stderr


# ------------------------------------------------------------------ two processes at once
@pytest.mark.slow
def test_two_processes_compiling_at_once_give_the_right_numbers(tmp_path):
    code = code_of("numba", only=MASS)
    env = dict(
        os.environ, LIESCREW_CACHE_DIR=str(tmp_path), PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", "")
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    for p in procs:
        out, err = p.communicate(timeout=1800)
        assert p.returncode == 0, err
        assert_right(json.loads(out.strip().splitlines()[-1]))
        assert "Warning" not in err, err
    got, err = run(tmp_path, backend="numba", only=MASS)  # what they left is whole
    assert_right(got)
    assert "Warning" not in err, err
