"""How a :class:`~liescrew.api.robot.Robot` method runs a kernel over leading batch axes.

- :func:`run`: one of the recursive kernels (:data:`liescrew.codegen.compiled.KERNELS`) on the robot's backend —
  one configuration straight to the generated code, a batch to the generated rows or numba's loop, else the
  batch-last kernel the code was generated from (:func:`batch_last`);
- :func:`fast`: the one-configuration shortcut that the state policy (:mod:`liescrew.api.policy`) tries first;
- :func:`batched`: any batch-first function of the flattened states ``(B, size)``, in chunks;
- :func:`recursive`: the ``method=`` choice of the terms (``"recursive"`` kernels or the ``"lagrange"`` path of
  :mod:`liescrew.api._lagrangian`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liescrew.codegen import compiled
from liescrew.multibody import batch

Array = NDArray[np.float64]


METHODS = {"recursive": True, "lagrange": False}  # method= of the terms: is it the recursive kernels'


def recursive(method: str) -> bool:
    """``True`` for ``method="recursive"``, ``False`` for ``"lagrange"``, else ``ValueError``."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}, got {method!r}")
    return METHODS[method]


def batched(
    robot, kernel: Callable[..., Array], tail: tuple[int, ...], chunk: int | None = None, **states: ArrayLike
) -> Array:
    """``kernel(*flat states) -> (B, *tail)`` over the states' leading axes ``lead``: ``lead + tail``. ``states``
    by name (checked by ``robot._states``); ``chunk`` configurations at a time (default
    :func:`liescrew.multibody.batch.chunk_for` of ``nv``)."""
    lead, flat = robot._states(**states)
    return batch.run(kernel, lead, flat, tail, chunk=batch.chunk_for(robot.nv) if chunk is None else chunk)


def declines(*states) -> None:
    """The shortcut of a method that has none (:func:`fast`): always the full path."""
    return None


def fast(robot, name: str) -> Callable:
    """The one-configuration shortcut of kernel ``name`` (:attr:`liescrew.codegen.compiled.Kernel.fast`: the
    generated code straight on one finite float64 configuration), or :func:`declines`: the generic backend, a
    robot too large to generate."""
    k = robot._kernel(name)
    return k.fast if k is not None and k.fast is not None else declines


def run(robot, name: str, tail: tuple[int, ...], matrix: bool, **arrays: ArrayLike) -> Array:
    """Kernel ``name`` (see :data:`liescrew.codegen.compiled.KERNELS`) over leading batch axes: ``lead + tail``
    (``"aba"``: ``tail = (3, nv)``, the rows ``(q̈, D, scale)`` of :func:`liescrew.algorithms.aba.articulated`);
    ``matrix``: the output is ``(nv, nv)`` (smaller chunks on the generic path)."""
    k = robot._kernel(name)
    nv = robot.nv
    if k is not None:
        xs = [np.asarray(a, dtype=float) for a in arrays.values()]
        if all(x.shape == ((robot.nq,) if a == "q" else (nv,)) for a, x in zip(arrays, xs)):
            xs = [np.ascontiguousarray(x) for x in xs]  # numba's compiled layout (a 0-d x would become (1,))
            # one configuration: straight to the generated code
            robot.space.check("q", xs[0])
            return k.single(*xs).reshape(tail)
    lead, flat = robot._states(**arrays)
    if k is None or not k.runs_batch(flat[0].shape[0]):
        kernel = batch_last(compiled.KERNELS[name][0], robot)  # the kernel the code was generated from
        chunk = batch.chunk_for(nv, matrix)
    else:
        kernel = k.batch
        chunk = k.chunk if k.how == "numba" else flat[0].shape[0]  # the rows chunk themselves
    with np.errstate(divide="ignore", invalid="ignore"):  # ABA's zero pivots are named by forward_dynamics
        return batch.run(lambda *x: kernel(*x).reshape((x[0].shape[0],) + tail), lead, flat, tail, chunk=chunk)


def batch_last(kernel, robot):
    """Wraps a batch-last kernel ``(n, B) ... -> (n, B)`` or ``(n, n, B)`` as ``(B, n) ... -> (B, ...)``."""

    def run(*xs: Array) -> Array:
        out = kernel(robot, *(np.ascontiguousarray(x.T) for x in xs))
        if isinstance(out, tuple):  # aba.articulated: (q̈, D, scale), each (n, B) -> (B, 3n)
            return np.concatenate([np.moveaxis(o, -1, 0) for o in out], axis=1)
        return np.moveaxis(out, -1, 0)

    return run
