"""Speed of the analytic dynamics derivatives, side by side with Pinocchio in one run. Writes
``benchmarks/DERIVATIVES.md``.

    python benchmarks/derivatives.py            # B = 1000 configurations, 7 repeats
    python benchmarks/derivatives.py --quick    # a smoke run

Per robot (UR5, Panda), µs per configuration, medians over repeats:
- one batched inverse-dynamics call (RNEA), and both RNEA derivatives ``(∂τ/∂q, ∂τ/∂q̇)`` in one batched call —
  their ratio is the target of issue 11 (≤ 4);
- Pinocchio's ``computeRNEADerivatives`` called once per configuration from a Python loop, as a user would;
- central differences of liescrew's own batched ``inverse_dynamics`` (what one would do without analytic
  derivatives): ``4n`` batched calls for both derivatives (``2n`` each; ``2n + 1`` with the unperturbed value);
- the same for forward dynamics (``forward_dynamics_derivatives`` vs ``computeABADerivatives``).
The calls of a round run back to back and ratios are medians of per-round ratios, so that the comparisons hold
on a shared, loaded machine.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import liescrew
from liescrew import Robot, robots
from liescrew.codegen import compiled
from liescrew.tools import validate

CASES = (("UR5", "ur5_robot", False), ("Panda", "panda", False), ("Solo-12 (floating)", "solo12", True))


def timed(fs: dict, repeats: int) -> dict[str, list[float]]:
    """Seconds per call of each function, ``repeats`` rounds, the functions run back to back in each round (so
    that a ratio compares calls made under the same load of a shared machine); one warm-up round first."""
    for f in fs.values():
        f()
    out: dict[str, list[float]] = {k: [] for k in fs}
    for _ in range(repeats):
        for k, f in fs.items():
            t = time.perf_counter()
            f()
            out[k].append(time.perf_counter() - t)
    return out


def ratio(ts: dict, a: str, b: str) -> float:
    """The median over rounds of ``a / b``."""
    return float(np.median(np.array(ts[a]) / np.array(ts[b])))


def central(robot: Robot, q, qd, qdd, h: float = 1e-6):
    """Both RNEA derivatives by central differences of the batched ``inverse_dynamics``: ``4 nv`` calls (``q ⊕ h e_k``
    by ``Robot.integrate``, so a floating base moves on its group)."""
    n = robot.nv
    dq, dv = np.empty(qd.shape + (n,)), np.empty(qd.shape + (n,))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        qp, qm = robot.integrate(q, e), robot.integrate(q, -e)
        dq[..., k] = (robot.inverse_dynamics(qp, qd, qdd) - robot.inverse_dynamics(qm, qd, qdd)) / (2 * h)
        dv[..., k] = (robot.inverse_dynamics(q, qd + e, qdd) - robot.inverse_dynamics(q, qd - e, qdd)) / (2 * h)
    return dq, dv


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="B = 100, 3 repeats")
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("DERIVATIVES.md"))
    args = ap.parse_args(argv)
    B, repeats = (100, 3) if args.quick else (args.batch, args.repeats)
    import os

    lines = [
        "# Analytic derivatives of the dynamics: benchmark",
        "",
        f"Produced by `python benchmarks/derivatives.py{' --quick' if args.quick else ''}`; medians of "
        f"{repeats} repeats, B = {B} configurations, µs per configuration.",
        "",
        f"- date: {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}",
        f"- CPU: {validate.cpu_name()}, {os.cpu_count()} cores (shared), {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, NumPy {np.__version__}, Pinocchio {pin.__version__}, "
        f"liescrew {liescrew.__version__}",
        "",
        "| robot | dof | ID (RNEA) | both RNEA derivatives | ratio to ID (target ≤ 4) | Pinocchio "
        "computeRNEADerivatives, Python loop | ratio to Pinocchio | central differences (4 nv ID calls) | "
        "analytic speed-up over central differences | FD (ABA) | forward_dynamics_derivatives | "
        "Pinocchio computeABADerivatives, loop | ratio to Pinocchio |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, name, floating in CASES:
        robot = Robot.from_urdf(robots.find(name), floating=floating)
        ref = validate.PinocchioModel(robot)
        q, qd, qdd = validate.random_states(robot, B, seed=0)
        tau = robot.inverse_dynamics(q, qd, qdd)
        robot.inverse_dynamics_derivatives(q[:2], qd[:2], qdd[:2])  # the first calls start numba's compiles
        robot.forward_dynamics(q[:2], qd[:2], tau[:2])
        robot.forward_dynamics_derivatives(q[:2], qd[:2], tau[:2])
        compiled.wait_for_numba(robot)  # the default backend compiles in the background: time it once ready
        pq = [ref.q(x) for x in q]
        pv, pa, pt = [ref.v(x) for x in qd], [ref.v(x) for x in qdd], [ref.v(x) for x in tau]
        m, d = ref.model, ref.data
        ts = timed(
            {
                "id": lambda: robot.inverse_dynamics(q, qd, qdd),
                "der": lambda: robot.inverse_dynamics_derivatives(q, qd, qdd),
                "pin": lambda: [pin.computeRNEADerivatives(m, d, a, b, c) for a, b, c in zip(pq, pv, pa)],
                "cd": lambda: central(robot, q, qd, qdd),
                "fd": lambda: robot.forward_dynamics(q, qd, tau),
                "fdd": lambda: robot.forward_dynamics_derivatives(q, qd, tau),
                "pin_fd": lambda: [pin.computeABADerivatives(m, d, a, b, c) for a, b, c in zip(pq, pv, pt)],
            },
            repeats,
        )
        us = {k: 1e6 * float(np.median(v)) / B for k, v in ts.items()}
        lines.append(
            f"| {label} | {robot.nv} | {us['id']:.3g} | {us['der']:.3g} | {ratio(ts, 'der', 'id'):.2f} | "
            f"{us['pin']:.3g} | {ratio(ts, 'der', 'pin'):.2f} | {us['cd']:.3g} | "
            f"{ratio(ts, 'cd', 'der'):.1f}× | {us['fd']:.3g} | {us['fdd']:.3g} | {us['pin_fd']:.3g} | "
            f"{ratio(ts, 'fdd', 'pin_fd'):.2f} |"
        )
        print(lines[-1], flush=True)
    lines += [
        "",
        "Times are medians over rounds; ratios are medians of the per-round ratios (the calls of a round run "
        "back to back, so a ratio compares calls made under the same machine load). Ratios below 1 mean "
        "liescrew is faster. Pinocchio is called once per configuration from Python "
        "(its per-call overhead included, as a Python user meets it); liescrew once per batch.",
    ]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
