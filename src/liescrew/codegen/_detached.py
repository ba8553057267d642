"""The detached numba build's process handling (standard library only): start a process in its own session that
outlives the one that asked, hold the robot folder's lock, run the builder under bounds, clean up after it.

What is built and how the outcome is recorded is :mod:`liescrew.codegen.compiled`'s (``_supervise``, ``_child``);
this module knows processes, limits, locks and files, nothing of kernels.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

# The bounds of one detached build (a builder process compiling a robot's kernels into numba's cache). numba
# compiles 0.2-0.9 ms per generated line (benchmarks/NUMBA_COMPILE.md: Talos' C, 28,922 lines, 14 s and 350 MB on
# the shared 2-core machine), so a build of a few kernels below MAX_NUMBA_OPS takes a minute at most; these leave
# a wide margin and stop a build that has gone wrong. Each can be set by the environment variable named beside it.
BUILD_SECONDS = 900.0  # wall clock of the builder (LIESCREW_BUILD_SECONDS); also its CPU time (RLIMIT_CPU)
BUILD_MEMORY = 4 << 30  # bytes of address space of the builder (RLIMIT_AS; LIESCREW_BUILD_MEMORY)
NICE = 10  # the builder's and its supervisor's priority: the programs that asked keep the machine first
LOCK_SECONDS = 3600.0  # how long a supervisor waits for another's build of the same robot folder to end


def bound(name: str, default: float) -> float:
    """The bound ``default``, or ``$name`` where it is set to a positive number."""
    try:
        value = float(os.environ.get(name, ""))
    except ValueError:
        return default
    return value if value > 0 else default


def spawn(code: str, payload: bytes) -> subprocess.Popen:
    """``python -c code`` in a session of its own (the parent's exit, or its terminal's hang-up, does not stop
    it), reading ``payload`` on its standard input; its output goes nowhere (it reports through the cache)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        close_fds=True,
    )
    try:
        assert proc.stdin is not None
        proc.stdin.write(payload)
        proc.stdin.close()
    except OSError:  # it died at once: its exit status says so to the waiter
        pass
    return proc


def lower_priority() -> None:
    try:
        os.nice(NICE)
    except (AttributeError, OSError):
        pass


def _limits() -> None:  # in the builder, before it runs (subprocess's preexec_fn)
    try:
        import resource

        seconds = int(bound("LIESCREW_BUILD_SECONDS", BUILD_SECONDS)) + 1
        memory = int(bound("LIESCREW_BUILD_MEMORY", BUILD_MEMORY))
        resource.setrlimit(resource.RLIMIT_CPU, (seconds, seconds + 5))
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    except (ImportError, ValueError, OSError):
        pass


def run_bounded(code: str, payload: bytes) -> tuple[str, str, str | None]:
    """``python -c code`` fed ``payload``, bounded in time (killed after :data:`BUILD_SECONDS`) and memory
    (:data:`BUILD_MEMORY`): ``(stdout, stderr, why it was stopped or None)``."""
    seconds = bound("LIESCREW_BUILD_SECONDS", BUILD_SECONDS)
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=_limits if os.name == "posix" else None,
    )
    why = None
    try:
        out, err = proc.communicate(payload, timeout=seconds)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        why = f"stopped after {seconds:g} s (LIESCREW_BUILD_SECONDS)"
    if why is None and proc.returncode != 0:
        tail = err.decode(errors="replace").strip().splitlines()[-1:] or [f"exit status {proc.returncode}"]
        why = tail[0] if proc.returncode > 0 else f"killed by signal {-proc.returncode} ({tail[0]})"
        why += (
            f" (the build is bounded to {seconds:g} s and {bound('LIESCREW_BUILD_MEMORY', BUILD_MEMORY) / 2**20:.0f}"
            " MiB: LIESCREW_BUILD_SECONDS, LIESCREW_BUILD_MEMORY)"
        )
    return out.decode(errors="replace"), err.decode(errors="replace"), why


def lock(folder: Path, name: str = ".compiling.lock"):
    """The exclusive lock ``name`` of ``folder`` (a robot's: ``.compiling.lock``), held until it is closed or the
    process ends (the system releases it however the process ends); ``None`` where locks are not to be had (it
    does not wait then) or after :data:`LOCK_SECONDS` of waiting."""
    try:
        import fcntl

        folder.mkdir(parents=True, exist_ok=True)
        f = open(folder / name, "a")
    except (ImportError, OSError):
        return None
    end = time.monotonic() + LOCK_SECONDS
    while True:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return f
        except BlockingIOError:
            if time.monotonic() > end:
                f.close()
                return None
            time.sleep(0.2)
        except OSError:
            return f


def locked(folder: Path) -> bool:
    """Whether a build holds the folder's lock now."""
    try:
        import fcntl

        with open(folder / ".compiling.lock", "a") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(f, fcntl.LOCK_UN)
    except (ImportError, OSError):
        pass
    return False


def temporary_files(folder: Path) -> list[Path]:
    """The temporary files of the folder and its ``__pycache__``: liescrew's (``.name-XXXX.tmp``, renamed into
    place when whole) and numba's (``file.tmp.UUID``)."""
    found: list[Path] = []
    for d in (folder, folder / "__pycache__"):
        if d.is_dir():
            found += [p for p in d.iterdir() if p.name.endswith(".tmp") or ".tmp." in p.name]
    return found


def clean(folder: Path, since: float, settle: float = 2.0) -> list[Path]:
    """Removes the temporary files left in ``folder`` by a builder that started at ``since`` (time.time()) and
    was stopped. Waits ``settle`` seconds first: a file another process is writing right now is renamed into
    place within milliseconds, so only the stopped builder's remain."""
    time.sleep(settle)
    gone = []
    for p in temporary_files(folder):
        try:
            if p.stat().st_mtime >= since - 1.0:
                p.unlink()
                gone.append(p)
        except OSError:
            pass
    return gone
