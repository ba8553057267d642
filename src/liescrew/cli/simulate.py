"""Integrates M q̈ + C q̇ + N = τ_f from (q0, q̇0) with no actuation, prints the energy balance and the final state,
and can plot joints and energies."""

from __future__ import annotations

import argparse

from liescrew.cli import options as O
from liescrew.cli.output import num, nums, pyplot, save, warn
from liescrew.errors import URDFError

HELP = "integrate a robot's free motion (optionally with friction) and check energy"


def add_options(p) -> None:
    """The options of ``liescrew simulate`` (its description: this module's docstring)."""
    O.urdf_argument(p)
    O.time_options(p, 5.0)
    p.add_argument("--method", choices=("rk4", "symplectic_euler"), default="rk4")
    O.state_options(p, "q0", "qd0", "deg")
    p.add_argument("--friction", action="store_true", help="apply the URDF's damping and Coulomb friction")
    O.plot_option(p)
    O.quiet_option(p)
    O.state_options(p, "base_pose", "base_twist")
    p.add_argument("--gravity", help="gx,gy,gz (default 0,0,-9.81); 0,0,0 for free flight")
    p.add_argument(
        "--contact",
        action="append",
        metavar="LINK[:point|frame]",
        help="hold LINK where it is at q0: a point contact (default) or a weld (frame); repeatable",
    )
    p.add_argument(
        "--limits",
        choices=("warn", "clamp", "error", "ignore"),
        default="warn",
        help="a joint leaving its URDF limits: warn once per joint (default), clamp, error, or ignore",
    )
    O.yes_option(p)
    O.robot_options(p, "simulate")
    p.set_defaults(func=command)


def _contact(robot, text: str) -> tuple[str, str, str]:
    """``LINK`` or ``LINK:point`` (held at a point, world axes) or ``LINK:frame`` (welded, link axes)."""
    link, _, kind = text.partition(":")
    kind = kind or "point"
    if kind not in ("point", "frame"):
        raise ValueError(f"--contact {text!r}: the kind after ':' must be 'point' or 'frame', got {kind!r}")
    from liescrew.algorithms.jacobian import link_frame

    link_frame(robot, link)  # an unknown link is named with the closest ones
    return (link, kind, "local_world_aligned" if kind == "point" else "local")


def change(d, start: float, scale: float, what: str = "largest change") -> str:
    """The largest ``|d|``: relative to ``|start|`` where that is not 0, else absolute (with the scale it is
    small against)."""
    import numpy as np

    worst = np.abs(d).max(axis=0) if np.ndim(d) > 1 else float(np.abs(d).max())
    text = nums(worst, ".1e") if np.ndim(worst) else num(worst, ".2e")
    if abs(start) > 0:
        rel = worst / abs(start)
        return f"{what} relative to the start {nums(rel, '.1e') if np.ndim(rel) else num(rel, '.2e')}"
    return f"{what} {text} (absolute: the start is 0; the motion's scale is {num(scale, '.3g')})"


def command(args: argparse.Namespace) -> int:
    import numpy as np

    from liescrew.tools.simulate import simulate

    O.steps(args)
    O.writable(args.plot, "--plot")
    if args.plot:
        pyplot()
    try:
        robot = O.robot(args, floating=args.floating)
        if args.gravity is not None:
            robot = robot.with_gravity(O.numbers(args.gravity, 3, "--gravity", None))
        q0 = O.vector(args.q0, robot.joint_names, "--q0")
        qd0 = O.vector(args.qd0, robot.joint_names, "--qd0")
        if args.deg:
            q0, qd0 = O.radians(robot, q0, qd0)
        q0, qd0, _ = O.with_base(robot, args, q0, qd0)
        robot._states(q=q0, qd=qd0)  # a non-unit quaternion is an error here, not in the integrator
        contacts = [_contact(robot, text) for text in args.contact or ()]
    except (FileNotFoundError, URDFError, ValueError) as e:
        return O.fail("simulate", e)
    import warnings

    from liescrew.tools.simulate import JointLimitWarning, NonFiniteState

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", JointLimitWarning)
        try:
            traj = simulate(
                robot,
                q0,
                qd0,
                args.t,
                args.dt,
                method=args.method,
                progress=not args.quiet,
                friction=args.friction,
                contacts=contacts or None,
                limits=args.limits,
            )
        except NonFiniteState as e:
            for w in caught:
                warn("simulate", w.message)
            return O.fail("simulate", e, 1)
    for w in caught:
        warn("simulate", w.message)
    E = traj.energy
    print(
        f"{robot.name}: {robot.dof} dof{', floating base' if robot.floating else ''}, {len(traj.t) - 1} steps "
        f"of {args.dt:g} s ({args.method}), friction {'on' if args.friction else 'off'}"
        + (
            f", {len(contacts)} contact{'s' if len(contacts) > 1 else ''}: "
            + ", ".join(f"{c[0]} ({c[1]})" for c in contacts)
            if contacts
            else ""
        )
    )
    # report as conserved only what this run conserves: K + P without friction (gravity is in P; ideal contacts
    # do no work), the momentum without gravity and contacts; an absolute change where the start is 0
    if args.friction:
        print(
            f"energy K + P: start {num(E[0])} J, end {num(E[-1])} J (friction dissipates {num(E[0] - E[-1])} J; "
            "not conserved)"
        )
    else:
        print(
            f"energy K + P (conserved: no friction{', ideal contacts' if contacts else ''}): start {num(E[0])} J, "
            f"end {num(E[-1])} J, {change(E - E[0], E[0], np.abs(traj.kinetic).max())}"
        )
    if robot.floating:
        h = robot.spatial_momentum(traj.q, traj.qd)
        if np.any(robot.gravity) or contacts:
            why = "gravity" if np.any(robot.gravity) else "the contacts"
            print(
                f"spatial momentum about the world origin: not conserved ({why} acts on the robot); "
                "end (m, f): " + nums(h[-1])
            )
        else:
            scale = float(np.abs(h[0]).max())
            print(
                "spatial momentum about the world origin (m, f), conserved (no gravity, no contacts): start "
                + nums(h[0])
                + "; "
                + change(h - h[0], scale, scale, "largest change per component")
            )
        print(
            f"  base pose at t = {traj.t[-1]:g} s: p = ({nums(traj.q[-1, :3])}), quaternion (w, x, y, z) = "
            f"({nums(traj.q[-1, 3:7])})"
        )
    if contacts:
        print(
            f"constraint drift max |e(q)|: {num(float(traj.drift.max()), '.2e')} (Baumgarte kp, kd = 100, 20); "
            "contact forces at the end: " + nums(traj.contact_forces[-1])
        )
    for name, qk in zip(robot.joint_names, traj.q[-1, robot.nq - robot.dof :]):
        print(f"  q[{name}] at t = {traj.t[-1]:g} s: {num(qk)}")
    if args.plot:
        _plot(robot, traj, args, h if robot.floating else None)
    return 0


def _plot(robot, traj, args, h) -> None:
    """Joints and energies, or for a free base its body ω and the spatial momentum."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    if robot.floating:
        for k, label in enumerate(("ωx", "ωy", "ωz")):
            ax1.plot(traj.t, traj.qd[:, k], label=label)
        ax1.set_ylabel("base body ω (rad/s)")
        ax1.legend(loc="upper right", fontsize="small")
        ax1.set_title(f"{robot.name}, floating base, g = {robot.gravity.tolist()}: {args.method}, dt = {args.dt:g} s")
        for k, label in enumerate(("mx", "my", "mz", "fx", "fy", "fz")):
            ax2.plot(traj.t, h[:, k], label=label, ls="-" if k < 3 else "--")
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("spatial momentum h₀ (world)")
        ax2.legend(loc="upper right", fontsize="small", ncol=2)
    else:
        for k, name in enumerate(robot.joint_names):
            ax1.plot(traj.t, traj.q[:, k], label=name)
        ax1.set_ylabel("q (rad or m)")
        ax1.legend(loc="upper right", fontsize="small", ncol=min(4, robot.dof))
        ax1.set_title(f"{robot.name}: free motion ({args.method}, dt = {args.dt:g} s)")
        ax2.plot(traj.t, traj.kinetic, label="K")
        ax2.plot(traj.t, traj.potential, label="P")
        ax2.plot(traj.t, traj.energy, "k--", label="K + P")
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("energy (J)")
        ax2.legend(loc="upper right", fontsize="small")
    save(fig, args.plot)
