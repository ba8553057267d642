"""Where robots live: the URDFs this project ships (``robots/``) and those of ``example-robot-data``.

``example-robot-data`` 6.x ships URDFs only (no Python module), under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots/``.
"""

from __future__ import annotations

import glob
import os
import sys
import sysconfig
from pathlib import Path

_REPO_ROBOTS = Path(__file__).resolve().parents[3] / "robots"

# the standard set that `liescrew validate` checks when given no file: (label, lookup name)
STANDARD = (("3r", "3r"), ("ur5", "ur5_robot"), ("kinova", "kinova"), ("double_pendulum", "double_pendulum"))


def shipped_dir() -> Path:
    """The ``robots/`` folder of this checkout."""
    if not _REPO_ROBOTS.is_dir():
        raise FileNotFoundError(f"the shipped robots folder is missing: {_REPO_ROBOTS} (install with pip -e)")
    return _REPO_ROBOTS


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

    Raises ``FileNotFoundError`` listing the robots there are when the name is unknown.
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
    have = sorted(shipped) + sorted(known)
    raise FileNotFoundError(f"no robot named {name!r}; known robots: {', '.join(have)}")
