"""liescrew vs Pinocchio, side by side in one process. Writes ``benchmarks/RESULTS.md``.

    python benchmarks/run.py            # the full run (a few minutes)
    python benchmarks/run.py --quick    # a smoke run with small batches and few repeats

Pinocchio is called once per configuration from a Python loop, as a user would; liescrew once per batch.
Every figure is the median of repeated runs; the spread is the min–max over those runs. Ratios are
liescrew / Pinocchio (below 1: liescrew is faster).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import liescrew
from liescrew import Robot, batch, random_robot, robots, validate

TERMS = ("M", "C", "N", "ID", "FD")
NAMES = {"M": "M (CRBA)", "C": "C", "N": "N", "ID": "inverse dyn. (RNEA)", "FD": "forward dyn. (ABA)"}


def ours(robot: Robot, term: str, q, qd, qdd):
    return {
        "M": lambda: robot.mass_matrix(q),
        "C": lambda: robot.coriolis_matrix(q, qd),
        "N": lambda: robot.gravity_vector(q),
        "ID": lambda: robot.inverse_dynamics(q, qd, qdd),
        "FD": lambda: robot.forward_dynamics(q, qd, qdd),
    }[term]


def theirs(ref: validate.PinocchioModel, term: str, q, qd, qdd):
    m, d = ref.model, ref.data
    pq = [ref.q(x) for x in np.atleast_2d(q)]
    pv = [ref.v(x) for x in np.atleast_2d(qd)]
    pa = [ref.v(x) for x in np.atleast_2d(qdd)]
    f = {
        "M": lambda: [pin.crba(m, d, a) for a in pq],
        "C": lambda: [pin.computeCoriolisMatrix(m, d, a, b) for a, b in zip(pq, pv)],
        "N": lambda: [pin.computeGeneralizedGravity(m, d, a) for a in pq],
        "ID": lambda: [pin.rnea(m, d, a, b, c) for a, b, c in zip(pq, pv, pa)],
        "FD": lambda: [pin.aba(m, d, a, b, c) for a, b, c in zip(pq, pv, pa)],
    }[term]
    return f


def timed(f, repeats: int, inner: int = 1) -> tuple[float, float, float]:
    """(median, min, max) seconds per call of ``f`` over ``repeats`` runs of ``inner`` calls."""
    f()  # warm up
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            f()
        ts.append((time.perf_counter() - t) / inner)
    return float(np.median(ts)), float(min(ts)), float(max(ts))


def states(robot: Robot, B: int, seed: int = 0):
    q, qd, qdd = validate.random_states(robot, B, seed)
    # τ for forward dynamics: the torques of those accelerations
    return q, qd, robot.inverse_dynamics(q, qd, qdd)


def fmt(x: float) -> str:
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


def bench_robots(cases, batches, repeats, single_inner, out):
    out.append("## Per configuration, side by side\n")
    out.append("µs per configuration: liescrew per batch / B, Pinocchio per call in a Python loop (the same "
               "configurations). Ratio = liescrew / Pinocchio; spread = min–max of liescrew over the repeats.\n")
    ratios = {}
    for label, path in cases:
        robot = Robot.from_urdf(path)
        ref = validate.PinocchioModel(robot, path)
        out.append(f"### {label} ({robot.dof} dof)\n")
        header = "| term | single call: liescrew µs | Pinocchio µs | ratio |"
        sep = "|---|---|---|---|"
        for B in batches:
            header += f" B={B:,}: liescrew µs/conf (spread) | Pinocchio µs/call | ratio |"
            sep += "---|---|---|"
        out += [header, sep]
        for term in TERMS:
            q1, qd1, tau1 = (x[0] for x in states(robot, 1, seed=1))
            if term != "FD":
                tau1 = np.random.default_rng(2).normal(size=robot.dof)
            s_ours = timed(ours(robot, term, q1, qd1, tau1), repeats, single_inner)[0]
            s_pin = timed(theirs(ref, term, q1, qd1, tau1), repeats, single_inner)[0]
            row = f"| {NAMES[term]} | {fmt(s_ours * 1e6)} | {fmt(s_pin * 1e6)} | {s_ours / s_pin:.1f} |"
            ratios[(label, term, 1)] = s_ours / s_pin
            for B in batches:
                q, qd, tau = states(robot, B)
                if term != "FD":
                    tau = np.random.default_rng(2).normal(size=q.shape)
                med, lo, hi = timed(ours(robot, term, q, qd, tau), repeats)
                pmed = timed(theirs(ref, term, q, qd, tau), max(3, repeats // 2))[0]
                r = med / pmed
                ratios[(label, term, B)] = r
                row += (f" {fmt(med / B * 1e6)} ({fmt(lo / B * 1e6)}–{fmt(hi / B * 1e6)}) | {fmt(pmed / B * 1e6)} |"
                        f" {r:.2f} |")
            out.append(row)
        out.append("")
    return ratios


def bench_scaling(dofs, B, repeats, folder, out):
    out.append(f"## Scaling with dof\n\nRandom serial chains (random axes, all joint kinds), batch of {B:,}; "
               "µs per configuration, and the exponent p of a least-squares fit time ∝ dofᵖ.\n")
    times = {t: [] for t in TERMS}
    ptimes = {t: [] for t in TERMS}
    for n in dofs:
        path = Path(folder) / f"chain_{n}.urdf"
        path.write_text(random_robot.random_urdf(n, seed=n, massless_fraction=0.0))
        robot = Robot.from_urdf(path)
        ref = validate.PinocchioModel(robot, path)
        q, qd, tau = states(robot, B)
        for term in TERMS:
            times[term].append(timed(ours(robot, term, q, qd, tau), repeats)[0] / B * 1e6)
            ptimes[term].append(timed(theirs(ref, term, q[:200], qd[:200], tau[:200]), 3)[0] / 200 * 1e6)
    out.append("| term | " + " | ".join(f"n={n}" for n in dofs) + " | exponent | Pinocchio's exponent |")
    out.append("|---|" + "---|" * (len(dofs) + 2))
    exps = {}
    for term in TERMS:
        p = np.polyfit(np.log(dofs), np.log(times[term]), 1)[0]
        pp = np.polyfit(np.log(dofs), np.log(ptimes[term]), 1)[0]
        exps[term] = p
        out.append(f"| {NAMES[term]} | " + " | ".join(fmt(t) for t in times[term]) + f" | {p:.2f} | {pp:.2f} |")
    out.append("")
    return exps


def bench_chunks(cases, works, B, repeats, out):
    out.append(f"## Chunk size\n\nliescrew computes large batches in chunks of `WORK // n` configurations "
               f"(`liescrew.batch.WORK = {batch.WORK}` joints × configurations). µs per configuration at B={B:,} "
               "for each WORK; the fastest in bold:\n")
    out.append("| robot | term | " + " | ".join(f"{w:,}" for w in works) + " |")
    out.append("|---|---|" + "---|" * len(works))
    saved = batch.WORK
    try:
        for label, path in cases:
            robot = Robot.from_urdf(path)
            q, qd, tau = states(robot, B)
            for term in TERMS:
                row = []
                for w in works:
                    batch.WORK = w
                    row.append(timed(ours(robot, term, q, qd, tau), repeats)[0] / B * 1e6)
                best = int(np.argmin(row))
                cells = [f"**{fmt(t)}**" if k == best else fmt(t) for k, t in enumerate(row)]
                out.append(f"| {label} | {NAMES[term]} | " + " | ".join(cells) + " |")
    finally:
        batch.WORK = saved
    out.append("")


def bench_symbolic(repeats, inner, B, folder, out):
    """The module that `liescrew symbolic --python` writes for the 3R arm, against the numeric path."""
    import importlib.util

    from liescrew import symbolic

    robot = Robot.from_urdf(robots.find("3r"))
    t0 = time.perf_counter()
    dyn = symbolic.dynamics(robot)
    derive = time.perf_counter() - t0
    path = Path(folder) / "arm3r_symbolic.py"
    path.write_text(symbolic.python_module(dyn))
    spec = importlib.util.spec_from_file_location("arm3r_symbolic", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out.append(f"## Generated symbolic module (3R arm)\n\n`liescrew symbolic robots/3r.urdf --python …` derived M, C, N "
               f"in {derive:.1f} s. µs per call (single) and per configuration (B={B:,}); ratio = generated / numeric:\n")
    out.append("| term | single: generated | single: numeric | ratio | batch: generated | batch: numeric | ratio |")
    out.append("|---|---|---|---|---|---|---|")
    q1, qd1, _ = (x[0] for x in states(robot, 1))
    q, qd, _ = states(robot, B)
    pairs = {"M": (lambda x, y: mod.mass_matrix(x), lambda x, y: robot.mass_matrix(x)),
             "C": (mod.coriolis_matrix, robot.coriolis_matrix),
             "N": (lambda x, y: mod.gravity_vector(x), lambda x, y: robot.gravity_vector(x))}
    for term, (gen, num) in pairs.items():
        sg = timed(lambda: gen(q1, qd1), repeats, inner)[0] * 1e6
        sn = timed(lambda: num(q1, qd1), repeats, inner)[0] * 1e6
        bg = timed(lambda: gen(q, qd), repeats)[0] / B * 1e6
        bn = timed(lambda: num(q, qd), repeats)[0] / B * 1e6
        out.append(f"| {NAMES[term]} | {fmt(sg)} | {fmt(sn)} | {sg / sn:.2f} | {fmt(bg)} | {fmt(bn)} | {bg / bn:.2f} |")
    out.append("")


def machine() -> list[str]:
    cpu = platform.processor() or "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return [
        f"- date: {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}",
        f"- machine: {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, NumPy {np.__version__}, Pinocchio {pin.__version__}, "
        f"liescrew {liescrew.__version__}",
        f"- OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '(unset)')}",
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small batches, few repeats (a smoke run)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("RESULTS.md")), help="where to write")
    args = ap.parse_args(argv)
    folder = tempfile.mkdtemp()
    chain30 = Path(folder) / "random_chain_30.urdf"
    chain30.write_text(random_robot.random_urdf(30, seed=30, massless_fraction=0.0))
    cases = [("3R arm", robots.find("3r")), ("UR5", robots.find("ur5_robot")), ("Panda", robots.find("panda")),
             ("Talos (talos_full_v2)", robots.find("talos_full_v2")), ("random 30-joint chain", chain30)]
    if args.quick:
        batches, repeats, inner, dofs, sB, works, cB = (10, 100), 2, 20, (5, 10, 20), 100, (4096, 16384), 1000
        cases = cases[:2]
    else:
        batches, repeats, inner, dofs, sB, works, cB = (100, 10_000), 7, 200, (5, 10, 20, 40, 70, 100), 2000, \
            (2048, 4096, 8192, 16384, 32768, 65536), 20_000
    t0 = time.perf_counter()
    out = ["# liescrew vs Pinocchio: benchmark results", "",
           f"Produced by `python benchmarks/run.py{' --quick' if args.quick else ''}`; the machines are shared "
           "and noisy, so every figure is a median of repeats.", ""]
    out += machine() + [""]
    ratios = bench_robots(cases, batches, repeats, inner, out)
    exps = bench_scaling(dofs, sB, max(3, repeats // 2), folder, out)
    bench_chunks([cases[1], cases[2], cases[-1]] if not args.quick else cases[1:2], works, cB,
                 max(3, repeats // 2), out)
    bench_symbolic(repeats, inner, batches[-1], folder, out)
    # targets of issue 3
    Bbig = batches[-1]
    out.append("## Targets\n")
    out.append("| target | measured | met |")
    out.append("|---|---|---|")
    for label in ("UR5", "Panda"):
        for term in TERMS:
            if (label, term, Bbig) in ratios:
                r = ratios[(label, term, Bbig)]
                out.append(f"| {label} {NAMES[term]}, B={Bbig:,}: ratio ≤ 1 | {r:.2f} | {'yes' if r <= 1 else 'no'} |")
    for term in ("ID", "M"):
        r = ratios[("UR5", term, 1)]
        out.append(f"| UR5 {NAMES[term]}, single call: ratio ≤ 25 | {r:.0f} | {'yes' if r <= 25 else 'no'} |")
    for term, bound in (("ID", 1.1), ("FD", 1.1), ("M", 2.1), ("C", 2.1)):
        out.append(f"| {NAMES[term]} grows as dofᵖ, p ≤ {bound} | {exps[term]:.2f} | {'yes' if exps[term] <= bound else 'no'} |")
    out.append(f"\nTotal benchmark time: {time.perf_counter() - t0:.0f} s.\n")
    Path(args.out).write_text("\n".join(out))
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
