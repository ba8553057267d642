"""Cold start: a fresh process and an empty cache, as a new user meets liescrew. Writes the "Cold start" section
of ``benchmarks/RESULTS.md`` (the rest of the file is left as it is).

    python benchmarks/first_call.py            # UR5, Panda, Talos
    python benchmarks/first_call.py --quick    # UR5 only (a smoke run)

For each robot and backend, one fresh Python process with an empty ``LIESCREW_CACHE_DIR`` times, in wall
seconds: ``import liescrew``, ``Robot.from_urdf``, then the first call of M, C, N, ID and FD, one after the
other (a term's first call pays for whatever it is the first to need), and says which tier served each one.
The backends: ``generic``, ``compiled``, ``numba`` as a user gets it by default (served in tiers while numba
compiles in a background process), ``numba`` waiting for numba at the first call (``LIESCREW_WAIT_FOR_NUMBA=1``,
as ``backend="numba"`` asked for by name), and Pinocchio (``import pinocchio``, ``buildModelFromUrdf``, the first
``crba``, ``computeCoriolisMatrix``, ``computeGeneralizedGravity``, ``rnea``, ``aba``). Each row is one run (a
first call happens once per process): the machine is shared, so the figures are noisy, and the CPU seconds of
import + from_urdf are given beside the wall time.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "RESULTS.md"
ROBOTS = (("UR5", "ur5_robot"), ("Panda", "panda"), ("Talos", "talos_full_v2"))
TERMS = ("M", "C", "N", "ID", "FD")
KERNEL = {"M": "crba", "C": "coriolis", "N": "gravity", "ID": "rnea", "FD": "aba"}

OURS = """
import json, os, sys, time
c0, t0 = time.process_time(), time.perf_counter()
import liescrew
from liescrew import Robot, robots
c1, t1 = time.process_time(), time.perf_counter()
r = Robot.from_urdf(robots.find({name!r}){backend})
c2, t2 = time.process_time(), time.perf_counter()
import numpy as np
q = r.neutral() + 0.1
v = np.linspace(-1, 1, r.nv)
calls = dict(M=lambda: r.mass_matrix(q), C=lambda: r.coriolis_matrix(q, v), N=lambda: r.gravity_vector(q),
             ID=lambda: r.inverse_dynamics(q, v, v), FD=lambda: r.forward_dynamics(q, v, v))
kernel = {kernel!r}
out = dict(import_s=t1 - t0, urdf_s=t2 - t1, cpu_s=c2 - c0, first={{}}, tier={{}})
for term, f in calls.items():
    s = time.perf_counter()
    f()
    out["first"][term] = time.perf_counter() - s
    out["tier"][term] = "generic" if r.backend == "generic" else r._compiled.tier(kernel[term])
print(json.dumps(out))
"""

THEIRS = """
import json, time
c0, t0 = time.process_time(), time.perf_counter()
import numpy as np
import pinocchio as pin
c1, t1 = time.process_time(), time.perf_counter()
from liescrew import robots
m = pin.buildModelFromUrdf(str(robots.find({name!r})))
d = m.createData()
c2, t2 = time.process_time(), time.perf_counter()
q = pin.neutral(m)
v = np.linspace(-1, 1, m.nv)
calls = dict(M=lambda: pin.crba(m, d, q), C=lambda: pin.computeCoriolisMatrix(m, d, q, v),
             N=lambda: pin.computeGeneralizedGravity(m, d, q), ID=lambda: pin.rnea(m, d, q, v, v),
             FD=lambda: pin.aba(m, d, q, v, v))
out = dict(import_s=t1 - t0, urdf_s=t2 - t1, cpu_s=c2 - c0, first={{}}, tier={{}})
for term, f in calls.items():
    s = time.perf_counter()
    f()
    out["first"][term] = time.perf_counter() - s
print(json.dumps(out))
"""

CASES = (  # label, backend argument, extra environment
    ("generic", "generic", {}),
    ("compiled", "compiled", {}),
    ("numba (default: tiers)", None, {}),
    ("numba, waiting for it", None, {"LIESCREW_WAIT_FOR_NUMBA": "1"}),
    ("Pinocchio", "pinocchio", {}),
)


def one(name: str, backend: str | None, extra: dict) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("LIESCREW_BACKEND", "LIESCREW_WAIT_FOR_NUMBA")}
    env.update(extra, PYTHONPATH=f"{ROOT / 'src'}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    with tempfile.TemporaryDirectory() as cache:
        env["LIESCREW_CACHE_DIR"] = cache
        code = THEIRS if backend == "pinocchio" else OURS
        code = code.format(name=name, kernel=KERNEL, backend="" if backend is None else f", backend={backend!r}")
        res = subprocess.run(
            [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True, timeout=7200
        )
    if res.returncode != 0:
        raise RuntimeError(f"{name} {backend}: {res.stderr.strip().splitlines()[-1:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def cpu_name() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def section(rows: list[tuple[str, str, dict]]) -> str:
    import numpy
    import pinocchio

    import liescrew

    lines = [
        "## Cold start\n",
        "Produced by `python benchmarks/first_call.py`: each row is one fresh Python process with an empty cache "
        "(`LIESCREW_CACHE_DIR`), as a new user meets liescrew; wall seconds for `import`, `from_urdf` (Pinocchio: "
        "`buildModelFromUrdf`) and the first call of each term, one after the other, and the CPU seconds of "
        "import + from_urdf. The tier that served each first call is in brackets: `g` the generic kernels, `c` "
        "the compiled code, `n` numba. The default backend (numba) serves the first calls from the generic "
        'kernels while a background process compiles numba; "waiting for it" is `LIESCREW_WAIT_FOR_NUMBA=1` '
        '(what `backend="numba"` asked for by name does). One run per row on a shared machine: noisy.\n',
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
        f"- machine: {cpu_name()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, NumPy {numpy.__version__}, Pinocchio {pinocchio.__version__}, "
        f"liescrew {liescrew.__version__}\n",
        "| robot | backend | import, s | from_urdf, s | CPU import + from_urdf, s | "
        + " | ".join(f"first {t}, s" for t in TERMS)
        + " |",
        "|---|---|---|---|---|" + "---|" * len(TERMS),
    ]
    short = {"generic": "g", "compiled": "c", "numba": "n"}
    for robot, label, r in rows:
        cells = []
        for t in TERMS:
            tier = r["tier"].get(t)
            cells.append(f"{r['first'][t]:.3g}" + (f" ({short.get(tier, tier)})" if tier else ""))
        lines.append(
            f"| {robot} | {label} | {r['import_s']:.2f} | {r['urdf_s']:.2f} | {r['cpu_s']:.2f} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines) + "\n"


def write(text: str) -> None:
    """Puts ``text`` in RESULTS.md in place of its "Cold start" section (at the end if it has none)."""
    old = RESULTS.read_text() if RESULTS.exists() else "# liescrew vs Pinocchio: benchmark results\n"
    start = old.find("## Cold start\n")
    if start < 0:
        new = old.rstrip("\n") + "\n\n" + text
    else:
        end = old.find("\n## ", start + 1)
        new = old[:start] + text + ("" if end < 0 else old[end:])
    RESULTS.write_text(new)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="UR5 only")
    ap.add_argument("--no-write", action="store_true", help="print the table only")
    ap.add_argument("--from-log", metavar="FILE", help="the table from the lines a run printed (no new run)")
    args = ap.parse_args()
    rows = []
    if args.from_log:
        labels = [label for label, _, _ in CASES]
        for line in Path(args.from_log).read_text().splitlines():
            robot, _, rest = line.partition(" ")
            label = next((lb for lb in labels if rest.startswith(lb + " {")), None)
            if label is not None:
                rows.append((robot, label, json.loads(rest[len(label) + 1 :])))
    for robot, name in () if args.from_log else ROBOTS[:1] if args.quick else ROBOTS:
        for label, backend, extra in CASES:
            r = one(name, backend, extra)
            rows.append((robot, label, r))
            print(robot, label, json.dumps(r), flush=True)
    text = section(rows)
    print(text)
    if not args.no_write:
        write(text)


if __name__ == "__main__":
    main()
