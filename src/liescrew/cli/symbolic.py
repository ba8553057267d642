"""Runs the robot's own kernels (CRBA, the Coriolis recursion, N) on SymPy symbols and prints M(q), C(q, q̇), N(q)
(entries of M's upper triangle, C, N; unsimplified, the common subexpressions first), as LaTeX, or writes a
standalone NumPy module. Work that would take minutes (a large robot, or simplifying a 6-joint arm) is refused
with what to do instead (--cse, --fast, --force); long work shows its progress."""

from __future__ import annotations

import argparse

from liescrew.cli import options as O
from liescrew.errors import URDFError

HELP = "M, C, N in closed form (SymPy), as text, LaTeX or a NumPy module"


def add_options(p) -> None:
    """The options of ``liescrew symbolic`` (its description: this module's docstring)."""
    O.urdf_argument(p)
    out = p.add_mutually_exclusive_group()
    out.add_argument("--latex", action="store_true", help="print LaTeX")
    out.add_argument("--python", metavar="OUT.py", help="write a standalone module (NumPy only)")
    p.add_argument(
        "--symbols",
        help="parameters kept as symbols: any of mass,com,inertia,lengths,gravity, or all; "
        "or parameters (each body's ten inertial parameters and each rotor's Ia_j) with lengths,gravity",
    )
    p.add_argument(
        "--fast",
        action="store_true",
        help="with simplification: use the numbers from the start (coefficients exact up to rounding)",
    )
    p.add_argument(
        "--cse",
        action="store_true",
        help="no simplification (the default above 4 joints): the "
        "common subexpressions of the traced kernels, then the entries",
    )
    p.add_argument("--floating", action="store_true", help="the root link is a free body (implies --cse)")
    p.add_argument(
        "--force",
        action="store_true",
        help="go ahead with work estimated to take minutes (a traced program above max_ops nodes, a "
        "simplification past max_terms), which is otherwise refused; its progress is shown either way",
    )
    O.robot_options(p, "symbolic")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    try:
        from liescrew.tools import symbolic
    except ImportError as e:
        return O.fail("symbolic", e)
    O.writable(args.python, "--python")
    try:
        robot = O.robot(args, floating=args.floating)
        names = tuple(x.strip() for x in args.symbols.split(",") if x.strip()) if args.symbols else ()
        if names == ("all",):
            names = symbolic.SYMBOLS
        simplify = False if args.cse else None  # None: simplified for fixed-base robots of up to 4 joints
        bounds = dict(max_ops=None, max_terms=None) if args.force else {}
        dyn = symbolic.dynamics(robot, symbols=names, simplify=simplify, exact=not args.fast, **bounds)
    except (FileNotFoundError, URDFError, ValueError) as e:
        return O.fail("symbolic", e)
    if args.python:
        with open(args.python, "w") as f:
            f.write(symbolic.python_module(dyn))
        print(
            f"wrote {args.python}: mass_matrix(q), coriolis_matrix(q, qd), gravity_vector(q) for {robot.name!r} "
            f"(joints {', '.join(robot.joint_names)}), derived in {dyn.seconds:.2f} s"
        )
    elif args.latex:
        print(symbolic.to_latex(dyn))
    else:
        print(symbolic.to_text(dyn))
        print(f"# derived in {dyn.seconds:.2f} s")
    return 0
