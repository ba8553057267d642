"""Sweeps on Dask: states per second, 1 against 2 workers, threads against processes, memory per worker, and
the overhead of Dask against a plain loop over the same chunks. Writes ``benchmarks/SWEEP_RESULTS.md``.

    python benchmarks/sweep.py            # the full run (several minutes; 10^7 states for the memory part)
    python benchmarks/sweep.py --quick    # a smoke run with small sweeps (prints; writes only with --out)

Every sweep writes a Zarr store (the dataset use case: states and the term, compressed) into a fresh temporary
folder; a rate is the median of repeated sweeps (min–max in brackets). The plain loop calls the very function a
Dask task runs for each chunk (``_chunk_store``: draw, compute, write), one chunk after another, in this process.
"""

from __future__ import annotations

import argparse
import datetime
import logging
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import liescrew
from liescrew import Robot, robots
from liescrew.tools import validate
from liescrew.tools.sweep import _chunk_shares, _chunk_store, _open_store, _prepare, sweep

HERE = Path(__file__).resolve().parent


def cluster(n_workers: int, threads: int = 1, processes: bool = True, trim: bool = False):
    """A LocalCluster on the loopback address. ``trim``: keep the ``MALLOC_TRIM_THRESHOLD_=65536`` that Dask's
    nanny puts in its workers' environment by default (glibc then hands every freed NumPy temporary back to the
    OS, and the kernels' temporaries cost page faults); without it, the workers run with glibc's defaults."""
    import dask
    from distributed import Client, LocalCluster

    environ = {} if trim else {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
    with dask.config.set(environ):
        c = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=threads,
            processes=processes,
            host="127.0.0.1",
            protocol="tcp",
            dashboard_address=":0",
            worker_dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
    return c, Client(c, set_as_default=False)


def plain_loop(robot: Robot, samples: int, term: str, chunk: int, out: str) -> None:
    plan, _, attrs, _ = _prepare(robot, samples, (term,), chunk, out, 0, (), None, (0.5,))
    _open_store(out, robot, plan, attrs)
    for k in range(plan.chunks):
        _chunk_store(robot, plan, k)


def cpu_seconds(client=None) -> float:
    """CPU time used so far by this process (which hosts a LocalCluster's scheduler) and the client's workers."""
    t = time.process_time()
    if client is not None:
        t += sum(client.run(time.process_time).values())
    return t


def rate(run, samples: int, repeats: int, client=None) -> tuple[float, float, float, float]:
    """(median, min, max) states per second of ``run(out)``, each run into a fresh store, and the median states
    per CPU-second (this process and the client's workers; not the pool of the local processes scheduler)."""
    rates, per_cpu = [], []
    for _ in range(repeats):
        d = tempfile.mkdtemp(prefix="sweep-bench-")
        try:
            c, t = cpu_seconds(client), time.perf_counter()
            run(os.path.join(d, "data.zarr"))
            rates.append(samples / (time.perf_counter() - t))
            per_cpu.append(samples / (cpu_seconds(client) - c))
        finally:
            shutil.rmtree(d, ignore_errors=True)
    return float(np.median(rates)), min(rates), max(rates), float(np.median(per_cpu))


def reset_peak() -> None:
    """Resets this process's peak RSS (VmHWM) to its current RSS (Linux: ``echo 5 > /proc/self/clear_refs``)."""
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


def peak_mib() -> float:
    """This process's peak RSS since the last :func:`reset_peak` (VmHWM), MiB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _loop_chunks(args) -> None:
    robot, plan, ks = args
    for k in ks:
        _chunk_shares(robot, plan, k)


def scaling_part(robot: Robot, say, samples: int, chunk: int, repeats: int) -> None:
    """Compute only (a torque envelope, nothing written), by turns: the plain loop, 1 and 2 Dask worker
    processes, and, as the machine's own ceiling, the same chunks split over 1 or 2 plain processes (no Dask)."""
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    c1, one = cluster(1)
    c2, two = cluster(2)
    kw = dict(terms=("ID",), chunk=chunk, reduce=("max_abs_tau",))
    for client in (one, two):
        sweep(robot, 2 * chunk, scheduler=client, **kw)  # warm up
    plan, _, _, _ = _prepare(robot, samples, ("ID",), chunk, None, 0, ("max_abs_tau",), None, (0.5,))
    pool = ProcessPoolExecutor(2, mp_context=get_context("spawn"))
    list(pool.map(_loop_chunks, [(robot, plan, [0]), (robot, plan, [1])]))  # warm up

    def split(parts: int):
        ks = list(range(plan.chunks))
        return lambda _o: list(pool.map(_loop_chunks, [(robot, plan, ks[i::parts]) for i in range(parts)]))

    runs: dict = {"plain loop": [], "1 worker": [], "2 workers": [], "1 plain process": [], "2 plain processes": []}
    load0 = os.getloadavg()[0]
    for _ in range(repeats):
        runs["plain loop"].append(rate(lambda _o: _loop_chunks((robot, plan, range(plan.chunks))), samples, 1)[0])
        runs["1 worker"].append(rate(lambda _o: sweep(robot, samples, scheduler=one, **kw), samples, 1, one)[0])
        runs["2 workers"].append(rate(lambda _o: sweep(robot, samples, scheduler=two, **kw), samples, 1, two)[0])
        runs["1 plain process"].append(rate(split(1), samples, 1)[0])
        runs["2 plain processes"].append(rate(split(2), samples, 1)[0])
        print("  scaling", {k: f"{v[-1]:.4g}" for k, v in runs.items()}, file=sys.stderr, flush=True)
    pool.shutdown()
    for client, c in ((one, c1), (two, c2)):
        client.close()
        c.close()
    med = {k: float(np.median(v)) for k, v in runs.items()}
    ratios = [b / a for a, b in zip(runs["1 worker"], runs["2 workers"])]
    plain = [b / a for a, b in zip(runs["1 plain process"], runs["2 plain processes"])]
    say(
        f"Compute only (`ID` of Panda reduced to `max_abs_tau`, nothing written), {samples:,} states, chunks of "
        f"{chunk:,}, {repeats} turns (load average {load0:.1f} → {os.getloadavg()[0]:.1f}); the last two columns "
        "split the same chunks over 1 or 2 plain processes without Dask, the machine's own ceiling:"
    )
    say()
    say("| | " + " | ".join(runs) + " |")
    say("|---|" + "---|" * len(runs))
    say(
        "| states/s, median [min–max] | "
        + " | ".join(f"{med[k]:,.0f} [{min(runs[k]):,.0f}–{max(runs[k]):,.0f}]" for k in runs)
        + " |"
    )
    say()
    say(
        f"- 2 workers / 1 worker: median **{np.median(ratios):.2f}×** (per turn: "
        f"{', '.join(f'{r:.2f}' for r in ratios)}; target ≥ 1.7); without Dask, 2 processes / 1 process: "
        f"**{np.median(plain):.2f}×** (per turn: {', '.join(f'{r:.2f}' for r in plain)}); Dask overhead, 1 worker "
        f"against the loop: **{(med['plain loop'] / med['1 worker'] - 1) * 100:+.1f} %** (target ≤ 10 %)"
    )
    say()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", help="where to write the tables (default benchmarks/SWEEP_RESULTS.md; --quick: nowhere)")
    ap.add_argument("--memory-samples", type=int, default=10**7, help="states of the memory run (default 1e7)")
    ap.add_argument(
        "--parts",
        default="throughput,scaling,memory",
        help="comma-separated parts to run (default all three; a subset prints and writes only with --out)",
    )
    args = ap.parse_args()
    parts = {x.strip() for x in args.parts.split(",")}
    samples = 40_000 if args.quick else 300_000
    repeats = 1 if args.quick else 3
    chunk = 10_000
    robot = Robot.from_urdf(robots.find("panda"))
    lines: list[str] = []
    say = lambda s="": (print(s, flush=True), lines.append(s))  # noqa: E731
    load = os.getloadavg()
    say("# Sweeps on Dask (`benchmarks/sweep.py`)")
    say()
    say(
        f"{datetime.date.today()}, CPU: {validate.cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, liescrew {liescrew.__version__}. **The machine was shared with other jobs "
        f"while this ran (load average {load[0]:.1f} at the start)**: the numbers are noisy and low."
    )
    say()
    if "throughput" in parts:
        say(
            f"Panda ({robot.dof} dof), {samples:,} states per sweep in chunks of {chunk:,}, each sweep writing a "
            f"Zarr store (states used + the term); median of {repeats} sweeps, [min–max], states/s."
        )
        say()
        configs = [("plain loop, this process", None)]
        configs += [(f"Dask local scheduler, {s}", s) for s in ("synchronous", "threads", "processes")]
        configs += [
            ("LocalCluster, 1 worker process", (1, 1, True)),
            ("LocalCluster, 2 worker processes", (2, 1, True)),
            ("LocalCluster, 1 worker, 2 threads", (1, 2, True)),
            ("LocalCluster, 1 worker process, Dask's MALLOC_TRIM", (1, 1, True, True)),
            ("LocalCluster, 2 worker processes, Dask's MALLOC_TRIM", (2, 1, True, True)),
        ]
        clusters = {}
        for label, spec in configs:
            if isinstance(spec, tuple):
                clusters[label] = cluster(*spec)
                sweep(robot, 2 * chunk, terms=("ID",), chunk=chunk, scheduler=clusters[label][1])  # warm up
        # the configurations take turns, repeat after repeat, so that a change in the machine's load hits them alike
        runs: dict = {}
        for _ in range(repeats):
            for label, spec in configs:
                sched = clusters[label][1] if label in clusters else spec
                for term in ("ID", "M"):
                    if spec is None:
                        run = lambda out, term=term: plain_loop(robot, samples, term, chunk, out)  # noqa: E731
                    else:
                        run = lambda out, term=term, sched=sched: sweep(  # noqa: E731
                            robot, samples, terms=(term,), chunk=chunk, out=out, scheduler=sched
                        )
                    client = clusters[label][1] if label in clusters else None
                    runs.setdefault((label, term), []).append(rate(run, samples, 1, client))
                    print(
                        f"  {label:<36} {term:<3} {runs[label, term][-1][0]:>10.4g} states/s",
                        file=sys.stderr,
                        flush=True,
                    )
        for c, client in clusters.values():
            client.close()
            c.close()
        results = {}
        for key, v in runs.items():
            walls = [x[0] for x in v]
            results[key] = (float(np.median(walls)), min(walls), max(walls), float(np.median([x[3] for x in v])))
        say("| how | ID states/s | M states/s | ID, M states per CPU-second |")
        say("|---|---|---|---|")
        for label, _ in configs:
            cells = [
                f"{results[label, t][0]:,.0f} [{results[label, t][1]:,.0f}–{results[label, t][2]:,.0f}]"
                for t in ("ID", "M")
            ]
            cpu = (
                "—"
                if label.endswith("processes") and "local" in label
                else f"{results[label, 'ID'][3]:,.0f}, {results[label, 'M'][3]:,.0f}"
            )
            say(f"| {label} | {cells[0]} | {cells[1]} | {cpu} |")
        say()
        for t in ("ID", "M"):
            one, two = (
                results["LocalCluster, 1 worker process", t][0],
                results["LocalCluster, 2 worker processes", t][0],
            )
            loop = results["plain loop, this process", t][0]
            say(
                f"- {t}: 2 workers / 1 worker = **{two / one:.2f}×** (target ≥ 1.7); Dask overhead, 1 worker process "
                f"against the plain loop: **{(loop / one - 1) * 100:+.1f} %** (target ≤ 10 %); synchronous local "
                f"scheduler against the loop: {(loop / results['Dask local scheduler, synchronous', t][0] - 1) * 100:+.1f} %; "
                f"local threads / processes: {results['Dask local scheduler, threads', t][0] / results['Dask local scheduler, processes', t][0]:.2f}"
            )
        for t in ("ID", "M"):
            a = results["LocalCluster, 1 worker process, Dask's MALLOC_TRIM", t]
            b = results["LocalCluster, 1 worker process", t]
            say(
                f"- {t}, Dask's default worker environment (`MALLOC_TRIM_THRESHOLD_=65536`) against glibc's defaults, "
                f"1 worker: {a[0] / b[0]:.2f}× the states/s, {a[3] / b[3]:.2f}× the states per CPU-second"
            )
        say(f"Load average at the end of these runs: {os.getloadavg()[0]:.1f}.")
        say()

    if "scaling" in parts:
        scaling_part(robot, say, 20_000 if args.quick else 200_000, chunk, 1 if args.quick else 5)

    if "memory" in parts:
        # memory: bounded by the chunk, not by the sample count (an envelope: ID reduced, no states kept)
        big = 10**5 if args.quick else args.memory_samples
        say(
            "Memory per worker (peak RSS of each worker process; a fresh 2-worker LocalCluster per row, glibc's "
            "malloc defaults), torque "
            "envelope of Panda (`terms=ID, reduce=max_abs_tau,quantiles`, nothing stored), and a dataset (`ID`, `M` "
            "into a Zarr store):"
        )
        say()
        say("| sweep | states | chunk | peak RSS per worker (MiB) | client peak RSS (MiB) | time (s) |")
        say("|---|---|---|---|---|---|")
        runs = [
            ("envelope", big // 10, chunk),
            ("envelope", big, chunk),
            ("envelope", big // 10, 10 * chunk),
            ("dataset ID+M", big // 10, chunk),
        ]
        for kind, n, ch in runs:
            c, client = cluster(2)
            client.run(reset_peak)
            base = client.run(peak_mib)
            reset_peak()
            d = tempfile.mkdtemp(prefix="sweep-bench-")
            try:
                t = time.perf_counter()
                if kind == "envelope":
                    sweep(robot, n, terms=("ID",), chunk=ch, scheduler=client, reduce=("max_abs_tau", "quantiles"))
                else:
                    sweep(robot, n, terms=("ID", "M"), chunk=ch, out=os.path.join(d, "d.zarr"), scheduler=client)
                secs = time.perf_counter() - t
            finally:
                shutil.rmtree(d, ignore_errors=True)
            peaks = client.run(peak_mib)
            me = peak_mib()
            client.close()
            c.close()
            say(
                f"| {kind} | {n:,} | {ch:,} | {', '.join(f'{peaks[w]:.0f}' for w in sorted(peaks))} "
                f"(idle {', '.join(f'{base[w]:.0f}' for w in sorted(base))}) | {me:.0f} | {secs:.1f} |"
            )
            print(f"  memory run {kind} {n} {ch}: {secs:.1f} s", file=sys.stderr, flush=True)
        say()
        say(
            "Peaks are VmHWM after resetting it (`/proc/self/clear_refs`) just before each sweep; 'idle' is a worker's "
            "RSS before the sweep (Python, NumPy, Dask, liescrew imported)."
        )

    out = args.out or (
        None if args.quick or parts != {"throughput", "scaling", "memory"} else HERE / "SWEEP_RESULTS.md"
    )
    if out is not None:
        Path(out).write_text("\n".join(lines) + "\n")
        print(f"written to {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
