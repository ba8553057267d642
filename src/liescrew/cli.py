"""``liescrew`` command line: ``liescrew validate [URDF ...]`` (also ``python -m liescrew``)."""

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
