"""Where robots live: the URDFs liescrew ships (package data, ``liescrew/data/robots/``: in a wheel as in a
checkout, whose ``robots/`` folder links to them) and those of ``example-robot-data``.

``example-robot-data`` 6.x ships URDFs only (no Python module), under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots/``.
"""

from __future__ import annotations

import glob
import os
import sys
import sysconfig
from collections.abc import Sequence
from pathlib import Path

from liescrew.multibody import checks

# package data (pyproject.toml's [tool.setuptools.package-data]); the checkout's robots/3r.urdf is a link to it
_SHIPPED = Path(__file__).resolve().parents[1] / "data" / "robots"

# the standard set that `liescrew validate` checks when given no file: (label, lookup name)
STANDARD = (("3r", "3r"), ("ur5", "ur5_robot"), ("kinova", "kinova"), ("double_pendulum", "double_pendulum"))


def shipped_dir() -> Path:
    """The folder of the URDFs liescrew ships (``3r.urdf``), inside the installed package."""
    if not _SHIPPED.is_dir():
        raise FileNotFoundError(f"the shipped robots folder is missing from the installed package: {_SHIPPED}")
    return _SHIPPED


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed ``example-robot-data``; ``FileNotFoundError`` if absent."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    candidates = [Path(env)] if env else []
    roots = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")} | {p for p in sys.path if p}
    for root in sorted(roots):
        candidates.append(Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots")
    candidates.append(Path(sys.prefix) / "share" / "example-robot-data" / "robots")
    for c in candidates:
        if c.is_dir():
            return c
    raise FileNotFoundError(
        "example-robot-data is not installed (pip install example-robot-data, or the test extra: "
        'pip install -e ".[test]")'
    )


def example_robots() -> dict[str, Path]:
    """Every URDF of ``example-robot-data``, by file stem (``ur5_robot``, ``panda``, ``talos_full_v2`` …)."""
    root = example_robot_data_dir()
    out: dict[str, Path] = {}
    for f in sorted(glob.glob(str(root / "**" / "*.urdf"), recursive=True)):
        out.setdefault(Path(f).stem, Path(f))
    return out


def find(name: str) -> Path:
    """The URDF for a robot name: a shipped robot (``3r``) or an ``example-robot-data`` file stem.

    Raises ``FileNotFoundError`` naming the closest few robot names when the name is unknown.
    """
    shipped = {p.stem: p for p in sorted(shipped_dir().glob("*.urdf"))}
    if name in shipped:
        return shipped[name]
    try:
        known = example_robots()
    except FileNotFoundError:
        known = {}
    if name in known:
        return known[name]
    raise FileNotFoundError(unknown(name))


def unknown(name: str, also: Sequence[str] = (), what: str = "robot") -> str:
    """``"no robot named 'pandaa'; did you mean 'panda', …? (71 robots known: …)"``: the closest few of the
    shipped names, example-robot-data's and ``also`` (difflib), never the whole list."""
    shipped = sorted(p.stem for p in shipped_dir().glob("*.urdf"))
    try:
        known, absent = sorted(example_robots()), ""
    except FileNotFoundError as e:
        known, absent = [], f"; {e}"
    names = [*shipped, *known, *also]
    return (
        f"no {what} named {name!r}{checks.closest(name, names)}{absent} ({len(set(shipped + known))} robots known: the shipped "
        f"{', '.join(shipped)} and example-robot-data's file stems, listed by liescrew.robots.example_robots())"
    )
