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

# each command's `--help` example, run as shown (robots by name: they work from any folder) by
# tests/test_examples_run.py
EXAMPLES = {
    "validate": "liescrew validate 3r --samples 20\n  liescrew validate ur5 panda --json > report.json",
    "info": "liescrew info 3r\n  liescrew info panda --strict",
    "dynamics": "liescrew dynamics 3r --q 0.3,-0.5,0.8 --qd 0.5,-1,2\n"
    "  liescrew dynamics 3r --q joint2=-30 --deg --tau 0,0,0 --json",
    "simulate": "liescrew simulate 3r --t 2 --dt 1e-3 --q0 joint2=0.5,joint3=-0.3 --plot run.png",
    "dzhanibekov": "liescrew dzhanibekov --t 30 --spin 5 --plot flip.png",
    "symbolic": "liescrew symbolic 3r --latex\n  liescrew symbolic 3r --python three_r.py",
    "compile": "liescrew compile 3r\n  liescrew compile 3r --python arm3r.py",
    "cache": "liescrew cache 3r\n  liescrew cache 3r --clear",
    "identify": "liescrew identify 3r --simulate --noise 0.01 --write-csv data.csv\n"
    "  liescrew identify 3r data.csv --physical --write-urdf identified.urdf",
    "sweep": "liescrew sweep 3r --samples 100000 --terms ID,M --out data.zarr --reduce max_abs_tau,cond_M\n"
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
        epilog="example: liescrew validate 3r; liescrew <COMMAND> --help for each command.",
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
