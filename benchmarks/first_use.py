"""First use, as a user meets it: the README's ten lines run twice in fresh processes from an empty cache, and
`simulate` on the 3R arm (10 s of RK4 at dt = 1e-3) from a fresh process with a warm cache.

For each run of the README: the script's wall time, the tier that served M at its first call and at the end
(`Robot.backend_status()`), and M's time per call after the ten lines; between the runs, how long the detached
numba build took after the first script ended. For `simulate`: the time of the call (and of the whole process)
on the default backend, and on `LIESCREW_BACKEND=compiled` for comparison. Medians of `--repeat` rounds, each
from a new empty cache.

    python benchmarks/first_use.py [--repeat 3] [--write benchmarks/FIRST_USE.md]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
sys.path.insert(0, str(SRC))

README = """
import json, time
t0 = time.perf_counter()
import numpy as np
from liescrew import Robot
arm = Robot.from_urdf("robots/3r.urdf")
q, qd, qdd = np.array([0.3, -0.5, 0.8]), np.array([0.5, -1.0, 2.0]), np.array([1.0, 0.0, -1.0])
t = time.perf_counter()
arm.mass_matrix(q)
first_call = time.perf_counter() - t
first = arm.backend_status()["terms"]["M"]
tau = arm.inverse_dynamics(q, qd, qdd)
arm.forward_dynamics(q, qd, tau)
arm.mass_matrix(np.random.default_rng(0).uniform(-1, 1, (1000, 3))).shape
t1 = time.perf_counter()
last = arm.backend_status()["terms"]["M"]
n = 2000
t = time.perf_counter()
for _ in range(n):
    arm.mass_matrix(q)
per_call = (time.perf_counter() - t) / n
print(json.dumps(dict(script=t1 - t0, first=first, last=last, M_us=per_call * 1e6, first_call=first_call)))
"""

SIMULATE = """
import json, time, warnings
t0 = time.perf_counter()
warnings.simplefilter("ignore")
from liescrew import Robot
from liescrew.tools.simulate import simulate
arm = Robot.from_urdf("robots/3r.urdf")
if {warm}:  # the loop alone: numba (or the compiled code) loaded by one call before the clock starts
    arm.forward_dynamics([0.3, -0.5, 0.8], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
t1 = time.perf_counter()
simulate(arm, [0.3, -0.5, 0.8], [0.0, 0.0, 0.0], 10.0, 1e-3, method="rk4")
t2 = time.perf_counter()
print(json.dumps(dict(simulate=t2 - t1, process=t2 - t0, FD=arm.backend_status()["terms"]["FD"])))
"""


def fresh(code: str, cache: Path, env: dict | None = None) -> dict:
    e = {k: v for k, v in os.environ.items() if k not in ("LIESCREW_BACKEND", "LIESCREW_WAIT_FOR_NUMBA")}
    e.update(LIESCREW_CACHE_DIR=str(cache), PYTHONPATH=f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    e.update(env or {})
    res = subprocess.run([sys.executable, "-c", code], env=e, cwd=ROOT, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def wait_for_build(cache: Path, names=("crba", "rnea", "aba"), timeout: float = 1800.0) -> float:
    """Seconds until the detached build has marked every kernel and released the robot folder's lock."""
    from liescrew.codegen import _detached

    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        folders = [d for d in cache.glob("3r-*") if d.is_dir()]
        if folders and all((folders[0] / f"{n}.numba").exists() for n in names) and not _detached.locked(folders[0]):
            return time.monotonic() - t0
        if folders and list(folders[0].glob("*.numba-failed")):
            raise RuntimeError(f"the detached build failed: {list(folders[0].glob('*.numba-failed'))}")
        time.sleep(0.1)
    raise RuntimeError("the detached build did not finish")


def cpu() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--write", type=Path, default=None, help="write the tables (markdown) to this file")
    args = ap.parse_args()
    runs: dict[str, list] = {
        k: [] for k in ("first", "second", "build", "sim", "sim_compiled", "loop", "loop_compiled")
    }
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as d:
            cache = Path(d)
            runs["first"].append(fresh(README, cache))
            runs["build"].append(wait_for_build(cache))
            runs["second"].append(fresh(README, cache))
            compiled = {"LIESCREW_BACKEND": "compiled"}
            runs["sim"].append(fresh(SIMULATE.format(warm=False), cache))
            runs["sim_compiled"].append(fresh(SIMULATE.format(warm=False), cache, compiled))
            runs["loop"].append(fresh(SIMULATE.format(warm=True), cache))
            runs["loop_compiled"].append(fresh(SIMULATE.format(warm=True), cache, compiled))
    med = lambda rows, key: statistics.median(r[key] for r in rows)  # noqa: E731
    tiers = lambda rows, key: "/".join(sorted({r[key] for r in rows}))  # noqa: E731
    load = os.getloadavg()[0]
    lines = [
        f"CPU: {cpu()} ({os.cpu_count()} cores), load average {load:.1f} at the end (the machine was shared with "
        f"other work); medians of {args.repeat} rounds, each from an empty cache.",
        "",
        "| README's ten lines | script (s) | M's first call (s) | served by | M at the end | M per call after (µs) |",
        "|---|---|---|---|---|---|",
    ]
    for label, key in (("first run (empty cache)", "first"), ("second run", "second")):
        rows = runs[key]
        lines.append(
            f"| {label} | {med(rows, 'script'):.2f} | {med(rows, 'first_call'):.3f} | {tiers(rows, 'first')} | "
            f"{tiers(rows, 'last')} | "
            f"{med(rows, 'M_us'):.1f} |"
        )
    lines += [
        "",
        f"The detached numba build (crba, rnea, aba) ended {statistics.median(runs['build']):.1f} s after the first "
        "script did.",
        "",
        "| simulate, 3R arm, 10 s, RK4, dt = 1e-3, warm cache | simulate (s) | whole process (s) | FD served by |",
        "|---|---|---|---|",
    ]
    for label, key in (
        ("default backend", "sim"),
        ("LIESCREW_BACKEND=compiled", "sim_compiled"),
        ("default backend, FD called once before (the loop alone)", "loop"),
        ("LIESCREW_BACKEND=compiled, FD called once before", "loop_compiled"),
    ):
        rows = runs[key]
        lines.append(f"| {label} | {med(rows, 'simulate'):.2f} | {med(rows, 'process'):.2f} | {tiers(rows, 'FD')} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        args.write.write_text(
            "# First use\n\n`python benchmarks/first_use.py --repeat 3 --write benchmarks/FIRST_USE.md`, "
            f"{time.strftime('%Y-%m-%d', time.gmtime())}.\n\n" + text
        )


if __name__ == "__main__":
    main()
