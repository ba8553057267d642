"""Prints M, C, N and τ = M q̈ + C q̇ + N at a state (or q̈ for a given τ) as tables labelled by joint, or JSON.
Values: 'a,b,c' in joint order or 'joint=value,…' (the rest zero)."""

from __future__ import annotations

import argparse

from liescrew.cli import options as O
from liescrew.cli.output import num, nums, plain, to_json
from liescrew.errors import URDFError

HELP = "M, C, N and τ (or q̈ for a given τ) at one state"


def add_options(p) -> None:
    """The options of ``liescrew dynamics`` (its description: this module's docstring)."""
    O.urdf_argument(p)
    O.state_options(p, "q", "qd", "qdd", "tau", "deg")
    O.json_option(p)
    O.state_options(p, "base_pose", "base_twist", "base_acc", "base_wrench")
    p.add_argument(
        "--link",
        help="also print this link's velocity, classical acceleration, Jacobian and operational-space inertia Λ",
    )
    p.add_argument(
        "--frame",
        choices=("world", "local", "local_world_aligned"),
        help="with --link: the frame of the twists (default local_world_aligned: the link origin, world axes)",
    )
    p.add_argument("--damping", type=float, help="with --link: Λ = (J M⁻¹ Jᵀ + damping·1)⁻¹ (default 0)")
    O.robot_options(p, "dynamics")
    p.set_defaults(func=command)


def _task(robot, args, q, qd, qdd) -> dict:
    """``--link``: the link's velocity, classical acceleration, Jacobian and Λ in ``--frame``."""
    import numpy as np

    frame = args.frame or "local_world_aligned"
    damping = O.finite(args.damping, "--damping", nonnegative=True) if args.damping is not None else 0.0
    task = {
        "link": args.link,
        "frame": frame,
        "velocity": robot.frame_velocity(q, qd, args.link, frame).tolist(),
        "classical_acceleration": robot.frame_acceleration(q, qd, qdd, args.link, frame, kind="classical").tolist(),
        "jacobian": robot.jacobian(q, args.link, frame).tolist(),
        "damping": damping,
    }
    try:
        task["Lambda"] = robot.operational_space_inertia(q, args.link, frame, damping=damping).tolist()
    except np.linalg.LinAlgError as e:  # a task the robot cannot move in all six directions
        task["Lambda"], task["Lambda_note"] = None, str(e)
    return task


def command(args: argparse.Namespace) -> int:
    import numpy as np

    try:
        robot = O.robot(args, floating=args.floating)
        names = robot.joint_names
        q = O.vector(args.q, names, "--q")
        qd = O.vector(args.qd, names, "--qd")
        qdd = O.vector(args.qdd, names, "--qdd")
        tau = O.vector(args.tau, names, "--tau") if args.tau is not None else None
        if args.tau is not None and args.qdd is not None:
            raise ValueError("give either --qdd (for τ) or --tau (for q̈), not both")
        if args.deg:
            q, qd, qdd = O.radians(robot, q, qd, qdd)
        q, qd, qdd = O.with_base(robot, args, q, qd, qdd)
        if tau is not None and robot.floating:
            tau = np.concatenate([O.numbers(args.base_wrench, 6, "--base-wrench", np.zeros(6)), tau])
        names = O.coordinates(robot)
        if args.link is None and (args.frame is not None or args.damping is not None):
            raise ValueError("--frame and --damping need --link (the task frame)")
        M = robot.mass_matrix(q)
        C = robot.coriolis_matrix(q, qd)
        N = robot.gravity_vector(q)
        given_tau = tau is not None
        if given_tau:
            qdd = robot.forward_dynamics(q, qd, tau)
        else:
            tau = robot.inverse_dynamics(q, qd, qdd)
        result = {"joint_names": list(names), "M": M.tolist(), "C": C.tolist(), "N": N.tolist(), "tau": tau.tolist()}
        if given_tau:
            result["qdd"] = qdd.tolist()
        task = None
        if args.link is not None:
            task = result["task"] = _task(robot, args, q, qd, qdd)
    except (FileNotFoundError, URDFError, ValueError, np.linalg.LinAlgError) as e:
        return O.fail("dynamics", e)
    if args.json:
        print(to_json(result))
        return 0
    width = max(12, max((len(n) for n in names), default=0) + 2)

    def matrix(title, A, labels=names, head=width):
        print(f"\n{title}")
        print(" " * head + "".join(f"{n:>{width}}" for n in names))
        for n, row in zip(labels, A):
            print(f"{n:<{head}}" + "".join(" " + num(x, f">{width - 1}.5g") for x in row))

    def column(title, values):
        print(f"\n{title}")
        for n, x in zip(names, values):
            print(f"{n:<{width}} {num(x, f'>{width - 1}.6g')}")

    print(
        f"{robot.name}: {robot.dof} dof{', floating base' if robot.floating else ''}, "
        f"q = {plain(np.round(q, 6))} (rad or m)"
    )
    matrix("M(q)", M)
    matrix("C(q, q̇)", C)
    column("N(q)", N)
    if "qdd" in result:
        column("τ (given)", tau)
        column("q̈ = M⁻¹(τ − C q̇ − N)", result["qdd"])
    else:
        column("τ = M q̈ + C q̇ + N", tau)
    if task is not None:
        rows = ("ωx", "ωy", "ωz", "vx", "vy", "vz")
        f = task["frame"]
        print(
            f"\nlink {task['link']!r}, frame {f!r} (twists (ω, v): ω then the velocity of "
            + ("the body point at the world origin" if f == "world" else "the link's origin")
            + (", world axes)" if f != "local" else ", the link's axes)")
        )
        print("  velocity J q̇:              " + nums(task["velocity"], sep="  "))
        print("  classical acceleration:     " + nums(task["classical_acceleration"], sep="  "))
        matrix(f"Jacobian J ({f})", task["jacobian"], rows, 6)
        if task["Lambda"] is None:
            print(f"\nΛ = (J M⁻¹ Jᵀ)⁻¹: not defined here: {task['Lambda_note']}")
        else:
            damped = f", damping {task['damping']:g}" if task["damping"] else ""
            print(f"\nΛ = (J M⁻¹ Jᵀ)⁻¹ (operational-space inertia{damped})")
            print(" " * 6 + "".join(f"{r:>13}" for r in rows))
            for r, row in zip(rows, task["Lambda"]):
                print(f"{r:<6}" + "".join(" " + num(x, ">12.5g") for x in row))
    return 0
