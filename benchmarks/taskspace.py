"""Speed of the task-space and contact terms, side by side with Pinocchio in one run. Writes
``benchmarks/TASKSPACE.md``.

    python benchmarks/taskspace.py            # single calls and B = 10,000, 5 repeats, and the 5 s standing run
    python benchmarks/taskspace.py --quick    # a smoke run (B = 200, 2 repeats, 0.1 s standing)

Rows, for Panda (fixed base, the hand ``panda_hand``, its frame welded for the contact) and Solo-12 (floating
base, the foot ``FL_FOOT`` for the task terms, four point feet for the contact):

- ``J̇ q̇`` (``frame_bias_acceleration``, local_world_aligned) vs Pinocchio's ``forwardKinematics(q, v, 0)`` +
  ``getFrameClassicalAcceleration`` (the same number, see docs/taskspace.md);
- ``Λ`` (``operational_space_inertia``, 6-D) vs Pinocchio's ``computeMinverse`` + ``computeFrameJacobian`` and
  ``(J M⁻¹ Jᵀ)⁻¹`` by NumPy;
- constrained forward dynamics vs Pinocchio's ``constraintDynamics`` (``RigidConstraintModel`` CONTACT_6D / 3D,
  initialised once).

Single: one configuration per call (liescrew's default backend), µs per call: through the public method (which takes
the policy's one-configuration shortcut, liescrew.api.policy._task_single, for an ordinary configuration) and, in
its own column, the method's body alone (the full path without the policy: neither its checks nor the shortcut).
B = 10,000: one batched liescrew call against Pinocchio called once per configuration from a Python loop, µs per
configuration. The calls of a round run back to back; ratios are medians of per-round ratios (below 1: liescrew
faster). Every term runs a kernel generated for the robot and the link or contact set (liescrew.codegen.compiled's
task kernels): its first use compiles it with numba in the background; the timing starts once numba serves it.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import liescrew
from liescrew import Robot, robots
from liescrew.codegen import compiled
from liescrew.tools import validate

LWA = "local_world_aligned"
FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
CASES = (  # label, urdf, floating, task link, contacts
    ("Panda", "panda", False, "panda_hand", [("panda_hand", "frame", "local")]),
    ("Solo-12 (floating)", "solo12", True, "FL_FOOT", [(f, "point", "local") for f in FEET]),
)


def timed(fs: dict, repeats: int, calls: int = 1) -> dict[str, list[float]]:
    """Seconds per call, ``repeats`` rounds of ``calls`` calls each, the functions back to back in a round."""
    for f in fs.values():
        f()
    out: dict[str, list[float]] = {k: [] for k in fs}
    for _ in range(repeats):
        for k, f in fs.items():
            t = time.perf_counter()
            for _ in range(calls):
                f()
            out[k].append((time.perf_counter() - t) / calls)
    return out


def ratio(ts: dict, a: str, b: str) -> float:
    return float(np.median(np.array(ts[a]) / np.array(ts[b])))


def pinocchio_side(ref, link: str, contacts):
    """Pinocchio's three functions for one configuration ``(pq, pv, ptau)``."""
    model = ref.model
    data = model.createData()
    fid = model.getFrameId(link)

    def bias(pq, pv):
        pin.forwardKinematics(model, data, pq, pv, np.zeros(model.nv))
        return pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)

    def lam(pq):
        Minv = pin.computeMinverse(model, data, pq)
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        J = pin.computeFrameJacobian(model, data, pq, fid, pin.LOCAL_WORLD_ALIGNED)
        return np.linalg.inv(J @ Minv @ J.T)

    cms = pin.StdVec_RigidConstraintModel()
    for c_link, kind, _ in contacts:
        f = model.frames[model.getFrameId(c_link)]
        ct = pin.ContactType.CONTACT_3D if kind == "point" else pin.ContactType.CONTACT_6D
        cms.append(pin.RigidConstraintModel(ct, model, f.parentJoint, f.placement, pin.LOCAL))
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    cdata = model.createData()
    pin.initConstraintDynamics(model, cdata, cms, cds)
    prox = pin.ProximalSettings(1e-12, 0.0, 1)

    def cfd(pq, pv, pt):
        return pin.constraintDynamics(model, cdata, pq, pv, pt, cms, cds, prox)

    return bias, lam, cfd


def standing_run(seconds: float, solo: Robot | None = None):
    """Solo-12 standing on four point feet under gravity (docs/contacts.md), ``seconds`` at dt = 1e-3 (RK4, the
    default Baumgarte gains): ``(trajectory, q0, wall seconds)``. Also run by tests/test_contacts.py (0.2 s)."""
    from liescrew.tools.simulate import simulate

    solo = Robot.from_urdf(robots.find("solo12"), floating=True) if solo is None else solo
    contacts = [(f, "point", LWA) for f in FEET]
    q0 = solo.neutral()
    q0[7:] = [0, 0.8, -1.6, 0, 0.8, -1.6, 0, -0.8, 1.6, 0, -0.8, 1.6]
    q0[2] = -min(solo.link_pose(q0, f)[2, 3] for f in FEET)
    J = np.concatenate([solo.jacobian(q0, f, LWA)[3:] for f in FEET])
    N = solo.gravity_vector(q0)
    tau0 = N - J.T @ np.linalg.lstsq(J[:, :6].T, N[:6], rcond=None)[0]

    def torque(t, q, qd):
        tau = tau0.copy()
        tau[6:] += 5.0 * (q0[7:] - q[7:]) - 0.1 * qd[6:]
        return tau

    t = time.perf_counter()
    traj = simulate(solo, q0, np.zeros(solo.nv), seconds, 1e-3, torque=torque, contacts=contacts)
    return traj, q0, time.perf_counter() - t


def standing(seconds: float, solo: Robot | None = None) -> tuple[float, float, float]:
    """:func:`standing_run`'s ``(max |Δz| of the base, max drift, wall seconds)``."""
    traj, q0, wall = standing_run(seconds, solo)
    return float(np.abs(traj.q[:, 2] - q0[2]).max()), float(traj.drift.max()), wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="B = 200, 2 repeats, 0.1 s standing")
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("TASKSPACE.md"))
    args = ap.parse_args(argv)
    B, repeats, calls, seconds = (200, 2, 20, 0.1) if args.quick else (args.batch, args.repeats, 200, 5.0)
    lines = [
        "# Task space and contacts: benchmark",
        "",
        f"Produced by `python benchmarks/taskspace.py{' --quick' if args.quick else ''}`; medians of {repeats} "
        f"repeats; single: µs per call ({calls} calls a round); batch: B = {B}, µs per configuration.",
        "",
        f"- date: {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}",
        f"- CPU: {validate.cpu_name()}, {os.cpu_count()} cores (shared), {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, NumPy {np.__version__}, Pinocchio {pin.__version__}, "
        f"liescrew {liescrew.__version__}, backend {os.environ.get('LIESCREW_BACKEND', 'default')}",
        "",
        "| robot | term | single: liescrew | single: Pinocchio | ratio (target ≤ 3) | single: without the "
        "policy's checks | its ratio | batch: liescrew | batch: Pinocchio loop | ratio (target ≤ 0.5) | served by |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, name, floating, link, contacts in CASES:
        robot = Robot.from_urdf(robots.find(name), floating=floating)
        ref = validate.PinocchioModel(robot)
        q, qd, _ = validate.random_states(robot, B, seed=0)
        tau = robot.inverse_dynamics(q, qd, np.zeros_like(qd))
        pq, pv, pt = [ref.q(x) for x in q], [ref.v(x) for x in qd], [ref.v(x) for x in tau]
        bias, lam, cfd = pinocchio_side(ref, link, contacts)
        R = type(robot)
        bare = {
            k: getattr(R, k).__wrapped__
            for k in (  # the methods' bodies, without the policy's checks
                "frame_bias_acceleration",
                "operational_space_inertia",
                "constrained_forward_dynamics",
            )
        }
        terms = {
            "J̇ q̇": (
                lambda a, b, c: robot.frame_bias_acceleration(a, b, link, LWA),
                lambda a, b, c: bias(a, b),
                lambda a, b, c: bare["frame_bias_acceleration"](robot, a, b, link, LWA),
                ("link", ("bias", link, LWA, "spatial")),
            ),
            "Λ (6-D)": (
                lambda a, b, c: robot.operational_space_inertia(a, link, LWA),
                lambda a, b, c: lam(a),
                lambda a, b, c: bare["operational_space_inertia"](robot, a, link, LWA),
                ("operational", ("inertia", (link,), LWA, 0.0)),
            ),
            "constrained FD": (
                lambda a, b, c: robot.constrained_forward_dynamics(a, b, c, contacts),
                lambda a, b, c: cfd(a, b, c),
                lambda a, b, c: bare["constrained_forward_dynamics"](robot, a, b, c, contacts),
                ("constrained", (tuple(contacts), 0.0, 0.0)),
            ),
        }
        what = {
            "J̇ q̇": f"J̇ q̇ of {link}",
            "Λ (6-D)": f"Λ of {link} (6-D)",
            "constrained FD": "constrained FD, " + ("hand welded" if not floating else "four point feet"),
        }
        for term, (ours, theirs, body, (kind, spec)) in terms.items():
            ours(q[0], qd[0], tau[0])  # the first use: its numba is made in the background
            ours(q[:1000], qd[:1000], tau[:1000])
            compiled.wait_for_numba(robot)
            k = robot._compiled.task(robot, kind, spec)
            served = "generic" if k is None else "numba" if k.how == "numba" else "compiled"
            one = timed(
                {
                    "ours": lambda: ours(q[0], qd[0], tau[0]),
                    "pin": lambda: theirs(pq[0], pv[0], pt[0]),
                    "body": lambda: body(q[0], qd[0], tau[0]),
                },
                repeats,
                calls,
            )
            many = timed(
                {"ours": lambda: ours(q, qd, tau), "pin": lambda: [theirs(a, b, c) for a, b, c in zip(pq, pv, pt)]},
                repeats,
            )
            us1 = {k: 1e6 * float(np.median(v)) for k, v in one.items()}
            usB = {k: 1e6 * float(np.median(v)) / B for k, v in many.items()}
            lines.append(
                f"| {label} | {what[term]} | {us1['ours']:.3g} | {us1['pin']:.3g} | "
                f"{ratio(one, 'ours', 'pin'):.2f} | {us1['body']:.3g} | {ratio(one, 'body', 'pin'):.2f} | "
                f"{usB['ours']:.3g} | {usB['pin']:.3g} | {ratio(many, 'ours', 'pin'):.2f} | {served} |"
            )
            print(lines[-1], flush=True)
    solo = Robot.from_urdf(robots.find("solo12"), floating=True)
    standing(0.01, solo)  # the kernel of the four held feet (kp > 0: the references are an input) is made first
    compiled.wait_for_numba(solo)
    dz, drift, wall = standing(seconds, solo)
    lines += [
        "",
        "Times are medians over rounds; ratios are medians of the per-round ratios (the calls of a round run "
        "back to back, so a ratio compares calls made under the same machine load: the machine is shared "
        "with about six other programs, so absolute times vary from round to round more than the ratios). "
        "Pinocchio is called once per configuration from Python (its per-call overhead included, as a "
        "Python user meets it).",
        "",
        "## Solo-12 standing on four feet",
        "",
        f"{seconds:g} s at dt = 1e-3 (RK4, Baumgarte kp, kd = 100, 20), under gravity, the standing torques of "
        f"docs/contacts.md: base height moved by at most {dz:.2e} m (target ≤ 1e-6 m); constraint drift "
        f"max |e(q)| {drift:.2e} m; {wall:.1f} s of wall time.",
    ]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
