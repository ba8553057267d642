"""Compiled robots: each kernel traced once per robot (:mod:`liescrew.codegen.tracer`), written to a module on disk,
and run three ways from that one source.

- ``"compiled"``: one configuration runs the straight-line code on Python floats with :mod:`math` (no NumPy
  call inside); a batch runs the same code on one NumPy array of shape ``(B,)`` per component, in chunks.
- ``"numba"``: the same code compiled by numba (an optional extra, ``pip install -e ".[fast]"``), for one
  configuration and for a loop over the configurations of a batch (a large batch split over threads), with
  numba's on-disk cache; the straight-line kernel reaches numba as LLVM IR (:mod:`liescrew.codegen.llvm`).
- ``"jax"``: the same code on ``jax.numpy``, ``jax.jit``-compiled (:mod:`liescrew.codegen.jaxgen`; ``pip install -e ".[jax]"``).
- ``"generic"``: no generated code; the kernels run eagerly on NumPy arrays (:mod:`liescrew.api.robot`).

The cache is a folder per robot under ``$LIESCREW_CACHE_DIR`` (default ``~/.cache/liescrew``, or
``$XDG_CACHE_HOME/liescrew``), named by a hash of the model and of liescrew's version. Each file starts with a
line holding the SHA-256 of the rest; a file whose hash does not match is regenerated, never trusted. Files are
written to a temporary name and renamed into place, so two processes compiling the same robot at once each see
either no file or a whole one.

Generation is bounded: a kernel whose program has more than :data:`MAX_OPS` assignments (or, for numba,
:data:`MAX_NUMBA_OPS`) falls back to the next path (numba → compiled → generic); ``benchmarks/RESULTS.md`` has
the measurements these limits come from. The size is estimated from the tree first (:func:`estimate_ops`), so
a kernel far above a limit is never traced.

The cache is never needed for a correct answer: a folder that cannot be written (or a path that is a file) is
worked around in memory, with one :class:`~liescrew.errors.CacheWarning` naming it; a damaged file — liescrew's
own or numba's (``*.nbi``, ``*.nbc``) — is discarded and rebuilt, with a warning.

First use (the default backend, numba, asked for by nobody in particular): a call never waits for a compile. A
kernel is served in tiers: numba from its first call where numba's cache holds it whole (loaded, not compiled);
else the ``compiled`` code, at once where its module is cached, else as soon as the process's background thread
has generated it (a fraction of a second for a small robot); the generic kernels until then. numba itself is
built by a detached process (:func:`_supervise`, :mod:`liescrew.codegen._detached`): in a session of its own, it
outlives the script that asked, one per robot folder at a time (its lock), at a lower priority, bounded in time
and memory; it marks a kernel ready only once every function of it is in numba's cache, and where it fails it
removes what it left half-made and records why (``{name}.numba-failed``: not tried again). A process still
running when it ends switches to numba (:meth:`Compiled.tier`, :func:`backend_status` say what serves a kernel
now; each change is one INFO line). ``LIESCREW_WAIT_FOR_NUMBA=1`` (or :func:`wait_for_numba`) waits for numba
instead; ``backend="numba"`` asked for by name always waits, and raises :class:`~liescrew.errors.BackendError`
where numba cannot run, where the default degrades to ``compiled`` with one
:class:`~liescrew.errors.BackendWarning`.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import logging
import os
import py_compile
import struct
import sys
import tempfile
import threading
import time
import types
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from liescrew.algorithms import aba, contacts, coriolis, crba, derivatives, jacobian, rnea, taskspace
from liescrew.codegen import _detached, llvm, tracer
from liescrew.errors import BackendError, BackendWarning, CacheWarning
from liescrew.multibody import space

log = logging.getLogger("liescrew")

BACKENDS = ("generic", "compiled", "numba", "jax")
FORMAT = 7  # bump when the generated code changes shape: old cache entries are then never read
MAX_OPS = 400_000  # above this, tracing and Python's compiler take longer than the generic path saves
# numba compiles a kernel (its LLVM IR and the loops around it) in 0.2-0.9 ms per generated line on a shared
# 2-core machine (benchmarks/NUMBA_COMPILE.md: Panda's six kernels, 18,786 lines, 9 s; Talos' C, 28,922 lines,
# 14 s and 350 MB), once per robot and kernel, in the background. Above this its memory and time grow past what
# a background compile should take (Talos' derivatives, 49,433 lines, run the compiled code); the task kernels
# (TASK_KINDS: Solo-12's constrained dynamics on four point feet is 14,045 lines) have the same bound.
MAX_NUMBA_OPS = 30_000


def numba_limit(name: str) -> int:
    """The most assignments kernel ``name`` is compiled by numba with (:data:`MAX_NUMBA_OPS`)."""
    return MAX_NUMBA_OPS


# The derivatives on NumPy rows lose to the generic kernels, which are vectorised over the joints, once their
# program is large enough; above MAX_ROWS_OPS[kernel] their batches run the generic path (single calls still run
# the generated code). Measured with the rows in their demand-driven order (tracer.Program._schedule), rows vs
# generic, µs per configuration: the derivatives of Solo-12 floating (14,968 lines) 12.8 vs 18.1 at B = 1,000, of
# a 20-joint random chain (28,773) 21.5 vs 35.1, of Talos (49,433) 73.6 vs 72.0 at B = 1,000 and 78.3 vs 70.2 at
# B = 500. CRBA and C no longer lose at any size measured: a 100-joint chain's CRBA, 251,152 lines, 219 vs 302 at
# B = 2,000 and 251 vs 277 at B = 500; Talos' 5,525 lines, 17.3 vs 25.8.
MAX_ROWS_OPS = {"rnea_derivatives": 40_000}
# On NumPy rows each generated line is one ufunc call on a chunk of b configurations: ~0.3 µs of Python whatever b,
# plus the arithmetic; the generic kernels cost per joint. Measured on the same chunk (compiled / generic time, on
# random chains of 5-100 joints, the 3R arm, UR5 and Panda, b = 100-2,000), the ratio is close to
# (lines per body) · (100 / b)^¼ / ROWS_LINES_PER_BODY[kernel], e.g. RNEA at b = 100: UR5 (93 lines per joint) 0.42,
# Panda (138) 0.66, a 5-joint chain (286) 1.25. From ROWS_MIN_CHUNK configurations a chunk the rows win or tie
# whatever the program (random chains of 20-100 joints at b = 500: 0.92-1.02; at 2,000: 0.55-0.81). A chunk runs
# the rows where it is that large or the estimate is at most 1, else the generic kernels. (Measured in the kernels'
# order, before the demand-driven one: rows now win a little earlier, e.g. Talos' ABA ties at b = 250, loses at 100.)
ROWS_LINES_PER_BODY = {"rnea": 220, "gravity": 70, "aba": 350, "crba": 150, "coriolis": 370, "rnea_derivatives": 630}
ROWS_MIN_CHUNK = 500
# a chunk holds at most ROWS_CHUNK configurations, fewer if its register rows (registers x b x 8 bytes) would
# pass ROWS_BYTES (a 100-joint chain's C has 4,624 registers: chunks of at most 3,628). In the demand-driven
# order longer rows are faster even past the L2 cache (that chain's ABA, 2,895 registers: 0.61 ns a line at
# b = 1,000, 0.51 at 2,000, 0.48 at 4,000), so the bound is on memory, not on speed.
ROWS_CHUNK = 4096
ROWS_BYTES = 2**27


def rows_chunk(registers: int) -> int:
    """Configurations per chunk of the rows form of a program with this many registers."""
    return max(1, min(ROWS_CHUNK, ROWS_BYTES // (8 * max(registers, 1))))


def equal_chunk(B: int, chunk: int) -> int:
    """Configurations per chunk when ``B`` are cut into equal chunks of at most ``chunk`` (a short last chunk
    costs as much as a whole one)."""
    return max(1, -(-B // max(1, -(-B // chunk))))


NUMBA_CHUNK = 1 << 16  # configurations per call of a numba batch (its output stays a few MB)
PARALLEL_MIN = 4096  # numba batches of at least this many configurations use every core
SLOW_COMPILE = 2.0  # seconds: a generation or numba compile that takes longer says so once (logging, INFO)
BACKGROUND_DELAY = 0.02  # seconds after a kernel's first use before the background makes it (the kernels
# asked for in the same moment are made together, one detached numba build for them)

# kernel name -> (batch-last kernel, its arguments, what it returns)
KERNELS: dict[str, tuple[Callable, tuple[str, ...]]] = {
    "rnea": (rnea.rnea, ("q", "qd", "qdd")),
    "gravity": (rnea.gravity, ("q",)),
    "crba": (crba.crba, ("q",)),
    "coriolis": (coriolis.coriolis, ("q", "qd")),
    "aba": (aba.articulated, ("q", "qd", "tau")),
    "rnea_derivatives": (derivatives.rnea_derivatives, ("q", "qd", "qdd")),  # (∂τ/∂q, ∂τ/∂q̇)
}

# The task-space and contact kernels: one per robot and per key (a link and frame, a stacked task, a contact set),
# traced from the functions of liescrew.algorithms.taskspace / contacts that the generic path runs. A kind is
# (kernel function (robot, *batch-last arrays, spec=...) -> (n_out, B), its arguments for a key, the size of
# each extra argument, a lower estimate of the program's assignments per body, the source lines of the checks of
# its one-configuration shortcut (nv, spec) -> lines, read by _single_source).
TASK_KINDS: dict[str, tuple[Callable, Callable, Callable | None, int, Callable]] = {
    "link": (
        taskspace.link_kernel,
        lambda spec: ("q", "qd", "qdd") if spec[0] == "acceleration" else ("q", "qd"),
        None,
        20,
        taskspace.link_checks_source,
    ),
    "operational": (
        taskspace.operational_kernel,
        lambda spec: ("q", "qd") if spec[0] == "bias" else ("q",),
        None,
        60,
        taskspace.operational_checks_source,
    ),
    "constrained": (
        contacts.constrained_kernel,
        lambda spec: ("q", "qd", "tau", "ref") if spec[1] else ("q", "qd", "tau"),
        lambda spec: 3 * len(spec[0]),
        150,
        contacts.constrained_checks_source,
    ),
}
# kernel name -> (kind, spec), and name -> (function, arguments) as KERNELS: filled by task_name
TASK_SPECS: dict[str, tuple[str, tuple]] = {}
TASK_KERNELS: dict[str, tuple[Callable, tuple[str, ...]]] = {}
TASK_ROWS_LINES_PER_BODY = 300  # the rows' estimate (Kernel.runs_batch) of a task kernel: between RNEA's and ABA's


def task_name(kind: str, spec: tuple) -> str:
    """The name of the task kernel ``kind`` of key ``spec`` (a hash of both: a Python name and a file name),
    registered in :data:`TASK_KERNELS`."""
    name = f"{kind}_{hashlib.sha256(repr((kind, spec)).encode()).hexdigest()[:16]}"
    if name not in TASK_KERNELS:
        fn, args = TASK_KINDS[kind][:2]
        TASK_SPECS[name] = (kind, spec)
        TASK_KERNELS[name] = (functools.partial(fn, spec=spec), tuple(args(spec)))
    return name


def has_single(name: str) -> bool:
    """Whether kernel ``name`` has a one-configuration shortcut (``{name}_single``): the core kernels of
    :data:`METHODS`, and the task kernels whose inputs are all states (not a contact set's references)."""
    return name in FAST or (name in TASK_SPECS and all(a in space.STATES for a in TASK_KERNELS[name][1]))


def definition(name: str) -> tuple[Callable, tuple[str, ...]]:
    """``(batch-last function, its arguments)`` of kernel ``name``: :data:`KERNELS` or :data:`TASK_KERNELS`."""
    return KERNELS[name] if name in KERNELS else TASK_KERNELS[name]


def arg_size(robot, name: str, arg: str) -> int:
    """The size of argument ``arg`` of kernel ``name``: ``nq`` for ``q``, ``nv`` for the other states, else
    given by the task kind (a contact set's references)."""
    if arg == "q":
        return robot.nq
    if arg in ("qd", "qdd", "tau"):
        return robot.nv
    kind, spec = TASK_SPECS[name]
    return TASK_KINDS[kind][2](spec)


# The backend table: the public Robot method that each generated kernel answers, with its one-configuration
# shortcut (liescrew.api.policy), on every backend but "generic"
METHODS = {
    "mass_matrix": "crba",
    "coriolis_matrix": "coriolis",
    "gravity_vector": "gravity",
    "inverse_dynamics": "rnea",
    "forward_dynamics": "aba",
}
FAST = tuple(METHODS.values())
# ... and where a kernel goes when a backend cannot run it (the program is above its size limit, a constant
# division by zero): numba to the compiled code, that to the generic kernels (None)
FALLBACK: dict[str, str | None] = {"numba": "compiled", "jax": None, "compiled": None, "generic": None}
# backends whose kernels another module builds from the generated module (robot, name, path, ops, n_out) ->
# Kernel, registered by that module when liescrew is imported (liescrew.codegen.jaxgen: "jax"), so that this one does not
# import it
BUILDERS: dict[str, Callable] = {}


def kernel(robot, name: str) -> Kernel | None:
    """The generated kernel ``name`` that serves ``robot`` on its backend, down the :data:`FALLBACK` chain, or
    ``None``: the generic kernels."""
    backend: str | None = robot.backend
    while backend is not None and backend != "generic":
        k = robot._compiled.get(robot, name, backend)
        if k is not None:
            return k
        backend = FALLBACK[backend]
    return None


# the task kernels' backends: numba, else the compiled code (also for "jax", which has no task kernels yet)
TASK_FALLBACK: dict[str, str | None] = {"numba": "compiled", "jax": "compiled", "compiled": None, "generic": None}


def kernels_for(robot) -> tuple[str, ...]:
    """The kernels a robot has: every one, fixed base or floating."""
    return tuple(KERNELS)


def numba_available() -> bool:
    """Whether numba is installed (not whether it imports: :func:`import_numba`)."""
    return importlib.util.find_spec("numba") is not None


class _Default(str):
    """The default backend's name, ``"numba"``: asked for by nobody in particular, so it is served in tiers
    (a call never waits for numba) and a numba that cannot run degrades to ``"compiled"`` with a warning. It
    equals ``"numba"`` in every comparison."""

    __slots__ = ()


def implicit(backend: str) -> bool:
    """Whether ``backend`` is the default numba (not asked for by name)."""
    return type(backend) is _Default


_NUMBA: list = []  # [numba] or [why it cannot be imported], once tried


def import_numba():
    """numba, imported once per process; :class:`BackendError` saying why where it cannot be (a numba built
    for another NumPy raises ImportError, sometimes something else)."""
    if not _NUMBA:
        try:
            import numba
        except Exception as e:  # noqa: BLE001  (whatever a broken install raises is the reason to give)
            _NUMBA.append(f"{type(e).__name__}: {e}")
        else:
            _NUMBA.append(numba)
    got = _NUMBA[0]
    if isinstance(got, str):
        raise BackendError(f"numba is installed but cannot be imported ({got})")
    return got


def _numba_broken() -> str | None:
    """Why numba cannot run in this process, if that is known already."""
    return _NUMBA[0] if _NUMBA and isinstance(_NUMBA[0], str) else None


def default_backend() -> str:
    """``$LIESCREW_BACKEND`` if set, else ``"numba"`` where numba is installed (and not known to be broken),
    else ``"compiled"``."""
    env = os.environ.get("LIESCREW_BACKEND")
    if env:
        return check_backend(env, "LIESCREW_BACKEND")
    return _Default("numba") if numba_available() and _numba_broken() is None else "compiled"


def check_backend(backend: str, what: str = "backend") -> str:
    """``backend`` if it is one of :data:`BACKENDS` and can run here. ``"numba"`` asked for by name is imported
    now: one that is missing or broken raises :class:`BackendError` (a ``ValueError``) saying why."""
    if implicit(backend):
        return backend
    if backend not in BACKENDS:
        raise ValueError(f"{what} must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}")
    if backend == "jax" and importlib.util.find_spec("jax") is None:
        raise BackendError(f'{what}="jax" needs JAX: pip install -e ".[jax]" (or use "compiled")')
    if backend == "numba":
        if not numba_available():
            raise BackendError(f'{what}="numba" needs numba: pip install -e ".[fast]" (or use "compiled")')
        try:
            import_numba()
        except BackendError as e:
            raise BackendError(
                f'{what}="numba": {e}; use "compiled" (the same generated code, without numba) or repair numba'
            ) from None
    return str(backend)


def wait_requested() -> bool:
    """``$LIESCREW_WAIT_FOR_NUMBA`` is set (and not ``0``): the default backend waits for numba at first use."""
    return os.environ.get("LIESCREW_WAIT_FOR_NUMBA", "") not in ("", "0")


def cache_dir() -> Path:
    env = os.environ.get("LIESCREW_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "liescrew"


@functools.cache
def _kernels_source() -> bytes:
    """The source of every module the generated code is traced from: a changed algorithm is a new cache entry."""
    from liescrew.lie import se3, so3, soa
    from liescrew.multibody import floating, kinematics

    return b"".join(
        Path(m.__file__).read_bytes()
        for m in (
            aba,
            tracer,
            coriolis,
            crba,
            derivatives,
            rnea,
            kinematics,
            so3,
            soa,
            floating,
            space,
            se3,
            jacobian,
            taskspace,
            contacts,
            sys.modules[__name__],
        )
    )


def model_hash(robot) -> str:
    """A hash of everything the generated code depends on: the robot's ``"codegen"`` fields
    (:func:`liescrew.multibody.fingerprint.fingerprint`: the joints, every link's frame, the kinematic and inertial
    arrays, gravity, the armature), liescrew's version and the source of the kernels it is traced from."""
    from liescrew.multibody.fingerprint import fingerprint

    h = _source_hash().copy()
    h.update(fingerprint(robot, "codegen").encode())
    return h.hexdigest()[:24]


@functools.cache
def _source_hash():
    """The SHA-256 state after liescrew's version and the kernels' source (:func:`_kernels_source`, ~285 kB): made
    once per process, copied by every :func:`model_hash`."""
    from liescrew._version import __version__

    h = hashlib.sha256(f"liescrew {__version__} format {FORMAT}\n".encode())
    h.update(_kernels_source())
    return h


def robot_folder(robot) -> Path:
    """The robot's folder in the cache, named by the model's hash."""
    return cache_dir() / f"{_safe(robot.name)}-{model_hash(robot)}"


class Kernel:
    """One kernel of one robot: ``single(*xs)`` on ``(n,)`` arrays, ``batch(*xs)`` on ``(B, n)`` arrays, giving
    ``(B, n_out)`` (``None``: batches run the generic kernels, see :data:`MAX_ROWS_OPS`), ``fast(*xs)`` the
    one-configuration shortcut of the robot's methods (see :func:`_fast`).
    ``path`` is the module's file, ``ops`` the number of assignments, ``how`` what runs (``"python"``,
    ``"numba"`` or ``"jax"``), ``chunk`` the configurations per chunk of ``batch``, ``bodies`` the moving bodies (a free base is one)."""

    def __init__(
        self,
        name: str,
        n_out: int,
        single: Callable,
        batch: Callable,
        path: Path,
        ops: int,
        how: str,
        fast: Callable,
        chunk: int,
        bodies: int,
    ):
        self.name, self.n_out, self.single, self.batch, self.path, self.ops, self.how, self.fast, self.chunk = (
            name,
            n_out,
            single,
            batch,
            path,
            ops,
            how,
            fast,
            chunk,
        )
        self.bodies = max(1, bodies)

    def runs_batch(self, B: int) -> bool:
        """Whether a batch of ``B`` configurations runs ``batch`` (else the generic kernels are faster): numba
        always; NumPy rows for chunks of :data:`ROWS_MIN_CHUNK` or more, or where the measured estimate says so
        (:data:`ROWS_LINES_PER_BODY`)."""
        if self.batch is None or B < 1:
            return False
        b = equal_chunk(B, self.chunk)  # the configurations per chunk of ``batch``
        return (
            self.how in ("numba", "jax")
            or b >= ROWS_MIN_CHUNK
            or self.ops / self.bodies * (100 / b) ** 0.25
            <= ROWS_LINES_PER_BODY.get(self.name, TASK_ROWS_LINES_PER_BODY)
        )


_MISSING = object()


class Compiled:
    """The kernels of one robot, generated lazily (only those a call needs) and kept for the robot's life.

    Held by :class:`liescrew.Robot`; pickling drops the compiled functions (they are rebuilt from the cache).
    On the default numba (:func:`implicit`) a kernel is served in tiers: see the module's docstring."""

    def __init__(self) -> None:
        self._kernels: dict[tuple[str, str], Kernel | None] = {}
        self.fast: dict[str, Callable] = {}  # kernel name -> the robot's one-configuration shortcut (Robot._fast)
        # (method, its non-state arguments) -> (task kernel name, Shortcut) or None (liescrew.api.policy)
        self.shortcuts: dict[tuple, tuple | None] = {}
        self._lock = threading.RLock()
        self._ready = threading.Condition(self._lock)
        self._pending: set[str] = set()  # kernels whose numba is being made in the background
        self.tasks: dict[tuple, Kernel | None] = {}  # (kind, spec) -> the task kernel in use (Compiled.task)
        self.told = False

    def __reduce__(self):
        return (Compiled, ())

    def get(self, robot, name: str, backend: str, wait: bool = False) -> Kernel | None:
        """The compiled kernel, or ``None`` where the robot is too large for ``backend`` (use the next one).
        On the default numba, unless ``wait`` (or ``$LIESCREW_WAIT_FOR_NUMBA``), what serves the kernel
        until numba is ready (``None``: the generic kernels)."""
        k = self._kernels.get((name, backend), _MISSING)
        if k is _MISSING:
            with self._lock:
                k = self._kernels.get((name, backend), _MISSING)
                if k is _MISSING:
                    if backend == "numba" and implicit(robot.backend) and not (wait or wait_requested()):
                        k = self._start_tiers(robot, name)
                    else:
                        k = self._build(robot, name, backend)
                    self._kernels[(name, backend)] = k
        return k

    def task(self, robot, kind: str, spec: tuple) -> Kernel | None:
        """The task kernel ``kind`` of key ``spec`` (:data:`TASK_KINDS`) for the robot's backend, down
        :data:`TASK_FALLBACK`, or ``None`` (the generic path: :func:`liescrew.algorithms.taskspace.kernel_rows`).
        Cached per key on the robot and on disk as the other kernels (the file is named by :func:`task_name`)."""
        key = (kind, spec)
        got = self.tasks.get(key, _MISSING)
        if got is not _MISSING and got is not None:
            return got
        name = task_name(kind, spec)
        backend: str | None = robot.backend
        if backend == "jax":  # no task kernels on jax.numpy yet (liescrew.codegen.jaxgen): the compiled code
            backend = TASK_FALLBACK[backend]
        k = None
        while backend is not None and backend != "generic":
            k = self.get(robot, name, backend)
            if k is not None:
                break
            backend = TASK_FALLBACK[backend]
        if k is not None and (k.how == "numba" or not (implicit(robot.backend) and name in self._pending)):
            self.tasks[key] = k  # final: numba, or the compiled code where numba is not coming
        return k

    def tier(self, name: str) -> str:
        """What serves kernel ``name`` now: ``"numba"``, ``"compiled"``, ``"generic"`` (the kernels on NumPy
        arrays), or ``"unused"`` (not called yet)."""
        with self._lock:
            if not any(key[0] == name for key in self._kernels):
                return "unused"
            for backend in ("numba", "compiled"):
                k = self._kernels.get((name, backend))
                if k is not None:
                    return "numba" if k.how == "numba" else "compiled"
            return "generic"

    def wait(self, names=None, timeout: float | None = None) -> bool:
        """Waits until no kernel (of ``names``, default all) is being compiled in the background; ``False`` if
        ``timeout`` seconds passed first."""
        end = None if timeout is None else time.monotonic() + timeout
        with self._ready:
            while self._pending & (set(names) if names is not None else self._pending):
                left = None if end is None else end - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._ready.wait(left)
        return True

    def status(self, robot) -> dict:
        """What is cached on disk for this robot: ``{kernel: bool}``, and where."""
        folder = robot_folder(robot)
        return {
            "folder": str(folder),
            **{k: _read(folder / f"{k}.py", quiet=True) is not None for k in kernels_for(robot)},
        }

    def _build(self, robot, name: str, backend: str, eager: bool = False) -> Kernel | None:
        t0 = time.perf_counter()
        limit = numba_limit(name) if backend == "numba" else MAX_OPS
        try:
            mod, path, ops, n_out, made = load_module(robot, name, limit)
        except ArithmeticError:  # a constant division by zero (a body that moves no mass): the generic path reports it
            return None
        if mod is None:  # too large for this backend
            return None
        if backend in BUILDERS:  # "jax": the same module's straight-line code on jax.numpy (liescrew.codegen.jaxgen)
            return BUILDERS[backend](robot, name, path, ops, n_out)
        if backend == "numba":
            try:
                single, batch, fast, compiled_now = _numba_kernel(mod, name, n_out, robot, path, eager)
            except BackendError as e:
                if not implicit(robot.backend):
                    raise
                _warn_backend(str(e))
                return None
            how, chunk = "numba", NUMBA_CHUNK
            made = made or compiled_now
        else:
            # the rows module (and so its registers) is made at the first batch: until then the chunk is its
            # upper bound, which gives runs_batch the same choice wherever the true chunk is 2 ROWS_MIN_CHUNK or
            # more (every program of up to 16,777 registers)
            chunk = ROWS_CHUNK
            single, batch, fast = _python(mod, name, n_out, robot)
            how = "python"
            if ops > MAX_ROWS_OPS.get(name, MAX_OPS):
                batch = None  # batches: the generic kernels are faster
        k = Kernel(name, n_out, single, batch, path, ops, how, fast, chunk, robot.dof + robot.floating)
        dt = time.perf_counter() - t0
        if made and dt > SLOW_COMPILE and not self.told:  # only when something was generated or compiled
            self.told = True
            log.info(
                "compiled %s for %s (%d operations, %s) in %.1f s; it is cached in %s (`liescrew compile` "
                "does this ahead of time)",
                name,
                robot.name,
                ops,
                how,
                dt,
                path.parent if path is not None else "memory only",
            )
        return k

    # ----------------------------------------------------------------- tiers (the default numba)
    def _start_tiers(self, robot, name: str) -> Kernel | None:
        """The kernel's first tier (numba where its cache has it whole, loaded now; else the compiled code where
        its module is cached, else the generic kernels), the rest made in the background: the module by this
        process's background thread, at once, then numba by a detached build. Called under the lock."""
        if _numba_broken() is not None:
            return None  # the warning was given: the robot runs on "compiled"
        folder = robot_folder(robot)
        if not _usable(folder):  # nowhere to hand numba's code over: the compiled code, in memory
            return None
        body = _read(folder / f"{name}.py")
        ops = _header_numbers(body)[0] if body is not None else None
        size = ops if ops is not None else estimate_ops(robot, name)
        if size > MAX_OPS:
            self._kernels[(name, "compiled")] = None
            return None  # the generic kernels, for good
        if ops is not None and ops <= numba_limit(name) and _marked(folder, name):
            k = self._load_numba(robot, name)  # numba's cache has it whole: loaded, nothing compiled
            if k is not None:
                _told_tier(robot, name, "numba", None)
                return k
        first = self._build(robot, name, "compiled") if ops is not None else None  # Python reads its .pyc
        self._kernels[(name, "compiled")] = first  # until the background is done: None means generic
        if ops is not None and ops > numba_limit(name):
            return None  # the compiled code, for good
        failed = _failed(folder, name) if ops is not None else None
        if failed is not None:  # an earlier build failed: not tried again (`liescrew cache --clear` retries)
            _warn_backend(
                f"numba could not build kernel {name} of {robot.name} in an earlier run ({failed}; recorded in "
                f"{folder / (name + FAILED)}, remove it or run `liescrew cache {robot.name} --clear` to try again)"
            )
            return None
        _told_tier(robot, name, "compiled" if first is not None else "generic", None)
        self._pending.add(name)
        _enqueue(self, robot, name, "make" if ops is not None else "generate")
        return None

    def _load_numba(self, robot, name: str) -> Kernel | None:
        """Kernel ``name`` on numba from its cache (marked whole), or ``None`` where that fails (said once)."""
        try:
            return self._build(robot, name, "numba")
        except Exception as e:  # noqa: BLE001  (the compiled code serves; say why)
            _warn_backend(f"numba kernel {name} of {robot.name} could not be loaded ({type(e).__name__}: {e})")
            return None

    def _generated(self, robot, name: str) -> bool:
        """The background thread made kernel ``name``'s module: the compiled code serves it from now. Whether
        numba is still to come (``False``: the module is above numba's limit, or could not be made)."""
        try:
            k = self._build(robot, name, "compiled")
        except Exception as e:  # noqa: BLE001  (the generic kernels keep serving; the numba build says more)
            log.debug("%s of %s: the compiled code could not be made (%s)", name, robot.name, e)
            return True
        with self._lock:
            self._kernels[(name, "compiled")] = k
            self._forget(name)
        if k is not None:
            _told_tier(robot, name, "compiled", "generic")
        if k is None or k.ops > numba_limit(name):
            with self._lock:
                self._pending.discard(name)
                self._ready.notify_all()
            return False
        return True

    def _forget(self, name: str) -> None:
        """Drops the robot's shortcut and task kernel of ``name``: rebuilt from the new tier at their next call."""
        self.fast.pop(name, None)
        if name in TASK_SPECS:
            self.tasks.pop(TASK_SPECS[name], None)

    def _finish(self, robot, name: str, error: str | None) -> None:
        """The background is done with kernel ``name`` (``error``: why numba could not): switch tiers."""
        before = self.tier(name)
        k = kc = None
        try:
            if error is None:
                k = self._build(robot, name, "numba")
            else:
                _warn_backend(error)
            if k is None:  # the compiled code this process made at the first call, else made now
                kc = self._kernels.get((name, "compiled")) or self._build(robot, name, "compiled")
        except Exception as e:  # noqa: BLE001  (the tier in use keeps serving; say why it stays)
            _warn_backend(f"numba kernel {name} of {robot.name} could not be loaded ({type(e).__name__}: {e})")
            with self._lock:
                self._pending.discard(name)
                self._ready.notify_all()
            return
        with self._lock:
            self._kernels[(name, "numba")] = k
            self._kernels[(name, "compiled")] = kc
            self._forget(name)
            after = self.tier(name)
            if after != before:  # said before a waiter is woken
                _told_tier(robot, name, after, before)
        time.sleep(0.05)  # a call that read the old tier just before the switch may have stored its shortcut
        with self._lock:
            self._forget(name)  # ... or its task kernel
            self._pending.discard(name)
            self._ready.notify_all()


FAILED = ".numba-failed"  # beside a kernel's module: why its detached numba build failed (not tried again)


def _told_tier(robot, name: str, tier: str, was: str | None) -> None:
    """The one INFO line of a term's tier (its first, and each change)."""
    term = next((t for t, k in TERM_KERNELS.items() if k == name), name)
    if was is None:
        log.debug("%s of %s: served by %s", term, robot.name, tier)
    else:
        log.info("%s of %s: now served by %s (was %s)", term, robot.name, tier, was)


TERM_KERNELS = {"M": "crba", "C": "coriolis", "N": "gravity", "ID": "rnea", "FD": "aba", "dID": "rnea_derivatives"}


def served_by(robot, term: str) -> str:
    """What computes ``term`` (``"M"``, ``"C"``, ``"N"``, ``"ID"``, ``"FD"``, ``"dID"`` or a kernel's name) for this
    robot now: ``"numba"``, ``"compiled"``, ``"generic"``, or ``"unused"`` before its first call."""
    if robot.backend == "generic":
        return "generic"
    name = TERM_KERNELS.get(term, term)
    if name not in KERNELS:
        raise ValueError(
            f"term must be one of {', '.join(TERM_KERNELS)} or a kernel ({', '.join(KERNELS)}), got {term!r}"
        )
    return robot._compiled.tier(name)


def on_disk(robot, name: str, folder: Path | None = None) -> str:
    """What the cache holds of kernel ``name``: ``"numba"`` (numba's cache has it whole), ``"failed"`` (its
    numba build failed, recorded: it runs the compiled code), ``"compiled"`` (the generated module), ``"none"``.
    ``folder``: the robot's (:func:`robot_folder`), where the caller has it."""
    folder = robot_folder(robot) if folder is None else folder
    body = _read(folder / f"{name}.py", quiet=True)
    if body is None or _header_numbers(body)[0] is None:
        return "none"
    if _marked(folder, name, check=False):
        return "numba"
    return "failed" if _failed(folder, name) is not None else "compiled"


def backend_status(robot) -> dict:
    """The robot's backends now, as plain data (:meth:`liescrew.Robot.backend_status`): ``backend`` (the robot's),
    ``terms`` ``{term: tier}`` (:func:`served_by` of each term of :data:`TERM_KERNELS`), ``building`` (the terms
    made in the background now: their module by this process, their numba by a detached build), ``cache`` (the
    robot's folder), ``cache_writable``, ``cached`` ``{term: what the cache holds}`` (:func:`on_disk`),
    ``failed`` ``{term: why its numba build failed}`` (recorded, not tried again) and ``build_running``
    (whether a detached build, of this process or another, holds the folder's lock)."""
    folder = robot_folder(robot)
    pending = set(robot._compiled._pending)
    failed = {}
    for term, name in TERM_KERNELS.items():
        why = _failed(folder, name) if folder.is_dir() else None
        if why is not None:
            failed[term] = why
    existing = _existing_parent(folder)
    writable = existing.is_dir() and os.access(existing, os.W_OK | os.X_OK)
    return {
        "backend": str(robot.backend),
        "terms": {term: served_by(robot, term) for term in TERM_KERNELS},
        "building": [term for term, name in TERM_KERNELS.items() if name in pending],
        "cache": str(folder),
        "cache_writable": writable,
        "cached": {term: on_disk(robot, name, folder) for term, name in TERM_KERNELS.items()},
        "failed": failed,
        "build_running": folder.is_dir() and _detached.locked(folder),
    }


def _existing_parent(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def wait_for_numba(robot, timeout: float | None = None) -> bool:
    """Waits until the robot's kernels compiled in the background (the default backend's first use) are
    ready and in use; ``False`` if ``timeout`` seconds passed first. ``$LIESCREW_WAIT_FOR_NUMBA=1`` makes
    every first call wait instead."""
    return robot._compiled.wait(timeout=timeout)


# ---------------------------------------------------------------------------------------------------------
# the background: one thread per process makes the modules (the compiled tier, at once) and starts the detached
# numba builds; one waiter thread per build switches the kernels it made to numba when it ends


_JOBS: list = []  # (compiled, robot, name, kind, queued at): kind "generate" (the module, then numba) or "make"
_JOBS_READY = threading.Condition()
_WORKER: list = []
_EXITING: list = []
_WANTED: dict = {}  # (robot folder, kernel) -> robot: numba wanted, no build started yet (started at exit)
_LAUNCHED: set = set()  # (robot folder, kernel): a detached build was started by this process
_LAUNCH_LOCK = threading.Lock()
# the supervisor of a detached build: reads its job, then compiled._supervise (which runs the builder, _child)
_SUPERVISOR = (
    "import pickle, sys\n"
    "path, blob = pickle.loads(sys.stdin.buffer.read())\n"
    "sys.path[:] = path\n"
    "from liescrew.codegen.compiled import _supervise\n"
    "_supervise(blob)\n"
)
_BUILDER = (
    "import pickle, sys\n"
    "path, blob = pickle.loads(sys.stdin.buffer.read())\n"
    "sys.path[:] = path\n"
    "from liescrew.codegen.compiled import _child\n"
    "_child(blob)\n"
)


def _enqueue(owner: Compiled, robot, name: str, kind: str) -> None:
    with _JOBS_READY:
        _JOBS.append((owner, robot, name, kind, time.monotonic()))
        _WANTED[(robot_folder(robot), name)] = (owner, robot)
        if not _WORKER:
            t = threading.Thread(target=_work, name="liescrew-numba", daemon=True)
            _WORKER.append(t)
            t.start()
        _JOBS_READY.notify()


def _work() -> None:
    while not _EXITING:
        with _JOBS_READY:
            while not _JOBS:
                _JOBS_READY.wait()
            first = _JOBS[0][4]
        time.sleep(max(0.0, first + BACKGROUND_DELAY - time.monotonic()))
        # the modules first, one after the other (each serves the compiled code as soon as it is made), with
        # the kernels asked for meanwhile; then one detached numba build per robot for all of them
        make: dict[int, tuple] = {}
        while True:
            with _JOBS_READY:
                jobs, _JOBS[:] = list(_JOBS), []
            if not jobs:
                break
            for owner, robot, name, kind, _ in jobs:
                if _EXITING:
                    return
                if kind == "make" or owner._generated(robot, name):
                    make.setdefault(id(owner), (owner, robot, []))[2].append(name)
                else:
                    _WANTED.pop((robot_folder(robot), name), None)
        if make and not _EXITING:
            _launch(list(make.values()))


def _launch(groups: list[tuple]) -> None:
    """Starts one detached build for ``groups`` (``(owner, robot, kernel names)`` each; the names no build of this
    process has started), and the thread that waits for it."""
    import pickle

    with _LAUNCH_LOCK:
        todo = []
        for owner, robot, names in groups:
            folder = robot_folder(robot)
            names = [n for n in names if (folder, n) not in _LAUNCHED]
            _LAUNCHED.update((folder, n) for n in names)
            for n in names:
                _WANTED.pop((folder, n), None)
            if names:
                todo.append((owner, robot, names))
        if not todo:
            return
        try:
            # the builder registers the task kernels by their keys
            jobs = [(robot, names, {n: TASK_SPECS[n] for n in names if n in TASK_SPECS}) for _, robot, names in todo]
            job = pickle.dumps((str(cache_dir()), jobs))
            proc = _detached.spawn(_SUPERVISOR, pickle.dumps((list(sys.path), job)))
        except Exception as e:  # noqa: BLE001
            why = f"the background compile could not start ({type(e).__name__}: {e})"
            for owner, robot, names in todo:
                for n in names:
                    owner._finish(robot, n, why)
            return
    if not _EXITING:
        threading.Thread(target=_wait_build, args=(todo, proc), name="liescrew-numba-wait", daemon=True).start()


def _wait_build(todo: list[tuple], proc) -> None:
    """Waits for a detached build, then switches each kernel it made to numba (what it could not: the compiled
    code, with the warning it recorded)."""
    t0 = time.perf_counter()
    proc.wait()
    for owner, robot, names in todo:
        folder = robot_folder(robot)
        for name in names:
            error = None
            if not _marked(folder, name):
                error = _failed(folder, name, what=True) or (
                    f"the background compile of {name} for {robot.name} ended without it (exit status "
                    f"{proc.returncode})"
                )
            owner._finish(robot, name, error)
    log.debug("the detached numba build of %d robots ended in %.1f s", len(todo), time.perf_counter() - t0)


def _start_no_builds() -> None:
    """This process starts no more detached builds, now or at its exit (those started go on): for tests that
    look at what is queued and would leave a build behind."""
    _EXITING.append(True)
    _WANTED.clear()


def _at_exit() -> None:
    """The process ends: the builds it wanted and has not started yet are started (they outlive it)."""
    _EXITING.append(True)
    wanted: dict = {}
    for (_, name), (owner, robot) in list(_WANTED.items()):
        wanted.setdefault(id(owner), (owner, robot, []))[2].append(name)
    try:
        _launch(list(wanted.values()))  # one build for them all
    except Exception:  # noqa: BLE001  (at exit nothing is left to tell)
        pass


def _supervise(blob: bytes) -> None:
    """The detached build (a process of its own session, at a low priority): one at a time per cache (its
    ``.numba-build.lock``), each robot under its folder's lock, runs the builder (:func:`_child`) bounded in time
    and memory (:mod:`liescrew.codegen._detached`), and where a kernel was not built records why
    (``{name}.numba-failed``: not tried again) and removes what the builder left half-made: temporary files,
    numba's files of that kernel."""
    import pickle

    _detached.lower_priority()
    folder_name, jobs = pickle.loads(blob)
    os.environ["LIESCREW_CACHE_DIR"] = folder_name
    held = _detached.lock(cache_dir(), ".numba-build.lock")  # noqa: F841  (one builder per cache at a time)
    for robot, names, specs in jobs:
        for kind, spec in specs.values():
            task_name(kind, spec)
        folder = robot_folder(robot)
        lock = _detached.lock(folder)  # one build of a robot folder at a time
        try:
            names = [n for n in names if not _marked(folder, n, check=False)]  # another build made them meanwhile
            if names:
                _build_detached(robot, names, specs, folder)
        finally:
            if lock is not None:
                lock.close()


def _build_detached(robot, names: list[str], specs: dict, folder: Path) -> None:
    """Runs the builder of ``names`` (bounded); records each failure and cleans up after it."""
    import json
    import pickle

    since = time.time()
    job = pickle.dumps((robot, names, str(cache_dir()), specs))
    out, err, stopped = _detached.run_bounded(_BUILDER, pickle.dumps((list(sys.path), job)))
    got: dict = {}
    for line in out.splitlines():
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        got[rec["name"]] = rec
    failed = []
    for name in names:
        rec = got.get(name)
        if rec is not None and rec.get("error") is None:
            continue
        why = (rec or {}).get("error") or stopped or "the builder ended without it"
        failed.append(name)
        _purge(folder / "__pycache__", f"{name}.*.nb[ic]")
        _record_failure(folder, name, why, (rec or {}).get("import"))
    if failed or stopped:
        _detached.clean(folder, since)


def _child(blob: bytes) -> None:
    """The builder: builds each kernel on numba (everything compiled into its cache) and marks it ready; one
    JSON line per kernel on stdout (to its supervisor, :func:`_supervise`)."""
    import json
    import pickle

    robot, names, folder, specs = pickle.loads(blob)
    for kind, spec in specs.values():
        task_name(kind, spec)
    os.environ["LIESCREW_CACHE_DIR"] = folder
    try:
        import_numba()
    except BackendError as e:
        for name in names:
            os.write(1, (json.dumps({"name": name, "error": str(e), "import": _NUMBA[0]}) + "\n").encode())
        return
    for name in names:
        error = None
        try:
            Compiled()._build(robot, name, "numba", eager=True)  # marked whole by _numba_kernel
        except Exception as e:  # noqa: BLE001  (said by the process that asked, as a warning)
            error = str(e) if isinstance(e, BackendError) else f"{type(e).__name__}: {e}"
        os.write(1, (json.dumps({"name": name, "error": error}) + "\n").encode())


@functools.cache
def _numba_version() -> str:
    """numba's version as installed (without importing it) and Python's: what a recorded failure holds for (read
    from the package's metadata once per process)."""
    from importlib import metadata

    try:
        version = metadata.version("numba")
    except metadata.PackageNotFoundError:
        version = "none"
    return f"numba {version} python {sys.version_info[0]}.{sys.version_info[1]}"


def _record_failure(folder: Path, name: str, why: str, import_error: str | None = None) -> None:
    import json

    rec = {"for": _numba_version(), "error": why, "import": import_error}
    _write(folder / f"{name}{FAILED}", json.dumps(rec) + "\n", "")


def _failed(folder: Path, name: str, what: bool = False) -> str | None:
    """Why the detached build of kernel ``name`` failed, where one did for this numba and Python (recorded
    beside the module), else ``None``. ``what``: as the warning's text; a numba that could not be imported is
    also noted for the process (new robots then run ``compiled``)."""
    import json

    body = _read(folder / f"{name}{FAILED}", quiet=True)
    if body is None:
        return None
    try:
        rec = json.loads(body)
    except ValueError:
        return None
    if rec.get("for") != _numba_version():
        return None  # another numba or Python: tried again
    if rec.get("import"):
        if not _NUMBA:
            _NUMBA.append(rec["import"])
        return rec["error"]
    if what:
        return f"numba failed to build kernel {name} of {folder.name.rsplit('-', 1)[0]} ({rec['error']})"
    return rec["error"]


def _after_fork() -> None:  # a forked child has no worker thread and no builds of its own
    _WORKER.clear()
    _JOBS.clear()
    _WANTED.clear()


import atexit  # noqa: E402

atexit.register(_at_exit)
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)


def _numba_stamp() -> str:
    numba = import_numba()
    return f"numba {numba.__version__} python {sys.version_info[0]}.{sys.version_info[1]}\n"


def _marked(folder: Path, name: str, check: bool = True) -> bool:
    """Whether numba's cache holds every function of kernel ``name`` (marked by the process that compiled
    it, for this numba and Python; ``check=False``: marked at all, without importing numba to check)."""
    body = _read(folder / f"{name}.numba", quiet=True)
    if body is None:
        return False
    if not check:
        return True
    try:
        return body == _numba_stamp()
    except BackendError:
        return False


def _mark(folder: Path, name: str) -> None:
    _write(folder / f"{name}.numba", _numba_stamp(), "")


_WARNED: set = set()


def _warn_once(key, message: str, category) -> None:
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(message, category, stacklevel=_outside())


def _outside() -> int:
    """The ``stacklevel`` of the first frame outside liescrew: a warning names the user's line."""
    package = os.path.dirname(os.path.dirname(__file__)) + os.sep  # src/liescrew/, every layer
    frame, level = sys._getframe(2), 2
    while frame is not None and frame.f_code.co_filename.startswith(package):
        frame, level = frame.f_back, level + 1
    return level


def _warn_backend(reason: str) -> None:
    """One warning per process and reason: the default numba cannot run, the robot stays on "compiled"."""
    _warn_once(
        ("backend", reason),
        f"{reason}; running the 'compiled' backend instead (the same numbers; set "
        "LIESCREW_BACKEND=compiled to choose it and silence this)",
        BackendWarning,
    )


# ---------------------------------------------------------------------------------------------------------
# generation and the cache


def trace(robot, name: str, limit: int | None = None) -> tuple[tracer.Program, list]:
    """Runs kernel ``name`` on tracer scalars: the program and its flattened outputs (:class:`tracer.TooLarge`
    once it records more than ``limit`` nodes). The last program traced is kept (one, of at most
    :data:`KEEP_TRACE` nodes, ~210 bytes each): the module parts made right after the kernel's module
    (:func:`load_part`: numba's LLVM IR in its background compile) read it instead of tracing again."""
    key = (robot_folder(robot), name)
    with _TRACE_LOCK:
        last = _LAST_TRACE.get(key)
    if last is not None and (limit is None or len(last[0].ops) <= limit):
        return last
    kernel, args = definition(name)
    p = tracer.Program(limit)
    arrays = [p.inputs_array(a, (arg_size(robot, name, a),)) for a in args]
    got = p, tracer.flatten(kernel(robot, *arrays))
    with _TRACE_LOCK:
        _LAST_TRACE.clear()
        if len(p.ops) <= KEEP_TRACE:
            _LAST_TRACE[key] = got
    return got


KEEP_TRACE = 2 * MAX_NUMBA_OPS  # nodes: the programs numba compiles (a larger one is not kept)
_LAST_TRACE: dict[tuple, tuple] = {}  # (robot folder, kernel) -> (program, outputs): the last trace
_TRACE_LOCK = threading.Lock()


def module_source(robot, name: str, limit: int | None = None) -> tuple[str, int, int]:
    """The generated module of kernel ``name``: ``(source, assignments, outputs)``. It defines
    ``{name}_tuple(*args)`` (one configuration, Python floats), and, for numba, ``{name}_loop`` over a batch
    around the straight-line kernel ``{name}_out(*args, out)`` and ``{name}_single`` (:func:`_single_source`);
    ``sin``, ``cos``, ``sqrt`` come from :mod:`math`. Two more parts are modules of their own, made at their
    first use (:func:`load_part`): the compiled code's batches (:func:`rows_module_source`) and numba's
    ``{name}_out`` as LLVM IR (:func:`llvm_module_source`)."""
    p, outs = trace(robot, name, limit)
    args = list(definition(name)[1])
    ops = p.count(outs)
    head = (
        f"# liescrew generated code: kernel {name!r} of robot {robot.name!r} ({robot.dof} dof), "
        f"{ops} assignments. Regenerated from the model; do not edit.\n" + MATH_IMPORTS + "\n"
    )
    if ops > MAX_OPS:
        return head + f"TOO_LARGE = {ops}\n", ops, len(outs)
    xs = ", ".join(args)
    each = ", ".join(f"{a}[b]" for a in args)
    loop = (  # for numba: a loop over the configurations, one call of the straight-line kernel (its LLVM IR) each
        f"\n\ndef {name}_loop({xs}, out):\n    for b in range({args[0]}.shape[0]):\n"
        f"        {name}_out({each}, out[b])\n    return out\n"
    )
    src = (
        head
        + f"{name}_out = None  # the kernel as LLVM IR ({name}_llvm.py), linked in where numba compiles (compiled._numba)\n\n\n"
        + p.source(f"{name}_tuple", args, outs)
        + loop
        + ("\n\n" + _single_source(robot, name) if has_single(name) else "")
    )
    return src, ops, len(outs)


def rows_module_source(robot, name: str) -> tuple[str, int, int]:
    """The compiled code's batch form of kernel ``name``: ``(source, assignments, outputs)``, a module defining
    ``{name}_rows(*args, out, regs)`` (NumPy rows ``(B,)`` per component, one ufunc into a preallocated row a
    line: :meth:`liescrew.codegen.tracer.Program.rows_source`) and ``{NAME}_ROWS_REGISTERS``. A module of its
    own, made at the first batch that runs it: it is the larger half of the code to generate and for Python
    to compile, and single configurations and numba never read it."""
    p, outs = trace(robot, name)
    ops = p.count(outs)
    rows, _ = p.rows_source(f"{name}_rows", list(definition(name)[1]), outs)
    head = (
        f"# liescrew generated code: NumPy rows of kernel {name!r} of robot {robot.name!r} ({robot.dof} dof), "
        f"{ops} assignments. Regenerated from the model; do not edit.\n" + ROWS_IMPORTS + "\n"
    )
    return head + rows, ops, len(outs)


def llvm_module_source(robot, name: str) -> tuple[str, int, int]:
    """numba's form of kernel ``name``: ``(source, assignments, outputs)``, a module defining ``{NAME}_LLVM``, the
    straight-line kernel as LLVM IR (:mod:`liescrew.codegen.llvm`), and ``{NAME}_SYMBOL``, its function's name.
    Made for numba alone, at its first compile."""
    p, outs = trace(robot, name)
    ops = p.count(outs)
    symbol, source = llvm.named_ir(p, f"liescrew_{name}", list(definition(name)[1]), outs)
    head = (
        f"# liescrew generated code: LLVM IR of kernel {name!r} of robot {robot.name!r} ({robot.dof} dof), "
        f"{ops} assignments. Regenerated from the model; do not edit.\n\n"
    )
    return head + f"{name.upper()}_SYMBOL = {symbol!r}\n{name.upper()}_LLVM = '''\\\n{source}'''\n", ops, len(outs)


# the parts of a kernel made at their first use, beside its module ({name}_{part}.py): part -> its source
PARTS: dict[str, Callable] = {"rows": rows_module_source, "llvm": llvm_module_source}


def load_part(robot, name: str, part: str):
    """Part ``part`` of kernel ``name`` (:data:`PARTS`), imported: read from the cache beside the kernel's
    module, else generated and written (in memory only where the cache cannot be written); a damaged file is
    discarded and rebuilt, with a warning, as :func:`load_module` does."""
    path = robot_folder(robot) / f"{name}_{part}.py"
    body = _read(path)
    if body is not None and _header_numbers(body)[0] is not None:
        mod = _import_cached(path)
        if mod is not None:
            return mod
    src, ops, n_out = PARTS[part](robot, name)
    written = _write(path, src, f"# ops={ops} outputs={n_out}\n")
    return _import_written(robot, f"{name}_{part}", path, src, written)[0]


# the ufuncs of the rows form (tracer.Program.rows_source), imported by every rows module; the functions of the
# Python form, from math (both read from tracer.OPERATIONS)
ROWS_IMPORTS = (
    "from numpy import array as np_array, empty as np_empty, "
    + ", ".join(f"{o.ufunc} as np_{name}" for name, o in tracer.OPERATIONS.items())
    + "\n"
)
MATH_IMPORTS = f"from math import {', '.join(tracer.FUNCTIONS)}, isfinite\n"


def _single_source(robot, name: str) -> str:
    """``{name}_single(*args, out, qtol, rtol)`` (numba): the one-configuration shortcut's kernel. Whether the
    configuration is an ordinary one — every input finite (else ``out`` is not written), a floating base's
    quaternion within ``qtol`` of norm 1, and the checks of the kernel's output (:func:`_checks_source`: for
    ``aba`` every pivot ``D_i`` above ``rtol`` times its scale, for a task kernel those of its kind) — and, where
    the inputs are finite, ``{name}_out`` into ``out`` (C-contiguous: ``(3, nv)`` for ``aba``, ``(n_out,)`` for a
    task kernel, any shape of ``n_out`` entries otherwise)."""
    args = definition(name)[1]
    lines = [f"def {name}_single({', '.join(args)}, out, qtol, rtol):"] + space.ordinary_source(robot.space, args)
    lines += [f"    {name}_out({', '.join(args)}, out)"]  # the LLVM kernel writes out's data flat
    return "\n".join(lines + _checks_source(robot, name, "out") + ["    return True"]) + "\n"


def _checks_source(robot, name: str, out: str) -> list[str]:
    """The lines of ``{name}_single`` (and of the compiled tier's shortcut) that ``return False`` unless the
    output, the variable ``out``, stands as the method's answer: ``aba``'s pivots (``out`` of shape ``(3, nv)``),
    a task kernel's checks (``TASK_KINDS``, ``out`` flat)."""
    if name == "aba":  # rows (q̈, D, scale) of liescrew.algorithms.aba.articulated
        return space.pivots_source(robot.nv, out)
    if name in TASK_SPECS:
        kind, spec = TASK_SPECS[name]
        return TASK_KINDS[kind][4](robot.nv, spec, out)
    return []


def module_file(robot, name: str) -> tuple[Path | None, int, int]:
    """The cached module of kernel ``name`` (generated and written if missing, stale or corrupt):
    ``(path, assignments, outputs)``; ``path`` is ``None`` where the cache cannot be written."""
    _, path, ops, n_out, _ = load_module(robot, name, MAX_OPS, load=False)
    return path, ops, n_out


def load_module(robot, name: str, limit: int, load: bool = True) -> tuple[object, Path | None, int, int, bool]:
    """Kernel ``name``'s generated module, imported: ``(module, path, assignments, outputs, generated)``.
    ``module`` is ``None`` where the program has more than ``limit`` assignments (counted, or estimated from
    the tree by :func:`estimate_ops` before any tracing), ``path`` where the cache cannot be written (the module
    then lives in memory only). A cached file that is damaged is discarded and rebuilt, with a warning."""
    path = robot_folder(robot) / f"{name}.py"
    body = _read(path)
    if body is not None:
        ops, n_out = _header_numbers(body)
        if ops is not None:
            if ops > limit or not load:
                return None, path, ops, n_out, False
            mod = _import_cached(path)
            if mod is not None:
                return mod, path, ops, n_out, False
    estimate = estimate_ops(robot, name)
    if estimate > limit:  # not traced at all
        log.debug("%s of %s: at least %d operations estimated, above the limit %d", name, robot.name, estimate, limit)
        return None, path, estimate, 0, False
    try:  # the estimate is a lower one: tracing stops where the recorded program is surely too large
        src, ops, n_out = module_source(robot, name, TRACE_FACTOR * limit)
    except tracer.TooLarge:
        log.debug(
            "%s of %s: stopped tracing at %d nodes, above the limit %d", name, robot.name, TRACE_FACTOR * limit, limit
        )
        if limit == MAX_OPS:  # said in the cache, so that no process traces it again
            _write(path, f"TOO_LARGE = {TRACE_FACTOR * limit}\n", f"# ops={TRACE_FACTOR * limit} outputs=0\n")
        return None, path, TRACE_FACTOR * limit, 0, True
    written = _write(path, src, f"# ops={ops} outputs={n_out}\n")
    if ops > limit or not load:
        return None, path if written else None, ops, n_out, True
    mod, at = _import_written(robot, name, path, src, written)
    return mod, at, ops, n_out, True


def _import_cached(path: Path):
    """The cached module at ``path``, imported; ``None`` where it cannot be (a damaged ``.pyc``, say): the file
    is then discarded, with a warning, and the caller generates it again."""
    try:
        return _import(path)
    except Exception as e:  # noqa: BLE001
        _damaged(path, e)
        _purge(path.parent / "__pycache__", f"{path.stem}.*.pyc")
        return None


def _import_written(robot, name: str, path: Path, src: str, written: bool) -> tuple[object, Path | None]:
    """The module just generated as ``src``, imported: ``(module, path)`` from the file where it was ``written``,
    else ``(module, None)`` in memory (also where the file cannot be read back)."""
    if written:
        try:
            return _import(path), path
        except OSError as e:  # written, yet not readable back
            _unusable(path.parent, e)
    return _import_source(robot, name, src), None


# the estimate of a kernel's assignments from the tree, before tracing: ``per body · bodies + per pair · pairs``
# where the pairs are (body, ancestor) couples (the off-diagonal blocks of M, C and the derivatives). The
# coefficients are below every program measured (random chains and trees of 5-40 joints, one floating, the 3R
# arm, UR5, Panda, Solo-12 fixed and floating), so that a kernel is skipped only when it is surely too large: 3R (3 bodies, 6 pairs): RNEA 226, N 63, M 73, C 852, ABA
# 937, derivatives 1,412; UR5 (6, 21): 550, 160, 256, 2,417, 2,450, 4,367; Solo-12 floating (18, 96): 2,092, 574,
# 925, 9,817, 7,820, 14,968; a random 10-joint chain (10, 55): 1,217, 426, 999, 1,924, 2,763, 2,921; a random
# 40-joint chain (40, 820): 12,470, 4,447, 43,727, 44,581, 24,517.
ESTIMATE = {
    "rnea": (50, 0),
    "gravity": (15, 0),
    "crba": (10, 6),
    "coriolis": (20, 25),
    "aba": (200, 0),
    "rnea_derivatives": (100, 30),
}
# Tracing stops at TRACE_FACTOR times the limit in recorded nodes: 54-99 % of the nodes recorded are live
# (counted) in the programs measured (every kernel of UR5, Panda, Solo-12 floating, a random 20-joint chain),
# so the program is then above the limit (0.54 · 2 > 1).
TRACE_FACTOR = 2


def estimate_ops(robot, name: str) -> int:
    """A lower estimate of kernel ``name``'s assignments for this robot, from its tree alone (no tracing)."""
    parent = np.asarray(robot.parent)
    n = len(parent)
    depth = np.zeros(n, dtype=np.int64)
    for i in range(n):  # parents come first
        p = int(parent[i])
        depth[i] = 1 if p < 0 else depth[p] + 1
    base = 6 if robot.floating else 0  # a free base is an ancestor of every joint, with six coordinates
    if name in TASK_SPECS:  # per body, of the kind
        return TASK_KINDS[TASK_SPECS[name][0]][3] * (n + (6 if robot.floating else 0))
    per_body, per_pair = ESTIMATE[name]
    bodies = n + (6 if robot.floating else 0)
    pairs = int(depth.sum()) + base * n
    return per_body * bodies + per_pair * pairs


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:40] or "robot"


def _digest(body: str) -> str:
    return hashlib.sha256(body.encode()).hexdigest()


def _read(path: Path, quiet: bool = False) -> str | None:
    """The file's body if its first line is the SHA-256 of the rest, else ``None`` (missing, unreadable or
    damaged; a damaged one is removed, with a warning unless ``quiet``)."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as e:
        if isinstance(e, UnicodeDecodeError) and not quiet:
            _damaged(path, e)
        return None
    first, _, body = text.partition("\n")
    if first == f"# sha256 {_digest(body)}":
        return body
    if not quiet:
        _damaged(path, ValueError("its checksum does not match"))
    return None


def _damaged(path: Path, why: BaseException) -> None:
    """A cache file that cannot be used: removed (it is rebuilt), and said once."""
    try:
        path.unlink()
    except OSError:
        pass
    _warn_once(
        ("damaged", str(path)),
        f"liescrew: discarded a damaged cache file {path} ({type(why).__name__}: "
        f"{why}); it is rebuilt (the cache folder is {path.parent}, set by LIESCREW_CACHE_DIR)",
        CacheWarning,
    )


def _unusable(folder: Path, why: OSError) -> None:
    _warn_once(
        ("unusable", str(cache_dir())),
        f"liescrew: the code cache {folder} cannot be written "
        f"({why.strerror or why}); computing without it, in memory (set LIESCREW_CACHE_DIR to a writable "
        "folder to keep the generated code between processes)",
        CacheWarning,
    )


def _usable(folder: Path) -> bool:
    """Whether files can be written in ``folder`` (made if missing); warns once where not."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError as e:
        _unusable(folder, e)
        return False


def _header_numbers(body: str) -> tuple[int | None, int]:
    first = body.partition("\n")[0]
    try:
        fields = dict(kv.split("=") for kv in first[2:].split())
        return int(fields["ops"]), int(fields["outputs"])
    except (KeyError, ValueError):
        return None, 0


def _write(path: Path, src: str, header: str) -> bool:
    """Writes ``header + src`` behind its checksum, atomically; ``False`` (and a warning, once) where the
    folder cannot be written."""
    body = header + src
    text = f"# sha256 {_digest(body)}\n{body}"
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)  # atomic: a reader sees the old file, or the whole new one
        return True
    except OSError as e:
        _unusable(path.parent, e)
        return False
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def _purge(folder: Path, pattern: str) -> list[Path]:
    """Removes the files of ``folder`` that match ``pattern``: those it removed."""
    gone = []
    for f in folder.glob(pattern) if folder.is_dir() else ():
        try:
            f.unlink()
            gone.append(f)
        except OSError:
            pass
    return gone


def _module_name(path: Path) -> str:
    return f"liescrew_generated_{path.parent.name.replace('-', '_')}_{path.stem}"


def _import(path: Path):
    """The generated module at ``path``, imported (registered in ``sys.modules``: numba's cache finds a
    function's module by name). It has no ``__file__``: it is an entry of liescrew's cache, not a module of the
    program, and tools that scan ``sys.modules`` for the program's own files leave it alone (hypothesis parses
    every such file of up to 512 kB for constants to draw, at the next draw after it is imported: 11 s in one
    test of this suite); its functions keep their file (``co_filename``) for tracebacks, ``inspect`` and numba."""
    if sys.dont_write_bytecode:  # PYTHONDONTWRITEBYTECODE (Docker images set it): the cache keeps the bytecode
        _keep_bytecode(path)
    name = _module_name(path)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # numba's cache finds a function's module by name
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    mod.__dict__.pop("__file__", None)
    return mod


def _keep_bytecode(path: Path) -> None:
    """Writes the generated module's bytecode beside it, in ``__pycache__`` as Python does, where Python itself
    will not (``PYTHONDONTWRITEBYTECODE``): otherwise every process compiles the module again (Talos' C, ~1 s)
    even though the module is cached. Checked by the source's hash, not its time stamp: the import reads it only
    while it matches the source. Where it cannot be written, the import compiles the source."""
    pyc = Path(importlib.util.cache_from_source(str(path)))
    try:
        if pyc.stat().st_mtime_ns >= path.stat().st_mtime_ns:  # written after the source (a newer source: again)
            return
    except OSError:
        pass
    try:
        py_compile.compile(
            str(path), cfile=str(pyc), doraise=True, invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH
        )
    except (OSError, py_compile.PyCompileError) as e:  # the import compiles it (and says what is wrong)
        log.debug("bytecode of %s not written: %s", path, e)


def _import_source(robot, name: str, src: str):
    """A generated module that lives in memory only (the cache cannot be written)."""
    mod = types.ModuleType(f"liescrew_generated_memory_{_safe(robot.name)}_{name}")
    exec(compile(src, f"<liescrew: {name} of {robot.name}>", "exec"), mod.__dict__)
    return mod


def _numba_kernel(mod, name: str, n_out: int, robot, path: Path | None, eager: bool):
    """:func:`_numba`, healing its cache: a failure with cache files present discards them (with a warning)
    and compiles again; one with a cache that cannot be written compiles in memory. Returns ``(single, batch,
    fast, compiled)`` (``compiled``: numba compiled something, rather than loading it all from its cache);
    :class:`BackendError` where numba cannot import or compile the kernel."""
    import_numba()
    first = None
    tries = ("cached", "healed", "memory") if path is not None else ("memory",)
    for attempt in tries:
        if attempt == "healed" and not _purge(path.parent / "__pycache__", f"{path.stem}.*.nb[ic]"):
            continue
        try:
            got = _numba(mod, name, n_out, robot, path if attempt != "memory" else None, eager)
        except Exception as e:  # noqa: BLE001  (numba's errors have no common base)
            first = first or e
            continue
        if attempt == "healed":
            _warn_once(
                ("damaged", str(path), "numba"),
                f"liescrew: discarded numba's damaged cache files of "
                f"{path} ({type(first).__name__}: {first}); they are rebuilt (the cache folder is "
                f"{path.parent}, set by LIESCREW_CACHE_DIR)",
                CacheWarning,
            )
        elif attempt == "memory" and path is not None:
            _unusable(path.parent / "__pycache__", OSError(f"numba: {type(first).__name__}: {first}"))
        if attempt != "memory" and not _marked(path.parent, name):  # every function is in numba's cache now
            _mark(path.parent, name)
        return got
    reason = str(first).strip().splitlines()[0] if str(first).strip() else ""
    raise BackendError(f"numba failed to compile kernel {name} of {robot.name} ({type(first).__name__}: {reason})")


# ---------------------------------------------------------------------------------------------------------
# the two ways to run a module


def _python(mod, name: str, n_out: int, robot):
    f_tuple = getattr(mod, f"{name}_tuple")
    rows: list = []  # (f_rows, registers, chunk): the rows module, loaded at the first batch (load_part)
    lock = threading.Lock()

    def batch(*xs: np.ndarray) -> np.ndarray:  # (B, n) each -> (B, n_out), in chunks of at most `chunk`
        if not rows:
            with lock:
                if not rows:
                    m = load_part(robot, name, "rows")
                    nreg = getattr(m, f"{name.upper()}_ROWS_REGISTERS")
                    rows.append((getattr(m, f"{name}_rows"), nreg, rows_chunk(nreg)))
        f_rows, nreg, chunk = rows[0]
        B = xs[0].shape[0]
        b = equal_chunk(B, chunk)
        regs, out, res = np.empty((nreg, b)), np.empty((n_out, b)), np.empty((B, n_out))
        with np.errstate(divide="ignore", invalid="ignore"):  # a zero pivot or a NaN state: checked by the caller
            for s in range(0, B, b):
                e = min(B, s + b)
                f_rows(*(np.ascontiguousarray(x[s:e].T) for x in xs), out[:, : e - s], regs[:, : e - s])
                res[s:e] = out[:, : e - s].T
        return res

    def single(*xs: np.ndarray) -> np.ndarray:
        try:
            return np.array(f_tuple(*(x.tolist() for x in xs)))
        except (ZeroDivisionError, ValueError):  # Python floats raise where NumPy gives inf or NaN: let NumPy say
            return batch(*(x[None] for x in xs))[0]

    if not has_single(name):
        return single, batch, None
    from liescrew.multibody import floating

    if name in TASK_SPECS:
        return single, batch, _fast(robot, name, _python_task_run(robot, name, n_out, f_tuple))
    shape, nv = out_shape(robot, name), robot.nv
    pivots = name == "aba"
    pack = struct.Struct(f"{nv if pivots else n_out}d").pack_into  # the floats straight into the array's memory
    empty = np.empty

    ordinary = space.ordinary_function(robot.space, KERNELS[name][1])
    qtol = 0.5 * floating.QUATERNION_TOLERANCE  # a borderline quaternion takes the full path

    def run(*xs: np.ndarray) -> np.ndarray | None:
        ls = [x.tolist() for x in xs]
        if not ordinary(*ls, qtol):  # a NaN or inf entry, a quaternion not of norm 1: the full path
            return None
        try:
            t = f_tuple(*ls)
        except (ZeroDivisionError, ValueError):
            return None
        if pivots:  # rows (q̈, D, scale)
            rtol = space.PIVOT_RTOL
            if not all(d > rtol * c for d, c in zip(t[nv : 2 * nv], t[2 * nv :])):
                return None
            out = empty(nv)
            pack(out, 0, *t[:nv])
        else:
            out = empty(shape)
            pack(out, 0, *t)
        return out

    return single, batch, _fast(robot, name, run)


def _python_task_run(robot, name: str, n_out: int, f_tuple: Callable) -> Callable:
    """The compiled tier's one-configuration run of task kernel ``name``: ``run(rtol, *xs)``, the output
    ``(n_out,)`` where the configuration is ordinary and the kernel's checks (:func:`_checks_source`) pass, else
    ``None``."""
    from liescrew.multibody import floating

    ordinary = space.ordinary_function(robot.space, definition(name)[1])
    scope: dict = {}
    src = "\n".join(["def checks(o, rtol):", *_checks_source(robot, name, "o"), "    return True"])
    exec(compile(src, f"<liescrew: checks of {name}>", "exec"), {}, scope)
    checks = scope["checks"]
    pack, empty = struct.Struct(f"{n_out}d").pack_into, np.empty
    qtol = 0.5 * floating.QUATERNION_TOLERANCE

    def run(rtol: float, *xs: np.ndarray) -> np.ndarray | None:
        ls = [x.tolist() for x in xs]
        if not ordinary(*ls, qtol):
            return None
        try:
            t = f_tuple(*ls)
        except (ArithmeticError, ValueError):  # a zero pivot (redundant contacts), say: the full path decides
            return None
        if not checks(t, rtol):
            return None
        out = empty(n_out)
        pack(out, 0, *t)
        return out

    return run


def _numba(mod, name: str, n_out: int, robot, path: Path | None, eager: bool = False):
    """The module's functions compiled by numba, into its cache beside ``path`` (``None``: in memory). The
    straight-line kernel itself is the module's LLVM IR (:mod:`liescrew.codegen.llvm`), which numba links into
    the batch loop and the single shortcut around it; a large batch runs the loop on slices in threads (the
    loop releases the GIL). ``eager`` is the background process's compile; nothing here is compiled lazily."""
    numba = import_numba()
    jit = dict(cache=path is not None, error_model="numpy", nogil=True)
    py = mod.__dict__.setdefault("_python_functions", {})  # the plain functions, kept for a second compile
    for kind in ("loop", "single"):
        if kind != "single" or has_single(name):
            py.setdefault(kind, getattr(mod, f"{name}_{kind}"))
    nargs = len(definition(name)[1])
    upper = name.upper()
    # the loops call the kernel: its LLVM IR (the kernel's llvm part), linked in by numba
    ir = load_part(robot, name, "llvm")
    setattr(mod, f"{name}_out", llvm.kernel(getattr(ir, f"{upper}_LLVM"), getattr(ir, f"{upper}_SYMBOL"), nargs))
    loop = numba.njit(**jit)(py["loop"])
    vec, mat = numba.types.Array(numba.float64, 1, "C"), numba.types.Array(numba.float64, 2, "C")
    loop.compile((mat,) * (nargs + 1))  # from numba's cache where it has it
    dispatchers = [loop]
    run_loop = _healing(loop, path)

    def single(*xs: np.ndarray) -> np.ndarray:
        out = np.empty((1, n_out))
        run_loop(*(np.ascontiguousarray(x)[None] for x in xs), out)
        return out[0]

    def batch(*xs: np.ndarray) -> np.ndarray:
        B = xs[0].shape[0]
        out = np.empty((B, n_out))
        xs = tuple(np.ascontiguousarray(x) for x in xs)
        threads = numba.get_num_threads() if B >= PARALLEL_MIN else 1  # threads pay off only for large batches
        if threads == 1:
            run_loop(*xs, out)
            return out
        cuts = np.linspace(0, B, threads + 1).astype(int)  # contiguous slices, the first one in this thread
        work = [_threads().submit(loop, *(x[s:e] for x in xs), out[s:e]) for s, e in zip(cuts[1:-1], cuts[2:])]
        run_loop(*(x[: cuts[1]] for x in xs), out[: cuts[1]])
        for w in work:
            w.result()
        return out

    compiled_now = lambda: any(sum(f._cache_misses.values()) for f in dispatchers)  # noqa: E731
    if not has_single(name):
        return single, batch, None, compiled_now()
    from liescrew.multibody import floating

    task = name in TASK_SPECS
    shape, pivots, empty = (n_out,) if task else out_shape(robot, name), name == "aba", np.empty
    sig = (vec,) * nargs + (numba.types.Array(numba.float64, len(shape), "C"), numba.float64, numba.float64)
    f_single = numba.njit(**jit)(py["single"])
    f_single.compile(sig)  # from numba's cache where it has one
    dispatchers.append(f_single)
    # the compiled function itself, without the dispatcher's typing of every argument (the arguments are
    # checked by _fast: float64 C-contiguous arrays of the right sizes)
    entry = getattr(f_single.overloads.get(f_single.signatures[0]), "entry_point", f_single)

    qtol = 0.5 * floating.QUATERNION_TOLERANCE  # a borderline quaternion takes the full path

    def run(*xs: np.ndarray) -> np.ndarray | None:
        out = empty(shape)
        if entry(*xs, out, qtol, space.PIVOT_RTOL):
            return out[0] if pivots else out  # aba: the row q̈
        return None

    def task_run(rtol: float, *xs: np.ndarray) -> np.ndarray | None:  # a task kernel's checks read rtol
        out = empty(n_out)
        return out if entry(*xs, out, qtol, rtol) else None

    return single, batch, _fast(robot, name, task_run if task else run), compiled_now()


_POOL: list = []  # the thread pool of numba's large batches, made at its first use
_POOL_LOCK = threading.Lock()


def _threads():
    """The thread pool of numba's large batches: ``numba.get_num_threads() - 1`` threads beside the caller's."""
    with _POOL_LOCK:
        if not _POOL:
            from concurrent.futures import ThreadPoolExecutor

            n = max(1, import_numba().get_num_threads() - 1)
            _POOL.append(ThreadPoolExecutor(n, thread_name_prefix="liescrew-batch"))
    return _POOL[0]


def _healing(dispatcher, path: Path | None) -> Callable:
    """``dispatcher``, whose first call (which loads from numba's cache or compiles) discards numba's damaged
    cache files of ``path`` and compiles again where it fails with some present."""
    ok: list = []

    def call(*args):
        if ok:
            return dispatcher(*args)
        try:
            res = dispatcher(*args)
        except Exception as e:  # noqa: BLE001
            if path is None or not _purge(path.parent / "__pycache__", f"{path.stem}.*.nb[ic]"):
                raise
            _warn_once(
                ("damaged", str(path), "numba"),
                f"liescrew: discarded numba's damaged cache files of "
                f"{path} ({type(e).__name__}: {e}); they are rebuilt",
                CacheWarning,
            )
            res = dispatcher(*args)
        ok.append(True)
        return res

    return call


def out_shape(robot, name: str) -> tuple[int, ...]:
    """The shape of one configuration's output of kernel ``name`` (``aba``: the rows ``(q̈, D, scale)``)."""
    nv = robot.nv
    return (nv, nv) if name in ("crba", "coriolis") else (3, nv) if name == "aba" else (nv,)


def _fast(robot, name: str, run: Callable) -> Callable:
    """The one-configuration shortcut of kernel ``name``: ``fast(*xs)`` is ``run(*xs)`` where every ``x`` is a
    float64 C-contiguous array of its size (``(nq,)`` or ``(nv,)``), else ``None``. ``run`` gives the output
    (``aba``: ``q̈`` alone) where the configuration is an ordinary one — finite, a unit base quaternion (with a
    margin: a borderline one takes the full path), regular pivots — else ``None``: the caller then takes the
    full path, whose checks and errors are the methods' own. A task kernel's is ``fast(rtol, *xs)`` (a strided
    ``x`` is copied, not declined), its output the flat ``(n_out,)`` (the method unpacks it: :class:`liescrew.algorithms.taskspace.Shortcut`), ``rtol`` read
    by its checks."""
    shapes = tuple((arg_size(robot, name, a),) for a in definition(name)[1])
    nd, f64 = np.ndarray, np.dtype(np.float64)

    def fast(*xs) -> np.ndarray | None:
        for x, s in zip(xs, shapes):
            if type(x) is not nd or x.shape != s or x.dtype is not f64 or not x.flags.c_contiguous:
                return None
        return run(*xs)

    if name not in TASK_SPECS:
        return fast
    n = len(shapes)

    contiguous = np.ascontiguousarray

    def task_fast(rtol: float, *xs) -> np.ndarray | None:  # a strided row of a batch (a column's slice) is copied
        if len(xs) != n:
            return None
        for x, s in zip(xs, shapes):
            if type(x) is not nd or x.shape != s or x.dtype is not f64:
                return None
        return run(rtol, *[x if x.flags.c_contiguous else contiguous(x) for x in xs])

    return task_fast


def standalone_module(robot) -> str:
    """One module with every kernel, NumPy and :mod:`math` only: ``liescrew compile URDF --python OUT.py``.

    Functions ``mass_matrix(q)``, ``coriolis_matrix(q, qd)``, ``gravity_vector(q)``,
    ``inverse_dynamics(q, qd, qdd)`` and ``forward_dynamics(q, qd, tau)`` take ``(n,)`` arrays (or ``(n, B)``
    arrays, batch last, for the ``_rows`` forms) — the names of ``liescrew symbolic --python``."""
    n = robot.nv
    parts = [
        f'"""Dynamics of {robot.name} ({n} velocity coordinates), generated by liescrew from its URDF: joints in the order\n'
        f'{list(robot.joint_names)}; twists (ω, v), wrenches (m, f). NumPy and math only."""\n\n'
        "import numpy as np\n" + MATH_IMPORTS + ROWS_IMPORTS + "\n"
    ]
    for name in ("rnea", "gravity", "crba", "coriolis", "aba"):
        src, ops, n_out = module_source(robot, name)
        if ops > MAX_OPS:
            raise ValueError(f"{robot.name}: kernel {name} has {ops} operations, above the limit {MAX_OPS}")
        parts.append(src.split("\n\n", 1)[1] + "\n")
        parts.append(rows_module_source(robot, name)[0].split("\n\n", 1)[1] + "\n")
    parts.append(f"""
def mass_matrix(q):
    return np.array(crba_tuple(q)).reshape({n}, {n})


def coriolis_matrix(q, qd):
    return np.array(coriolis_tuple(q, qd)).reshape({n}, {n})


def gravity_vector(q):
    return np.array(gravity_tuple(q))


def inverse_dynamics(q, qd, qdd):
    return np.array(rnea_tuple(q, qd, qdd))


def forward_dynamics(q, qd, tau):
    return np.array(aba_tuple(q, qd, tau)[:{n}])
""")
    return "".join(parts)
