"""Spins a free rigid body about its intermediate principal axis with a tiny perturbation, measures the flip period and
compares it with the closed form."""

from __future__ import annotations

import argparse

from liescrew.cli import options as O
from liescrew.cli.output import num, pyplot, save

HELP = "the intermediate-axis flip of a free rigid body (section 6.1)"


def add_options(p) -> None:
    """The options of ``liescrew dzhanibekov`` (its description: this module's docstring)."""
    O.time_options(p, 30.0)
    p.add_argument("--spin", type=float, default=5.0, help="spin about the intermediate axis, rad/s (default 5)")
    p.add_argument("--perturbation", type=float, default=1e-3, help="about the other axes, rad/s (default 1e-3)")
    O.plot_option(p)
    O.quiet_option(p)
    O.yes_option(p)
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    import numpy as np

    from liescrew.tools import rigid_body

    O.steps(args)
    if O.finite(args.spin, "--spin") == 0.0:
        raise O.UsageError("--spin must be non-zero (rad/s about the intermediate axis)")
    O.finite(args.perturbation, "--perturbation")
    O.writable(args.plot, "--plot")
    if args.plot:
        pyplot()
    moments = np.array([1.0, 2.0, 3.0]) * 0.01  # a T-handle-like body: J1 < J2 < J3 (kg m²)
    body = rigid_body.RigidBody.from_principal(0.2, moments)
    omega = np.array([args.perturbation, args.spin, args.perturbation]) + 0.0
    traj = rigid_body.simulate(
        body, np.eye(4), np.concatenate([omega, np.zeros(3)]), args.t, args.dt, progress=not args.quiet
    )
    w2 = traj.T[:, 1]
    s = np.signbit(w2)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    crossings = traj.t[idx] - w2[idx] * (traj.t[idx + 1] - traj.t[idx]) / (w2[idx + 1] - w2[idx])
    closed = rigid_body.intermediate_axis_period(moments, omega)
    print(
        f"torque-free body, principal moments {moments.tolist()} kg m², ω0 = {omega.tolist()} rad/s about the "
        f"intermediate axis, {len(traj.t) - 1} RKMK4 steps of {args.dt:g} s"
    )
    if len(crossings) >= 3:
        measured = 2.0 * float(np.mean(np.diff(crossings)))
        print(
            f"ω2 flips sign {len(crossings)} times; period {num(measured)} s, closed form 4K(k²)/p = {num(closed)} s "
            f"(relative difference {num(abs(measured - closed) / closed, '.2e')})"
        )
    else:
        print(f"ω2 flipped {len(crossings)} times in {args.t:g} s (closed-form period {num(closed)} s): run longer")
    K = traj.kinetic
    Pw = traj.momentum_world
    print(
        f"drift over the run: kinetic energy {num(abs(K - K[0]).max() / K[0], '.2e')}, spatial momentum in the "
        f"inertial frame {num(np.abs(Pw - Pw[0]).max() / np.abs(Pw[0]).max(), '.2e')} (relative)"
    )
    if args.plot:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(8, 4))
        for k in range(3):
            ax.plot(traj.t, traj.T[:, k], label=f"ω{k + 1} (J{k + 1} = {moments[k]:g})")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("body angular velocity (rad/s)")
        ax.set_title("Dzhanibekov effect: spin about the intermediate axis flips")
        ax.legend(loc="upper right", fontsize="small")
        save(fig, args.plot)
    return 0
