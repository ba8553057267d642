"""``liescrew`` command line (also ``python -m liescrew``): ``validate``, ``simulate``, ``dzhanibekov``,
``symbolic``, ``info``, ``dynamics``, ``identify``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from liescrew.codegen.compiled import BACKENDS  # the one backend table: what --backend accepts everywhere
from liescrew.errors import URDFError, URDFWarning
from liescrew.multibody import checks
from liescrew.multibody import floating as _floating
from liescrew.multibody import robots as robot_files
from liescrew.tools import validate as V

if TYPE_CHECKING:
    import numpy

_ABBREV = {"tau": "τ (rnea)", "qdd": "q̈ (aba)", "qdd_residual": "residual"}
# the options that take a list of numbers: `--q -0.3,0.5` is a value, not an option
_VECTOR_OPTIONS = ("--q", "--qd", "--qdd", "--tau", "--q0", "--qd0")
MAX_STEPS = 10_000_000  # simulate/dzhanibekov refuse more time steps than this without --yes


class UsageError(ValueError):
    """A user error in the arguments: one line naming the argument, exit status 2."""


def _json(obj) -> str:
    """JSON with every non-finite number as ``null`` (JSON has no NaN), and a ``"note"`` saying so."""
    import math

    count = 0

    def clean(x):
        nonlocal count
        if isinstance(x, float) and not math.isfinite(x):
            count += 1
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if hasattr(x, "tolist"):
            return clean(x.tolist())
        return x

    out = clean(obj)
    if count:
        note = f"{count} non-finite number{'s' if count > 1 else ''} (NaN or ±inf) written as null"
        if isinstance(out, dict):
            out["note"] = note
        else:
            out = {"results": out, "note": note}
    return json.dumps(out, indent=1, allow_nan=False)


def _usage(check, *args, **kw):
    """A :mod:`liescrew.multibody.checks` check whose refusal becomes a :class:`UsageError` (one line, exit status 2)."""
    try:
        return check(*args, **kw)
    except (TypeError, ValueError) as e:
        raise UsageError(str(e)) from None


def _writable(path: str | None, what: str) -> None:
    """Checks, before a long run, that ``path`` can be written: its folder exists and is writable."""
    _usage(checks.writable, path, what)


def _finite(value: float, what: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    return _usage(checks.number, value, what, positive=positive, nonnegative=nonnegative)


def _steps(args, what: str = "--t") -> None:
    """``--t``/``--dt`` checks shared by simulate and dzhanibekov; a run of more than MAX_STEPS needs --yes."""
    _finite(args.dt, "--dt", positive=True)
    _finite(args.t, "--t", nonnegative=True)
    steps = args.t / args.dt
    if steps > MAX_STEPS and not args.yes:
        raise UsageError(f"--t {args.t:g} with --dt {args.dt:g} is {steps:.3g} steps (more than {MAX_STEPS:.0e}); "
                         "add --yes to run it anyway")




def _urdf_path(text: str) -> str:
    """A URDF argument: an existing file, else a robot name (``3r``, ``ur5_robot``, ``panda``, … the names
    :func:`liescrew.multibody.robots.find` knows, as ``liescrew sweep`` takes them), else the path as given (its loader says
    it is not found)."""
    path = Path(text)
    if path.exists() or path.suffix in (".urdf", ".xacro") or "/" in text or "\\" in text:
        return text
    try:
        return str(robot_files.find(text))
    except FileNotFoundError as e:
        try:
            known = [p.stem for p in robot_files.shipped_dir().glob("*.urdf")] + list(robot_files.example_robots())
        except FileNotFoundError:
            known = []
        hint = checks.closest(text, known)
        raise FileNotFoundError(f"no URDF file or robot named {text!r}{hint} ({e})" if hint else str(e)) from None


def _robot(args: argparse.Namespace, **kw):
    """``Robot.from_urdf`` of ``args.urdf`` (a file or a robot name) with the shared options ``--backend`` and
    ``--strict`` where the command has them."""
    from liescrew.api.robot import Robot

    return Robot.from_urdf(_urdf_path(args.urdf), strict=bool(getattr(args, "strict", False)),
                           backend=getattr(args, "backend", None) or "", **kw)


# what each command that loads a URDF adds of the shared robot options (--floating only where it reads it; --backend
# and --strict are applied to every load by main(): $LIESCREW_BACKEND for the call, URDFWarning as an error)
_ROBOT_OPTIONS = {"info": ("floating", "backend", "strict"), "dynamics": ("floating", "backend", "strict"),
                  "simulate": ("floating", "backend", "strict"), "compile": ("backend", "strict"),
                  "symbolic": ("strict",), "identify": ("backend", "strict"),
                  "sweep": ("floating", "backend", "strict"), "validate": ("backend",)}
URDF_HELP = "URDF file or robot name (3r, ur5_robot, panda, …: shipped or example-robot-data)"


def _robot_options(p: argparse.ArgumentParser, command: str) -> None:
    """The option group every command that loads a URDF shares (see ``_ROBOT_OPTIONS``); options the command
    defines itself are kept as they are."""
    have = {o for a in p._actions for o in a.option_strings}
    group = p.add_argument_group("robot options")
    wanted = _ROBOT_OPTIONS[command]
    if "floating" in wanted and "--floating" not in have:
        group.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    if "backend" in wanted and "--backend" not in have:
        group.add_argument("--backend", choices=BACKENDS, help="what runs the terms (default $LIESCREW_BACKEND, "
                           "else numba where installed, else compiled)")
    if "strict" in wanted and "--strict" not in have:
        group.add_argument("--strict", action="store_true", help="a physically impossible inertia in the URDF is "
                           "an error (exit 2) instead of a warning")


def _targets(args: argparse.Namespace) -> list[tuple[str, Path]]:
    if args.all:
        return [(name, path) for name, path in robot_files.example_robots().items()]
    if args.urdf:
        return [(Path(p).stem, Path(_urdf_path(p))) for p in args.urdf]
    return [(label, robot_files.find(name)) for label, name in robot_files.STANDARD]


def _validate(args: argparse.Namespace) -> int:
    from liescrew.tools.simulate import _Progress

    _usage(checks.count, args.samples, "--samples", what="states")
    _usage(checks.memory, args.samples * V.MIN_STATE_BYTES, "--samples", f"{args.samples} states (at least "
           f"{V.MIN_STATE_BYTES} bytes each)")
    _usage(checks.seed, args.seed, "--seed")
    _usage(checks.tolerance, args.tolerance, "--tolerance")
    _usage(checks.count, args.lagrange_max_dof, "--lagrange-max-dof", minimum=0)
    _writable(args.markdown, "--markdown")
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
              f"random states (tolerance {args.tolerance:g}), methods: {', '.join(methods)}"
              + (", floating base (Pinocchio's JointModelFreeFlyer)" if args.floating else ""))
    bar = _Progress(len(targets), args.all and not quiet, "validating")
    reports = []
    for k, (label, path) in enumerate(targets):
        rep = V.check(label, path, samples=args.samples, seed=args.seed, tolerance=args.tolerance, methods=methods,
                      backend=args.backend, floating=args.floating, lagrange_max_dof=args.lagrange_max_dof)
        reports.append(rep)
        bar(k + 1)
        if quiet:
            continue
        if rep.reason is not None:
            print(f"\n{label}: NOT CHECKED — {rep.reason}")
            continue
        if rep.error is not None:  # could not run: not a verdict on the dynamics
            print(f"\n{label}: ERROR — {rep.error}")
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
        if rep.warnings:
            print(f"  the URDF warns {len(rep.warnings)}× (physically impossible inertias, used as written; --json "
                  "lists them)")
    failed = [r for r in reports if r.status == "FAIL"]
    errors = [r for r in reports if r.status == "ERROR"]
    skipped = sum(r.status == "NOT CHECKED" for r in reports)
    if args.markdown:
        Path(args.markdown).write_text(V.markdown(reports))
    if quiet:
        print(_json([r.as_dict() for r in reports]))
    else:
        print(f"\n{V.summary(reports)}")
        if args.markdown:
            print(f"report written to {args.markdown}")
    # exit status: 1 the dynamics disagree (FAIL); else 3 (V.EXIT_ERROR) a comparison could not run (ERROR); robots
    # asked for by name must be checked (1), while --all lists robots it cannot handle with their reason
    if failed:
        return 1
    if errors:
        return V.EXIT_ERROR
    return 1 if (skipped and not args.all) else 0


def _table(header: list[str], rows: list[list[str]], right_from: int | None = None, right: tuple[int, ...] = ()) -> None:
    """Prints an aligned table, two spaces in: each column as wide as its widest cell (names, joint kinds such as
    ``continuous mimic``, numbers); numbers right-aligned (columns ``right`` and from ``right_from`` on)."""
    widths = [max(len(str(r[k])) for r in [header] + rows) for k in range(len(header))]

    def line(cells):
        out = []
        for k, (c, w) in enumerate(zip(cells, widths)):
            ok = k in right or (right_from is not None and k >= right_from)
            out.append(f"{c:>{w}}" if ok else (f"{c:<{w}}" if k < len(cells) - 1 else str(c)))
        return "  " + " ".join(out)

    for r in [header] + rows:
        print(line(r).rstrip())


def _info(args: argparse.Namespace) -> int:
    import numpy as np


    try:
        robot = _robot(args, floating=args.floating)
    except (FileNotFoundError, URDFError) as e:
        print(f"liescrew info: {e}", file=sys.stderr)
        return 2
    fmt = lambda x: "—" if x is None else f"{x:.4g}"  # noqa: E731
    print(f"{robot.name}: {robot.dof} dof, root link {robot.root!r}, {len(robot.urdf_joints)} joints, "
          f"{len(robot.link_inertias)} links")
    if robot.floating:
        print(f"floating base: the root link {robot.root!r} is a free body of mass "
              f"{robot.base_inertia[5, 5]:.6g} kg"
              + (f" (the URDF's floating joint {robot.base_joint!r} from 'world')" if robot.base_joint else "")
              + f"; q has 7 + {robot.dof} = {robot.nq} values (p, quaternion w x y z, joints), velocities "
              f"6 + {robot.dof} = {robot.nv} (base body twist ω, v, joint rates)")
    print(f"total mass {sum(m for m, _, _ in robot.link_inertias.values()):.6g} kg "
          f"(moving: {robot.total_mass:.6g} kg); gravity {robot.gravity.tolist()}")
    print("\njoints (depth-first; q follows the moving ones in this order):")
    rows = []
    for j in robot.urdf_joints:
        axis = "—" if j["axis"] is None else "(" + ", ".join(f"{a:.3g}" for a in j["axis"]) + ")"
        rows.append([j["name"], j["type"] + (" mimic" if j["mimic"] else ""), axis, j["parent"], j["child"]]
                    + [fmt(j[k]) for k in ("lower", "upper", "velocity", "effort", "damping", "friction")])
    _table(["name", "type", "axis", "parent", "child", "lower", "upper", "velocity", "effort", "damping",
            "friction"], rows, right_from=5)
    print("\nlinks (centre of mass in the link frame; rotational inertia at the centre of mass, link axes):")
    rows = []
    for name, (m, c, J) in robot.link_inertias.items():
        J = np.asarray(J)
        rows.append([name, f"{m:.4g}", "(" + ", ".join(f"{x:.4g}" for x in np.asarray(c)) + ")",
                     " ".join(f"{x:.4g}" for x in (J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]))])
    _table(["name", "mass", "centre of mass", "inertia (ixx iyy izz ixy ixz iyz)"], rows, right=(1,))
    if robot.mimic_joints:
        print(f"\n<mimic> is ignored: {', '.join(robot.mimic_joints)} are independent coordinates (as Pinocchio's "
              "default); Robot.from_urdf(path, mimic=True) makes them follow their joint")
    status = robot._compiled.status(robot)
    cached = [k for k, v in status.items() if k != "folder" and v]
    print(f"\nbackend {robot.backend!r} (LIESCREW_BACKEND or from_urdf(backend=...)); generated code cached for "
          f"{', '.join(cached) if cached else 'no kernel yet'} in {status['folder']}")
    return 0


def _compile(args: argparse.Namespace) -> int:
    import time

    from liescrew.api.robot import Robot
    from liescrew.codegen import compiled

    try:
        robot = Robot.from_urdf(args.urdf, backend=args.backend or "", floating=args.floating,
                                mimic=args.mimic)
    except (FileNotFoundError, URDFError, ValueError) as e:
        print(f"liescrew compile: {e}", file=sys.stderr)
        return 2
    if args.python:
        try:
            Path(args.python).write_text(compiled.standalone_module(robot))
        except (OSError, ValueError) as e:
            print(f"liescrew compile: {e}", file=sys.stderr)
            return 2
        print(f"wrote {args.python}: mass_matrix, coriolis_matrix, gravity_vector, inverse_dynamics, "
              f"forward_dynamics of {robot.name} ({robot.dof} dof), NumPy and math only")
        return 0
    names = compiled.kernels_for(robot)
    robot._compiled.told = True  # no "compiled … in N s" notice: each kernel's line says it
    print(f"{robot.name}: {robot.dof} dof{', floating base' if robot.floating else ''}, backend {robot.backend!r}, "
          f"{len(names)} kernels", flush=True)
    for i, name in enumerate(names, 1):
        # the line is shown before the work (a large kernel takes minutes), finished after it
        print(f"  [{i}/{len(names)}] {name:<16} ", end="", flush=True)
        t0 = time.perf_counter()
        k = None
        if robot.backend != "generic":  # ahead of time: the default numba waits here instead of in the background
            k = robot._compiled.get(robot, name, robot.backend, wait=True)
            if k is None and robot.backend == "numba":
                k = robot._compiled.get(robot, name, "compiled")
        dt = time.perf_counter() - t0
        what = "generic kernels (too large to generate)" if k is None else f"{k.ops} operations, {k.how}"
        print(f"{what:<36} {dt:6.2f} s  {'' if k is None or k.path is None else k.path}", flush=True)
    return 0


def _dynamics(args: argparse.Namespace) -> int:
    import numpy as np

    from liescrew.api.robot import Robot

    try:
        robot = Robot.from_urdf(args.urdf, floating=args.floating)
        names = robot.joint_names
        q = _vector(args.q, names, "--q")
        qd = _vector(args.qd, names, "--qd")
        qdd = _vector(args.qdd, names, "--qdd")
        tau = _vector(args.tau, names, "--tau") if args.tau is not None else None
        if args.tau is not None and args.qdd is not None:
            raise ValueError("give either --qdd (for τ) or --tau (for q̈), not both")
        if args.deg:
            q, qd, qdd = _radians(robot, q, qd, qdd)
        q, qd, qdd = _with_base(robot, args, q, qd, qdd)
        if tau is not None and robot.floating:
            tau = np.concatenate([_numbers(args.base_wrench, 6, "--base-wrench", np.zeros(6)), tau])
        names = _coordinates(robot)
        if args.link is None and (args.frame is not None or args.damping is not None):
            raise ValueError("--frame and --damping need --link (the task frame)")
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
        task = None
        if args.link is not None:
            frame = args.frame or "local_world_aligned"
            damping = _finite(args.damping, "--damping", nonnegative=True) if args.damping is not None else 0.0
            task = {"link": args.link, "frame": frame,
                    "velocity": robot.frame_velocity(q, qd, args.link, frame).tolist(),
                    "classical_acceleration": robot.frame_acceleration(q, qd, qdd, args.link, frame,
                                                                       kind="classical").tolist(),
                    "jacobian": robot.jacobian(q, args.link, frame).tolist(), "damping": damping}
            try:
                task["Lambda"] = robot.operational_space_inertia(q, args.link, frame, damping=damping).tolist()
            except np.linalg.LinAlgError as e:  # a task the robot cannot move in all six directions
                task["Lambda"], task["Lambda_note"] = None, str(e)
            result["task"] = task
    except (FileNotFoundError, URDFError, ValueError, np.linalg.LinAlgError) as e:
        print(f"liescrew dynamics: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(_json(result))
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

    print(f"{robot.name}: {robot.dof} dof{', floating base' if robot.floating else ''}, "
          f"q = {np.round(q, 6).tolist()} (rad or m)")
    table("M(q)", M)
    table("C(q, q̇)", C)
    column("N(q)", N)
    if "qdd" in result:
        column("τ (given)", tau)
        column("q̈ = M⁻¹(τ − C q̇ − N)", result["qdd"])
    else:
        column("τ = M q̈ + C q̇ + N", tau)
    if task is not None:
        rows = ("ωx", "ωy", "ωz", "vx", "vy", "vz")
        f = task["frame"]
        print(f"\nlink {task['link']!r}, frame {f!r} (twists (ω, v): ω then the velocity of "
              + ("the body point at the world origin" if f == "world" else "the link's origin")
              + (", world axes)" if f != "local" else ", the link's axes)"))
        print("  velocity J q̇:              " + "  ".join(f"{x:.6g}" for x in task["velocity"]))
        print("  classical acceleration:     " + "  ".join(f"{x:.6g}" for x in task["classical_acceleration"]))
        print(f"\nJacobian J ({f})")
        print(" " * 6 + "".join(f"{n:>{width}}" for n in names))
        for r, row in zip(rows, task["jacobian"]):
            print(f"{r:<6}" + "".join(f" {x:>{width - 1}.5g}" for x in row))
        if task["Lambda"] is None:
            print(f"\nΛ = (J M⁻¹ Jᵀ)⁻¹: not defined here: {task['Lambda_note']}")
        else:
            damped = f", damping {task['damping']:g}" if task["damping"] else ""
            print(f"\nΛ = (J M⁻¹ Jᵀ)⁻¹ (operational-space inertia{damped})")
            print(" " * 6 + "".join(f"{r:>13}" for r in rows))
            for r, row in zip(rows, task["Lambda"]):
                print(f"{r:<6}" + "".join(f" {x:>12.5g}" for x in row))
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
            out[names.index(name.strip())] = _number(value, f"{what} {name.strip()}")
        return out
    if any("=" in x for x in items):
        raise ValueError(f"{what}: give either {n} values or name=value pairs, not a mix")
    if len(items) != n:
        raise ValueError(f"{what}: expected {n} values (one per joint: {', '.join(names)}), got {len(items)}")
    return np.array([_number(x, what) for x in items])


def _number(text: str, what: str) -> float:
    import math

    try:
        x = float(text)
    except ValueError:
        raise UsageError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(x):
        raise UsageError(f"{what}: {text.strip()!r} is not a finite number")
    return x


BASE_NAMES = _floating.BASE_VELOCITY_NAMES
_coordinates = _floating.velocity_names  # labels of the velocity coordinates: a floating base's (ω, v) first


def _numbers(text: str | None, n: int, what: str, default):
    import numpy as np

    if not text:
        return np.asarray(default, dtype=float)
    items = [x.strip() for x in text.split(",") if x.strip()]
    if len(items) != n:
        raise ValueError(f"{what}: expected {n} comma-separated values, got {len(items)}")
    return np.array([_number(x, what) for x in items])


def _with_base(robot, args, q, qd, qdd=None):
    """Prepends a floating robot's base: ``--base-pose x,y,z,qw,qx,qy,qz`` (default the origin, unrotated),
    ``--base-twist ωx,ωy,ωz,vx,vy,vz`` (body twist, default 0) and ``--base-acc`` (its rate, default 0)."""
    import numpy as np

    if not robot.floating:
        for flag in ("base_pose", "base_twist", "base_acc", "base_wrench"):
            if getattr(args, flag, None):
                raise ValueError(f"--{flag.replace('_', '-')} needs --floating (the robot is fixed to the world)")
        return q, qd, qdd
    pose = _numbers(args.base_pose, 7, "--base-pose (x,y,z,qw,qx,qy,qz)", [0, 0, 0, 1, 0, 0, 0])
    q = np.concatenate([pose, q])
    qd = np.concatenate([_numbers(args.base_twist, 6, "--base-twist (ωx,ωy,ωz,vx,vy,vz)", np.zeros(6)), qd])
    if qdd is not None:
        qdd = np.concatenate([_numbers(getattr(args, "base_acc", None), 6, "--base-acc", np.zeros(6)), qdd])
    return q, qd, qdd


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


def _contact(robot, text: str) -> tuple[str, str, str]:
    """``LINK`` or ``LINK:point`` (held at a point, world axes) or ``LINK:frame`` (welded, link axes)."""
    link, _, kind = text.partition(":")
    kind = kind or "point"
    if kind not in ("point", "frame"):
        raise ValueError(f"--contact {text!r}: the kind after ':' must be 'point' or 'frame', got {kind!r}")
    from liescrew.algorithms.jacobian import link_frame

    link_frame(robot, link)  # an unknown link is named with the closest ones
    return (link, kind, "local_world_aligned" if kind == "point" else "local")


def _change(d, start: float, scale: float, what: str = "largest change") -> str:
    """The largest ``|d|``: relative to ``|start|`` where that is not 0, else absolute (with the scale it is
    small against)."""
    import numpy as np

    worst = np.abs(d).max(axis=0) if np.ndim(d) > 1 else float(np.abs(d).max())
    text = (", ".join(f"{x:.1e}" for x in worst) if np.ndim(worst) else f"{worst:.2e}")
    if abs(start) > 0:
        rel = worst / abs(start)
        return f"{what} relative to the start {(', '.join(f'{x:.1e}' for x in rel) if np.ndim(rel) else f'{rel:.2e}')}"
    return f"{what} {text} (absolute: the start is 0; the motion's scale is {scale:.3g})"


def _simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from liescrew.api.robot import Robot
    from liescrew.tools.simulate import simulate

    _steps(args)
    _writable(args.plot, "--plot")
    if args.plot:
        _pyplot()
    try:
        robot = Robot.from_urdf(args.urdf, floating=args.floating)
        if args.gravity is not None:
            robot = robot.with_gravity(_numbers(args.gravity, 3, "--gravity", None))
        q0 = _vector(args.q0, robot.joint_names, "--q0")
        qd0 = _vector(args.qd0, robot.joint_names, "--qd0")
        if args.deg:
            q0, qd0 = _radians(robot, q0, qd0)
        q0, qd0, _ = _with_base(robot, args, q0, qd0)
        robot._states(q=q0, qd=qd0)  # a non-unit quaternion is an error here, not in the integrator
        contacts = [_contact(robot, text) for text in args.contact or ()]
    except (FileNotFoundError, URDFError, ValueError) as e:
        print(f"liescrew simulate: {e}", file=sys.stderr)
        return 2
    import warnings

    from liescrew.tools.simulate import JointLimitWarning, NonFiniteState

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", JointLimitWarning)
        try:
            traj = simulate(robot, q0, qd0, args.t, args.dt, method=args.method, progress=not args.quiet,
                            friction=args.friction, contacts=contacts or None, limits=args.limits)
        except NonFiniteState as e:
            for w in caught:
                print(f"liescrew simulate: warning: {w.message}", file=sys.stderr)
            print(f"liescrew simulate: {e}", file=sys.stderr)
            return 1
    for w in caught:
        print(f"liescrew simulate: warning: {w.message}", file=sys.stderr)
    E = traj.energy
    print(f"{robot.name}: {robot.dof} dof{', floating base' if robot.floating else ''}, {len(traj.t) - 1} steps "
          f"of {args.dt:g} s ({args.method}), friction {'on' if args.friction else 'off'}"
          + (f", {len(contacts)} contact{'s' if len(contacts) > 1 else ''}: "
             + ", ".join(f"{c[0]} ({c[1]})" for c in contacts) if contacts else ""))
    # report as conserved only what this run conserves: K + P without friction (gravity is in P; ideal contacts
    # do no work), the momentum without gravity and contacts; an absolute change where the start is 0
    if args.friction:
        print(f"energy K + P: start {E[0]:.6g} J, end {E[-1]:.6g} J (friction dissipates {E[0] - E[-1]:.6g} J; "
              "not conserved)")
    else:
        print(f"energy K + P (conserved: no friction{', ideal contacts' if contacts else ''}): start {E[0]:.6g} J, "
              f"end {E[-1]:.6g} J, {_change(E - E[0], E[0], np.abs(traj.kinetic).max())}")
    if robot.floating:
        h = robot.spatial_momentum(traj.q, traj.qd)
        if np.any(robot.gravity) or contacts:
            why = "gravity" if np.any(robot.gravity) else "the contacts"
            print(f"spatial momentum about the world origin: not conserved ({why} acts on the robot); "
                  "end (m, f): " + ", ".join(f"{x:.6g}" for x in h[-1]))
        else:
            scale = float(np.abs(h[0]).max())
            print("spatial momentum about the world origin (m, f), conserved (no gravity, no contacts): start "
                  + ", ".join(f"{x:.6g}" for x in h[0]) + "; "
                  + _change(h - h[0], scale, scale, "largest change per component"))
        print("  base pose at t = {:g} s: p = ({}), quaternion (w, x, y, z) = ({})".format(
            traj.t[-1], ", ".join(f"{x:.6g}" for x in traj.q[-1, :3]), ", ".join(f"{x:.6g}" for x in traj.q[-1, 3:7])))
    if contacts:
        print(f"constraint drift max |e(q)|: {float(traj.drift.max()):.2e} (Baumgarte kp, kd = 100, 20); contact "
              "forces at the end: " + ", ".join(f"{x:.6g}" for x in traj.contact_forces[-1]))
    for name, qk in zip(robot.joint_names, traj.q[-1, robot.nq - robot.dof:]):
        print(f"  q[{name}] at t = {traj.t[-1]:g} s: {qk:.6g}")
    if args.plot and robot.floating:
        plt = _pyplot()
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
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
        _save(fig, args.plot)
    elif args.plot:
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

    from liescrew.tools import rigid_body

    _steps(args)
    if _finite(args.spin, "--spin") == 0.0:
        raise UsageError("--spin must be non-zero (rad/s about the intermediate axis)")
    _finite(args.perturbation, "--perturbation")
    _writable(args.plot, "--plot")
    if args.plot:
        _pyplot()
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
    from liescrew.api.robot import Robot

    try:
        from liescrew.tools import symbolic
    except ImportError as e:
        print(f"liescrew symbolic: {e}", file=sys.stderr)
        return 2
    _writable(args.python, "--python")
    try:
        robot = Robot.from_urdf(args.urdf, floating=args.floating)
        names = tuple(x.strip() for x in args.symbols.split(",") if x.strip()) if args.symbols else ()
        if names == ("all",):
            names = symbolic.SYMBOLS
        simplify = False if args.cse else None  # None: simplified for fixed-base robots of up to 4 joints
        dyn = symbolic.dynamics(robot, symbols=names, simplify=simplify, exact=not args.fast)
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


def _identify(args: argparse.Namespace) -> int:
    from liescrew.cli import identify as identify_cli

    return identify_cli.command(args)



def _sweep(args: argparse.Namespace) -> int:

    import numpy as np

    from liescrew.tools.sweep import SweepError, sweep

    def split(text: str | None) -> tuple[str, ...]:
        return tuple(x.strip() for x in (text or "").split(",") if x.strip())

    _usage(checks.count, args.samples, "--samples", what="states")
    _usage(checks.count, args.chunk, "--chunk", what="states")
    _usage(checks.seed, args.seed, "--seed")
    try:
        robot = _robot(args, floating=args.floating)
        if args.out is None and not args.reduce:
            raise SweepError("nothing to keep: give --out DATA.zarr for the arrays, --reduce for envelopes, or both")
        res = sweep(robot, args.samples, terms=split(args.terms), chunk=args.chunk, out=args.out,
                    scheduler=args.scheduler, seed=args.seed, reduce=split(args.reduce),
                    ranges=_sweep_ranges(args.range), progress=not (args.quiet or args.json))
    except (FileNotFoundError, URDFError, ValueError, ConnectionError, ImportError) as e:
        print(f"liescrew sweep: {e}", file=sys.stderr)
        return 2
    red = res.reductions
    if args.json:
        print(_json({"robot": robot.name, "floating": robot.floating, "q_names": res.attrs["q_names"],
                     "coordinate_names": res.attrs["coordinate_names"],
                     "samples": args.samples, "chunks": res.chunks, "computed": res.computed,
                     "skipped": res.skipped, "seconds": res.seconds, "out": res.store,
                     "reductions": {k: dict(v) for k, v in red.items()}}))
        return 0
    rate = args.samples * res.computed / max(res.chunks, 1) / max(res.seconds, 1e-9)
    print(f"{robot.name}{', floating base' if robot.floating else ''}: {args.samples} states, terms "
          f"{', '.join(res.attrs['liescrew_sweep']['terms'])}, {res.chunks} chunks of {args.chunk} ({res.computed} "
          f"computed, {res.skipped} already in the store) in {res.seconds:.2f} s ({rate:.3g} states/s)")
    if robot.floating:
        print(f"q: {', '.join(res.attrs['q_names'][:7])}, then the {robot.dof} joints; q̇, q̈, τ: "
              f"{', '.join(res.attrs['coordinate_names'][:6])} (the base's body twist; for τ its wrench m, f), "
              "then the joints")
    if res.store:
        print(f"wrote {res.store}: " + ", ".join(f"{k}{tuple(v.shape)}" for k, v in res.items()))
    names = res.attrs["coordinate_names"]
    width = max(12, max(len(n) for n in names) + 2)
    base = 6 if robot.floating else 0
    if "max_abs_tau" in red:
        m = red["max_abs_tau"]
        print("\nmax |τ| per joint (effort limit from the URDF) and the state where it occurs (index):" if not base
              else "\nmax |τ| per coordinate (effort limit from the URDF; the base's rows: the wrench (m, f) on the "
              "free base, base axes, that its drawn acceleration needs and no motor gives) and the state where it "
              "occurs (index):")
        for j, n in enumerate(names):
            lim = f"limit {robot.effort_limit[j - base]:.4g}" if j >= base else "free base"
            print(f"  {n:<{width}} {m['value'][j]:>11.5g}  ({lim})  at #{m['index'][j]}: "
                  f"q = {np.round(m['q'][j], 4).tolist()}")
    if "quantiles" in red:
        qs = red["quantiles"]
        print(f"\nquantiles of τ per {'coordinate' if base else 'joint'} "
              f"(relative accuracy {qs['relative_accuracy']:g}):")
        print(f"  {'':<{width}}" + "".join(f"{f'{x:g}':>11}" for x in qs["levels"]))
        for j, n in enumerate(names):
            print(f"  {n:<{width}}" + "".join(f"{x:>11.4g}" for x in qs["tau"][:, j]))
    if "cond_M" in red:
        c = red["cond_M"]
        print(f"\nworst condition number of M: {c['value']:.6g} at #{c['index']}: q = {np.round(c['q'], 4).tolist()}")
    for name, r in red.items():
        if r.get("skipped"):
            print(f"{name}: {r['skipped']} state(s) with a non-finite {'M' if name == 'cond_M' else 'τ'} skipped")
    return 0


def _sweep_ranges(items: list[str] | None) -> dict | None:
    """``--range NAME=A`` (``[-A, A]``) or ``NAME=LOW:HIGH``, each side one number or comma-separated values per
    coordinate (``q=-1,-1,-1:1,1,1``); NAME one of ``q, qd, qdd, tau, base_position``."""
    if not items:
        return None
    out: dict = {}
    for item in items:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not value.strip():
            raise UsageError(f"--range {item!r}: expected NAME=A or NAME=LOW:HIGH (NAME one of q, qd, qdd, tau, "
                             "base_position)")

        def side(text: str, what: str):
            xs = [_number(x, what) for x in text.split(",") if x.strip()]
            if not xs:
                raise UsageError(f"{what}: no number in {text!r}")
            return xs[0] if len(xs) == 1 else xs

        what = f"--range {name}"
        if ":" in value:
            lo, hi = value.split(":", 1)
            out[name] = (side(lo, what), side(hi, what))
        else:
            out[name] = side(value, what)
    return out


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line naming the argument (and where to find help), exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


_EXAMPLES = {
    "validate": "liescrew validate robots/3r.urdf --samples 20\n  liescrew validate --all --json > report.json",
    "info": "liescrew info robots/3r.urdf",
    "dynamics": "liescrew dynamics robots/3r.urdf --q 0.3,-0.5,0.8 --qd 0.5,-1,2\n"
                "  liescrew dynamics robots/3r.urdf --q joint2=-30 --deg --tau 0,0,0 --json",
    "simulate": "liescrew simulate robots/double_pendulum.urdf --t 2 --dt 1e-3 --q0 0.5,-0.3 --plot run.png",
    "dzhanibekov": "liescrew dzhanibekov --t 30 --spin 5 --plot flip.png",
    "symbolic": "liescrew symbolic robots/3r.urdf --latex\n  liescrew symbolic robots/3r.urdf --python three_r.py",
    "compile": "liescrew compile robots/3r.urdf\n  liescrew compile robots/3r.urdf --python arm3r.py",
    "identify": "liescrew identify robots/3r.urdf --simulate --noise 0.01\n  liescrew identify robots/3r.urdf data.csv "
                "--write-urdf identified.urdf",
    "sweep": "liescrew sweep robots/3r.urdf --samples 100000 --terms ID,M --out data.zarr --reduce max_abs_tau,cond_M",
}
_UNITS = ("units: SI — angles in rad (degrees with --deg where offered), lengths in m, velocities in rad/s or "
          "m/s, accelerations in rad/s² or m/s², torques in N·m (forces in N), time in s.")


def build_parser() -> argparse.ArgumentParser:
    from liescrew._version import __version__

    parser = _Parser(
        prog="liescrew",
        description="Rigid-body dynamics in screw theory, checked against Pinocchio.",
        epilog="example: liescrew validate robots/3r.urdf; liescrew <COMMAND> --help for each command.",
    )
    parser.add_argument("--version", action="version", version=f"liescrew {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add = sub.add_parser

    def add_parser(name, **kw):
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        kw["epilog"] = f"example:\n  {_EXAMPLES[name]}\n\n{_UNITS}"
        return _add(name, **kw)

    sub.add_parser = add_parser
    p = sub.add_parser(
        "validate",
        help="compare M, C, N, K, P, inverse and forward dynamics with Pinocchio",
        description="For each robot, the worst relative error of each term against Pinocchio over random "
        "states, for the recursive (default) and the Lagrangian methods, and a verdict. Exits 1 if any "
        "term is off. With no URDF: the 3R arm, UR5, Kinova and the double pendulum.",
    )
    p.add_argument("urdf", nargs="*", help="URDF files or robot names (default: the standard robots)")
    p.add_argument("--all", action="store_true", help="every URDF of example-robot-data (recursive methods; "
                   "robots that cannot be handled are listed with the reason)")
    p.add_argument("--lagrange", action="store_true", help="with --all: also the Lagrangian path")
    p.add_argument("--json", action="store_true", help="print a JSON list (name, urdf, dof, errors, passed, reason)")
    p.add_argument("--markdown", metavar="FILE", help="also write a Markdown report")
    p.add_argument("--samples", type=int, default=20, help="random states per robot (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", type=float, default=V.TOLERANCE, help="relative tolerance (default 1e-9)")
    p.add_argument("--backend", choices=BACKENDS, default="compiled",
                   help="what runs the recursive terms (default compiled: generated code, no numba compile wait)")
    p.add_argument("--floating", action="store_true", help="load the root link as a free body and compare with "
                   "Pinocchio's JointModelFreeFlyer")
    p.add_argument("--lagrange-max-dof", type=int, default=V.LAGRANGE_MAX_DOF, metavar="N",
                   help=f"skip the Lagrangian C (O(n³) memory) and the terms built on it above N dof, with a note "
                   f"(default {V.LAGRANGE_MAX_DOF}; 0: no limit)")
    _robot_options(p, "validate")
    p.set_defaults(func=_validate)

    p = sub.add_parser("info", help="a URDF's joints, links, masses and dof",
                       description="Lists the joints (name, type, axis, parent, child, limits, damping, friction), "
                       "the links (mass, centre of mass, inertia), the total mass and the dof.")
    p.add_argument("urdf", help=URDF_HELP)
    p.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    _robot_options(p, "info")
    p.set_defaults(func=_info)

    p = sub.add_parser("compile", help="generate (and with numba compile) a robot's kernels ahead of time",
                       description="Generates the straight-line code of RNEA, N, CRBA, C and ABA for a URDF into "
                       "the cache ($LIESCREW_CACHE_DIR, default ~/.cache/liescrew) and, with the numba backend, "
                       "compiles it, so that the first call does not wait. --python writes one standalone module "
                       "instead (NumPy and math only). Example: liescrew compile robots/3r.urdf --python arm.py")
    p.add_argument("urdf", help=URDF_HELP)
    p.add_argument("--backend", choices=[b for b in BACKENDS if b != "generic"], help="default: numba where installed")
    p.add_argument("--python", metavar="OUT.py", help="write a standalone module instead")
    p.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    p.add_argument("--mimic", action="store_true", help="<mimic> joints follow their joint (fewer coordinates)")
    _robot_options(p, "compile")
    p.set_defaults(func=_compile)

    p = sub.add_parser("dynamics", help="M, C, N and τ (or q̈ for a given τ) at one state",
                       description="Prints M, C, N and τ = M q̈ + C q̇ + N at a state (or q̈ for a given τ) as "
                       "tables labelled by joint, or JSON. Values: 'a,b,c' in joint order or 'joint=value,…' "
                       "(the rest zero).")
    p.add_argument("urdf", help=URDF_HELP)
    p.add_argument("--q", help="joint positions")
    p.add_argument("--qd", help="joint velocities (default zero)")
    p.add_argument("--qdd", help="joint accelerations, for τ (default zero)")
    p.add_argument("--tau", help="joint torques: print q̈ instead")
    p.add_argument("--deg", action="store_true", help="angles (and their rates) in degrees")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    p.add_argument("--base-pose", help="with --floating: x,y,z,qw,qx,qy,qz (default 0,0,0,1,0,0,0)")
    p.add_argument("--base-twist", help="with --floating: the base's body twist ωx,ωy,ωz,vx,vy,vz (default 0)")
    p.add_argument("--base-acc", help="with --floating: the base twist's rate, for τ (default 0)")
    p.add_argument("--base-wrench", help="with --floating and --tau: the wrench on the base, mx,my,mz,fx,fy,fz in "
                   "base axes (default 0)")
    p.add_argument("--link", help="also print this link's velocity, classical acceleration, Jacobian and "
                   "operational-space inertia Λ")
    p.add_argument("--frame", choices=("world", "local", "local_world_aligned"),
                   help="with --link: the frame of the twists (default local_world_aligned: the link origin, world axes)")
    p.add_argument("--damping", type=float, help="with --link: Λ = (J M⁻¹ Jᵀ + damping·1)⁻¹ (default 0)")
    _robot_options(p, "dynamics")
    p.set_defaults(func=_dynamics)

    p = sub.add_parser("simulate", help="integrate a robot's free motion (optionally with friction) and check energy",
                       description="Integrates M q̈ + C q̇ + N = τ_f from (q0, q̇0) with no actuation, prints the "
                       "energy balance and the final state, and can plot joints and energies.")
    p.add_argument("urdf", help=URDF_HELP)
    p.add_argument("--t", type=float, default=5.0, help="duration in seconds (default 5)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (default 1e-3)")
    p.add_argument("--method", choices=("rk4", "symplectic_euler"), default="rk4")
    p.add_argument("--q0", help="initial q: 'a,b,c' in joint order or 'joint=value,…' (default zero)")
    p.add_argument("--qd0", help="initial q̇, same forms (default zero)")
    p.add_argument("--deg", action="store_true", help="angles in degrees (prismatic joints stay in metres)")
    p.add_argument("--friction", action="store_true", help="apply the URDF's damping and Coulomb friction")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure (needs matplotlib)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    p.add_argument("--base-pose", help="with --floating: x,y,z,qw,qx,qy,qz (default 0,0,0,1,0,0,0)")
    p.add_argument("--base-twist", help="with --floating: the base's body twist ωx,ωy,ωz,vx,vy,vz (default 0)")
    p.add_argument("--gravity", help="gx,gy,gz (default 0,0,-9.81); 0,0,0 for free flight")
    p.add_argument("--contact", action="append", metavar="LINK[:point|frame]",
                   help="hold LINK where it is at q0: a point contact (default) or a weld (frame); repeatable")
    p.add_argument("--limits", choices=("warn", "clamp", "error", "ignore"), default="warn",
                   help="a joint leaving its URDF limits: warn once per joint (default), clamp, error, or ignore")
    p.add_argument("--yes", action="store_true", help=f"run even more than {MAX_STEPS:.0e} steps")
    _robot_options(p, "simulate")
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
    p.add_argument("--yes", action="store_true", help=f"run even more than {MAX_STEPS:.0e} steps")
    p.set_defaults(func=_dzhanibekov)

    p = sub.add_parser("symbolic", help="M, C, N in closed form (SymPy), as text, LaTeX or a NumPy module",
                       description="Runs the robot's own kernels (CRBA, the Coriolis recursion, N) on SymPy symbols "
                       "and prints M(q), C(q, q̇), N(q) (entries of M's upper triangle, C, N; unsimplified, the common "
                       "subexpressions first), as LaTeX, or writes a standalone NumPy module.")
    p.add_argument("urdf", help=URDF_HELP)
    out = p.add_mutually_exclusive_group()
    out.add_argument("--latex", action="store_true", help="print LaTeX")
    out.add_argument("--python", metavar="OUT.py", help="write a standalone module (NumPy only)")
    p.add_argument("--symbols", help="parameters kept as symbols: any of mass,com,inertia,lengths,gravity, or all; "
                   "or parameters (each body's ten inertial parameters) with lengths,gravity")
    p.add_argument("--fast", action="store_true", help="with simplification: use the numbers from the start "
                   "(coefficients exact up to rounding)")
    p.add_argument("--cse", action="store_true", help="no simplification (the default above 4 joints): the "
                   "common subexpressions of the traced kernels, then the entries")
    p.add_argument("--floating", action="store_true", help="the root link is a free body (implies --cse)")
    _robot_options(p, "symbolic")
    p.set_defaults(func=_symbolic)

    p = sub.add_parser("identify", help="identify inertial (and friction) parameters from measured torques",
                       description="Finds the base parameters (the identifiable combinations of the inertial "
                       "parameters), fits them to measured data by least squares (standard errors, torque "
                       "prediction error) and reports whether every body is physically consistent. DATA.csv: a "
                       "header row and columns q_<joint>, tau_<joint> for every joint, optionally qd_<joint>, "
                       "qdd_<joint> and t (seconds); missing qd/qdd are filtered from q and t (Savitzky–Golay). "
                       "--simulate makes its own data from the URDF and reports the error against the truth.")
    p.add_argument("urdf", help=URDF_HELP + "; the prior: what the data cannot determine keeps its values")
    p.add_argument("data", nargs="?", help="CSV of measurements")
    p.add_argument("--simulate", action="store_true", help="self-check: Fourier-series excitation, noisy torques")
    p.add_argument("--noise", type=float, default=0.01, help="with --simulate: torque noise as a fraction of each "
                   "joint's RMS torque (default 0.01)")
    p.add_argument("--duration", type=float, default=20.0, help="with --simulate: seconds (default 20)")
    p.add_argument("--rate", type=float, default=100.0, help="with --simulate: samples per second (default 100)")
    p.add_argument("--seed", type=int, default=0, help="with --simulate: random seed (default 0)")
    p.add_argument("--write-csv", metavar="OUT.csv", help="with --simulate: write the data")
    p.add_argument("--friction", action="store_true", help="also viscous and Coulomb friction per joint")
    p.add_argument("--physical", action="store_true", help="keep every body physically consistent (log-Cholesky)")
    p.add_argument("--write-urdf", metavar="OUT.urdf", help="write the URDF with the identified parameters")
    p.add_argument("--plot", metavar="FIG.png", help="measured vs predicted torque per joint (needs matplotlib)")
    p.add_argument("--window", type=int, default=11, help="Savitzky–Golay window in samples, odd (default 11)")
    p.add_argument("--order", type=int, default=3, help="Savitzky–Golay polynomial order (default 3)")
    _robot_options(p, "identify")
    p.set_defaults(func=_identify)

    p = sub.add_parser("sweep", help="terms over millions of states on Dask: a Zarr dataset, torque envelopes",
                       description="Draws states uniformly within the joint limits (chunk k from a seed derived from "
                       "(seed, k)), evaluates the terms on Dask (this machine, or a cluster given its address) and "
                       "writes them to a Zarr store (resumed if interrupted) and/or reduces them: per-joint max |τ| "
                       "and quantiles, worst cond(M), each with the state where it occurs.")
    p.add_argument("urdf", help=URDF_HELP)
    p.add_argument("--samples", type=int, required=True, help="number of states")
    p.add_argument("--floating", action="store_true", help="the root link is a free body (floating base): q gets "
                   "7 + n columns (position within ±1 m, uniform orientation), q̇, q̈, τ 6 + n (base twist first)")
    p.add_argument("--terms", default="ID", help="comma-separated, any of M,C,N,ID,FD,K,P (default ID)")
    p.add_argument("--out", metavar="DATA.zarr", help="Zarr store to write (resumed if it holds the same sweep)")
    p.add_argument("--reduce", help="comma-separated, any of max_abs_tau,quantiles,cond_M")
    p.add_argument("--chunk", type=int, default=10_000, help="states per task (default 10000)")
    p.add_argument("--scheduler", help="address of a Dask scheduler (tcp://host:8786), or threads / processes "
                   "(default: this machine)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--range", action="append", metavar="NAME=A|LOW:HIGH",
                   help="the range a state is drawn in (repeatable): NAME one of q, qd, qdd, tau, base_position "
                   "(--floating); A for [-A, A] or LOW:HIGH, each one number or comma-separated values per "
                   "coordinate; e.g. --range base_position=-2:2 --range qd=0.5")
    p.add_argument("--json", action="store_true", help="print the summary and reductions as JSON (strict: a "
                   "non-finite number is null, with a note)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _robot_options(p, "sweep")
    p.set_defaults(func=_sweep)
    return parser


def _negative_values(argv: list[str]) -> list[str]:
    """``--q -0.3,0.5`` → ``--q=-0.3,0.5``: argparse would take a value starting with ``-`` for an option."""
    import re

    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok in _VECTOR_OPTIONS and i + 1 < len(argv) and re.match(r"^-(\.?\d|inf|nan)", argv[i + 1], re.I):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _show_notices() -> None:
    """The library's notices (logger ``liescrew``, INFO and above) on stderr, one line each: the library
    itself never prints."""
    import logging

    logger = logging.getLogger("liescrew")
    if not any(getattr(h, "_liescrew_cli", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("liescrew: %(message)s"))
        handler._liescrew_cli = True
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


def _call(args: argparse.Namespace) -> int:
    """Runs a command with the shared robot options applied to every load: a robot name resolved to its URDF,
    ``--backend`` as ``$LIESCREW_BACKEND`` for the call, ``--strict`` turning a URDFWarning into an error, and
    every warning shown as one line ``liescrew COMMAND: warning: …`` (never Python's ``file.py:174:`` form)."""
    import os
    import warnings

    urdf = getattr(args, "urdf", None)
    if isinstance(urdf, str):
        args.urdf = _urdf_path(urdf)
    elif isinstance(urdf, list):
        args.urdf = [_urdf_path(u) for u in urdf]

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"liescrew {args.command}: warning: {str(message).splitlines()[0] if str(message) else category.__name__}",
              file=sys.stderr)

    before = os.environ.get("LIESCREW_BACKEND")
    backend = getattr(args, "backend", None) if args.command != "validate" else None
    try:
        if backend:
            os.environ["LIESCREW_BACKEND"] = backend
        with warnings.catch_warnings():
            warnings.showwarning = show
            if getattr(args, "strict", False):
                warnings.simplefilter("error", URDFWarning)
            return args.func(args)
    finally:
        if backend:
            if before is None:
                os.environ.pop("LIESCREW_BACKEND", None)
            else:
                os.environ["LIESCREW_BACKEND"] = before


def main(argv: list[str] | None = None) -> int:
    """The ``liescrew`` command. Exit status: 0 done, 1 a check failed (or an internal error, in one line), 3
    ``validate`` could not run a comparison (ERROR: memory, the cache, …, not a verdict on the dynamics), 2 a
    user error (one line naming the argument or the file). Never a traceback (``LIESCREW_DEBUG=1`` shows it)."""
    import os

    parser = build_parser()
    args = parser.parse_args(_negative_values(list(sys.argv[1:] if argv is None else argv)))
    _show_notices()
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    import numpy as np

    try:
        return _call(args)
    except UsageError as e:
        print(f"liescrew {args.command}: {e}", file=sys.stderr)
        return 2
    except URDFWarning as e:  # --strict: the URDF's warning is an error
        print(f"liescrew {args.command}: {e} (--strict)", file=sys.stderr)
        return 2
    except (FileNotFoundError, URDFError, ValueError, TypeError, np.linalg.LinAlgError) as e:
        if os.environ.get("LIESCREW_DEBUG"):
            raise
        print(f"liescrew {args.command}: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `liescrew info robot.urdf | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"\nliescrew {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:  # never a verdict, never "internal error": the arguments asked for too much
        print(f"liescrew {args.command}: out of memory: the arguments ask for more memory than this machine has "
              "(use fewer samples, states or steps)", file=sys.stderr)
        return 2
    except OSError as e:  # a file that could not be written after all
        print(f"liescrew {args.command}: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # a bug: one line that says so, never a traceback
        if os.environ.get("LIESCREW_DEBUG"):
            raise
        print(f"liescrew {args.command}: internal error ({type(e).__name__}: {e}); please report it "
              "(LIESCREW_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
