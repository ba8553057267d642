"""Single calls of M, C, N, ID and FD through the Robot methods on numba, µs a call: one robot per process, to run
side by side over two checkouts (``PYTHONPATH=<checkout>/src``), as ``benchmarks/FIRST_USE.md`` does.

    PYTHONPATH=src python benchmarks/single_calls.py ur5_robot   # prints one JSON line: {"M": µs, ...}

The first call of each term (numba's load, or its compile) happens before the clock starts; medians of 7 rounds
of 5,000 calls.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

import numpy as np

from liescrew import Robot, robots


def main(name: str) -> dict[str, float]:
    r = Robot.from_urdf(robots.find(name), backend="numba")
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-1, 1, r.nv) for _ in range(3))
    calls = {
        "M": lambda: r.mass_matrix(q),
        "C": lambda: r.coriolis_matrix(q, qd),
        "N": lambda: r.gravity_vector(q),
        "ID": lambda: r.inverse_dynamics(q, qd, qdd),
        "FD": lambda: r.forward_dynamics(q, qd, qdd),
    }
    for f in calls.values():
        f()
    out = {}
    for k, f in calls.items():
        rounds = []
        for _ in range(7):
            t = time.perf_counter()
            for _ in range(5000):
                f()
            rounds.append((time.perf_counter() - t) / 5000 * 1e6)
        out[k] = statistics.median(rounds)
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1] if len(sys.argv) > 1 else "ur5_robot")))
