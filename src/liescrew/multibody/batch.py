"""Leading batch axes: check shapes, flatten to ``(B, n)``, run a kernel in cache-sized chunks, reshape back."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

# A chunk holds WORK // n configurations (joints × configurations ≈ WORK), so that a chunk's arrays stay in
# the cache, but never fewer than MIN_CHUNK: the per-joint loops cost a fixed Python overhead per chunk, and
# fewer configurations would make that overhead per configuration grow with n. benchmarks/RESULTS.md has the sweep.
# Kernels that return an n x n matrix (M, C) also keep that output below MATRIX_WORK numbers per chunk.
WORK = 32768
MIN_CHUNK = 2048
MATRIX_WORK = 2**19


def chunk_for(n: int, matrix: bool = False) -> int:
    """Configurations per chunk for a robot with ``n`` joints (``matrix``: the kernel returns ``(n, n)``)."""
    chunk = max(MIN_CHUNK, WORK // max(n, 1))
    return min(chunk, max(64, MATRIX_WORK // max(n * n, 1))) if matrix else chunk


def as_states(
    n: int | Mapping[str, int], describe: Callable[[str, int], str] | None = None, **arrays: ArrayLike
) -> tuple[tuple[int, ...], list[Array]]:
    """Checks that each array is ``(..., n)`` (``n`` one size, or a size per array name) and that their leading
    axes broadcast together; ``describe(name, n)`` says what the size is made of, for the error.

    Returns the common leading shape and the arrays broadcast to it and flattened to ``(B, n)``.
    """
    out = {}
    for name, a in arrays.items():
        x = np.asarray(a, dtype=float)
        size = n[name] if isinstance(n, Mapping) else n
        if x.ndim == 0 or x.shape[-1] != size:
            what = describe(name, size) if describe else "one value per joint"
            raise ValueError(f"{name} must have shape (..., {size}) ({what}), got {x.shape}")
        out[name] = x
    try:
        lead = np.broadcast_shapes(*(x.shape[:-1] for x in out.values()))
    except ValueError:
        shapes = ", ".join(f"{k}{v.shape}" for k, v in out.items())
        raise ValueError(f"leading batch axes disagree: {shapes}; expected the same leading axes") from None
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
