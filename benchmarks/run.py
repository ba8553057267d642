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
from liescrew import Robot, robots
from liescrew.codegen import compiled
from liescrew.multibody import batch, random_robot
from liescrew.tools import validate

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


def timed_long(f, repeats: int, seconds: float = 0.05) -> tuple[float, float, float]:
    """:func:`timed` with as many calls a run as fill ``seconds``: a run of one short call is mostly noise."""
    f()
    t = time.perf_counter()
    f()
    return timed(f, repeats, max(1, int(seconds / max(time.perf_counter() - t, 1e-9))))


def states(robot: Robot, B: int, seed: int = 0):
    q, qd, qdd = validate.random_states(robot, B, seed)
    # τ for forward dynamics: the torques of those accelerations
    return q, qd, robot.inverse_dynamics(q, qd, qdd)


def fmt(x: float) -> str:
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


BACKENDS = ("generic", "compiled", "numba")


def bench_robots(cases, batches, repeats, single_inner, out):
    out.append("## Per configuration, side by side\n")
    out.append(
        "µs per call (one configuration) and per configuration (a batch of B, liescrew per batch / B), for "
        "every backend, and Pinocchio called per configuration from a Python loop on the same "
        "configurations. Ratio = liescrew / Pinocchio (below 1: liescrew is faster). `numba` batches of at least "
        "`compiled.PARALLEL_MIN` use both cores (slices in threads); a kernel above `compiled.MAX_NUMBA_OPS` runs the "
        "`compiled` code instead (marked *), and a kernel above `compiled.MAX_ROWS_OPS` runs "
        "its batches on the generic kernels (marked †).\n"
    )
    ratios = {}
    for label, path in cases:
        robots_ = {b: Robot.from_urdf(path, backend=b) for b in BACKENDS}
        ref = validate.PinocchioModel(robots_["generic"], path)
        n = robots_["generic"].dof
        out.append(f"### {label} ({n} dof)\n")
        for B in (1,) + tuple(batches):
            what = "single call, µs" if B == 1 else f"B={B:,}, µs per configuration"
            out.append(f"{what}:\n")
            out.append(
                "| term | "
                + " | ".join(BACKENDS)
                + " | Pinocchio | "
                + " | ".join(f"{b} / Pinocchio" for b in BACKENDS)
                + " |"
            )
            out.append("|---|" + "---|" * (2 * len(BACKENDS) + 1))
            for term in TERMS:
                if B == 1:
                    q, qd, tau = (x[0] for x in states(robots_["generic"], 1, seed=1))
                else:
                    q, qd, tau = states(robots_["generic"], B)
                if term != "FD":
                    tau = np.random.default_rng(2).normal(size=q.shape)
                inner = single_inner if B == 1 else 1
                pmed = timed(theirs(ref, term, q, qd, tau), max(3, repeats // 2), inner)[0] / B
                cells, rs = [], []
                for b in BACKENDS:
                    med = timed(ours(robots_[b], term, q, qd, tau), repeats, inner)[0] / B
                    r = med / pmed
                    ratios[(label, term, B, b)] = r
                    k = robots_[b]._kernel(KERNEL[term]) if b != "generic" else None
                    star = "*" if b == "numba" and (k is None or k.how != "numba") else ""
                    star += "†" if B > 1 and k is not None and k.batch is None else ""
                    cells.append(fmt(med * 1e6) + star)
                    rs.append(f"{r:.2f}")
                out.append(
                    f"| {NAMES[term]} | " + " | ".join(cells) + f" | {fmt(pmed * 1e6)} | " + " | ".join(rs) + " |"
                )
            out.append("")
    return ratios


KERNEL = {"M": "crba", "C": "coriolis", "N": "gravity", "ID": "rnea", "FD": "aba"}


def bench_first_call(cases, out, kernels=None):
    """Generation (tracing, writing, Python's compiler) plus the first call, from an empty cache; ``kernels``
    (default: every one) which kernels."""
    out.append("## Generation and first call, from an empty cache\n")
    out.append(
        "Seconds from an empty cache to the first result of each kernel (`compiled`: tracing, writing "
        "the module, Python's compiler; `numba`: the same plus numba's compiler), and the size of the "
        f"generated code. Above {compiled.MAX_NUMBA_OPS:,} assignments numba is not used (—), above "
        f"{compiled.MAX_OPS:,} neither is the generated code.\n"
    )
    out.append("| robot | kernel | assignments | compiled, s | numba, s | numba, from its cache, s |")
    out.append("|---|---|---|---|---|---|")
    saved = os.environ.get("LIESCREW_CACHE_DIR")
    try:
        for label, path in cases:
            os.environ["LIESCREW_CACHE_DIR"] = tempfile.mkdtemp()
            for name in kernels or compiled.KERNELS:
                cells = []
                for b in ("compiled", "numba", "numba"):
                    robot = Robot.from_urdf(path, backend=b)
                    t = time.perf_counter()
                    k = robot._compiled.get(robot, name, b)
                    cells.append("—" if k is None else f"{time.perf_counter() - t:.2f}")
                ops = compiled.module_file(robot, name)[1]
                out.append(f"| {label} | {name} | {ops:,} | " + " | ".join(cells) + " |")
    finally:
        if saved is None:
            os.environ.pop("LIESCREW_CACHE_DIR", None)
        else:
            os.environ["LIESCREW_CACHE_DIR"] = saved
    out.append("")


def bench_simulate(out):
    from liescrew.tools import simulate

    out.append("## Simulation\n")
    out.append(
        "Wall time of `simulate` (RK4, dt = 1e-3, no actuation) with the default backend, after a first "
        "call has compiled the kernels.\n"
    )
    out.append("| robot | simulated | backend | wall time, s |")
    out.append("|---|---|---|---|")
    res = {}
    for label, name in (("3R arm", "3r"), ("Panda", "panda")):
        robot = Robot.from_urdf(robots.find(name))
        q0 = np.full(robot.dof, 0.3)
        simulate.simulate(robot, q0, np.zeros(robot.dof), 0.01, 1e-3)  # compile
        compiled.wait_for_numba(robot)  # the default backend compiles numba in the background: wait for it
        t = time.perf_counter()
        simulate.simulate(robot, q0, np.zeros(robot.dof), 10.0, 1e-3)
        res[label] = time.perf_counter() - t
        out.append(f"| {label} | 10 s | {robot.backend} | {res[label]:.2f} |")
    out.append("")
    return res


def bench_scaling(dofs, B, repeats, folder, out, figure=None):
    out.append(
        f"## Scaling with dof\n\nRandom serial chains (random axes, all joint kinds). µs per configuration "
        f"at B = {B:,} with the `compiled` backend (numba would stop at `MAX_NUMBA_OPS`), the exponent p of a "
        "least-squares fit time ∝ dofᵖ, and Pinocchio's. Each figure is the median of "
        f"{repeats} rounds that each time every chain once (at least 50 ms a time), so that a slow spell "
        "of the machine falls on all chains alike rather than on one.\n"
    )
    single = {(b, t): [] for b in BACKENDS + ("pinocchio",) for t in ("ID", "M")}
    per_conf = {(b, t): [] for b in BACKENDS + ("pinocchio",) for t in ("ID", "M")}
    chains = []
    for n in dofs:
        path = Path(folder) / f"chain_{n}.urdf"
        path.write_text(random_robot.random_urdf(n, seed=n, massless_fraction=0.0))
        robot = Robot.from_urdf(path, backend="compiled")
        chains.append((path, robot, validate.PinocchioModel(robot, path), states(robot, B)))
    rounds = {(n, term, who): [] for n in dofs for term in TERMS for who in ("ours", "pin")}
    for _ in range(repeats):  # interleaved: round after round over every chain and term
        for n, (path, robot, ref, (q, qd, tau)) in zip(dofs, chains):
            for term in TERMS:
                rounds[(n, term, "ours")].append(timed_long(ours(robot, term, q, qd, tau), 1)[0] / B * 1e6)
                rounds[(n, term, "pin")].append(
                    timed_long(theirs(ref, term, q[:200], qd[:200], tau[:200]), 1)[0] / 200 * 1e6
                )
    times = {t: [float(np.median(rounds[(n, t, "ours")])) for n in dofs] for t in TERMS}
    ptimes = {t: [float(np.median(rounds[(n, t, "pin")])) for n in dofs] for t in TERMS}
    for k_n, (path, robot, ref, (q, qd, tau)) in enumerate(chains if figure is not None else []):
        for b in BACKENDS:
            rb = Robot.from_urdf(path, backend=b)
            for term in ("ID", "M"):
                k = rb._kernel(KERNEL[term]) if b != "generic" else None
                fallback = b == "numba" and (k is None or k.how != "numba")
                one = timed(ours(rb, term, q[0], qd[0], tau[0]), 3, 50)[0] * 1e6
                many = timed(ours(rb, term, q, qd, tau), 3)[0] / B * 1e6
                single[(b, term)].append(np.nan if fallback else one)
                per_conf[(b, term)].append(np.nan if fallback else many)
        for term in ("ID", "M"):
            single[("pinocchio", term)].append(timed(theirs(ref, term, q[0], qd[0], tau[0]), 3, 50)[0] * 1e6)
            per_conf[("pinocchio", term)].append(ptimes[term][k_n])
    out.append("| term | " + " | ".join(f"n={n}" for n in dofs) + " | exponent | Pinocchio's exponent |")
    out.append("|---|" + "---|" * (len(dofs) + 2))
    exps = {}
    for term in TERMS:
        p = np.polyfit(np.log(dofs), np.log(times[term]), 1)[0]
        pp = np.polyfit(np.log(dofs), np.log(ptimes[term]), 1)[0]
        exps[term] = p
        out.append(f"| {NAMES[term]} | " + " | ".join(fmt(t) for t in times[term]) + f" | {p:.2f} | {pp:.2f} |")
    out.append("")
    if figure is not None:
        speed_figure(dofs, single, per_conf, B, figure)
        out.append(f"![speed]({Path(figure).name}): `docs/speed.png`, the same chains, every backend and Pinocchio.\n")
    return exps


def speed_figure(dofs, single, per_conf, B, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"generic": "C0", "compiled": "C1", "numba": "C2", "pinocchio": "k"}
    for ax, data, title in (
        (axes[0], single, "one configuration: µs per call"),
        (axes[1], per_conf, f"batch of {B:,}: µs per configuration"),
    ):
        for (b, term), ys in data.items():
            ax.loglog(
                dofs,
                ys,
                marker="o" if term == "ID" else "s",
                ls="-" if term == "ID" else "--",
                color=styles[b],
                label=f"{b} {'inverse dyn.' if term == 'ID' else 'M'}",
            )
        ax.set_xlabel("dof (random chains)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle("liescrew backends and Pinocchio (Python loop), " + machine()[1].split(": ", 1)[1])
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def bench_chunks(cases, works, B, repeats, out):
    out.append(
        f"## Chunk size\n\nliescrew computes large batches in chunks of `WORK // n` configurations "
        f"(`liescrew.multibody.batch.WORK = {batch.WORK}` joints × configurations). µs per configuration at B={B:,} "
        "for each WORK; the fastest in bold:\n"
    )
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

    from liescrew.tools import symbolic

    robot = Robot.from_urdf(robots.find("3r"))
    t0 = time.perf_counter()
    dyn = symbolic.dynamics(robot)
    derive = time.perf_counter() - t0
    path = Path(folder) / "arm3r_symbolic.py"
    path.write_text(symbolic.python_module(dyn))
    spec = importlib.util.spec_from_file_location("arm3r_symbolic", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out.append(
        f"## Generated symbolic module (3R arm)\n\n`liescrew symbolic robots/3r.urdf --python …` derived M, C, N "
        f"in {derive:.1f} s. µs per call (single) and per configuration (B={B:,}); ratio = generated / numeric:\n"
    )
    out.append("| term | single: generated | single: numeric | ratio | batch: generated | batch: numeric | ratio |")
    out.append("|---|---|---|---|---|---|---|")
    q1, qd1, _ = (x[0] for x in states(robot, 1))
    q, qd, _ = states(robot, B)
    pairs = {
        "M": (lambda x, y: mod.mass_matrix(x), lambda x, y: robot.mass_matrix(x)),
        "C": (mod.coriolis_matrix, robot.coriolis_matrix),
        "N": (lambda x, y: mod.gravity_vector(x), lambda x, y: robot.gravity_vector(x)),
    }
    for term, (gen, num) in pairs.items():
        sg = timed(lambda: gen(q1, qd1), repeats, inner)[0] * 1e6
        sn = timed(lambda: num(q1, qd1), repeats, inner)[0] * 1e6
        bg = timed(lambda: gen(q, qd), repeats)[0] / B * 1e6
        bn = timed(lambda: num(q, qd), repeats)[0] / B * 1e6
        out.append(f"| {NAMES[term]} | {fmt(sg)} | {fmt(sn)} | {sg / sn:.2f} | {fmt(bg)} | {fmt(bn)} | {bg / bn:.2f} |")
    out.append("")


def machine() -> list[str]:
    cpu = validate.cpu_name()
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
    ap.add_argument("--figure", default=None, help="where to draw docs/speed.png (full run: docs/speed.png)")
    ap.add_argument(
        "--previous",
        metavar="RESULTS.md",
        help="the results of an earlier commit on the same machine, appended for comparison (the no-regression check)",
    )
    args = ap.parse_args(argv)
    folder = tempfile.mkdtemp()
    os.environ.setdefault("LIESCREW_CACHE_DIR", str(Path(folder) / "cache"))
    cases = [
        ("3R arm", robots.find("3r")),
        ("UR5", robots.find("ur5_robot")),
        ("Panda", robots.find("panda")),
        ("Talos (talos_full_v2)", robots.find("talos_full_v2")),
    ]
    figure = args.figure
    if args.quick:
        # the 3R arm alone, whose kernels the test suite compiles anyway (its cache is shared): a smoke run of
        # every table in seconds, not the minutes UR5's and two random robots' numba compiles took
        batches, repeats, inner, dofs, sB, works, cB = (100,), 2, 20, (3,), 100, (4096,), 1000
        cases = cases[:1]
    else:
        batches, repeats, inner, dofs, sB, works, cB = (
            (100, 10_000),
            7,
            200,
            (5, 10, 20, 40, 70, 100),
            2000,
            (8192, 32768),
            20_000,
        )
        figure = figure or str(Path(__file__).resolve().parents[1] / "docs" / "speed.png")
    t0 = time.perf_counter()
    out = [
        "# liescrew vs Pinocchio: benchmark results",
        "",
        f"Produced by `python benchmarks/run.py{' --quick' if args.quick else ''}`; the machines are shared "
        "and noisy, so every figure is a median of repeats.",
        "",
    ]
    out += machine() + [""]
    ratios = bench_robots(cases, batches, repeats, inner, out)
    bench_first_call(
        cases[:1] if args.quick else [cases[1], cases[2], cases[3]], out, kernels=("crba",) if args.quick else None
    )
    sim = bench_simulate(out) if not args.quick else {}
    exps = bench_scaling(dofs, sB, repeats, folder, out, figure=figure)
    bench_chunks([cases[0]] if args.quick else [cases[1], cases[2]], works, cB, max(3, repeats // 2), out)
    bench_symbolic(repeats, inner, batches[-1], folder, out)
    # targets of issue 9
    Bbig = batches[-1]
    out.append("## Targets\n")
    out.append("| target | measured | met |")
    out.append("|---|---|---|")
    single_bound = {"ID": 15, "N": 15, "M": 20, "C": 25, "FD": 25}
    for label in ("UR5", "Panda"):
        for term in TERMS:
            if (label, term, 1, "compiled") not in ratios:
                continue
            r = ratios[(label, term, 1, "compiled")]
            out.append(
                f"| {label} {NAMES[term]}, single call, compiled: ≤ {single_bound[term]}× Pinocchio | {r:.1f} | "
                f"{'yes' if r <= single_bound[term] else 'no'} |"
            )
            r = ratios[(label, term, 1, "numba")]
            out.append(f"| {label} {NAMES[term]}, single call, numba: ≤ 2× | {r:.2f} | {'yes' if r <= 2 else 'no'} |")
            r = ratios[(label, term, Bbig, "compiled")]
            out.append(
                f"| {label} {NAMES[term]}, B={Bbig:,}, compiled: ≤ 1.0× | {r:.2f} | {'yes' if r <= 1 else 'no'} |"
            )
            r = ratios[(label, term, Bbig, "numba")]
            out.append(
                f"| {label} {NAMES[term]}, B={Bbig:,}, numba (2 cores): ≤ 0.3× | {r:.2f} | "
                f"{'yes' if r <= 0.3 else 'no'} |"
            )
    for label, bound in (("3R arm", 1.0), ("Panda", 3.0)):
        if label in sim:
            out.append(
                f"| simulate {label}, 10 s: ≤ {bound:g} s wall | {sim[label]:.2f} | {'yes' if sim[label] <= bound else 'no'} |"
            )
    for term, bound in (("ID", 1.1), ("FD", 1.1), ("M", 2.1), ("C", 2.1)):
        out.append(
            f"| {NAMES[term]} grows as dofᵖ, p ≤ {bound} | {exps[term]:.2f} | {'yes' if exps[term] <= bound else 'no'} |"
        )
    out.append(f"\nTotal benchmark time: {time.perf_counter() - t0:.0f} s.\n")
    if args.previous:
        prev = Path(args.previous).read_text().splitlines()
        out.append("## Before: the same benchmark at the last commit before the compiled backends\n")
        out.append(
            "Run on the same machine just before this one, with that commit's own `benchmarks/run.py` "
            "(the `generic` path was then the only one); its tables, headings demoted:\n"
        )
        out += [("#" + x if x.startswith("#") else x) for x in prev[1:]]
    text = "\n".join(out)
    Path(args.out).write_text(text + kept_sections(Path(args.out), text))
    print(text)
    return 0


def kept_sections(path: Path, new: str) -> str:
    """The ``## `` sections of the file this run replaces that it does not write itself (the cold start of
    ``benchmarks/first_call.py``, the before/after of ``benchmarks/regression.py``): they are kept, at the end."""
    if not path.exists():
        return ""
    mine = {line for line in new.splitlines() if line.startswith("## ")}
    old = path.read_text().split("\n## ")
    kept = ["## " + s.rstrip("\n") for s in old[1:] if "## " + s.splitlines()[0] not in mine]
    return "".join("\n\n" + s for s in kept) + ("\n" if kept else "")


if __name__ == "__main__":
    sys.exit(main())
