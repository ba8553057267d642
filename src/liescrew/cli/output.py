"""What the command line prints and how: numbers (never ``-0``), aligned tables, strict JSON, one-line warnings
and notices, figures. The library itself never prints; the commands print through these."""

from __future__ import annotations

import json
import sys
from typing import Any


def num(x: float, spec: str = ".6g") -> str:
    """``format(x, spec)``, with a zero always shown as ``0`` (never ``-0``, nor ``-0.00`` for a small negative
    number rounded to zero); the width of ``spec`` is kept."""
    s = format(float(x), spec)
    t = s.strip().rstrip("%")
    if t.startswith("-"):
        try:
            if float(t) == 0.0:  # -0.0, or a negative number rounded to zero
                return format(0.0, spec)
        except ValueError:
            pass
    return s


def nums(xs, spec: str = ".6g", sep: str = ", ") -> str:
    """Numbers joined by ``sep``, each by :func:`num`."""
    return sep.join(num(x, spec) for x in xs)


def plain(x) -> Any:
    """``x`` (a number or an array) as Python numbers (``tolist``), every ``-0.0`` made ``0.0``."""
    import numpy as np

    return (np.asarray(x, dtype=float) + 0.0).tolist()


def table(header: list[str], rows: list[list[str]], right_from: int | None = None, right: tuple[int, ...] = ()) -> None:
    """Prints an aligned table, two spaces in: each column as wide as its widest cell (names, joint kinds such as
    ``continuous mimic``, numbers); numbers right-aligned (columns ``right`` and from ``right_from`` on)."""
    widths = [max(len(str(r[k])) for r in [header] + rows) for k in range(len(header))]

    def line(cells):
        out = []
        for k, (c, w) in enumerate(zip(cells, widths)):
            ok = k in right or (right_from is not None and k >= right_from)
            out.append(f"{c:>{w}}" if ok else (f"{c:<{w}}" if k < len(cells) - 1 else str(c)))
        return "  " + " ".join(out)

    for r in [header] + rows:
        print(line(r).rstrip())


def to_json(obj) -> str:
    """JSON with every non-finite number as ``null`` (JSON has no NaN), and a ``"note"`` saying so; ``-0.0`` is
    written ``0.0``."""
    import math

    count = 0

    def clean(x):
        nonlocal count
        if isinstance(x, float):
            if not math.isfinite(x):
                count += 1
                return None
            return x + 0.0
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if hasattr(x, "tolist"):
            return clean(x.tolist())
        return x

    out = clean(obj)
    if count:
        note = f"{count} non-finite number{'s' if count > 1 else ''} (NaN or ±inf) written as null"
        if isinstance(out, dict):
            out["note"] = note
        else:
            out = {"results": out, "note": note}
    return json.dumps(out, indent=1, allow_nan=False)


def warning_line(command: str, message) -> str:
    """A warning as the user sees it: one line ``liescrew COMMAND: warning: …`` (its first line), never Python's
    ``file.py:174: URDFWarning`` form."""
    text = str(message)
    first = text.splitlines()[0] if text.strip() else type(message).__name__
    return f"liescrew {command}: warning: {first}"


def warn(command: str, message) -> None:
    print(warning_line(command, message), file=sys.stderr)


def show_notices() -> None:
    """The library's notices (logger ``liescrew``, INFO and above) on stderr, one line each: the library
    itself never prints."""
    import logging

    logger = logging.getLogger("liescrew")
    if not any(getattr(h, "_liescrew_cli", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("liescrew: %(message)s"))
        handler._liescrew_cli = True  # type: ignore[attr-defined]
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


def pyplot():
    """matplotlib's pyplot on the Agg backend; a missing matplotlib ends the command with one line."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SystemExit('liescrew: --plot needs matplotlib: pip install -e ".[plot]"') from None
    return plt


def save(fig, path: str) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"plot written to {path}")
