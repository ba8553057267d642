"""Generates the straight-line code of RNEA, N, CRBA, C and ABA for a URDF into the cache ($LIESCREW_CACHE_DIR, default
~/.cache/liescrew) and, with the numba backend, compiles it, so that the first call does not wait. --python OUT.py
writes one standalone module instead (NumPy and math only)."""

from __future__ import annotations

import argparse
from pathlib import Path

from liescrew.cli import options as O
from liescrew.codegen.compiled import BACKENDS
from liescrew.errors import URDFError

HELP = "generate (and with numba compile) a robot's kernels ahead of time"


def add_options(p) -> None:
    """The options of ``liescrew compile`` (its description: this module's docstring)."""
    O.urdf_argument(p)
    p.add_argument("--backend", choices=[b for b in BACKENDS if b != "generic"], help="default: numba where installed")
    p.add_argument("--python", metavar="OUT.py", help="write a standalone module instead")
    p.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    p.add_argument("--mimic", action="store_true", help="<mimic> joints follow their joint (fewer coordinates)")
    O.robot_options(p, "compile")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    import time

    from liescrew.codegen import compiled

    try:
        robot = O.robot(args, floating=args.floating, mimic=args.mimic)
    except (FileNotFoundError, URDFError, ValueError) as e:
        return O.fail("compile", e)
    if args.python:
        try:
            Path(args.python).write_text(compiled.standalone_module(robot))
        except (OSError, ValueError) as e:
            return O.fail("compile", e)
        print(
            f"wrote {args.python}: mass_matrix, coriolis_matrix, gravity_vector, inverse_dynamics, "
            f"forward_dynamics of {robot.name} ({robot.dof} dof), NumPy and math only"
        )
        return 0
    names = compiled.kernels_for(robot)
    robot._compiled.told = True  # no "compiled … in N s" notice: each kernel's line says it
    print(
        f"{robot.name}: {robot.dof} dof{', floating base' if robot.floating else ''}, backend {robot.backend!r}, "
        f"{len(names)} kernels",
        flush=True,
    )
    for i, name in enumerate(names, 1):
        # the line is shown before the work (a large kernel takes minutes), finished after it
        print(f"  [{i}/{len(names)}] {name:<16} ", end="", flush=True)
        t0 = time.perf_counter()
        k = None
        if robot.backend != "generic":  # ahead of time: the default numba waits here instead of in the background
            k = robot._compiled.get(robot, name, robot.backend, wait=True)
            if k is None and robot.backend == "numba":
                k = robot._compiled.get(robot, name, "compiled")
            if k is not None and k.how == "python" and k.batch is not None:
                compiled.load_part(robot, name, "rows")  # the batches' module too, made otherwise at the first batch
        dt = time.perf_counter() - t0
        what = "generic kernels (too large to generate)" if k is None else f"{k.ops} operations, {k.how}"
        print(f"{what:<36} {dt:6.2f} s  {'' if k is None or k.path is None else k.path}", flush=True)
    return 0
