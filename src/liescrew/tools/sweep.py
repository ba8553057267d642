"""Sweeps over millions of states on Dask: datasets of ``(q, q̇, q̈, τ, M, …)`` and torque envelopes.

A sweep cuts ``samples`` states into chunks of ``chunk`` states; chunk ``k`` is one Dask task that draws its
states from a seed derived from ``(seed, k)`` (``SeedSequence(seed, spawn_key=(k,))``, the ``k``-th child of
``SeedSequence(seed).spawn``), calls the batched methods of :class:`~liescrew.Robot` on them, and either returns
them (a lazy Dask array per term) or writes them into a Zarr store, one array per term and per state, each
chunk of the sweep one Zarr chunk. The result depends on ``(robot, samples, chunk, seed, ranges)`` only: not on
the number of workers nor on the order in which chunks finish.

Resuming: the store records, per chunk, a completion flag written (atomically, as every Zarr chunk of a local
store is) after the chunk's data and its share of the reductions. A sweep started again with the same
arguments skips the chunks whose flag is set; a chunk whose writing was interrupted has no flag and is
computed again.

Reductions (``reduce=``: ``max_abs_tau``, ``quantiles``, ``cond_M``) are merged from each chunk's share without
keeping the states, deterministically: see :mod:`liescrew.tools.reductions`.

A floating robot (``Robot.from_urdf(path, floating=True)``) sweeps the same way: ``q`` has ``nq = 7 + n``
columns (base position, base quaternion ``(w, x, y, z)``, joints), ``qd, qdd, tau`` and the terms' rows
``nv = 6 + n`` (the base's body twist ``(ω, v)``, its rate, its wrench ``(m, f)``, then the joints), ``M`` and
``C`` are ``(nv, nv)``. Its ``q`` is drawn as :meth:`Robot.random_configuration` draws it: the joints, then the
base position in the box :data:`BASE_POSITION_RANGE`, then a uniformly random orientation.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from liescrew.api.robot import Robot
from liescrew.multibody import checks, floating
from liescrew.tools import reductions

TERMS = ("M", "C", "N", "ID", "FD", "K", "P")
STATES = ("q", "qd", "qdd", "tau")
REDUCTIONS = ("max_abs_tau", "quantiles", "cond_M")
RANGES = STATES + ("base_position",)  # what ranges= may set ("base_position": floating robots only)
# the states each term reads
NEEDS = {
    "M": ("q",),
    "C": ("q", "qd"),
    "N": ("q",),
    "ID": ("q", "qd", "qdd"),
    "FD": ("q", "qd", "tau"),
    "K": ("q", "qd"),
    "P": ("q",),
}
# the term each reduction reads
REDUCTION_NEEDS = {"max_abs_tau": "ID", "quantiles": "ID", "cond_M": "M"}
DEFAULT_CHUNK = 10_000
DEFAULT_QUANTILES = (0.01, 0.05, 0.5, 0.95, 0.99)
QDD_RANGE = 10.0  # default |q̈| bound, rad/s² (m/s² for prismatic joints)
TAU_RANGE = 10.0  # default |τ| bound where the URDF gives no effort limit, N·m (N)
QD_RANGE = math.pi  # default |q̇| bound where the URDF gives no velocity limit, rad/s (m/s)
# a floating base: its position within ±BASE_POSITION_RANGE m per axis (Robot.random_configuration's default box),
# its body twist (ω, v) within ±QD_RANGE, the twist's rate within ±QDD_RANGE, its wrench (m, f) within ±TAU_RANGE
BASE_POSITION_RANGE = 1.0
# the local scheduler for scheduler=None: benchmarks/sweep.py measures threads against processes
LOCAL_SCHEDULER = "threads"
FORMAT = 2  # version of the store layout (2: the reductions' shares count the non-finite rows they skipped)
# A sweep is refused before anything is submitted when it would build more than MAX_TASKS chunk tasks (the graph
# is held in this process, a node per task) or when one chunk task would hold more than the memory bound of
# liescrew.multibody.checks.max_bytes() (8 GiB unless $LIESCREW_MAX_BYTES) divided by the local cores: see estimate().
MAX_TASKS = 100_000


class SweepError(ValueError):
    """A sweep's arguments or its store are wrong; the message says what and how to fix it."""


# ---------------------------------------------------------------------------------------------- the robot's hash
def robot_hash(robot: Robot) -> str:
    """A stable SHA-256 of what a sweep's states and terms depend on: the robot's ``"sweep"`` fields
    (:func:`liescrew.multibody.fingerprint.fingerprint`: every field — names, joints, kinematics, inertias, the
    armature, gravity, limits, friction, a floating base and its inertia — but the URDF's path and the backend).
    The same URDF fixed and floating hashes differently, and so does ``robot.with_armature(…)``; the same model
    loaded from another folder hashes the same."""
    from liescrew.multibody.fingerprint import fingerprint

    return fingerprint(robot, "sweep")


# ---------------------------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class _Plan:
    """What every chunk task needs besides the robot (small, pickled into each task)."""

    nq: int  # columns of q (7 + n for a floating robot)
    nv: int  # columns of qd, qdd, tau and of the terms (6 + n for a floating robot)
    floating: bool
    total: int
    chunk: int
    seed: int
    terms: tuple[str, ...]
    states: tuple[str, ...]  # the states the terms use (stored beside them)
    reduce: tuple[str, ...]
    low: dict = field(default_factory=dict)  # state -> lower bound of the uniform draw: q (n,) joints, else (nv,)
    high: dict = field(default_factory=dict)
    given: bool = False
    out: str | None = None

    @property
    def chunks(self) -> int:
        return -(-self.total // self.chunk)

    def bounds(self, k: int) -> tuple[int, int]:
        return k * self.chunk, min(self.total, (k + 1) * self.chunk)

    def width(self, state: str) -> int:
        """Columns of a state: ``nq`` for ``q``, ``nv`` for the others."""
        return self.nq if state == "q" else self.nv


def _tail(term: str, n: int) -> tuple[int, ...]:
    """A term's shape per state, ``n`` the size of the velocity coordinates (``nv``)."""
    return {"M": (n, n), "C": (n, n), "K": (), "P": ()}.get(term, (n,))


# ---------------------------------------------------------------------------------------------- one chunk
def chunk_states(plan: _Plan, k: int) -> dict[str, np.ndarray]:
    """The states of chunk ``k``: ``q, qd, qdd, tau`` drawn uniformly in their ranges, always all four and in
    this order, from ``SeedSequence(seed, spawn_key=(k,))`` (so the terms asked for do not change them).

    A floating robot's ``q (b, 7 + n)`` comes from the same stream in :meth:`Robot.random_configuration`'s order:
    the joints, the base position (uniform in its box), a uniformly random unit quaternion ``(w, x, y, z)``."""
    s, e = plan.bounds(k)
    rng = np.random.default_rng(np.random.SeedSequence(plan.seed, spawn_key=(k,)))
    out = {}
    for name in STATES:
        x = rng.uniform(plan.low[name], plan.high[name], (e - s, len(plan.low[name])))
        if name == "q" and plan.floating:
            p = rng.uniform(plan.low["base_position"], plan.high["base_position"], (e - s, 3))
            x = np.concatenate([p, floating.random_quaternions(rng, (e - s,)), x], axis=1)
        out[name] = x
    return out


def _terms(robot: Robot, terms: Sequence[str], st: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    calls: dict[str, Callable[[], np.ndarray]] = {
        "M": lambda: robot.mass_matrix(st["q"]),
        "C": lambda: robot.coriolis_matrix(st["q"], st["qd"]),
        "N": lambda: robot.gravity_vector(st["q"]),
        "ID": lambda: robot.inverse_dynamics(st["q"], st["qd"], st["qdd"]),
        "FD": lambda: robot.forward_dynamics(st["q"], st["qd"], st["tau"]),
        "K": lambda: robot.kinetic_energy(st["q"], st["qd"]),
        "P": lambda: robot.potential_energy(st["q"]),
    }
    return {t: calls[t]() for t in terms}


def _states_of(plan: _Plan, k: int, given: Mapping[str, np.ndarray] | None) -> dict[str, np.ndarray]:
    if given is None:
        return chunk_states(plan, k)
    st = {name: np.asarray(x, dtype=float) for name, x in given.items()}
    if plan.floating and "q" in st:  # given lazily (Dask, Zarr): checked here, chunk by chunk
        s, e = plan.bounds(k)
        _check_quaternions(st["q"], f"samples['q'] (rows {s} to {e - 1})")
    return st


def _check_quaternions(q: np.ndarray, name: str) -> None:
    """:func:`liescrew.multibody.floating.check_quaternions` as a :class:`SweepError`, on the finite rows (a row with NaN or
    inf is a NaN row of the result, as everywhere: see :func:`liescrew.api.policy.governed`)."""
    try:
        floating.check_quaternions(q[np.isfinite(q).all(axis=-1)], name)
    except ValueError as e:
        raise SweepError(f"{e} (the robot is floating: q = (p, quaternion wxyz, joints))") from None


def _chunk_arrays(robot: Robot, plan: _Plan, k: int, given=None) -> dict[str, np.ndarray]:
    """Chunk ``k``'s states and terms, for the in-memory result."""
    st = _states_of(plan, k, given)
    res = _terms(robot, plan.terms, st)
    return {**{s: st[s] for s in plan.states}, **res}


def _chunk_shares(robot: Robot, plan: _Plan, k: int, given=None) -> dict[str, np.ndarray]:
    """Chunk ``k``'s share of the reductions only (only the terms they need are computed)."""
    st = _states_of(plan, k, given)
    need = tuple(t for t in TERMS if t in {REDUCTION_NEEDS[r] for r in plan.reduce})
    return reductions.shares(plan.reduce, plan.bounds(k)[0], st, _terms(robot, need, st))


def _chunk_store(robot: Robot, plan: _Plan, k: int, given=None) -> dict[str, np.ndarray]:
    """Computes chunk ``k``, writes its states, terms and shares into the store, then its completion flag."""
    import zarr

    st = _states_of(plan, k, given)
    res = _terms(robot, plan.terms, st)
    s, e = plan.bounds(k)
    shares = reductions.shares(plan.reduce, s, st, res)
    g: Any = zarr.open_group(plan.out, mode="r+")  # zarr's own types do not narrow to arrays
    for name in plan.states:
        g[name][s:e] = st[name]
    for name in plan.terms:
        g[name][s:e] = res[name]
    meta = g["_sweep"]
    for name, value in shares.items():
        meta[name][k] = value
    meta["done"][k] = 1  # last: a chunk without its flag is recomputed on resume
    return shares


# ---------------------------------------------------------------------------------------------- the result
class SweepResult(Mapping):
    """A mapping ``name -> Dask array`` of the states used (``q``, ``qd``, ``qdd``, ``tau``) and the terms
    (``M``, ``ID``, …), leading axis the sample; lazy without ``out=``, read from the store with it.

    ``reductions``: the merged reductions (see the module's docstring); ``store``: the Zarr store's path or
    ``None``; ``chunks``, ``computed``, ``skipped``: chunks in all, computed by this call, found finished in
    the store; ``seconds``: wall time of this call; ``attrs``: the store's attributes (or what they would be)."""

    def __init__(
        self,
        arrays: dict,
        reductions: dict,
        store: str | None,
        chunks: int,
        computed: int,
        skipped: int,
        seconds: float,
        attrs: dict,
        scheduler: Any,
    ) -> None:
        self._arrays = arrays
        self.reductions, self.store, self.chunks = reductions, store, chunks
        self.computed, self.skipped, self.seconds, self.attrs = computed, skipped, seconds, attrs
        self._scheduler = scheduler

    def __getitem__(self, key: str):
        return self._arrays[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._arrays)

    def __len__(self) -> int:
        return len(self._arrays)

    def compute(self) -> dict[str, np.ndarray]:
        """Every array as NumPy, computed together (each chunk once) on the sweep's scheduler."""
        import dask

        names = list(self._arrays)
        with _scheduler(self._scheduler) as (client, local):
            if client is not None:
                values = client.compute([self._arrays[k] for k in names], sync=True)
            else:
                values = dask.compute(*(self._arrays[k] for k in names), scheduler=local)
        return dict(zip(names, values))

    def __repr__(self) -> str:
        where = f"store {self.store!r}" if self.store else "in memory"
        return (
            f"SweepResult({', '.join(f'{k}{tuple(v.shape)}' for k, v in self._arrays.items())}; {where}; "
            f"reductions: {', '.join(self.reductions) or 'none'})"
        )


# ---------------------------------------------------------------------------------------------- checks
def _check_args(robot: Robot, terms, chunk, reduce, quantiles) -> tuple[tuple, tuple, int, tuple]:
    if not isinstance(robot, Robot):
        raise SweepError(f"robot must be a liescrew.Robot, got {type(robot).__name__}")
    terms = (terms,) if isinstance(terms, str) else tuple(terms)
    bad = [t for t in terms if t not in TERMS]
    if bad or not terms:
        raise SweepError(
            f"terms: unknown term(s) {', '.join(map(repr, bad)) or '(none given)'}: choose from {', '.join(TERMS)}"
        )
    terms = tuple(t for t in TERMS if t in terms)  # canonical order, no duplicates
    reduce = (reduce,) if isinstance(reduce, str) else tuple(reduce or ())
    bad = [r for r in reduce if r not in REDUCTIONS]
    if bad:
        raise SweepError(
            f"reduce: unknown reduction(s) {', '.join(map(repr, bad))}: choose from {', '.join(REDUCTIONS)}"
        )
    reduce = tuple(r for r in REDUCTIONS if r in reduce)
    for r in reduce:
        if REDUCTION_NEEDS[r] not in terms:
            raise SweepError(f"reduction {r!r} needs the term {REDUCTION_NEEDS[r]!r} in terms (got {', '.join(terms)})")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise SweepError(f"chunk must be a positive number of states, got {chunk!r}")
    try:
        chunk = checks.count(chunk, "chunk", what="states")
    except (TypeError, ValueError) as e:
        raise SweepError(str(e)) from None
    try:
        levels = tuple(checks.number(x, "quantiles", low=0.0, high=1.0) for x in quantiles)
    except (TypeError, ValueError):
        levels = ()
    if not levels:
        raise SweepError(f"quantiles must be levels in [0, 1], got {quantiles!r}")
    return terms, reduce, int(chunk), levels


def _ranges(robot: Robot, ranges: Mapping | None) -> tuple[dict, dict]:
    """Default ranges of the uniform draw, overridden by ``ranges``: ``q`` over the joints ``(n,)``; ``qd, qdd,
    tau`` over the velocity coordinates ``(nv,)``, a floating base's six first; ``base_position`` ``(3,)``."""
    n = robot.dof
    lo, hi = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    limited = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    vel = np.asarray(robot.velocity_limit, float)
    eff = np.asarray(robot.effort_limit, float)
    vel = np.where(np.isfinite(vel) & (vel > 0), vel, QD_RANGE)
    eff = np.where(np.isfinite(eff) & (eff > 0), eff, TAU_RANGE)
    acc = np.full(n, QDD_RANGE)
    if robot.floating:  # the base's twist, its rate and its wrench first
        vel, acc, eff = (
            np.concatenate([np.full(6, b), x]) for b, x in ((QD_RANGE, vel), (QDD_RANGE, acc), (TAU_RANGE, eff))
        )
    low = {"q": np.where(limited, lo, -np.pi), "qd": -vel, "qdd": -acc, "tau": -eff}
    high = {"q": np.where(limited, hi, np.pi), "qd": vel, "qdd": acc, "tau": eff}
    if robot.floating:
        low["base_position"], high["base_position"] = np.full(3, -BASE_POSITION_RANGE), np.full(3, BASE_POSITION_RANGE)
    for name, value in (ranges or {}).items():
        if name not in RANGES or (name == "base_position" and not robot.floating):
            extra = "" if robot.floating else " (base_position: for a floating robot only)"
            raise SweepError(
                f"ranges: unknown state {name!r}: choose from {', '.join(RANGES if robot.floating else STATES)}{extra}"
            )
        n = len(low[name])
        what = {
            "q": "one per joint: the base's orientation is always uniformly random"
            + (", its position is ranges['base_position']" if robot.floating else ""),
            "base_position": "x, y, z",
        }.get(name, "one per joint" if not robot.floating else "6 for the base (ω, v) then one per joint")
        try:
            if np.ndim(value) == 0 or (np.ndim(value) == 1 and len(value) == n and not isinstance(value, tuple)):
                a = np.abs(np.broadcast_to(np.asarray(value, float), (n,)))
                pair = (-a, a)
            else:
                a, b = value
                pair = (np.broadcast_to(np.asarray(a, float), (n,)), np.broadcast_to(np.asarray(b, float), (n,)))
        except (TypeError, ValueError):
            raise SweepError(
                f"ranges[{name!r}] must be a bound a (for [-a, a]) or a pair (low, high), each a number "
                f"or {n} values ({what}), got {value!r}"
            ) from None
        if not (np.all(np.isfinite(pair[0])) and np.all(np.isfinite(pair[1])) and np.all(pair[0] <= pair[1])):
            raise SweepError(f"ranges[{name!r}] must be finite with low <= high, got {value!r}")
        low[name], high[name] = np.array(pair[0]), np.array(pair[1])
    return low, high


def _given_states(samples, robot: Robot, need: Sequence[str], chunk: int):
    """Given states (a mapping of NumPy or Dask arrays, or a Zarr group or its path) as Dask arrays chunked by
    ``chunk``, ``q`` ``(B, nq)`` and the others ``(B, nv)``; returns (count, {name: dask array}). A floating
    robot's quaternions are checked here when ``q`` is a NumPy array, else in each chunk's task."""
    import dask.array as da

    if isinstance(samples, (str, os.PathLike)):
        import zarr

        try:
            samples = zarr.open_group(str(samples), mode="r")
        except Exception as e:  # noqa: BLE001 - zarr raises several kinds
            raise SweepError(f"samples: cannot open the Zarr store {str(samples)!r}: {e}") from None
    if hasattr(samples, "array_keys"):  # a Zarr group
        samples = {name: samples[name] for name in samples.array_keys() if name in STATES}
    if not isinstance(samples, Mapping):
        raise SweepError(
            f"samples must be a positive count, a mapping of arrays named {', '.join(STATES)}, or a "
            f"Zarr store holding them; got {type(samples).__name__}"
        )
    bad = [k for k in samples if k not in STATES]
    if bad:
        raise SweepError(f"samples: unknown state(s) {', '.join(map(repr, bad))}: the names are {', '.join(STATES)}")
    missing = [s for s in need if s not in samples]
    if missing:
        raise SweepError(f"samples: the terms asked for need the state(s) {', '.join(missing)}, which are not given")
    arrays = {}
    for name in need:
        x, n = samples[name], robot.nq if name == "q" else robot.nv
        if isinstance(x, np.ndarray) or not hasattr(x, "shape"):  # in memory (else a Dask or Zarr array)
            try:
                x = np.asarray(x, dtype=float)
            except (TypeError, ValueError) as e:
                raise SweepError(f"samples[{name!r}] must be an array of numbers (B, {n}): {e}") from None
        if len(x.shape) != 2 or x.shape[1] != n:
            raise SweepError(
                f"samples[{name!r}] must have shape (B, {n}) ({robot._describe(name, n)}), got {tuple(x.shape)}"
            )
        if name == "q" and robot.floating and isinstance(x, np.ndarray):
            _check_quaternions(x, "samples['q']")
        x = x if isinstance(x, da.Array) else da.from_array(x, chunks=(chunk, n))
        arrays[name] = x.astype(float).rechunk((chunk, n))
    sizes = {x.shape[0] for x in arrays.values()}
    if len(sizes) != 1:
        raise SweepError(
            f"samples: the states have different lengths: "
            f"{', '.join(f'{k}{tuple(v.shape)}' for k, v in arrays.items())}"
        )
    total = sizes.pop()
    if total < 1:
        raise SweepError("samples: the given states are empty (0 rows)")
    return total, arrays


def _given_print(arrays: Mapping) -> str:
    """A hash of the given states' first and last rows (for a resumed sweep: the same inputs, cheaply)."""
    import hashlib

    h = hashlib.sha256()
    for name in sorted(arrays):
        x = arrays[name]
        h.update(name.encode() + repr(tuple(x.shape)).encode())
        h.update(np.asarray(x[:8], dtype="<f8").tobytes() + np.asarray(x[-8:], dtype="<f8").tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------------------------- the store
def _attrs(robot: Robot, plan: _Plan, levels: Sequence[float], given_print: str | None) -> dict:
    from liescrew._version import __version__

    sweep = {
        "format": FORMAT,
        "samples": plan.total,
        "chunk": plan.chunk,
        "terms": list(plan.terms),
        "states": list(plan.states),
        "reduce": list(plan.reduce),
        "quantiles": list(levels),
        "quantile_accuracy": reductions.QUANTILE_ACCURACY,
    }
    if given_print is None:
        sweep.update(seed=plan.seed, ranges={s: [plan.low[s].tolist(), plan.high[s].tolist()] for s in plan.low})
    else:
        sweep.update(given_states=given_print)
    return {
        "robot": robot.name,
        "floating": bool(robot.floating),
        "joint_names": list(robot.joint_names),
        "q_names": list(floating.configuration_names(robot)),
        "coordinate_names": list(floating.velocity_names(robot)),
        "robot_hash": robot_hash(robot),
        "liescrew_version": __version__,
        "liescrew_sweep": sweep,
    }


def _base(floating_base: bool) -> str:
    return "floating base" if floating_base else "fixed base"


def _open_store(out, robot: Robot, plan: _Plan, attrs: dict) -> np.ndarray:
    """Creates the store, or checks that an existing one was written by the same sweep; returns ``done``."""
    import zarr

    path = Path(out)
    try:
        if path.exists() and not path.is_dir():
            raise SweepError(f"out={str(out)!r} is a file, not a Zarr store (a directory)")
        fresh = not path.exists() or not any(path.iterdir())
        if fresh:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / f".write-test-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
    except OSError as e:
        raise SweepError(f"out={str(out)!r} is not writable: {e.strerror or e}") from None
    if not fresh:
        try:
            g: Any = zarr.open_group(str(path), mode="r+")
            have: dict[str, Any] = dict(g.attrs)
        except Exception:  # noqa: BLE001
            raise SweepError(
                f"out={str(out)!r} exists and is not a Zarr store: choose another path or remove it"
            ) from None
        if "liescrew_sweep" not in have:
            raise SweepError(
                f"out={str(out)!r} is a Zarr store that no liescrew sweep wrote: refusing to write into "
                "it; choose another path or remove it"
            )
        if have.get("robot_hash") != attrs["robot_hash"]:
            old_base = bool(have.get("floating", False))  # a store that does not say holds a fixed robot
            there = len(have.get("q_names", have.get("joint_names", [])))
            why = (
                f" (a {_base(old_base)} there, a {_base(robot.floating)} here: q has {plan.nq} values here, "
                f"{there} there)"
                if old_base != robot.floating
                else ""
            )
            raise SweepError(
                f"out={str(out)!r} holds a sweep of another robot ({have.get('robot')!r}, "
                f"{_base(old_base)}, hash {str(have.get('robot_hash'))[:12]}…) than {robot.name!r} "
                f"({_base(robot.floating)}, hash {attrs['robot_hash'][:12]}…){why}: refusing to mix "
                "them; choose another out or remove it"
            )
        if have.get("liescrew_version") != attrs["liescrew_version"]:
            raise SweepError(
                f"out={str(out)!r} was written by liescrew {have.get('liescrew_version')}, this is "
                f"{attrs['liescrew_version']}: refusing to mix them; choose another out or remove it"
            )
        old, new = have["liescrew_sweep"], attrs["liescrew_sweep"]
        diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        if diff:
            raise SweepError(
                f"out={str(out)!r} holds a sweep with other arguments ({', '.join(diff)} differ): a "
                "resumed sweep must be started with the same ones; choose another out or remove it"
            )
        if "_sweep" in g and "done" in g["_sweep"]:
            return np.asarray(g["_sweep"]["done"][:], dtype=bool)
        # the store's creation was interrupted: lay it out again (no chunk can be finished)
    g = zarr.open_group(str(path), mode="a")
    g.attrs.update(attrs)
    N, n, c = plan.total, plan.nv, plan.chunk
    for name in plan.states:
        w = plan.width(name)
        g.create_array(name, shape=(N, w), chunks=(c, w), dtype="f8", fill_value=np.nan, overwrite=True)
    for name in plan.terms:
        tail = _tail(name, n)
        g.create_array(name, shape=(N,) + tail, chunks=(c,) + tail, dtype="f8", fill_value=np.nan, overwrite=True)
    meta = g.require_group("_sweep")
    for name, (shape, dtype) in reductions.partial_shapes(plan.reduce, plan.nv, plan.nq).items():
        meta.create_array(name, shape=(plan.chunks,) + shape, chunks=(1,) + shape, dtype=dtype, overwrite=True)
    meta.create_array("done", shape=(plan.chunks,), chunks=(1,), dtype="u1", fill_value=0, overwrite=True)
    return np.zeros(plan.chunks, dtype=bool)


def _stored_shares(out: str, plan: _Plan, done: np.ndarray, acc: dict | None) -> dict | None:
    """Merges the shares of the chunks already finished in the store, a block of chunks at a time."""
    import zarr

    meta: Any = zarr.open_group(out, mode="r")["_sweep"]
    names = list(reductions.partial_shapes(plan.reduce, plan.nv, plan.nq))
    if not names:
        return acc
    idx = np.nonzero(done)[0]
    for a in range(0, len(idx), 64):
        ks = idx[a : a + 64]
        block = {name: meta[name].get_orthogonal_selection((ks,)) for name in names}
        for r in range(len(ks)):
            acc = reductions.merge(acc, {name: block[name][r] for name in names})
    return acc


# ---------------------------------------------------------------------------------------------- schedulers
def _probe(address: str, timeout: float) -> None:
    """Checks within ``timeout`` seconds that a Dask scheduler listens at a ``tcp://host:port`` address: it
    accepts the connection and sends, unasked, the first frame of its handshake (distributed's TCP framing: a
    uint64 byte count, then a uint64 number of frames — small numbers). A peer that says nothing, or that sends
    anything else (an SSH or HTTP banner), is a ``ConnectionError`` naming the address, before distributed would
    wait forever or read a banner as a frame length. Other protocols (``tls://``, ``ucx://``, …) are left to
    distributed's own timeout."""
    import socket
    import struct
    from urllib.parse import urlsplit

    if not address.startswith("tcp://"):
        return
    try:
        parts = urlsplit(address)
        host, port = parts.hostname, parts.port
    except ValueError as e:
        raise SweepError(f"scheduler: cannot read the address {address!r} ({e}); expected tcp://host:port") from None
    if not host or port is None:
        raise SweepError(f"scheduler: the address {address!r} has no host or port; expected tcp://host:port")
    deadline = time.monotonic() + timeout
    head = b""
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            while len(head) < 16:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                sock.settimeout(left)
                try:
                    data = sock.recv(16 - len(head))
                except TimeoutError:
                    break
                if not data:
                    break
                head += data
                if len(head) >= 8 and struct.unpack("=Q", head[:8])[0] > 2**32:
                    break  # not a frame length: no need to wait for more
    except OSError as e:
        raise ConnectionError(
            f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
            f"({type(e).__name__}: {e}); is it running, and is the address right?"
        ) from None
    nbytes, frames = struct.unpack("=QQ", head) if len(head) == 16 else (None, None)
    if nbytes is None or not (8 <= nbytes <= 2**32 and 1 <= frames <= 2**16 and 8 * (1 + frames) <= nbytes):
        said = "said nothing" if not head else f"sent {head[:16]!r}"
        raise ConnectionError(
            f"the peer at {address} is not a Dask scheduler: it accepted the connection but "
            f"{said} within {timeout:g} s where a scheduler sends its handshake; is the address "
            "right (the scheduler's port, often 8786)?"
        )


class _scheduler:
    """``with _scheduler(spec) as (client, local)``: a ``distributed.Client`` (made from an address, closed at
    the end) or the name of a local Dask scheduler."""

    LOCAL = ("threads", "processes", "synchronous", "sync", "single-threaded")

    def __init__(self, spec: Any, timeout: float = 5.0) -> None:
        self.spec, self.timeout, self.own = spec, timeout, None

    def __enter__(self):
        spec = self.spec
        if spec is None:
            return None, LOCAL_SCHEDULER
        if isinstance(spec, str) and spec in self.LOCAL:
            return None, spec
        if isinstance(spec, str):
            try:
                from distributed import Client
            except ImportError:
                raise SweepError('a scheduler address needs distributed: pip install -e ".[sweep]"') from None
            address = spec if "://" in spec else f"tcp://{spec}"
            _probe(address, self.timeout)
            try:
                self.own = Client(address, timeout=self.timeout, set_as_default=False)
            except (OSError, TimeoutError, MemoryError, ValueError) as e:
                raise ConnectionError(
                    f"cannot reach the Dask scheduler at {address} within {self.timeout:g} s "
                    f"({type(e).__name__}: {e}); is it running, and is the address right?"
                ) from None
            return self.own, None
        if hasattr(spec, "submit") and hasattr(spec, "compute"):  # a distributed.Client
            return spec, None
        raise SweepError(
            f"scheduler must be None, one of {', '.join(self.LOCAL)}, an address such as "
            f"'tcp://host:8786', or a distributed.Client; got {spec!r}"
        )

    def __exit__(self, *exc) -> None:
        if self.own is not None:
            self.own.close()


def _progress_callable(progress, label: str = "sweeping") -> Callable[[int, int], None] | None:
    if progress is None or progress is False:
        return None
    if progress is True:
        from liescrew.tools.simulate import _Progress

        bar: dict = {}

        def draw(done: int, total: int) -> None:
            if "bar" not in bar:
                bar["bar"] = _Progress(total, True, label)
            bar["bar"](done)

        return draw
    if callable(progress):
        return progress
    raise SweepError(f"progress must be True, False or a callable (done, total), got {progress!r}")


def _run(tasks: list, client, local: str | None, on_share: Callable[[dict], None], tick: Callable[[], None]) -> None:
    """Computes the chunk tasks (Dask delayed), handing each result to ``on_share`` as it arrives."""
    import dask

    if not tasks:
        return
    if client is not None:
        from distributed import as_completed

        futures = client.compute(tasks)
        try:
            for fut in as_completed(futures, loop=client.loop):
                on_share(fut.result())
                fut.release()
                tick()
        except BaseException:
            client.cancel(futures)
            raise
        return
    from dask.callbacks import Callback

    keys = {t.key for t in tasks}

    class _Tick(Callback):
        def _posttask(self, key, result, dsk, state, id):  # noqa: A002 - dask's name
            if key in keys:
                tick()

    workers = os.cpu_count() or 1
    wave = 4 * workers  # results are merged a wave at a time: memory bounded by the wave, not the sweep
    pool = None
    if local == "processes":  # one pool for the whole sweep (Dask would start one per compute call)
        from concurrent.futures import ProcessPoolExecutor

        from dask.multiprocessing import get_context

        pool = ProcessPoolExecutor(workers, mp_context=get_context())
    try:
        with _Tick():
            for a in range(0, len(tasks), wave):
                extra = {"pool": pool} if pool is not None else {}
                for share in dask.compute(*tasks[a : a + wave], scheduler=local, num_workers=workers, **extra):
                    on_share(share)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)


# ---------------------------------------------------------------------------------------------- the sweep
def _require_dask() -> None:
    for name in ("dask", "dask.array", "zarr"):
        try:
            __import__(name)
        except ImportError:
            raise ImportError(
                f'liescrew.tools.sweep needs dask, distributed and zarr ({name} is missing): pip install -e ".[sweep]"'
            ) from None


def estimate(
    plan_or_robot, samples: int | None = None, terms: Sequence[str] = ("M", "C", "N", "ID"), chunk: int = DEFAULT_CHUNK
) -> dict:
    """What a sweep would take, before it starts: ``tasks`` (chunks), ``task_bytes`` (memory one chunk task holds:
    its four drawn states and its terms, 8 bytes a number, twice over for the batched kernels' temporaries) and
    ``total_bytes`` (the arrays of every state: what a store holds or ``compute()`` returns). Give a plan, or a
    robot with ``samples``, ``terms`` and ``chunk``."""
    if isinstance(plan_or_robot, _Plan):
        plan = plan_or_robot
        nq, nv, total, chunk, terms = plan.nq, plan.nv, plan.total, plan.chunk, plan.terms
    else:
        robot = plan_or_robot
        if samples is None:
            raise TypeError("estimate(robot, samples, ...): give the number of samples with a robot")
        nq, nv, total = robot.nq, robot.nv, int(samples)
    per_state = nq + 3 * nv + sum(int(np.prod(_tail(t, nv))) for t in terms)
    tasks = -(-total // chunk)
    return {"tasks": tasks, "task_bytes": 2 * 8 * per_state * min(chunk, total), "total_bytes": 8 * per_state * total}


def _refuse_oversized(plan: _Plan) -> None:
    """Refuses, before anything is built or submitted, more than :data:`MAX_TASKS` tasks or a chunk task above the
    memory bound shared by the cores (see :func:`estimate`)."""
    e = estimate(plan)
    if e["tasks"] > MAX_TASKS:
        need = -(-plan.total // MAX_TASKS)
        raise SweepError(
            f"samples={plan.total:.6g} in chunks of {plan.chunk} is {e['tasks']:.3g} tasks (more than "
            f"{MAX_TASKS:,}): use chunk ≥ {need:,} or fewer samples"
        )
    workers = os.cpu_count() or 1
    bound = checks.max_bytes()
    if bound and e["task_bytes"] * workers > bound:
        raise SweepError(
            f"chunk={plan.chunk}: one task would hold about {checks._human(e['task_bytes'])} "
            f"({workers} at once on this machine: more than {checks._human(bound)}); use a smaller "
            "chunk (or raise LIESCREW_MAX_BYTES)"
        )


def _prepare(robot: Robot, samples, terms, chunk, out, seed, reduce, ranges, quantiles):
    """Checks the arguments; returns the plan, the given states (Dask arrays) or ``None``, the store's
    attributes and the quantile levels."""
    terms, reduce, chunk, levels = _check_args(robot, terms, chunk, reduce, quantiles)
    need = tuple(s for s in STATES if any(s in NEEDS[t] for t in terms))
    given = None
    if isinstance(samples, (bool, float)) or (isinstance(samples, (int, np.integer)) and samples < 1):
        raise SweepError(f"samples must be a positive whole number of states (or given states), got {samples!r}")
    try:
        seed = checks.seed(seed)
        if isinstance(samples, (int, np.integer)):
            checks.count(samples, "samples", what="states")
    except (TypeError, ValueError) as e:
        raise SweepError(str(e)) from None
    if isinstance(samples, (int, np.integer)):
        total = int(samples)
        low, high = _ranges(robot, ranges)
    else:
        if ranges:
            raise SweepError("ranges applies to drawn states only, not to given samples")
        total, given = _given_states(samples, robot, need, chunk)
        low = high = {}
    chunk = min(chunk, total)  # a chunk larger than the sweep is the whole sweep (the store's chunks too)
    plan = _Plan(
        nq=robot.nq,
        nv=robot.nv,
        floating=bool(robot.floating),
        total=total,
        chunk=chunk,
        seed=int(seed),
        terms=terms,
        states=need,
        reduce=reduce,
        low=low,
        high=high,
        given=given is not None,
        out=None if out is None else str(out),
    )
    _refuse_oversized(plan)
    attrs = _attrs(robot, plan, levels, None if given is None else _given_print(given))
    return plan, given, attrs, levels


def sweep(
    robot: Robot,
    samples,
    terms: Sequence[str] = ("M", "C", "N", "ID"),
    chunk: int = DEFAULT_CHUNK,
    out: str | os.PathLike | None = None,
    scheduler: Any = None,
    seed: int = 0,
    reduce: Sequence[str] = (),
    *,
    ranges: Mapping | None = None,
    quantiles: Sequence[float] = DEFAULT_QUANTILES,
    progress: bool | Callable[[int, int], None] = False,
    connect_timeout: float = 5.0,
) -> SweepResult:
    """Evaluates ``terms`` of ``robot`` over many states, in chunks of ``chunk`` states, on Dask.

    Sizes: ``n = robot.dof`` joints; ``nq = robot.nq``, ``nv = robot.nv`` (both ``n`` for a fixed robot;
    ``7 + n`` and ``6 + n`` for a floating one, see :mod:`liescrew.multibody.floating`).

    ``samples``: a count ``B`` of states drawn uniformly — ``q`` within the joint limits (``[-π, π]`` without),
    ``qd`` within ``±velocity limit`` (``±π``), ``qdd`` within ``±10``, ``tau`` within ``±effort limit``
    (``±10``) — ranges that ``ranges={"qd": 0.5, "tau": (low, high)}`` overrides (a bound ``a`` means
    ``[-a, a]``; a number, or one value per joint for ``q`` and ``nv`` values for the others); or given
    states: a mapping of NumPy or Dask arrays named ``q (B, nq), qd, qdd, tau (B, nv)`` (those the terms need),
    or a Zarr store (path or group) holding them. A floating robot's drawn ``q`` is
    :meth:`Robot.random_configuration`'s: the joints as above, the base position uniform in
    ``±BASE_POSITION_RANGE`` (1 m) per axis (``ranges={"base_position": a or (low, high)}``, 3 values), a
    uniformly random orientation; its base twist ``(ω, v)`` is drawn within ``±π`` (rad/s, m/s), the twist's
    rate within ``±10``, the base wrench ``(m, f)`` (for ``FD``) within ``±10`` — as for a joint without limits;
    the first six of ``nv`` values in ``ranges`` set them. Given base quaternions must have norm 1 (to
    ``floating.QUATERNION_TOLERANCE``): a NumPy ``q`` is checked at once, a lazy one (Dask, Zarr) in each
    chunk's task, the error naming its rows.

    ``terms``: any of ``M`` ``(B, nv, nv)``, ``C`` ``(B, nv, nv)``, ``N`` ``(B, nv)``, ``ID`` (τ from ``q, qd,
    qdd``, ``(B, nv)``), ``FD`` (q̈ from ``q, qd, tau``, ``(B, nv)``), ``K``, ``P`` ``(B,)``. For a floating
    robot ``ID``'s first six columns are the wrench on the free base that the drawn base acceleration needs.

    ``out``: a directory for a Zarr store holding one array per term under its name, the states used under
    ``q, qd, qdd, tau``, and the attributes ``floating``, ``joint_names``, ``q_names`` (``nq`` labels: ``base.x``
    … ``base.qz`` first when floating), ``coordinate_names`` (``nv`` labels: ``base.ωx`` … ``base.vz`` first),
    ``robot_hash`` (:func:`robot_hash`), ``liescrew_version``; a store left by an interrupted sweep with the same
    arguments is resumed, one written for another robot (the same URDF fixed instead of floating too), version
    or arguments is refused. On a cluster, the workers write the chunks themselves:
    ``out`` must be on a file system that every worker sees. Without ``out`` the arrays are lazy Dask arrays.

    ``scheduler``: ``None`` (Dask's local scheduler, :data:`LOCAL_SCHEDULER`), ``"threads"``, ``"processes"``,
    ``"synchronous"``, an address ``"tcp://host:8786"`` (reached within ``connect_timeout`` seconds or
    ``ConnectionError``) or a ``distributed.Client``. The robot is one key of the graph: shipped once.

    ``reduce``: any of ``max_abs_tau``, ``quantiles`` (at ``quantiles`` levels), ``cond_M``; computed now
    (without keeping the states when there is no ``out``) into ``result.reductions``, ``nv`` rows labelled by
    ``coordinates`` (see :func:`liescrew.tools.reductions.summary`); for a floating robot the six base rows of
    ``max_abs_tau`` are the largest components of the base wrench ``(m, f)`` that ``ID`` needs — what contacts
    or a support would have to supply, not a motor.

    ``progress``: ``True`` for a bar on stderr, or a callable ``(chunks done, chunks) -> None``.
    Raises :class:`SweepError` (a ``ValueError``) for bad arguments or a store that does not match, before
    anything is submitted: ``samples`` a whole number in ``[1, 10¹²]`` (:data:`liescrew.multibody.checks.MAX_SAMPLES`),
    ``chunk`` ≥ 1, ``seed`` in ``[0, 2⁶³ − 1]``, ``connect_timeout`` > 0, and a plan of more than
    :data:`MAX_TASKS` tasks or a chunk task above the memory bound (:func:`estimate`) refused with what to change.
    Rows whose τ or M is not finite are skipped by the reductions and counted (:mod:`liescrew.tools.reductions`).
    """
    t0 = time.perf_counter()
    _require_dask()
    try:
        connect_timeout = checks.number(connect_timeout, "connect_timeout", positive=True)
    except (TypeError, ValueError) as e:
        raise SweepError(str(e)) from None
    plan, given, attrs, levels = _prepare(robot, samples, terms, chunk, out, seed, reduce, ranges, quantiles)
    tick_cb = _progress_callable(progress, f"sweeping {robot.name}" + (" (floating base)" if robot.floating else ""))
    task = _task_maker(robot, plan, given, attrs, out)
    shares = _Shares(plan, tick_cb)
    with _scheduler(scheduler, connect_timeout) as (client, local):  # connected first: no store for a dead address
        done = np.zeros(plan.chunks, dtype=bool) if out is None else _open_store(out, robot, plan, attrs)
        todo = [k for k in range(plan.chunks) if not done[k]]
        shares.resume(int(done.sum()))
        if out is not None:
            if plan.reduce:
                shares.acc = _stored_shares(str(out), plan, done, shares.acc)
            _run([task(_chunk_store, k, "store") for k in todo], client, local, shares.add, shares.tick)
            arrays = _stored_arrays(str(out), plan)
        else:
            if plan.reduce:
                _run([task(_chunk_shares, k, "reduce") for k in todo], client, local, shares.add, shares.tick)
            arrays = _lazy_arrays(plan, [task(_chunk_arrays, k, "chunk") for k in range(plan.chunks)])
    merged = reductions.summary(plan.reduce, shares.acc, levels, floating.velocity_names(robot))
    return SweepResult(
        arrays,
        merged,
        None if out is None else str(out),
        plan.chunks,
        computed=len(todo) if (out is not None or plan.reduce) else 0,
        skipped=int(done.sum()),
        seconds=time.perf_counter() - t0,
        attrs=attrs,
        scheduler=scheduler,
    )


def _task_maker(robot: Robot, plan: _Plan, given, attrs: dict, out) -> Callable[[Callable, int, str], Any]:
    """``task(fn, k, kind)``: the Dask delayed call ``fn(robot, plan, k, given chunk k or None)``. The robot is
    one key of the graph (shipped once); task keys name the sweep: its arguments, the store and the given
    arrays (Dask names them by content), so that two sweeps never share a key."""
    import dask

    given_blocks = None
    if given is not None:
        delayed = {name: x.to_delayed().ravel() for name, x in given.items()}
        given_blocks = [{name: b[k] for name, b in delayed.items()} for k in range(plan.chunks)]
    names = sorted(x.name for x in given.values()) if given is not None else []
    token = attrs["robot_hash"][:16] + "-" + dask.base.tokenize(attrs["liescrew_sweep"], str(out), names)
    robot_d = dask.delayed(robot, name=f"liescrew-robot-{attrs['robot_hash'][:16]}", traverse=False)

    def task(fn: Callable, k: int, kind: str) -> Any:
        arg = None if given_blocks is None else given_blocks[k]
        return dask.delayed(fn, pure=True)(robot_d, plan, k, arg, dask_key_name=f"liescrew-{kind}-{token}-{k}")

    return task


class _Shares:
    """The reductions' shares merged as the chunks finish (``acc``, ``None`` without reductions), and the count of
    finished chunks reported to the progress callable."""

    def __init__(self, plan: _Plan, tick_cb: Callable[[int, int], None] | None) -> None:
        self.plan, self.tick_cb, self.done = plan, tick_cb, 0
        self.acc: dict | None = None

    def resume(self, done: int) -> None:
        """Starts the count at the ``done`` chunks a store already holds (reported when there are some)."""
        self.done = done
        if self.tick_cb is not None and done:
            self.tick_cb(done, self.plan.chunks)

    def add(self, share: dict) -> None:
        """Merges one chunk's share (:func:`liescrew.tools.reductions.merge`)."""
        self.acc = reductions.merge(self.acc, share) if self.plan.reduce else None

    def tick(self) -> None:
        """Counts one more finished chunk."""
        self.done += 1
        if self.tick_cb is not None:
            self.tick_cb(self.done, self.plan.chunks)


def _stored_arrays(out: str, plan: _Plan) -> dict[str, Any]:
    """The store's states and terms as Dask arrays read from it."""
    import dask.array as da
    import zarr

    stored: Any = zarr.open_group(out, mode="r")
    return {name: da.from_zarr(stored[name]) for name in plan.states + plan.terms}


def _lazy_arrays(plan: _Plan, parts: list) -> dict[str, Any]:
    """The states and terms as lazy Dask arrays ``(total, …)``, one block per chunk task of ``parts``."""
    import dask.array as da

    arrays = {}
    for name in plan.states + plan.terms:
        tail = (plan.width(name),) if name in STATES else _tail(name, plan.nv)
        blocks = []
        for k, p in enumerate(parts):
            start, end = plan.bounds(k)
            blocks.append(da.from_delayed(p[name], shape=(end - start,) + tail, dtype=float))
        arrays[name] = da.concatenate(blocks, axis=0) if len(blocks) > 1 else blocks[0]
    return arrays
