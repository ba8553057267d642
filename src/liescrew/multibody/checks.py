"""One check per concept for the arguments of the public API and the command line.

Every check returns the value in its canonical form (a ``float``, an ``int``, a float array, a ``Path``) or
raises ``TypeError`` (the wrong kind of thing: ``None``, a string, a bool for a number, a list for a mapping)
or ``ValueError`` (the right kind, out of range: NaN, inf, negative, zero, too large, wrong shape), and the
message starts with the argument's name as the caller gave it (``"samples"`` from the API, ``"--samples"``
from the command line), so that the same concept is refused in the same words everywhere.

The bounds that are not physics but protection against a typo (:data:`MAX_SAMPLES`, :data:`MAX_BYTES`) are
documented in ``docs/errors.md``; a caller that truly wants more passes its own ``maximum``.
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

# the largest count of states/samples any call accepts unless its caller raises the bound: 10¹² rows is beyond
# what a sweep could ever finish, so a larger number is a typo, not a request
MAX_SAMPLES = 10**12
# the largest seed: NumPy's SeedSequence takes any non-negative integer, but liescrew stores seeds as int64
MAX_SEED = 2**63 - 1
# the memory a single call may plan to allocate before it refuses (bytes): 8 GiB by default, or
# $LIESCREW_MAX_BYTES (a number of bytes; 0 for no limit)
DEFAULT_MAX_BYTES = 8 * 2**30


def max_bytes() -> int:
    """The memory bound of :func:`memory`: ``$LIESCREW_MAX_BYTES`` if set (0: no limit), else 8 GiB."""
    raw = os.environ.get("LIESCREW_MAX_BYTES", "").strip()
    if not raw:
        return DEFAULT_MAX_BYTES
    try:
        value = int(float(raw))
    except ValueError:
        raise ValueError(f"LIESCREW_MAX_BYTES must be a number of bytes (0: no limit), got {raw!r}") from None
    return value if value > 0 else 0


def _is_number(value: Any) -> bool:
    return (
        value is not None
        and not isinstance(value, (bool, np.bool_))
        and isinstance(value, (int, float, np.integer, np.floating))
    )


def number(
    value: Any,
    name: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> float:
    """A finite real number as ``float``: ``TypeError`` for anything but an int or float (``bool``, ``None``,
    strings refused), ``ValueError`` for NaN/inf, ``positive`` (> 0), ``nonnegative`` (≥ 0), or outside
    ``[low, high]``."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()  # a 0-d array of a number is that number
    if not _is_number(value):
        raise TypeError(f"{name} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if positive and not x > 0.0:
        raise ValueError(f"{name} must be > 0, got {x:g}")
    if nonnegative and x < 0.0:
        raise ValueError(f"{name} must be ≥ 0, got {x:g}")
    if low is not None and x < low:
        raise ValueError(f"{name} must be ≥ {low:g}, got {x:g}")
    if high is not None and x > high:
        raise ValueError(f"{name} must be ≤ {high:g}, got {x:g}")
    return x


def integer(value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None, what: str = "") -> int:
    """A whole number as ``int`` (a float with an integral value such as ``1e6`` is accepted; ``bool`` is not),
    within ``[minimum, maximum]``. ``what`` describes it in the message (``"states"``)."""
    if isinstance(value, (bool, np.bool_)) or value is None:
        raise TypeError(f"{name} must be a whole number{' of ' + what if what else ''}, got {value!r}")
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value) or value != int(value):
            raise ValueError(f"{name} must be a whole number{' of ' + what if what else ''}, got {value!r}")
        value = int(value)
    if not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be a whole number{' of ' + what if what else ''}, got {value!r}")
    k = int(value)
    if minimum is not None and k < minimum:
        of = f" of {what}" if what else ""
        kind = {1: f"a positive whole number{of}", 0: f"a non-negative whole number{of}"}.get(
            minimum, f"at least {minimum}{' ' + what if what else ''}"
        )
        raise ValueError(f"{name} must be {kind}, got {k}")
    if maximum is not None and k > maximum:
        raise ValueError(f"{name} must be at most {maximum:.6g}{' ' + what if what else ''}, got {k:.6g}")
    return k


def count(value: Any, name: str, *, minimum: int = 1, maximum: int | None = MAX_SAMPLES, what: str = "") -> int:
    """A count (samples, chunk, steps): a whole number in ``[minimum, maximum]`` (default ``[1, MAX_SAMPLES]``)."""
    return integer(value, name, minimum=minimum, maximum=maximum, what=what)


def product_count(a: float, b: float, name: str, *, maximum: int = 10**7, what: str = "samples") -> int:
    """``ceil(a · b)`` as a count in ``[1, maximum]`` (samples = duration × rate): an overflowing product is refused
    like any other too large one."""
    x = float(a) * float(b)
    if not x <= maximum:
        raise ValueError(f"{name} must be at most {maximum:.6g} {what}, got {x:.6g}")
    return count(math.ceil(x), name, maximum=maximum, what=what)


def seed(value: Any, name: str = "seed") -> int:
    """A random seed: a whole number in ``[0, 2⁶³ − 1]`` (what ``numpy.random.default_rng`` and the stores take)."""
    return integer(value, name, minimum=0, maximum=MAX_SEED)


def generator(value: Any, name: str = "rng") -> np.random.Generator:
    """A random generator: a ``numpy.random.Generator`` as it is, a seed (:func:`seed`) or ``None`` (fresh
    entropy) made into one."""
    if isinstance(value, np.random.Generator) or value is None:
        return np.random.default_rng(value)
    try:
        return np.random.default_rng(seed(value, name))
    except (TypeError, ValueError) as e:
        raise type(e)(
            f"{name} must be a numpy.random.Generator, a seed (a whole number in [0, 2⁶³ − 1]) or None, got {value!r}"
        ) from None


def shape(value: Any, name: str = "shape") -> tuple[int, ...]:
    """A batch shape: a tuple of non-negative whole numbers (one whole number ``k`` means ``(k,)``)."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        value = (value,)
    if isinstance(value, (str, bytes)) or not isinstance(value, (tuple, list)):
        raise TypeError(f"{name} must be a tuple of whole numbers (a batch shape), got {value!r}")
    return tuple(integer(k, f"{name}[{i}]", minimum=0) for i, k in enumerate(value))


def broadcast(value: Any, target: tuple[int, ...], name: str, against: str) -> np.ndarray:
    """``value`` as a float array broadcast to ``target`` (a read-only view), else ``ValueError`` naming ``name``,
    its shape and what it must broadcast to (``against``: whose shape ``target`` is)."""
    x = real_array(value, name, f"a number or numbers broadcasting to {target} ({against})")
    try:
        return np.broadcast_to(x, target)
    except ValueError:
        raise ValueError(f"{name} must be a number or broadcast to {target} ({against}), got shape {x.shape}") from None


def tolerance(value: Any, name: str = "tolerance", *, high: float = 1.0) -> float:
    """A relative tolerance: finite, ``> 0`` and ``≤ high`` (default 1: a tolerance above 100 % accepts
    anything)."""
    x = number(value, name, positive=True)
    if x > high:
        raise ValueError(f"{name} must be ≤ {high:g} (a relative tolerance), got {x:g}")
    return x


def rate(value: Any, name: str = "rate") -> float:
    """A rate (samples per second, a frequency): finite and ``> 0``."""
    return number(value, name, positive=True)


def order(value: Any, name: str = "order", *, minimum: int = 0, maximum: int | None = None) -> int:
    """A polynomial or derivative order: a whole number ``≥ minimum`` (default 0)."""
    return integer(value, name, minimum=minimum, maximum=maximum)


def real_array(value: Any, name: str, expect: str) -> np.ndarray:
    """``value`` as a float array (no copy where it already is one), refused with the argument's name and what was
    ``expect``-ed, never NumPy's words: ``TypeError`` for ``None``, strings, complex numbers, an object array or
    list holding anything but real numbers (``None`` would silently become NaN: its index is named); ``ValueError``
    for a ragged list (rows of different lengths)."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be {expect}, got {value!r}")
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        return value
    try:
        a = np.asarray(value)
    except ValueError:  # NumPy's "inhomogeneous shape"
        raise ValueError(f"{name} must be {expect}: a ragged sequence (its rows have different lengths)") from None
    except TypeError:
        raise TypeError(f"{name} must be {expect}, got {type(value).__name__}") from None
    if a.dtype == object:
        flat = a.reshape(-1)
        for k, x in enumerate(flat.tolist()):
            if not _is_number(x):
                where = tuple(int(i) for i in np.unravel_index(k, a.shape)) if a.ndim > 1 else k
                raise TypeError(f"{name} must be {expect}: entry {where} is {x!r}")
    elif a.dtype.kind not in "biuf":
        kind = "complex numbers" if a.dtype.kind == "c" else f"{a.dtype} values"
        raise TypeError(f"{name} must be {expect} (real numbers), got {kind}")
    return a.astype(float, copy=False)


def floats(value: Any, name: str, expect: str) -> np.ndarray:
    """``value`` as a float array (a copy), or ``TypeError``/``ValueError`` naming ``name`` and what was
    ``expect``-ed (:func:`real_array`: ``None``, strings, object arrays and ragged lists are refused with the
    argument's name, not NumPy's message)."""
    return np.array(real_array(value, name, expect), dtype=float)


def vector(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a finite float array of exactly ``shape``: ``TypeError`` for non-numbers, ``ValueError``
    for another shape or a non-finite entry (the same signature as ``model._finite_vector``)."""
    x = floats(value, name, f"an array of numbers of shape {shape}")
    if x.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite, got {x.tolist()}")
    return x


def size(value: Any, n: int, name: str, meaning: str = "") -> np.ndarray:
    """A float array whose last axis has exactly ``n`` entries (leading batch axes kept); ``meaning`` says what
    they are (``"one per joint: a, b"``). No broadcasting: a 1-value array for ``n > 1`` is refused."""
    x = floats(value, name, f"an array of numbers (..., {n})")
    if x.ndim == 0 or x.shape[-1] != n:
        raise ValueError(
            f"{name} must have {n} values on its last axis{' (' + meaning + ')' if meaning else ''}, "
            f"got shape {x.shape}"
        )
    return x


def closest(name: Any, choices: Sequence[str]) -> str:
    """``"; did you mean 'a', 'b'?"`` for the choices close to ``name``, or ``""``."""
    near = difflib.get_close_matches(str(name), list(choices), n=3, cutoff=0.5)
    return f"; did you mean {', '.join(map(repr, near))}?" if near else ""


def choice(value: Any, choices: Sequence[str], name: str) -> str:
    """One of ``choices`` (strings), else ``ValueError`` listing them and the closest."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    if value not in choices:
        raise ValueError(
            f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}" + closest(value, choices)
        )
    return value


def mapping(value: Any, name: str, what: str = "{name: value}") -> Mapping:
    """A mapping (``dict``-like); a list of pairs or anything else is ``TypeError`` with a hint."""
    if not isinstance(value, Mapping):
        hint = " (a list of pairs? use dict(...))" if isinstance(value, (list, tuple)) else ""
        raise TypeError(f"{name} must be a mapping {what}, got {type(value).__name__}{hint}")
    return value


def wrenches(value: Any, links: Sequence[str], lead: tuple[int, ...] = (), name: str = "wrenches") -> dict:
    """A mapping ``{link name: W}`` with each ``W = (m, f)`` finite, broadcasting to ``lead + (6,)``; a link not in
    ``links`` is named with the closest ones. Returns ``{link: float array}`` (``W`` as given, not broadcast)."""
    mapping(value, name, "{link name: W} with W = (m, f) of shape (..., 6)")
    out = {}
    for link, W in value.items():
        if link not in links:
            raise ValueError(
                f"{name}: no link named {link!r}" + (closest(link, links) or f" (links: {', '.join(links)})")
            )
        x = floats(W, f"{name}[{link!r}]", "numbers of shape (..., 6)")
        if x.ndim == 0 or x.shape[-1] != 6:
            raise ValueError(f"{name}[{link!r}] must have shape (..., 6) (m, f), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name}[{link!r}] must be finite, got {x.tolist()}")
        try:
            np.broadcast_shapes(x.shape, lead + (6,))
        except ValueError:
            raise ValueError(f"{name}[{link!r}] must broadcast to {lead + (6,)}, got {x.shape}") from None
        out[link] = x
    return out


def per_joint(
    joints: Any, current: np.ndarray, new: Any, name: str, nonnegative: bool = False, *, robot_name: str = "the robot"
) -> np.ndarray:
    """A ``{joint name: value}`` mapping merged into ``current``, or one value per joint; finite values only
    (``nonnegative``: ≥ 0). ``joints``: the joint names, or a robot (its ``joint_names`` and name: the signature
    of ``model._per_joint``). Returns a new array."""
    if hasattr(joints, "joint_names"):
        robot_name = f"robot {getattr(joints, 'name', '?')!r}"
        joints = joints.joint_names
    joint_names = tuple(joints)
    out = np.array(current, dtype=float)
    if isinstance(new, Mapping):
        for joint, value in new.items():
            if joint not in joint_names:
                raise ValueError(
                    f"{name}: {robot_name} has no moving joint named {joint!r}" + closest(joint, joint_names)
                )
            out[joint_names.index(joint)] = number(value, f"{name}[{joint!r}]", nonnegative=nonnegative)
        return out
    x = vector(new, (len(joint_names),), name) if not isinstance(new, (str, bytes)) else None
    if x is None:
        raise TypeError(f"{name} must be a {{joint name: value}} mapping or one value per joint, got {new!r}")
    if nonnegative and np.any(x < 0):
        k = int(np.argmax(x < 0))
        raise ValueError(f"{name} must be ≥ 0: joint {joint_names[k]!r} has {x[k]:g}")
    return x


def writable(path: Any, name: str) -> Path | None:
    """A file that can be written: its folder exists and is writable and it is not a folder itself. ``None``
    or ``""`` pass through as ``None`` (no file asked for)."""
    if path is None or path == "":
        return None
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{name} must be a file name, got {path!r}")
    p = Path(path)
    folder = p.absolute().parent
    if p.is_dir():
        raise ValueError(f"{name}: {p} is a folder; give a file name")
    if not folder.is_dir():
        raise ValueError(f"{name}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{name}: the folder {folder} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"{name}: {p} exists and is not writable")
    return p


def memory(nbytes: float, name: str, what: str, *, limit: int | None = None) -> None:
    """Refuses a planned allocation of ``nbytes`` above ``limit`` (default :func:`max_bytes`) with a
    ``ValueError`` naming the argument, the estimate and how to raise the bound; ``what`` says what the
    memory holds."""
    limit = max_bytes() if limit is None else limit
    if limit and nbytes > limit:
        raise ValueError(
            f"{name}: {what} would need about {_human(nbytes)} (more than {_human(limit)}); "
            "use a smaller value, or raise the bound with LIESCREW_MAX_BYTES (bytes; 0: no limit)"
        )


def _human(nbytes: float) -> str:
    for unit, k in (("EB", 2**60), ("PB", 2**50), ("TB", 2**40), ("GB", 2**30), ("MB", 2**20), ("kB", 2**10)):
        if nbytes >= k:
            return f"{nbytes / k:.3g} {unit}"
    return f"{nbytes:.0f} B"


# ------------------------------------------------------------------ added for identify and sweep (helper "armature")
def flag(value: Any, name: str, none: bool = False) -> bool | None:
    """A yes/no argument: ``True`` or ``False`` (NumPy's booleans too; ``none``: ``None`` as well, kept); anything
    else (``1``, ``"yes"``, ``None``) is a ``TypeError`` naming the argument, never silently taken for its truth
    value."""
    if value is None and none:
        return None
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False{' or None' if none else ''}, got {value!r}")
    return bool(value)
