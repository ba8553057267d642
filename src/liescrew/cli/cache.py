"""Shows liescrew's code cache: where it is (LIESCREW_CACHE_DIR), its size, and for a robot what serves each term
on the default backend (numba once its detached build is done, the compiled code until then, the generic kernels
before the compiled code is generated), what the cache holds of each, any numba build that failed (not tried
again) and whether a build is running now. --clear removes the robot's folder (with no robot: every robot's
folder of the cache), so that everything is generated, and numba built, again."""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

from liescrew.cli import options as O
from liescrew.errors import URDFError

HELP = "where the generated code is cached, its size, and what serves a robot's terms"

# a robot's folder in the cache: its name, a dash, the model's 24-digit hash (codegen.compiled.robot_folder)
ROBOT_FOLDER = re.compile(r".+-[0-9a-f]{24}$")


def add_options(p) -> None:
    """The options of ``liescrew cache`` (its description: this module's docstring)."""
    O.urdf_argument(p, help="a URDF file or a robot name (optional: without one, the whole cache)", nargs="?")
    O.robot_options(p, "cache")
    p.add_argument("--clear", action="store_true", help="remove the robot's folder (without a robot: every one)")
    p.set_defaults(func=command)


def size(folder: Path) -> tuple[int, int]:
    """``(files, bytes)`` under ``folder``."""
    files = [f for f in folder.rglob("*") if f.is_file()] if folder.is_dir() else []
    return len(files), sum(f.stat().st_size for f in files)


def human(n: int) -> str:
    for unit in ("bytes", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1000
    return str(n)


def command(args: argparse.Namespace) -> int:
    from liescrew.codegen import _detached, compiled

    root = compiled.cache_dir()
    files, total = size(root)
    folders = sorted(d for d in root.iterdir() if d.is_dir() and ROBOT_FOLDER.match(d.name)) if root.is_dir() else []
    print(f"cache {root} (LIESCREW_CACHE_DIR): {files} files, {human(total)}, {len(folders)} robot folders")
    if args.urdf is None:
        if args.clear:
            return clear(folders, _detached)
        return 0
    try:
        robot = O.robot(args, floating=args.floating)
    except (FileNotFoundError, URDFError) as e:
        return O.fail("cache", e)
    if args.clear:
        return clear([compiled.robot_folder(robot)], _detached)
    status = robot.backend_status()
    files, total = size(Path(status["cache"]))
    note = "" if status["cache_writable"] else "; it cannot be written: generated code lives in memory only"
    print(f"{robot.name}: {status['cache']} ({files} files, {human(total)}{note})")
    print(f"backend {status['backend']!r}; a numba build is {'running' if status['build_running'] else 'not running'}")
    print("term  cached     (numba: a new process runs numba from the first call; compiled: the compiled code)")
    for term, held in status["cached"].items():
        why = status["failed"].get(term)
        print(f"{term:<5} {held:<10}" + (f" numba failed: {why}" if why else ""))
    return 0


def clear(folders: list[Path], _detached) -> int:
    """Removes each folder (a robot's) unless a build holds it now."""
    busy = 0
    for folder in folders:
        if not folder.is_dir():
            print(f"{folder}: nothing cached")
            continue
        if _detached.locked(folder):
            print(f"{folder}: a numba build is running in it; left as it is (clear it once the build ends)")
            busy += 1
            continue
        n, b = size(folder)
        shutil.rmtree(folder, ignore_errors=True)
        print(f"removed {folder} ({n} files, {human(b)})")
    return 1 if busy else 0
