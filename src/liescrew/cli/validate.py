"""For each robot, the worst relative error of each term against Pinocchio over random states, for the recursive
(default) and the Lagrangian methods, and a verdict. Exits 1 if any term is off. With no URDF: the 3R arm, UR5,
Kinova and the double pendulum."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from liescrew.cli import options as O
from liescrew.cli.output import num, to_json
from liescrew.codegen.compiled import BACKENDS
from liescrew.multibody import checks
from liescrew.multibody import robots as robot_files
from liescrew.tools import validate as V

_ABBREV = {"tau": "τ (rnea)", "qdd": "q̈ (aba)", "qdd_residual": "residual"}


HELP = "compare M, C, N, K, P, inverse and forward dynamics with Pinocchio"


def add_options(p) -> None:
    """The options of ``liescrew validate`` (its description: this module's docstring)."""
    O.urdf_argument(p, "URDF files or robot names (default: the standard robots)", nargs="*")
    p.add_argument(
        "--all",
        action="store_true",
        help="every URDF of example-robot-data (recursive methods; "
        "robots that cannot be handled are listed with the reason)",
    )
    p.add_argument("--lagrange", action="store_true", help="with --all: also the Lagrangian path")
    O.json_option(p, "print a JSON list (name, urdf, dof, errors, passed, reason)")
    p.add_argument("--markdown", metavar="FILE", help="also write a Markdown report")
    p.add_argument("--samples", type=int, default=20, help="random states per robot (default 20)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", type=float, default=V.TOLERANCE, help="relative tolerance (default 1e-9)")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="compiled",
        help="what runs the recursive terms (default compiled: generated code, no numba compile wait)",
    )
    p.add_argument(
        "--floating",
        action="store_true",
        help="load the root link as a free body and compare with Pinocchio's JointModelFreeFlyer",
    )
    p.add_argument(
        "--lagrange-max-dof",
        type=int,
        default=V.LAGRANGE_MAX_DOF,
        metavar="N",
        help=f"skip the Lagrangian C (O(n³) memory) and the terms built on it above N dof, with a note "
        f"(default {V.LAGRANGE_MAX_DOF}; 0: no limit)",
    )
    O.robot_options(p, "validate")
    p.set_defaults(func=command)


def _targets(args: argparse.Namespace) -> list[tuple[str, Path]]:
    if args.all:
        return [(name, path) for name, path in robot_files.example_robots().items()]
    if args.urdf:
        return [(Path(p).stem, Path(O.urdf_path(p))) for p in args.urdf]
    return [(label, robot_files.find(name)) for label, name in robot_files.STANDARD]


def command(args: argparse.Namespace) -> int:
    from liescrew.tools.simulate import _Progress

    O.usage(checks.count, args.samples, "--samples", what="states")
    O.usage(
        checks.memory,
        args.samples * V.MIN_STATE_BYTES,
        "--samples",
        f"{args.samples} states (at least {V.MIN_STATE_BYTES} bytes each)",
    )
    O.usage(checks.seed, args.seed, "--seed")
    O.usage(checks.tolerance, args.tolerance, "--tolerance")
    O.usage(checks.count, args.lagrange_max_dof, "--lagrange-max-dof", minimum=0)
    O.writable(args.markdown, "--markdown")
    try:
        V.import_pinocchio()
        targets = _targets(args)
    except (V.PinocchioMissing, FileNotFoundError) as e:
        print(f"liescrew validate: {e}", file=sys.stderr)
        return 2
    methods = ("recursive", "lagrange") if (args.lagrange or not args.all) else ("recursive",)
    quiet = args.json
    if not quiet:
        print(
            f"liescrew vs Pinocchio: worst relative error max|ours − pin| / max(1, max|pin|) over {args.samples} "
            f"random states (tolerance {args.tolerance:g}), methods: {', '.join(methods)}"
            + (", floating base (Pinocchio's JointModelFreeFlyer)" if args.floating else "")
        )
    bar = _Progress(len(targets), args.all and not quiet, "validating")
    reports = []
    for k, (label, path) in enumerate(targets):
        rep = V.check(
            label,
            path,
            samples=args.samples,
            seed=args.seed,
            tolerance=args.tolerance,
            methods=methods,
            backend=args.backend,
            floating=args.floating,
            lagrange_max_dof=args.lagrange_max_dof,
        )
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
        print(
            f"\n{label}  ({rep.dof} dof, {Path(path).name})  {'PASS' if rep.passed else 'FAIL'}  [{rep.seconds:.2f} s]"
        )
        for method in methods:
            suffix = "" if method == "recursive" else f":{method}"
            row = [(t, rep.errors[t + suffix]) for t in V.TERMS if t + suffix in rep.errors]
            cells = "  ".join(
                f"{_ABBREV.get(t, t)} {num(e, '.1e')}{'' if e <= rep.tolerance_of(t + suffix) else ' !'}"
                for t, e in row
            )
            print(f"  {method:<9}  {cells}")
        if rep.term_tolerance:
            print(
                "  (q̈ held to n κ(M) ε = "
                + ", ".join(num(v, ".1e") for v in rep.term_tolerance.values())
                + ": M is ill-conditioned; the residual is held to the tolerance)"
            )
        if rep.note:
            print(f"  note: {rep.note}")
        if rep.warnings:
            print(
                f"  the URDF warns {len(rep.warnings)}× (physically impossible inertias used as written, or "
                "incomplete forms read as Pinocchio reads them: docs/urdf.md; --json lists them)"
            )
    failed = [r for r in reports if r.status == "FAIL"]
    errors = [r for r in reports if r.status == "ERROR"]
    skipped = sum(r.status == "NOT CHECKED" for r in reports)
    if args.markdown:
        Path(args.markdown).write_text(V.markdown(reports))
    if quiet:
        print(to_json([r.as_dict() for r in reports]))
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
