"""Before and after on the same machine in one run: the single-call and B = 10,000 rows of ``run.py`` for UR5 and
Panda on the ``compiled`` and ``numba`` backends, timed for two source trees of liescrew (``--before`` and
``--after``, each a ``src`` folder) in interleaved rounds of fresh processes, with Pinocchio's Python loop timed
in the same processes for the ratios.

    git worktree add /tmp/before <commit>
    python benchmarks/regression.py --before /tmp/before/src --after src --out benchmarks/REGRESSION.md

Each process times every row (median of repeats); a row's figure is the median over the rounds. The trees keep
their own code caches (warmed by a first, untimed round), so numba's compiles are not timed.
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
from pathlib import Path

from liescrew.tools.validate import cpu_name

ROBOTS = ("ur5_robot", "panda")
BACKENDS = ("compiled", "numba")
TERMS = ("M", "C", "N", "ID", "FD")

CHILD = r"""
import json, sys, time
import numpy as np
import pinocchio as pin
from liescrew import Robot, robots
try:
    from liescrew.tools import validate
except ImportError:  # a tree before the layers (liescrew/validate.py)
    from liescrew import validate

def timed(f, repeats, inner):
    f()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            f()
        ts.append((time.perf_counter() - t) / inner)
    return float(np.median(ts))

out = {}
B = int(sys.argv[1])
for name in %(robots)r:
    path = robots.find(name)
    ref = validate.PinocchioModel(Robot.from_urdf(path, backend="generic"), path)
    m, d = ref.model, ref.data
    for backend in %(backends)r:
        r = Robot.from_urdf(path, backend=backend)
        q, qd, qdd = validate.random_states(r, B, seed=0)
        calls = {"M": lambda x: r.mass_matrix(x[0]), "C": lambda x: r.coriolis_matrix(x[0], x[1]),
                 "N": lambda x: r.gravity_vector(x[0]), "ID": lambda x: r.inverse_dynamics(*x),
                 "FD": lambda x: r.forward_dynamics(*x)}
        P = min(200, B)  # Pinocchio's loop over these configurations
        pq, pv, pa = [ref.q(x) for x in q[:P]], [ref.v(x) for x in qd[:P]], [ref.v(x) for x in qdd[:P]]
        pins = {"M": lambda i: pin.crba(m, d, pq[i]), "C": lambda i: pin.computeCoriolisMatrix(m, d, pq[i], pv[i]),
                "N": lambda i: pin.computeGeneralizedGravity(m, d, pq[i]),
                "ID": lambda i: pin.rnea(m, d, pq[i], pv[i], pa[i]), "FD": lambda i: pin.aba(m, d, pq[i], pv[i], pa[i])}
        for term in %(terms)r:
            one = (q[0], qd[0], qdd[0])
            single = timed(lambda: calls[term](one), 5, 200)
            batch = timed(lambda: calls[term]((q, qd, qdd)), 3, 1) / B
            p = timed(lambda: [pins[term](i) for i in range(P)], 5, 1) / P
            out[f"{name}|{backend}|{term}"] = (single, batch, p)
print(json.dumps(out))
"""


def run_tree(src: str, cache: str, B: int) -> dict:
    env = dict(os.environ, PYTHONPATH=src, LIESCREW_CACHE_DIR=cache)
    code = CHILD % dict(robots=ROBOTS, backends=BACKENDS, terms=TERMS)
    p = subprocess.run([sys.executable, "-c", code, str(B)], env=env, capture_output=True, text=True, timeout=3600)
    if p.returncode != 0:
        raise SystemExit(f"{src}: {p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", required=True, help="the src folder of the earlier tree")
    ap.add_argument("--after", required=True, help="the src folder of the tree to check")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved timed rounds (default 3)")
    ap.add_argument("--batch", type=int, default=10_000, help="configurations of the batch rows (default 10,000)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("REGRESSION.md")))
    args = ap.parse_args(argv)
    trees = {"before": str(Path(args.before).resolve()), "after": str(Path(args.after).resolve())}
    caches = {k: tempfile.mkdtemp(prefix=f"liescrew-{k}-") for k in trees}
    for k in trees:  # warm the caches: numba's compiles are not what is compared
        run_tree(trees[k], caches[k], 100)
    rounds: dict[str, list[dict]] = {k: [] for k in trees}
    for _ in range(args.rounds):
        for k in trees:
            rounds[k].append(run_tree(trees[k], caches[k], args.batch))
    med = {
        k: {row: [statistics.median(r[row][j] for r in rs) for j in range(3)] for row in rs[0]}
        for k, rs in rounds.items()
    }
    lines = [
        "# Before and after, same machine, one run",
        "",
        f"`python benchmarks/regression.py --before {args.before} --after {args.after}`: {cpu_name()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}; medians of {args.rounds} interleaved rounds "
        "of fresh processes (each row itself a median of repeats). Ratios are liescrew / Pinocchio's Python "
        "loop, timed in the same process; below 1, liescrew is faster.",
        "",
        f"| robot | backend | term | single, before | single, after | B = {args.batch:,}, before | "
        f"B = {args.batch:,}, after |",
        "|---|---|---|---|---|---|---|",
    ]
    worse = 0
    for row in med["after"]:
        name, backend, term = row.split("|")
        (sb, bb, pb), (sa, ba, pa) = med["before"][row], med["after"][row]
        rb1, ra1, rbB, raB = sb / pb, sa / pa, bb / pb, ba / pa
        worse += (ra1 > 1.15 * rb1) + (raB > 1.15 * rbB)
        lines.append(
            f"| {name} | {backend} | {term} | {rb1:.2f} ({sb * 1e6:.1f} µs) | {ra1:.2f} ({sa * 1e6:.1f} µs) | "
            f"{rbB:.3f} ({bb * 1e6:.2f} µs) | {raB:.3f} ({ba * 1e6:.2f} µs) |"
        )
    lines += [
        "",
        f"Rows where the after ratio is more than 15 % above the before ratio: {worse} of {2 * len(med['after'])}.",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
