"""The option groups the commands share, and how they are read: the robot (a URDF file or a robot name,
``--floating``, ``--backend``, ``--strict``), the state vectors (``--q``, ``--qd``, …, ``--base-pose`` …), the
time steps (``--t``, ``--dt``, ``--yes``) and the output options (``--json``, ``--quiet``, ``--plot``); and
:func:`run`, which applies the robot options to every load of a command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from liescrew.codegen.compiled import BACKENDS  # the one backend table: what --backend accepts everywhere
from liescrew.errors import URDFWarning
from liescrew.multibody import checks
from liescrew.multibody import floating as _floating
from liescrew.multibody import robots as robot_files

if TYPE_CHECKING:
    import numpy

MAX_STEPS = 10_000_000  # simulate/dzhanibekov refuse more time steps than this without --yes
# the options that take a list of numbers: `--q -0.3,0.5` (and `--gravity -9.81,0,0`) is a value, not an option
VECTOR_OPTIONS = (
    "--q",
    "--qd",
    "--qdd",
    "--tau",
    "--q0",
    "--qd0",
    "--base-pose",
    "--base-twist",
    "--base-acc",
    "--base-wrench",
    "--gravity",
)
BASE_NAMES = _floating.BASE_VELOCITY_NAMES
coordinates = _floating.velocity_names  # labels of the velocity coordinates: a floating base's (ω, v) first


class UsageError(ValueError):
    """A user error in the arguments: one line naming the argument, exit status 2."""


# ------------------------------------------------------------------------------------------------- checks
def usage(check, *args, **kw):
    """A :mod:`liescrew.multibody.checks` check whose refusal becomes a :class:`UsageError` (one line, exit status 2)."""
    try:
        return check(*args, **kw)
    except (TypeError, ValueError) as e:
        raise UsageError(str(e)) from None


def writable(path: str | None, what: str) -> None:
    """Checks, before a long run, that ``path`` can be written: its folder exists and is writable."""
    usage(checks.writable, path, what)


def finite(value: float, what: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    return usage(checks.number, value, what, positive=positive, nonnegative=nonnegative)


# ------------------------------------------------------------------------------------------------- the robot
URDF_HELP = "URDF file or robot name (3r, ur5, panda, …: shipped or example-robot-data)"
# the names of `liescrew validate`'s standard set (ur5 → ur5_robot) are robot names too
ALIASES = {label: name for label, name in robot_files.STANDARD if label != name}

# what each command that loads a URDF adds of the shared robot options (--floating only where it reads it); the
# API has no backend for a symbolic derivation, nor strict for a comparison with Pinocchio
ROBOT_OPTIONS = {
    "info": ("floating", "backend", "strict"),
    "dynamics": ("floating", "backend", "strict"),
    "simulate": ("floating", "backend", "strict"),
    "compile": ("backend", "strict"),
    "symbolic": ("strict",),
    "identify": ("backend", "strict"),
    "sweep": ("floating", "backend", "strict"),
    "validate": ("backend",),
    "cache": ("floating",),
}


ROBOT, STATE, TIME, OUTPUT = (
    "robot options",
    "state (in joint order 'a,b,c', or 'joint=value,…' with the rest zero)",
    "time steps",
    "output options",
)


def group(p: argparse.ArgumentParser, title: str):
    """The argument group ``title`` of ``p`` (made on first use): ``--help`` lists the shared options together."""
    for g in p._action_groups:
        if g.title == title:
            return g
    return p.add_argument_group(title)


def urdf_argument(p: argparse.ArgumentParser, help: str = URDF_HELP, nargs: str | None = None) -> None:
    """The positional URDF-or-name argument (before any other positional), first of the robot options."""
    group(p, ROBOT).add_argument("urdf", help=help, **({"nargs": nargs} if nargs else {}))


def robot_options(p: argparse.ArgumentParser, command: str) -> None:
    """The option group every command that loads a URDF shares (see ``ROBOT_OPTIONS``); options the command
    defines itself (with its own help or choices) are kept as they are."""
    have = {o for a in p._actions for o in a.option_strings}
    robot_group = group(p, ROBOT)
    wanted = ROBOT_OPTIONS[command]
    if "floating" in wanted and "--floating" not in have:
        robot_group.add_argument("--floating", action="store_true", help="the root link is a free body (floating base)")
    if "backend" in wanted and "--backend" not in have:
        robot_group.add_argument(
            "--backend",
            choices=BACKENDS,
            help="what runs the terms (default $LIESCREW_BACKEND, else numba where installed, else compiled)",
        )
    if "strict" in wanted and "--strict" not in have:
        robot_group.add_argument(
            "--strict",
            action="store_true",
            help="a physically impossible inertia in the URDF is an error (exit 2) instead of a warning",
        )


def urdf_path(text: str) -> str:
    """A URDF argument: an existing file, else a robot name (``3r``, ``ur5``, ``ur5_robot``, ``panda``, … the
    names :func:`liescrew.multibody.robots.find` knows, and ``validate``'s standard ones). A path (a ``.urdf`` or
    ``.xacro`` name, or one with a folder) that does not exist, or an unknown name, is ``FileNotFoundError``
    (exit status 2 in every command), an unknown name with the closest few names."""
    path = Path(text)
    if path.exists():
        return text
    if path.suffix in (".urdf", ".xacro") or "/" in text or "\\" in text:
        raise FileNotFoundError(f"URDF file not found: {text}")
    try:
        return str(robot_files.find(ALIASES.get(text, text)))
    except FileNotFoundError:
        raise FileNotFoundError(robot_files.unknown(text, also=list(ALIASES), what="URDF file or robot")) from None


def robot(args: argparse.Namespace, **kw):
    """``Robot.from_urdf`` of ``args.urdf`` (a file or a robot name) with the shared options ``--backend`` and
    ``--strict`` where the command has them (``kw``: ``floating=``, ``mimic=``)."""
    from liescrew.api.robot import Robot

    return Robot.from_urdf(
        urdf_path(args.urdf),
        strict=bool(getattr(args, "strict", False)),
        backend=getattr(args, "backend", None) or "",
        **kw,
    )


def run(args: argparse.Namespace) -> int:
    """Runs a command with the shared robot options applied to every load: a robot name resolved to its URDF,
    ``--backend`` as ``$LIESCREW_BACKEND`` for the call, ``--strict`` turning a URDFWarning into an error, and
    every warning shown as one line ``liescrew COMMAND: warning: …`` (never Python's ``file.py:174:`` form)."""
    import os
    import warnings

    from liescrew.cli.output import warn

    urdf = getattr(args, "urdf", None)
    if isinstance(urdf, str):
        args.urdf = urdf_path(urdf)
    elif isinstance(urdf, list):
        args.urdf = [urdf_path(u) for u in urdf]

    def show(message, category, filename, lineno, file=None, line=None):
        warn(args.command, message if str(message).strip() else category.__name__)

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


# ------------------------------------------------------------------------------------------------- the state
def state_options(p: argparse.ArgumentParser, *names: str) -> None:
    """The joint-space vectors (``--q``, ``--qd``, ``--qdd``, ``--tau``, ``--q0``, ``--qd0``: 'a,b,c' in joint
    order or 'joint=value,…'), ``--deg``, and a floating base's ``--base-pose``, ``--base-twist``, ``--base-acc``,
    ``--base-wrench``, in the order given."""
    helps = {
        "q": "joint positions",
        "qd": "joint velocities (default zero)",
        "qdd": "joint accelerations, for τ (default zero)",
        "tau": "joint torques: print q̈ instead",
        "q0": "initial q (default zero)",
        "qd0": "initial q̇ (default zero)",
        "deg": "angles (and their rates) in degrees (prismatic joints stay in metres)",
        "base_pose": "with --floating: x,y,z,qw,qx,qy,qz (default 0,0,0,1,0,0,0)",
        "base_twist": "with --floating: the base's body twist ωx,ωy,ωz,vx,vy,vz (default 0)",
        "base_acc": "with --floating: the base twist's rate, for τ (default 0)",
        "base_wrench": "with --floating and --tau: the wrench on the base, mx,my,mz,fx,fy,fz in base axes (default 0)",
    }
    state = group(p, STATE)
    for name in names:
        flag = "--" + name.replace("_", "-")
        if name == "deg":
            state.add_argument(flag, action="store_true", help=helps[name])
        else:
            state.add_argument(flag, help=helps[name])


def number(text: str, what: str) -> float:
    import math

    try:
        x = float(text)
    except ValueError:
        raise UsageError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(x):
        raise UsageError(f"{what}: {text.strip()!r} is not a finite number")
    return x


def vector(text: str | None, names: tuple[str, ...], what: str) -> numpy.ndarray:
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
            out[names.index(name.strip())] = number(value, f"{what} {name.strip()}")
        return out
    if any("=" in x for x in items):
        raise ValueError(f"{what}: give either {n} values or name=value pairs, not a mix")
    if len(items) != n:
        raise ValueError(f"{what}: expected {n} values (one per joint: {', '.join(names)}), got {len(items)}")
    return np.array([number(x, what) for x in items])


def numbers(text: str | None, n: int, what: str, default):
    """``n`` comma-separated numbers (``default`` when none is given)."""
    import numpy as np

    if not text:
        return np.asarray(default, dtype=float)
    items = [x.strip() for x in text.split(",") if x.strip()]
    if len(items) != n:
        raise ValueError(f"{what}: expected {n} comma-separated values, got {len(items)}")
    return np.array([number(x, what) for x in items])


def with_base(robot, args, q, qd, qdd=None):
    """Prepends a floating robot's base: ``--base-pose x,y,z,qw,qx,qy,qz`` (default the origin, unrotated),
    ``--base-twist ωx,ωy,ωz,vx,vy,vz`` (body twist, default 0) and ``--base-acc`` (its rate, default 0)."""
    import numpy as np

    if not robot.floating:
        for flag in ("base_pose", "base_twist", "base_acc", "base_wrench"):
            if getattr(args, flag, None):
                raise ValueError(f"--{flag.replace('_', '-')} needs --floating (the robot is fixed to the world)")
        return q, qd, qdd
    pose = numbers(args.base_pose, 7, "--base-pose (x,y,z,qw,qx,qy,qz)", [0, 0, 0, 1, 0, 0, 0])
    q = np.concatenate([pose, q])
    qd = np.concatenate([numbers(args.base_twist, 6, "--base-twist (ωx,ωy,ωz,vx,vy,vz)", np.zeros(6)), qd])
    if qdd is not None:
        qdd = np.concatenate([numbers(getattr(args, "base_acc", None), 6, "--base-acc", np.zeros(6)), qdd])
    return q, qd, qdd


def radians(robot, *values):
    """Degrees to radians for angular coordinates (and their rates); prismatic ones stay in metres."""
    import numpy as np

    angular = np.array([t != "prismatic" for t in robot.joint_types], dtype=bool)
    return tuple(np.where(angular, np.radians(x), x) for x in values)


# ------------------------------------------------------------------------------------------------- time steps
def time_options(p: argparse.ArgumentParser, t: float) -> None:
    """``--t`` (default ``t`` seconds), ``--dt`` (default 1e-3); :func:`yes_option` adds ``--yes``."""
    group(p, TIME).add_argument("--t", type=float, default=t, help=f"duration in seconds (default {t:g})")
    group(p, TIME).add_argument("--dt", type=float, default=1e-3, help="time step (default 1e-3)")


def yes_option(p: argparse.ArgumentParser) -> None:
    group(p, TIME).add_argument("--yes", action="store_true", help=f"run even more than {MAX_STEPS:.0e} steps")


def steps(args) -> None:
    """``--t``/``--dt`` checks shared by simulate and dzhanibekov; a run of more than MAX_STEPS needs --yes."""
    finite(args.dt, "--dt", positive=True)
    finite(args.t, "--t", nonnegative=True)
    n = args.t / args.dt
    if n > MAX_STEPS and not args.yes:
        raise UsageError(
            f"--t {args.t:g} with --dt {args.dt:g} is {n:.3g} steps (more than {MAX_STEPS:.0e}); "
            "add --yes to run it anyway"
        )


# ------------------------------------------------------------------------------------------------- output
def plot_option(
    p: argparse.ArgumentParser, metavar: str = "FILE.png", help: str = "write a figure (needs matplotlib)"
) -> None:
    group(p, OUTPUT).add_argument("--plot", metavar=metavar, help=help)


def quiet_option(p: argparse.ArgumentParser) -> None:
    group(p, OUTPUT).add_argument("--quiet", action="store_true", help="no progress bar")


def json_option(p: argparse.ArgumentParser, help: str = "print JSON") -> None:
    group(p, OUTPUT).add_argument("--json", action="store_true", help=help)


def fail(command: str, error: BaseException | str, code: int = 2) -> int:
    """One line ``liescrew COMMAND: …`` on stderr; returns the exit status."""
    print(f"liescrew {command}: {error}", file=sys.stderr)
    return code
