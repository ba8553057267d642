"""How long numba takes to compile a robot's kernels from an empty cache: each kernel of M, C, N, ID, FD (and the
ID derivatives) compiled the way the background process compiles it (every loop and the one-configuration
shortcut, ``eager``), in a fresh process per robot, into a fresh cache. Seconds, medians of ``--rounds``.

    python benchmarks/numba_compile.py [--robots 3r ur5 panda] [--rounds 3]

Run it on two checkouts back to back (``PYTHONPATH=<checkout>/src``) to compare them; the numbers depend on
the machine's load more than on anything else, so compare within one session.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

KERNELS = ("crba", "coriolis", "gravity", "rnea", "aba", "rnea_derivatives")

CHILD = r"""
import json, sys, time
import numba
numba.njit(lambda x: x + 1.0)(1.0)  # numba's own start-up is not the kernels'
from liescrew import Robot, robots
from liescrew.codegen import compiled
robot = Robot.from_urdf(robots.find(sys.argv[1]), backend="compiled")
out = {}
for name in sys.argv[2:]:
    mod, path, ops, n_out, _ = compiled.load_module(robot, name, 10**9)
    t = time.perf_counter()
    compiled._numba(mod, name, n_out, robot, path, True)
    out[name] = (ops, time.perf_counter() - t)
print(json.dumps(out))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["3r", "ur5", "panda"])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    from liescrew import robots

    names = dict(robots.STANDARD)
    print(
        f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; Python {platform.python_version()}"
    )
    print("| robot | kernel | lines | numba compile, s |\n|---|---|---|---|")
    for label in args.robots:
        times: dict[str, list[float]] = {}
        ops: dict[str, int] = {}
        for _ in range(args.rounds):
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, LIESCREW_CACHE_DIR=cache)
                res = subprocess.run(
                    [sys.executable, "-c", CHILD, names.get(label, label), *KERNELS],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                )
            for k, (n, t) in json.loads(res.stdout.strip().splitlines()[-1]).items():
                ops[k] = n
                times.setdefault(k, []).append(t)
        for k in KERNELS:
            print(f"| {label} | {k} | {ops[k]:,} | {statistics.median(times[k]):.2f} |")
        total = sum(statistics.median(times[k]) for k in KERNELS)
        print(f"| {label} | all six | | {total:.1f} |")


if __name__ == "__main__":
    main()
