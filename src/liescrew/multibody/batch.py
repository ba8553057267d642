"""Leading batch axes: check shapes, flatten to ``(B, n)``, run a kernel in cache-sized chunks, reshape back."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.multibody import checks

Array = NDArray[np.float64]

# A chunk holds WORK // n configurations (joints × configurations ≈ WORK), so that a chunk's arrays stay in
# the cache, but never fewer than MIN_CHUNK: the per-joint loops cost a fixed Python overhead per chunk, and
# fewer configurations would make that overhead per configuration grow with n. benchmarks/RESULTS.md has the sweep.
# Kernels that return an n x n matrix (M, C) also keep that output below MATRIX_WORK numbers per chunk.
WORK = 32768
MIN_CHUNK = 2048
MATRIX_WORK = 2**19


class SingularConfiguration(np.linalg.LinAlgError):
    """A ``LinAlgError`` about one configuration of a batch: ``index`` (flat) into the arrays the check was given,
    ``text`` the message with ``{at}`` where the configuration goes (a text without it names none: a single
    configuration). A check runs on a chunk of a batch, or on the configurations a fallback takes again
    (``q[bad]``): :meth:`moved` names the same configuration in the arrays those rows came from, so that the error
    names it in the whole batch the caller gave (:func:`liescrew.algorithms.taskspace.run`)."""

    def __init__(self, text: str, index: int, at: int | tuple[int, ...] | None = None):
        self.text, self.index = text, int(index)
        self.at = self.index if at is None else at
        super().__init__(text.format(at=self.at))

    def __reduce__(self):
        return type(self), (self.text, self.index, self.at)

    def moved(self, rows: np.ndarray, lead: tuple[int, ...] | None = None) -> SingularConfiguration:
        """The same error for configuration ``rows[index]`` (``rows``: the flat indices of the rows checked);
        with ``lead`` (the batch's leading shape) it is named by its index on those axes, ``(i, j)``."""
        i = int(rows[self.index])
        at = tuple(int(x) for x in np.unravel_index(i, lead)) if lead is not None and len(lead) > 1 else i
        return SingularConfiguration(self.text, i, at)


def chunk_for(n: int, matrix: bool = False) -> int:
    """Configurations per chunk for a robot with ``n`` joints (``matrix``: the kernel returns ``(n, n)``)."""
    chunk = max(MIN_CHUNK, WORK // max(n, 1))
    return min(chunk, max(64, MATRIX_WORK // max(n * n, 1))) if matrix else chunk


def lead_shape(arrays: Mapping[str, np.ndarray], extra: int = 0) -> tuple[int, ...]:
    """The leading batch axes of states ``arrays`` by name, each ``(..., size)``, broadcast together; ``ValueError``
    naming every shape where they do not broadcast, or where the batch they make would not fit in memory
    (:func:`liescrew.multibody.checks.memory`, estimated before anything of that size is allocated: the states
    broadcast to the batch, ``extra`` more numbers a row for the caller's output)."""
    shapes = [x.shape[:-1] for x in arrays.values()]
    try:
        lead = shapes[0] if all(s == shapes[0] for s in shapes) else np.broadcast_shapes(*shapes)
    except ValueError:
        given = ", ".join(f"{k}{v.shape}" for k, v in arrays.items())
        raise ValueError(f"leading batch axes disagree: {given}; expected the same leading axes") from None
    rows = math.prod(lead)  # Python ints: no overflow
    # what flattening allocates: a copy of each state that is broadcast (fewer rows, or a stride-0 view)
    width = extra + sum(x.shape[-1] for x in arrays.values() if x.size < rows * x.shape[-1] or 0 in x.strides)
    if rows > 1 and width:
        given = ", ".join(f"{k}{v.shape}" for k, v in arrays.items())
        checks.memory(8.0 * rows * width, given, f"a batch of {rows:.6g} configurations (leading axes {lead})")
    return lead


def as_states(
    n: int | Mapping[str, int], describe: Callable[[str, int], str] | None = None, **arrays: ArrayLike
) -> tuple[tuple[int, ...], list[Array]]:
    """Checks that each array is ``(..., n)`` (``n`` one size, or a size per array name) and that their leading
    axes broadcast together; ``describe(name, n)`` says what the size is made of, for the error.

    Returns the common leading shape and the arrays broadcast to it and flattened to ``(B, n)``.
    """
    out = {}
    for name, a in arrays.items():
        size = n[name] if isinstance(n, Mapping) else n
        x = a if isinstance(a, np.ndarray) and a.dtype == np.float64 else None  # the common case: nothing to check
        if x is None or x.ndim == 0 or x.shape[-1] != size:
            what = describe(name, size) if describe else "one value per joint"
            x = checks.real_array(a, name, f"numbers of shape (..., {size}) ({what})")
            if x.ndim == 0 or x.shape[-1] != size:
                raise ValueError(f"{name} must have shape (..., {size}) ({what}), got {x.shape}")
        out[name] = x
    lead = lead_shape(out)
    B = int(np.prod(lead, dtype=np.int64))
    flat = [np.ascontiguousarray(np.broadcast_to(x, lead + x.shape[-1:]).reshape(B, x.shape[-1])) for x in out.values()]
    return lead, flat


def run(
    kernel: Callable[..., Array], lead: tuple[int, ...], flat: Sequence[Array], tail: tuple[int, ...], chunk: int
) -> Array:
    """``kernel(*chunks) -> (b, *tail)`` over chunks of the flattened batch; result ``lead + tail``."""
    B = flat[0].shape[0]
    if B <= chunk:
        return kernel(*flat).reshape(lead + tail)
    out = np.empty((B,) + tail)
    for s in range(0, B, chunk):
        out[s : s + chunk] = kernel(*(x[s : s + chunk] for x in flat))
    return out.reshape(lead + tail)
