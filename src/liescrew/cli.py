"""``liescrew`` command line (also ``python -m liescrew``): ``validate``, ``simulate``, ``dzhanibekov``,
``symbolic``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import robots as robot_files
from . import validate as V
from .errors import URDFError

_ABBREV = {"tau": "τ (rnea)", "qdd": "q̈ (aba)"}


def _targets(args: argparse.Namespace) -> list[tuple[str, Path]]:
    if args.urdf:
        return [(Path(p).stem, Path(p)) for p in args.urdf]
    return [(label, robot_files.find(name)) for label, name in robot_files.STANDARD]


def _validate(args: argparse.Namespace) -> int:
    try:
        V.import_pinocchio()
    except V.PinocchioMissing as e:
        print(f"liescrew validate: {e}", file=sys.stderr)
        return 2
    try:
        targets = _targets(args)
    except FileNotFoundError as e:
        print(f"liescrew validate: {e}", file=sys.stderr)
        return 2
    failed = 0
    print(f"liescrew vs Pinocchio: worst relative error max|ours − pin| / max(1, max|pin|) over {args.samples} "
          f"random states (tolerance {args.tolerance:g})")
    for label, path in targets:
        try:
            rep = V.compare(path, samples=args.samples, seed=args.seed, tolerance=args.tolerance, name=label)
        except (FileNotFoundError, URDFError, ValueError) as e:
            failed += 1
            print(f"\n{label}: NOT CHECKED — {e}")
            continue
        except Exception as e:  # Pinocchio refusing a file, say: report it, never a traceback
            failed += 1
            print(f"\n{label}: NOT CHECKED — {type(e).__name__}: {e}")
            continue
        verdict = "PASS" if rep.passed else "FAIL"
        failed += not rep.passed
        print(f"\n{label}  ({rep.dof} dof, {Path(path).name})  {verdict}  [{rep.seconds:.2f} s]")
        for method in V.METHODS:
            suffix = "" if method == "recursive" else f":{method}"
            row = [(t, rep.errors[t + suffix]) for t in V.TERMS if t + suffix in rep.errors]
            cells = "  ".join(f"{_ABBREV.get(t, t)} {e:.1e}{'' if e <= rep.tolerance else ' !'}" for t, e in row)
            print(f"  {method:<9}  {cells}")
    n = len(targets)
    print(f"\n{n - failed} of {n} robots pass" + ("" if not failed else f"; {failed} fail"))
    return 1 if failed else 0


def _vector(text: str | None, names: tuple[str, ...], what: str) -> "np.ndarray":
    """``"0.1,0.2,0.3"`` (joint order) or ``"j1=0.1,j2=0.2"`` (the rest zero) → an array in joint order."""
    import numpy as np

    n = len(names)
    out = np.zeros(n)
    if not text:
        return out
    items = [x.strip() for x in text.split(",") if x.strip()]
    if all("=" in x for x in items):
        for item in items:
            name, value = item.split("=", 1)
            if name.strip() not in names:
                raise ValueError(f"{what}: no moving joint named {name.strip()!r} (joints: {', '.join(names)})")
            out[names.index(name.strip())] = float(value)
        return out
    if any("=" in x for x in items):
        raise ValueError(f"{what}: give either {n} values or name=value pairs, not a mix")
    if len(items) != n:
        raise ValueError(f"{what}: expected {n} values (one per joint: {', '.join(names)}), got {len(items)}")
    return np.array([float(x) for x in items])


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SystemExit('liescrew: --plot needs matplotlib: pip install -e ".[plot]"') from None
    return plt


def _save(fig, path: str) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"plot written to {path}")


def _simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from . import Robot
    from .simulate import simulate

    try:
        robot = Robot.from_urdf(args.urdf)
        q0 = _vector(args.q0, robot.joint_names, "--q0")
        qd0 = _vector(args.qd0, robot.joint_names, "--qd0")
        if args.deg:
            q0, qd0 = np.radians(q0), np.radians(qd0)
    except (FileNotFoundError, URDFError, ValueError) as e:
        print(f"liescrew simulate: {e}", file=sys.stderr)
        return 2
    traj = simulate(robot, q0, qd0, args.t, args.dt, method=args.method, progress=not args.quiet,
                    friction=args.friction)
    E = traj.energy
    drift = float(np.abs(E - E[0]).max() / max(1.0, abs(E[0]), float(np.abs(traj.kinetic).max())))
    print(f"{robot.name}: {robot.dof} dof, {len(traj.t) - 1} steps of {args.dt:g} s ({args.method}), "
          f"friction {'on' if args.friction else 'off'}")
    print(f"energy K + P: start {E[0]:.6g} J, end {E[-1]:.6g} J, largest relative change {drift:.2e}")
    for name, qk in zip(robot.joint_names, traj.q[-1]):
        print(f"  q[{name}] at t = {traj.t[-1]:g} s: {qk:.6g}")
    if args.plot:
        plt = _pyplot()
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for k, name in enumerate(robot.joint_names):
            ax1.plot(traj.t, traj.q[:, k], label=name)
        ax1.set_ylabel("q (rad or m)")
        ax1.legend(loc="upper right", fontsize="small", ncol=min(4, robot.dof))
        ax1.set_title(f"{robot.name}: free motion ({args.method}, dt = {args.dt:g} s)")
        ax2.plot(traj.t, traj.kinetic, label="K")
        ax2.plot(traj.t, traj.potential, label="P")
        ax2.plot(traj.t, E, "k--", label="K + P")
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("energy (J)")
        ax2.legend(loc="upper right", fontsize="small")
        _save(fig, args.plot)
    return 0


def _dzhanibekov(args: argparse.Namespace) -> int:
    import numpy as np

    from . import rigid_body

    moments = np.array([1.0, 2.0, 3.0]) * 0.01  # a T-handle-like body: J1 < J2 < J3 (kg m²)
    body = rigid_body.RigidBody.from_principal(0.2, moments)
    omega = np.array([args.perturbation, args.spin, args.perturbation])
    traj = rigid_body.simulate(body, np.eye(4), np.concatenate([omega, np.zeros(3)]), args.t, args.dt,
                               progress=not args.quiet)
    w2 = traj.T[:, 1]
    s = np.signbit(w2)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    crossings = traj.t[idx] - w2[idx] * (traj.t[idx + 1] - traj.t[idx]) / (w2[idx + 1] - w2[idx])
    closed = rigid_body.intermediate_axis_period(moments, omega)
    print(f"torque-free body, principal moments {moments.tolist()} kg m², ω0 = {omega.tolist()} rad/s about the "
          f"intermediate axis, {len(traj.t) - 1} RKMK4 steps of {args.dt:g} s")
    if len(crossings) >= 3:
        measured = 2.0 * float(np.mean(np.diff(crossings)))
        print(f"ω2 flips sign {len(crossings)} times; period {measured:.6g} s, closed form 4K(k²)/p = {closed:.6g} s "
              f"(relative difference {abs(measured - closed) / closed:.2e})")
    else:
        print(f"ω2 flipped {len(crossings)} times in {args.t:g} s (closed-form period {closed:.6g} s): run longer")
    K = traj.kinetic
    Pw = traj.momentum_world
    print(f"drift over the run: kinetic energy {abs(K - K[0]).max() / K[0]:.2e}, spatial momentum in the inertial "
          f"frame {np.abs(Pw - Pw[0]).max() / np.abs(Pw[0]).max():.2e} (relative)")
    if args.plot:
        plt = _pyplot()
        fig, ax = plt.subplots(figsize=(8, 4))
        for k in range(3):
            ax.plot(traj.t, traj.T[:, k], label=f"ω{k + 1} (J{k + 1} = {moments[k]:g})")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("body angular velocity (rad/s)")
        ax.set_title("Dzhanibekov effect: spin about the intermediate axis flips")
        ax.legend(loc="upper right", fontsize="small")
        _save(fig, args.plot)
    return 0


def _symbolic(args: argparse.Namespace) -> int:
    from . import Robot

    try:
        from . import symbolic
    except ImportError as e:
        print(f"liescrew symbolic: {e}", file=sys.stderr)
        return 2
    try:
        robot = Robot.from_urdf(args.urdf)
        names = tuple(x.strip() for x in args.symbols.split(",") if x.strip()) if args.symbols else ()
        if names == ("all",):
            names = symbolic.SYMBOLS
        dyn = symbolic.dynamics(robot, symbols=names, exact=not args.fast)
    except (FileNotFoundError, URDFError, ValueError) as e:
        print(f"liescrew symbolic: {e}", file=sys.stderr)
        return 2
    if args.python:
        with open(args.python, "w") as f:
            f.write(symbolic.python_module(dyn))
        print(f"wrote {args.python}: mass_matrix(q), coriolis_matrix(q, qd), gravity_vector(q) for {robot.name!r} "
              f"(joints {', '.join(robot.joint_names)}), derived in {dyn.seconds:.2f} s")
    elif args.latex:
        print(symbolic.to_latex(dyn))
    else:
        print(symbolic.to_text(dyn))
        print(f"# derived in {dyn.seconds:.2f} s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="liescrew",
        description="Rigid-body dynamics in screw theory, checked against Pinocchio.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser(
        "validate",
        help="compare M, C, N, K, P, inverse and forward dynamics with Pinocchio",
        description="For each robot, the worst relative error of each term against Pinocchio over random "
        "states, for the recursive (default) and the Lagrangian methods, and a verdict. Exits 1 if any "
        "term is off. With no URDF: the 3R arm, UR5, Kinova and the double pendulum.",
    )
    p.add_argument("urdf", nargs="*", help="URDF files (default: the standard robots)")
    p.add_argument("--samples", type=int, default=20, help="random states per robot (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", type=float, default=V.TOLERANCE, help="relative tolerance (default 1e-9)")
    p.set_defaults(func=_validate)

    p = sub.add_parser("simulate", help="integrate a robot's free motion (optionally with friction) and check energy",
                       description="Integrates M q̈ + C q̇ + N = τ_f from (q0, q̇0) with no actuation, prints the "
                       "energy balance and the final state, and can plot joints and energies.")
    p.add_argument("urdf", help="URDF file")
    p.add_argument("--t", type=float, default=5.0, help="duration in seconds (default 5)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (default 1e-3)")
    p.add_argument("--method", choices=("rk4", "symplectic_euler"), default="rk4")
    p.add_argument("--q0", help="initial q: 'a,b,c' in joint order or 'joint=value,…' (default zero)")
    p.add_argument("--qd0", help="initial q̇, same forms (default zero)")
    p.add_argument("--deg", action="store_true", help="angles in degrees")
    p.add_argument("--friction", action="store_true", help="apply the URDF's damping and Coulomb friction")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure (needs matplotlib)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("dzhanibekov", help="the intermediate-axis flip of a free rigid body (section 6.1)",
                       description="Spins a free rigid body about its intermediate principal axis with a tiny "
                       "perturbation, measures the flip period and compares it with the closed form.")
    p.add_argument("--t", type=float, default=30.0, help="duration in seconds (default 30)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (default 1e-3)")
    p.add_argument("--spin", type=float, default=5.0, help="spin about the intermediate axis, rad/s (default 5)")
    p.add_argument("--perturbation", type=float, default=1e-3, help="about the other axes, rad/s (default 1e-3)")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure (needs matplotlib)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_dzhanibekov)

    p = sub.add_parser("symbolic", help="M, C, N in closed form (SymPy), as text, LaTeX or a NumPy module",
                       description="Derives M(q), C(q, q̇), N(q) symbolically with the same screw construction as "
                       "the numeric path and prints them (entries of M's upper triangle, C, N), as LaTeX, or "
                       "writes a standalone NumPy module.")
    p.add_argument("urdf", help="URDF file")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--latex", action="store_true", help="print LaTeX")
    out.add_argument("--python", metavar="OUT.py", help="write a standalone module (NumPy only)")
    p.add_argument("--symbols", help="parameters kept as symbols: any of mass,com,inertia,lengths,gravity, or all")
    p.add_argument("--fast", action="store_true", help="use the numbers from the start (for 6+ joints; "
                   "coefficients exact up to rounding)")
    p.set_defaults(func=_symbolic)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    if getattr(args, "samples", 1) < 1:
        parser.error("--samples must be at least 1")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
