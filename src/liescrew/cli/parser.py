"""The ``liescrew`` argument parser: one subcommand per module of :mod:`liescrew.cli` (its ``HELP`` line, its
docstring as the description, its ``add_options`` with the shared groups of :mod:`liescrew.cli.options`), an
example and the units in every ``--help``, usage errors in one line."""

from __future__ import annotations

import argparse
import re

from liescrew.cli import cache, dynamics, dzhanibekov, identify, info, simulate, sweep, symbolic, validate
from liescrew.cli import compile as compile_command
from liescrew.cli.options import VECTOR_OPTIONS

# in the order `liescrew --help` lists them
COMMANDS = (validate, info, compile_command, cache, dynamics, simulate, dzhanibekov, symbolic, identify, sweep)

EXAMPLES = {
    "validate": "liescrew validate robots/3r.urdf --samples 20\n  liescrew validate --all --json > report.json",
    "info": "liescrew info robots/3r.urdf\n  liescrew info panda --strict",
    "dynamics": "liescrew dynamics robots/3r.urdf --q 0.3,-0.5,0.8 --qd 0.5,-1,2\n"
    "  liescrew dynamics robots/3r.urdf --q joint2=-30 --deg --tau 0,0,0 --json",
    "simulate": "liescrew simulate robots/double_pendulum.urdf --t 2 --dt 1e-3 --q0 0.5,-0.3 --plot run.png",
    "dzhanibekov": "liescrew dzhanibekov --t 30 --spin 5 --plot flip.png",
    "symbolic": "liescrew symbolic robots/3r.urdf --latex\n  liescrew symbolic robots/3r.urdf --python three_r.py",
    "compile": "liescrew compile robots/3r.urdf\n  liescrew compile robots/3r.urdf --python arm3r.py",
    "cache": "liescrew cache robots/3r.urdf\n  liescrew cache robots/3r.urdf --clear",
    "identify": "liescrew identify robots/3r.urdf --simulate --noise 0.01\n  liescrew identify robots/3r.urdf data.csv "
    "--write-urdf identified.urdf",
    "sweep": "liescrew sweep robots/3r.urdf --samples 100000 --terms ID,M --out data.zarr --reduce max_abs_tau,cond_M\n"
    "  liescrew sweep solo12 --floating --samples 10000 --reduce max_abs_tau --range base_position=-2:2",
}
UNITS = (
    "units: SI — angles in rad (degrees with --deg where offered), lengths in m, velocities in rad/s or "
    "m/s, accelerations in rad/s² or m/s², torques in N·m (forces in N), time in s."
)


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line naming the argument (and where to find help), exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from liescrew._version import __version__

    parser = Parser(
        prog="liescrew",
        description="Rigid-body dynamics in screw theory, checked against Pinocchio.",
        epilog="example: liescrew validate robots/3r.urdf; liescrew <COMMAND> --help for each command.",
    )
    parser.add_argument("--version", action="version", version=f"liescrew {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    _add = sub.add_parser

    def add_parser(name, **kw):
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        kw["epilog"] = f"example:\n  {EXAMPLES[name]}\n\n{UNITS}"
        return _add(name, **kw)

    sub.add_parser = add_parser  # type: ignore[method-assign]
    for module in COMMANDS:  # each command's module: its one-line HELP, its docstring the description, its options
        name = module.__name__.rpartition(".")[2]
        module.add_options(sub.add_parser(name, help=module.HELP, description=(module.__doc__ or "").strip()))
    return parser


def negative_values(argv: list[str]) -> list[str]:
    """``--q -0.3,0.5`` → ``--q=-0.3,0.5``: argparse would take a value starting with ``-`` for an option."""
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok in VECTOR_OPTIONS and i + 1 < len(argv) and re.match(r"^-(\.?\d|inf|nan)", argv[i + 1], re.I):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out
