"""``liescrew`` command line (also ``python -m liescrew``): ``validate``, ``simulate``, ``dzhanibekov``,
``symbolic``, ``info``, ``dynamics``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from . import robots as robot_files
from . import validate as V
from .errors import URDFError

if TYPE_CHECKING:
    import numpy

_ABBREV = {"tau": "τ (rnea)", "qdd": "q̈ (aba)", "qdd_residual": "residual"}


def _targets(args: argparse.Namespace) -> list[tuple[str, Path]]:
    if args.all:
        return [(name, path) for name, path in robot_files.example_robots().items()]
    if args.urdf:
        return [(Path(p).stem, Path(p)) for p in args.urdf]
    return [(label, robot_files.find(name)) for label, name in robot_files.STANDARD]


def _validate(args: argparse.Namespace) -> int:
    import json

    from .simulate import _Progress

    try:
        V.import_pinocchio()
        targets = _targets(args)
    except (V.PinocchioMissing, FileNotFoundError) as e:
        print(f"liescrew validate: {e}", file=sys.stderr)
        return 2
    methods = ("recursive", "lagrange") if (args.lagrange or not args.all) else ("recursive",)
    quiet = args.json
    if not quiet:
        print(f"liescrew vs Pinocchio: worst relative error max|ours − pin| / max(1, max|pin|) over {args.samples} "
              f"random states (tolerance {args.tolerance:g}), methods: {', '.join(methods)}")
    bar = _Progress(len(targets), args.all and not quiet, "validating")
    reports = []
    for k, (label, path) in enumerate(targets):
        rep = V.check(label, path, samples=args.samples, seed=args.seed, tolerance=args.tolerance, methods=methods)
        reports.append(rep)
        bar(k + 1)
        if quiet:
            continue
        if rep.reason is not None:
            print(f"\n{label}: NOT CHECKED — {rep.reason}")
            continue
        print(f"\n{label}  ({rep.dof} dof, {Path(path).name})  {'PASS' if rep.passed else 'FAIL'}  [{rep.seconds:.2f} s]")
        for method in methods:
            suffix = "" if method == "recursive" else f":{method}"
            row = [(t, rep.errors[t + suffix]) for t in V.TERMS if t + suffix in rep.errors]
            cells = "  ".join(f"{_ABBREV.get(t, t)} {e:.1e}{'' if e <= rep.tolerance_of(t + suffix) else ' !'}"
                              for t, e in row)
            print(f"  {method:<9}  {cells}")
        if rep.term_tolerance:
            print("  (q̈ held to n κ(M) ε = " + ", ".join(f"{v:.1e}" for v in rep.term_tolerance.values())
                  + ": M is ill-conditioned; the residual is held to the tolerance)")
        if rep.note:
            print(f"  note: {rep.note}")
    checked = [r for r in reports if r.reason is None]
    failed = [r for r in checked if not r.passed]
    skipped = len(reports) - len(checked)
    if args.markdown:
        Path(args.markdown).write_text(V.markdown(reports))
    if quiet:
        print(json.dumps([r.as_dict() for r in reports], indent=1))
    else:
        print(f"\n{len(reports)} robots: {len(checked) - len(failed)} pass, {len(failed)} fail, {skipped} not checked")
        if args.markdown:
            print(f"report written to {args.markdown}")
    # --all lists robots it cannot handle with their reason; robots asked for by name must be checked
    return 1 if failed or (skipped and not args.all) else 0


def _info(args: argparse.Namespace) -> int:
    import numpy as np

    from . import Robot

    try:
        robot = Robot.from_urdf(args.urdf)
    except (FileNotFoundError, URDFError) as e:
        print(f"liescrew info: {e}", file=sys.stderr)
        return 2
    fmt = lambda x: "—" if x is None else f"{x:.4g}"  # noqa: E731
    print(f"{robot.name}: {robot.dof} dof, root link {robot.root!r}, {len(robot.urdf_joints)} joints, "
          f"{len(robot.link_inertias)} links")
    print(f"total mass {sum(m for m, _, _ in robot.link_inertias.values()):.6g} kg "
          f"(moving: {robot.total_mass:.6g} kg); gravity {robot.gravity.tolist()}")
    print("\njoints (depth-first; q follows the moving ones in this order):")
    print(f"  {'name':<24} {'type':<10} {'axis':<22} {'parent':<20} {'child':<20} {'lower':>8} {'upper':>8} "
          f"{'velocity':>8} {'effort':>8} {'damping':>8} {'friction':>8}")
    for j in robot.urdf_joints:
        axis = "—" if j["axis"] is None else "(" + ", ".join(f"{a:.3g}" for a in j["axis"]) + ")"
        kind = j["type"] + (" mimic" if j["mimic"] else "")
        print(f"  {j['name']:<24} {kind:<10} {axis:<22} {j['parent']:<20} {j['child']:<20} {fmt(j['lower']):>8} "
              f"{fmt(j['upper']):>8} {fmt(j['velocity']):>8} {fmt(j['effort']):>8} {fmt(j['damping']):>8} "
              f"{fmt(j['friction']):>8}")
    print("\nlinks (centre of mass in the link frame; rotational inertia at the centre of mass, link axes):")
    print(f"  {'name':<24} {'mass':>10}  {'centre of mass':<28} inertia (ixx iyy izz ixy ixz iyz)")
    for name, (m, c, J) in robot.link_inertias.items():
        com = "(" + ", ".join(f"{x:.4g}" for x in np.asarray(c)) + ")"
        J = np.asarray(J)
        inert = " ".join(f"{x:.4g}" for x in (J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]))
        print(f"  {name:<24} {m:>10.4g}  {com:<28} {inert}")
    if robot.mimic_joints:
        print(f"\n<mimic> is ignored: {', '.join(robot.mimic_joints)} are independent coordinates (as Pinocchio)")
    return 0


def _dynamics(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from . import Robot

    try:
        robot = Robot.from_urdf(args.urdf)
        names = robot.joint_names
        q = _vector(args.q, names, "--q")
        qd = _vector(args.qd, names, "--qd")
        qdd = _vector(args.qdd, names, "--qdd")
        tau = _vector(args.tau, names, "--tau") if args.tau is not None else None
        if args.tau is not None and args.qdd is not None:
            raise ValueError("give either --qdd (for τ) or --tau (for q̈), not both")
        if args.deg:
            q, qd, qdd = _radians(robot, q, qd, qdd)
        M = robot.mass_matrix(q)
        C = robot.coriolis_matrix(q, qd)
        N = robot.gravity_vector(q)
        if tau is None:
            tau = robot.inverse_dynamics(q, qd, qdd)
            result = {"joint_names": list(names), "M": M.tolist(), "C": C.tolist(), "N": N.tolist(),
                      "tau": tau.tolist()}
        else:
            qdd = robot.forward_dynamics(q, qd, tau)
            result = {"joint_names": list(names), "M": M.tolist(), "C": C.tolist(), "N": N.tolist(),
                      "tau": tau.tolist(), "qdd": qdd.tolist()}
    except (FileNotFoundError, URDFError, ValueError, np.linalg.LinAlgError) as e:
        print(f"liescrew dynamics: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    width = max(12, max((len(n) for n in names), default=0) + 2)

    def table(title, A):
        print(f"\n{title}")
        print(" " * width + "".join(f"{n:>{width}}" for n in names))
        for n, row in zip(names, A):
            print(f"{n:<{width}}" + "".join(f" {x:>{width - 1}.5g}" for x in row))

    def column(title, values):
        print(f"\n{title}")
        for n, x in zip(names, values):
            print(f"{n:<{width}} {x:>{width - 1}.6g}")

    print(f"{robot.name}: {robot.dof} dof, q = {np.round(q, 6).tolist()} (rad or m)")
    table("M(q)", M)
    table("C(q, q̇)", C)
    column("N(q)", N)
    if "qdd" in result:
        column("τ (given)", tau)
        column("q̈ = M⁻¹(τ − C q̇ − N)", result["qdd"])
    else:
        column("τ = M q̈ + C q̇ + N", tau)
    return 0


def _vector(text: str | None, names: tuple[str, ...], what: str) -> numpy.ndarray:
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


def _radians(robot, *values):
    """Degrees to radians for angular coordinates (and their rates); prismatic ones stay in metres."""
    import numpy as np

    angular = np.array([t != "prismatic" for t in robot.joint_types], dtype=bool)
    return tuple(np.where(angular, np.radians(x), x) for x in values)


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
            q0, qd0 = _radians(robot, q0, qd0)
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


def _sweep(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from . import Robot
    from .sweep import SweepError, sweep

    def split(text: str | None) -> tuple[str, ...]:
        return tuple(x.strip() for x in (text or "").split(",") if x.strip())

    try:
        path = Path(args.urdf)
        robot = Robot.from_urdf(path if path.exists() or path.suffix == ".urdf" else robot_files.find(args.urdf))
        if args.out is None and not args.reduce:
            raise SweepError("nothing to keep: give --out DATA.zarr for the arrays, --reduce for envelopes, or both")
        res = sweep(robot, args.samples, terms=split(args.terms), chunk=args.chunk, out=args.out,
                    scheduler=args.scheduler, seed=args.seed, reduce=split(args.reduce),
                    progress=not (args.quiet or args.json))
    except (FileNotFoundError, URDFError, ValueError, ConnectionError, ImportError) as e:
        print(f"liescrew sweep: {e}", file=sys.stderr)
        return 2
    red = res.reductions
    if args.json:
        plain = lambda x: x.tolist() if isinstance(x, np.ndarray) else x  # noqa: E731
        print(json.dumps({"robot": robot.name, "samples": args.samples, "chunks": res.chunks, "computed": res.computed,
                          "skipped": res.skipped, "seconds": res.seconds, "out": res.store,
                          "reductions": {k: {a: plain(b) for a, b in v.items()} for k, v in red.items()}}, indent=1))
        return 0
    rate = args.samples * res.computed / max(res.chunks, 1) / max(res.seconds, 1e-9)
    print(f"{robot.name}: {args.samples} states, terms {', '.join(res.attrs['liescrew_sweep']['terms'])}, "
          f"{res.chunks} chunks of {args.chunk} ({res.computed} computed, {res.skipped} already in the store) "
          f"in {res.seconds:.2f} s ({rate:.3g} states/s)")
    if res.store:
        print(f"wrote {res.store}: " + ", ".join(f"{k}{tuple(v.shape)}" for k, v in res.items()))
    names = robot.joint_names
    width = max(12, max(len(n) for n in names) + 2)
    if "max_abs_tau" in red:
        m = red["max_abs_tau"]
        print(f"\nmax |τ| per joint (effort limit from the URDF) and the state where it occurs (index):")
        for j, n in enumerate(names):
            lim = robot.effort_limit[j]
            print(f"  {n:<{width}} {m['value'][j]:>11.5g}  (limit {lim:.4g})  at #{m['index'][j]}: "
                  f"q = {np.round(m['q'][j], 4).tolist()}")
    if "quantiles" in red:
        qs = red["quantiles"]
        print(f"\nquantiles of τ per joint (relative accuracy {qs['relative_accuracy']:g}):")
        print(f"  {'':<{width}}" + "".join(f"{f'{x:g}':>11}" for x in qs["levels"]))
        for j, n in enumerate(names):
            print(f"  {n:<{width}}" + "".join(f"{x:>11.4g}" for x in qs["tau"][:, j]))
    if "cond_M" in red:
        c = red["cond_M"]
        print(f"\nworst condition number of M: {c['value']:.6g} at #{c['index']}: q = {np.round(c['q'], 4).tolist()}")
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
    p.add_argument("--all", action="store_true", help="every URDF of example-robot-data (recursive methods; "
                   "robots that cannot be handled are listed with the reason)")
    p.add_argument("--lagrange", action="store_true", help="with --all: also the Lagrangian path")
    p.add_argument("--json", action="store_true", help="print a JSON list (name, urdf, dof, errors, passed, reason)")
    p.add_argument("--markdown", metavar="FILE", help="also write a Markdown report")
    p.add_argument("--samples", type=int, default=20, help="random states per robot (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", type=float, default=V.TOLERANCE, help="relative tolerance (default 1e-9)")
    p.set_defaults(func=_validate)

    p = sub.add_parser("info", help="a URDF's joints, links, masses and dof",
                       description="Lists the joints (name, type, axis, parent, child, limits, damping, friction), "
                       "the links (mass, centre of mass, inertia), the total mass and the dof.")
    p.add_argument("urdf", help="URDF file")
    p.set_defaults(func=_info)

    p = sub.add_parser("dynamics", help="M, C, N and τ (or q̈ for a given τ) at one state",
                       description="Prints M, C, N and τ = M q̈ + C q̇ + N at a state (or q̈ for a given τ) as "
                       "tables labelled by joint, or JSON. Values: 'a,b,c' in joint order or 'joint=value,…' "
                       "(the rest zero).")
    p.add_argument("urdf", help="URDF file")
    p.add_argument("--q", help="joint positions")
    p.add_argument("--qd", help="joint velocities (default zero)")
    p.add_argument("--qdd", help="joint accelerations, for τ (default zero)")
    p.add_argument("--tau", help="joint torques: print q̈ instead")
    p.add_argument("--deg", action="store_true", help="angles (and their rates) in degrees")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_dynamics)

    p = sub.add_parser("simulate", help="integrate a robot's free motion (optionally with friction) and check energy",
                       description="Integrates M q̈ + C q̇ + N = τ_f from (q0, q̇0) with no actuation, prints the "
                       "energy balance and the final state, and can plot joints and energies.")
    p.add_argument("urdf", help="URDF file")
    p.add_argument("--t", type=float, default=5.0, help="duration in seconds (default 5)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (default 1e-3)")
    p.add_argument("--method", choices=("rk4", "symplectic_euler"), default="rk4")
    p.add_argument("--q0", help="initial q: 'a,b,c' in joint order or 'joint=value,…' (default zero)")
    p.add_argument("--qd0", help="initial q̇, same forms (default zero)")
    p.add_argument("--deg", action="store_true", help="angles in degrees (prismatic joints stay in metres)")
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

    p = sub.add_parser("sweep", help="terms over millions of states on Dask: a Zarr dataset, torque envelopes",
                       description="Draws states uniformly within the joint limits (chunk k from a seed derived from "
                       "(seed, k)), evaluates the terms on Dask (this machine, or a cluster given its address) and "
                       "writes them to a Zarr store (resumed if interrupted) and/or reduces them: per-joint max |τ| "
                       "and quantiles, worst cond(M), each with the state where it occurs.")
    p.add_argument("urdf", help="URDF file (or the name of a shipped / example-robot-data robot, e.g. panda)")
    p.add_argument("--samples", type=int, required=True, help="number of states")
    p.add_argument("--terms", default="ID", help="comma-separated, any of M,C,N,ID,FD,K,P (default ID)")
    p.add_argument("--out", metavar="DATA.zarr", help="Zarr store to write (resumed if it holds the same sweep)")
    p.add_argument("--reduce", help="comma-separated, any of max_abs_tau,quantiles,cond_M")
    p.add_argument("--chunk", type=int, default=10_000, help="states per task (default 10000)")
    p.add_argument("--scheduler", help="address of a Dask scheduler (tcp://host:8786), or threads / processes "
                   "(default: this machine)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the summary and reductions as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_sweep)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    if getattr(args, "samples", 1) < 1:
        parser.error("--samples must be at least 1")
    try:
        return args.func(args)
    except BrokenPipeError:  # `liescrew info robot.urdf | head`: stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
