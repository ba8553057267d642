"""Compiled robots: each kernel traced once per robot (:mod:`liescrew.codegen`), written to a module on disk,
and run three ways from that one source.

- ``"compiled"``: one configuration runs the straight-line code on Python floats with :mod:`math` (no NumPy
  call inside); a batch runs the same code on one NumPy array of shape ``(B,)`` per component, in chunks.
- ``"numba"``: the same code compiled by numba (an optional extra, ``pip install -e ".[fast]"``), for one
  configuration and for a parallel loop over the configurations of a batch (``prange``), with numba's
  on-disk cache.
- ``"jax"``: the same code on ``jax.numpy``, ``jax.jit``-compiled (:mod:`liescrew.jaxgen`; ``pip install -e ".[jax]"``).
- ``"generic"``: no generated code; the kernels run eagerly on NumPy arrays (:mod:`liescrew.model`).

The cache is a folder per robot under ``$LIESCREW_CACHE_DIR`` (default ``~/.cache/liescrew``, or
``$XDG_CACHE_HOME/liescrew``), named by a hash of the model and of liescrew's version. Each file starts with a
line holding the SHA-256 of the rest; a file whose hash does not match is regenerated, never trusted. Files are
written to a temporary name and renamed into place, so two processes compiling the same robot at once each see
either no file or a whole one.

Generation is bounded: a kernel whose program has more than :data:`MAX_OPS` assignments (or, for numba,
:data:`MAX_NUMBA_OPS`) falls back to the next path (numba → compiled → generic); ``benchmarks/RESULTS.md`` has
the measurements these limits come from.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import struct
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

from . import aba, codegen, coriolis, crba, derivatives, rnea

BACKENDS = ("generic", "compiled", "numba", "jax")
FORMAT = 4  # bump when the generated code changes shape: old cache entries are then never read
MAX_OPS = 400_000  # above this, tracing and Python's compiler take longer than the generic path saves
# numba compiles 1.3-2 ms per generated line here (Panda's derivatives, 8,028 lines: 9-12 s; Solo-12's ABA, 7,864:
# 10.4 s; Solo-12's derivatives, 15,004: 32 s), once per robot and kernel: above this the first call waits too long
MAX_NUMBA_OPS = 10_000
# The derivatives on NumPy rows lose to the generic kernels, which are vectorised over the joints, once their
# program is large enough; above MAX_ROWS_OPS[kernel] their batches run the generic path (single calls still run
# the generated code). Measured with the rows in their demand-driven order (codegen.Program._schedule), rows vs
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
SLOW_COMPILE = 2.0  # seconds: a first call that compiles for longer says so once on stderr

# kernel name -> (batch-last kernel, its arguments, what it returns)
KERNELS: dict[str, tuple[Callable, tuple[str, ...]]] = {
    "rnea": (rnea.rnea, ("q", "qd", "qdd")),
    "gravity": (rnea.gravity, ("q",)),
    "crba": (crba.crba, ("q",)),
    "coriolis": (coriolis.coriolis, ("q", "qd")),
    "aba": (aba.articulated, ("q", "qd", "tau")),
    "rnea_derivatives": (derivatives.rnea_derivatives, ("q", "qd", "qdd")),  # (∂τ/∂q, ∂τ/∂q̇)
}


def kernels_for(robot) -> tuple[str, ...]:
    """The kernels a robot has: every one, fixed base or floating."""
    return tuple(KERNELS)


def numba_available() -> bool:
    return importlib.util.find_spec("numba") is not None


def default_backend() -> str:
    """``$LIESCREW_BACKEND`` if set, else ``"numba"`` where numba is installed, else ``"compiled"``."""
    env = os.environ.get("LIESCREW_BACKEND")
    if env:
        return check_backend(env, "LIESCREW_BACKEND")
    return "numba" if numba_available() else "compiled"


def check_backend(backend: str, what: str = "backend") -> str:
    if backend not in BACKENDS:
        raise ValueError(f"{what} must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}")
    if backend == "numba" and not numba_available():
        raise ValueError(f'{what}="numba" needs numba: pip install -e ".[fast]" (or use "compiled")')
    if backend == "jax" and importlib.util.find_spec("jax") is None:
        raise ValueError(f'{what}="jax" needs JAX: pip install -e ".[jax]" (or use "compiled")')
    return backend


def cache_dir() -> Path:
    env = os.environ.get("LIESCREW_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "liescrew"


@functools.cache
def _kernels_source() -> bytes:
    """The source of every module the generated code is traced from: a changed algorithm is a new cache entry."""
    from . import floating, kinematics, soa

    return b"".join(Path(m.__file__).read_bytes() for m in (aba, codegen, coriolis, crba, derivatives, rnea,
                                                              kinematics, soa, floating, sys.modules[__name__]))


def model_hash(robot) -> str:
    """A hash of everything the generated code depends on: the model's arrays and names, liescrew's version and
    the source of the kernels it is traced from."""
    from . import __version__

    h = hashlib.sha256(f"liescrew {__version__} format {FORMAT}\n".encode())
    h.update(_kernels_source())
    h.update(repr((robot.joint_names, robot.joint_types, robot.floating)).encode())
    for a in (robot.parent, robot.screw, robot.origin, robot.inertia, robot.gravity, robot.base_inertia):
        if a is not None:
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:24]


def robot_folder(robot) -> Path:
    """The robot's folder in the cache, named by the model's hash."""
    return cache_dir() / f"{_safe(robot.name)}-{model_hash(robot)}"


class Kernel:
    """One kernel of one robot: ``single(*xs)`` on ``(n,)`` arrays, ``batch(*xs)`` on ``(B, n)`` arrays, giving
    ``(B, n_out)`` (``None``: batches run the generic kernels, see :data:`MAX_ROWS_OPS`), ``fast(*xs)`` the
    one-configuration shortcut of the robot's methods (see :func:`_fast`).
    ``path`` is the module's file, ``ops`` the number of assignments, ``how`` what runs (``"python"``,
    ``"numba"`` or ``"jax"``), ``chunk`` the configurations per chunk of ``batch``, ``bodies`` the moving bodies (a free base is one)."""

    def __init__(self, name: str, n_out: int, single: Callable, batch: Callable, path: Path, ops: int, how: str,
                 fast: Callable, chunk: int, bodies: int):
        self.name, self.n_out, self.single, self.batch, self.path, self.ops, self.how, self.fast, self.chunk = (
            name, n_out, single, batch, path, ops, how, fast, chunk)
        self.bodies = max(1, bodies)

    def runs_batch(self, B: int) -> bool:
        """Whether a batch of ``B`` configurations runs ``batch`` (else the generic kernels are faster): numba
        always; NumPy rows for chunks of :data:`ROWS_MIN_CHUNK` or more, or where the measured estimate says so
        (:data:`ROWS_LINES_PER_BODY`)."""
        if self.batch is None or B < 1:
            return False
        b = equal_chunk(B, self.chunk)  # the configurations per chunk of ``batch``
        return (self.how in ("numba", "jax") or b >= ROWS_MIN_CHUNK
                or self.ops / self.bodies * (100 / b) ** 0.25 <= ROWS_LINES_PER_BODY[self.name])


class Compiled:
    """The kernels of one robot, generated lazily (only those a call needs) and kept for the robot's life.

    Held by :class:`liescrew.Robot`; pickling drops the compiled functions (they are rebuilt from the cache)."""

    def __init__(self) -> None:
        self._kernels: dict[tuple[str, str], Kernel | None] = {}
        self.fast: dict[str, Callable] = {}  # kernel name -> the robot's one-configuration shortcut (Robot._fast)
        self._lock = threading.Lock()
        self.told = False

    def __reduce__(self):
        return (Compiled, ())

    def get(self, robot, name: str, backend: str) -> Kernel | None:
        """The compiled kernel, or ``None`` where the robot is too large for ``backend`` (use the next one)."""
        key = (name, backend)
        if key not in self._kernels:
            with self._lock:
                if key not in self._kernels:
                    self._kernels[key] = self._build(robot, name, backend)
        return self._kernels[key]

    def status(self, robot) -> dict:
        """What is cached on disk for this robot: ``{kernel: bool}``, and where."""
        folder = robot_folder(robot)
        return {"folder": str(folder), **{k: _read(folder / f"{k}.py") is not None for k in kernels_for(robot)}}

    def _build(self, robot, name: str, backend: str) -> Kernel | None:
        t0 = time.perf_counter()
        try:
            path, ops, n_out = module_file(robot, name)
        except ArithmeticError:  # a constant division by zero (a body that moves no mass): the generic path reports it
            return None
        if ops > MAX_OPS or (backend == "numba" and ops > MAX_NUMBA_OPS):
            return None
        if backend == "jax":  # the same module's straight-line code on jax.numpy, jit-compiled (liescrew.jaxgen)
            from . import jaxgen

            return jaxgen.robot_kernel(robot, name, path, ops, n_out)
        mod = _import(path)
        if backend == "numba":
            single, batch, fast = _numba(mod, name, n_out, robot)
            how, chunk = "numba", NUMBA_CHUNK
        else:
            chunk = rows_chunk(getattr(mod, f"{name.upper()}_ROWS_REGISTERS"))
            single, batch, fast = _python(mod, name, n_out, robot, chunk)
            how = "python"
            if ops > MAX_ROWS_OPS.get(name, MAX_OPS):
                batch = None  # batches: the generic kernels are faster
        k = Kernel(name, n_out, single, batch, path, ops, how, fast, chunk, robot.dof + robot.floating)
        if backend == "numba":  # compile now (numba compiles at the first call), from its cache where it has one
            k.single(*[robot.neutral() if a == "q" else np.zeros(robot.nv) for a in KERNELS[name][1]])
        dt = time.perf_counter() - t0
        if dt > SLOW_COMPILE and not self.told:
            self.told = True
            print(f"liescrew: compiled {name} for {robot.name} ({ops} operations, {backend}) in {dt:.1f} s; "
                  f"it is cached in {path.parent} (`liescrew compile` does this ahead of time)", file=sys.stderr)
        return k


# ---------------------------------------------------------------------------------------------------------
# generation and the cache


def trace(robot, name: str) -> tuple[codegen.Program, list]:
    """Runs kernel ``name`` on tracer scalars: the program and its flattened outputs."""
    kernel, args = KERNELS[name]
    p = codegen.Program()
    arrays = [p.inputs_array(a, (robot.nq if a == "q" else robot.nv,)) for a in args]
    return p, codegen.flatten(kernel(robot, *arrays))


def module_source(robot, name: str) -> tuple[str, int, int]:
    """The generated module of kernel ``name``: ``(source, assignments, outputs)``. It defines
    ``{name}_tuple(*args)`` (one configuration, Python floats), ``{name}_out(*args, out)`` (the same with an
    output array, for numba), ``{name}_rows(*args, out, regs)`` (NumPy rows ``(B,)`` per component, one ufunc
    into a preallocated row a line: :meth:`liescrew.codegen.Program.rows_source`) and, for numba, ``{name}_single`` (:func:`_single_source`); ``sin``, ``cos``, ``sqrt``
    come from :mod:`math` and ``np_*`` from NumPy."""
    p, outs = trace(robot, name)
    args = list(KERNELS[name][1])
    ops = p.count(outs)
    head = (f"# liescrew generated code: kernel {name!r} of robot {robot.name!r} ({robot.dof} dof), "
            f"{ops} assignments. Regenerated from the model; do not edit.\n"
            "from math import sin, cos, sqrt, isfinite\n" + ROWS_IMPORTS + "\n")
    if ops > MAX_OPS:
        return head + f"TOO_LARGE = {ops}\n", ops, len(outs)
    rows, _ = p.rows_source(f"{name}_rows", args, outs)
    xs = ", ".join(args)
    each = ", ".join(f"{a}[b]" for a in args)
    loops = "".join(  # for numba: a loop over the configurations, one call of the straight-line kernel each
        f"\n\ndef {name}_{kind}({xs}, out):\n    for b in {rng}({args[0]}.shape[0]):\n"
        f"        {name}_out({each}, out[b])\n    return out\n" for kind, rng in (("loop", "range"), ("ploop", "prange")))
    src = (head + "try:\n    from numba import prange\nexcept ImportError:  # the loops are for numba only\n"
           "    prange = range\n\n\n" + p.source(f"{name}_tuple", args, outs, "tuple") + "\n\n"
           + p.source(f"{name}_out", args + ["out"], outs, "out") + "\n\n" + rows + loops + "\n\n"
           + _single_source(robot, name, len(outs)))
    return src, ops, len(outs)


# the ufuncs of the rows form (codegen.Program.rows_source), imported by every generated module
ROWS_IMPORTS = ("from numpy import array as np_array, empty as np_empty, add as np_add, subtract as np_sub, multiply as np_mul, "
                "true_divide as np_div, negative as np_neg, sin as np_sin, cos as np_cos, sqrt as np_sqrt\n")


def _single_source(robot, name: str, n_out: int) -> str:
    """``{name}_single(*args, out, qtol, rtol)`` (numba): the one-configuration shortcut's kernel. Whether the
    configuration is an ordinary one — every input finite (else ``out`` is not written), a floating base's
    quaternion within ``qtol`` of norm 1, and for ``aba`` every pivot ``D_i`` above ``rtol`` times its scale —
    and, where the inputs are finite, ``{name}_out`` into ``out`` (any shape of ``n_out`` entries)."""
    args = KERNELS[name][1]
    lines = [f"def {name}_single({', '.join(args)}, out, qtol, rtol):"]
    for a in args:
        lines += [f"    for i in range({robot.nq if a == 'q' else robot.nv}):", f"        if not isfinite({a}[i]):",
                  "            return False"]
    lines += ["    o = out.reshape(%d)" % n_out, f"    {name}_out({', '.join(args)}, o)"]
    if robot.floating:
        lines += ["    if not abs(sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]) - 1.0) <= qtol:",
                  "        return False"]
    if name == "aba":  # rows (q̈, D, scale) of liescrew.aba.articulated
        nv = robot.nv
        lines += [f"    for i in range({nv}):", f"        if not o[{nv} + i] > rtol * o[{2 * nv} + i]:",
                  "            return False"]
    return "\n".join(lines + ["    return True"]) + "\n"


def module_file(robot, name: str) -> tuple[Path, int, int]:
    """The cached module of kernel ``name`` (generated and written if missing, stale or corrupt)."""
    path = robot_folder(robot) / f"{name}.py"
    text = _read(path)
    if text is not None:
        ops, n_out = _header_numbers(text)
        if ops is not None:
            return path, ops, n_out
    src, ops, n_out = module_source(robot, name)
    _write(path, src, f"# ops={ops} outputs={n_out}\n")
    return path, ops, n_out


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:40] or "robot"


def _digest(body: str) -> str:
    return hashlib.sha256(body.encode()).hexdigest()


def _read(path: Path) -> str | None:
    """The file's body if its first line is the SHA-256 of the rest, else ``None`` (missing or corrupt)."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError):
        return None
    first, _, body = text.partition("\n")
    return body if first == f"# sha256 {_digest(body)}" else None


def _header_numbers(body: str) -> tuple[int | None, int]:
    first = body.partition("\n")[0]
    try:
        fields = dict(kv.split("=") for kv in first[2:].split())
        return int(fields["ops"]), int(fields["outputs"])
    except (KeyError, ValueError):
        return None, 0


def _write(path: Path, src: str, header: str) -> None:
    body = header + src
    text = f"# sha256 {_digest(body)}\n{body}"
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)  # atomic: a reader sees the old file, or the whole new one
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _import(path: Path):
    name = f"liescrew_generated_{path.parent.name.replace('-', '_')}_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # numba's cache finds a function's module by name
    spec.loader.exec_module(mod)
    return mod


# ---------------------------------------------------------------------------------------------------------
# the two ways to run a module


def _python(mod, name: str, n_out: int, robot, chunk: int):
    f_tuple, f_rows = getattr(mod, f"{name}_tuple"), getattr(mod, f"{name}_rows")
    nreg = getattr(mod, f"{name.upper()}_ROWS_REGISTERS")

    def batch(*xs: np.ndarray) -> np.ndarray:  # (B, n) each -> (B, n_out), in chunks of at most `chunk`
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

    if name not in FAST:
        return single, batch, None
    from math import isfinite, sqrt

    from . import floating, model

    shape, nv, base = out_shape(robot, name), robot.nv, robot.floating
    pivots = name == "aba"
    pack = struct.Struct(f"{nv if pivots else n_out}d").pack_into  # the floats straight into the array's memory
    empty = np.empty

    def run(*xs: np.ndarray) -> np.ndarray | None:
        ls = [x.tolist() for x in xs]
        if not isfinite(sum(map(sum, ls))):  # a NaN or inf entry (or a sum that overflows): the full path
            return None
        if base:
            w, x, y, z = ls[0][3:7]
            if not abs(sqrt(w * w + x * x + y * y + z * z) - 1.0) <= 0.5 * floating.QUATERNION_TOLERANCE:
                return None
        try:
            t = f_tuple(*ls)
        except (ZeroDivisionError, ValueError):
            return None
        if pivots:  # rows (q̈, D, scale)
            rtol = model.PIVOT_RTOL
            if not all(d > rtol * c for d, c in zip(t[nv:2 * nv], t[2 * nv:])):
                return None
            out = empty(nv)
            pack(out, 0, *t[:nv])
        else:
            out = empty(shape)
            pack(out, 0, *t)
        return out

    return single, batch, _fast(robot, name, run)


def _numba(mod, name: str, n_out: int, robot):
    import numba

    jit = dict(cache=True, error_model="numpy")
    f_out = numba.njit(**jit)(getattr(mod, f"{name}_out"))
    setattr(mod, f"{name}_out", f_out)  # the loops call the compiled kernel
    loop = numba.njit(**jit)(getattr(mod, f"{name}_loop"))
    ploop = numba.njit(parallel=True, **jit)(getattr(mod, f"{name}_ploop"))

    def single(*xs: np.ndarray) -> np.ndarray:
        return f_out(*xs, np.empty(n_out))

    def batch(*xs: np.ndarray) -> np.ndarray:
        B = xs[0].shape[0]
        out = np.empty((B, n_out))
        # threads pay off only for large batches (and a loaded machine stalls them at every barrier)
        (ploop if B >= PARALLEL_MIN else loop)(*(np.ascontiguousarray(x) for x in xs), out)
        return out

    if name not in FAST:
        return single, batch, None
    from . import floating, model

    shape, pivots, empty = out_shape(robot, name), name == "aba", np.empty
    vec = numba.types.Array(numba.float64, 1, "C")
    sig = (vec,) * len(KERNELS[name][1]) + (numba.types.Array(numba.float64, len(shape), "C"),
                                             numba.float64, numba.float64)
    f_single = numba.njit(**jit)(getattr(mod, f"{name}_single"))
    f_single.compile(sig)  # from numba's cache where it has one
    # the compiled function itself, without the dispatcher's typing of every argument (the arguments are
    # checked by _fast: float64 C-contiguous arrays of the right sizes)
    entry = getattr(f_single.overloads.get(f_single.signatures[0]), "entry_point", f_single)

    def run(*xs: np.ndarray) -> np.ndarray | None:
        out = empty(shape)
        if entry(*xs, out, 0.5 * floating.QUATERNION_TOLERANCE, model.PIVOT_RTOL):
            return out[0] if pivots else out  # aba: the row q̈
        return None

    return single, batch, _fast(robot, name, run)


# the kernels of the robot's methods' one-configuration shortcut (Robot.mass_matrix, coriolis_matrix,
# gravity_vector, inverse_dynamics, forward_dynamics)
FAST = ("crba", "coriolis", "gravity", "rnea", "aba")


def out_shape(robot, name: str) -> tuple[int, ...]:
    """The shape of one configuration's output of kernel ``name`` (``aba``: the rows ``(q̈, D, scale)``)."""
    nv = robot.nv
    return (nv, nv) if name in ("crba", "coriolis") else (3, nv) if name == "aba" else (nv,)


def _fast(robot, name: str, run: Callable) -> Callable:
    """The one-configuration shortcut of kernel ``name``: ``fast(*xs)`` is ``run(*xs)`` where every ``x`` is a
    float64 C-contiguous array of its size (``(nq,)`` or ``(nv,)``), else ``None``. ``run`` gives the output
    (``aba``: ``q̈`` alone) where the configuration is an ordinary one — finite, a unit base quaternion (with a
    margin: a borderline one takes the full path), regular pivots — else ``None``: the caller then takes the
    full path, whose checks and errors are the methods' own."""
    shapes = tuple((robot.nq,) if a == "q" else (robot.nv,) for a in KERNELS[name][1])
    nd, f64 = np.ndarray, np.dtype(np.float64)

    def fast(*xs) -> np.ndarray | None:
        for x, s in zip(xs, shapes):
            if type(x) is not nd or x.shape != s or x.dtype is not f64 or not x.flags.c_contiguous:
                return None
        return run(*xs)

    return fast


def standalone_module(robot) -> str:
    """One module with every kernel, NumPy and :mod:`math` only: ``liescrew compile URDF --python OUT.py``.

    Functions ``mass_matrix(q)``, ``coriolis_matrix(q, qd)``, ``gravity_vector(q)``,
    ``inverse_dynamics(q, qd, qdd)`` and ``forward_dynamics(q, qd, tau)`` take ``(n,)`` arrays (or ``(n, B)``
    arrays, batch last, for the ``_rows`` forms) — the names of ``liescrew symbolic --python``."""
    n = robot.nv
    parts = [f'"""Dynamics of {robot.name} ({n} velocity coordinates), generated by liescrew from its URDF: joints in the order\n'
             f'{list(robot.joint_names)}; twists (ω, v), wrenches (m, f). NumPy and math only."""\n\n'
             "import numpy as np\nfrom math import sin, cos, sqrt, isfinite\n" + ROWS_IMPORTS + "\n"]
    for name in ("rnea", "gravity", "crba", "coriolis", "aba"):
        src, ops, n_out = module_source(robot, name)
        if ops > MAX_OPS:
            raise ValueError(f"{robot.name}: kernel {name} has {ops} operations, above the limit {MAX_OPS}")
        parts.append(src.split("\n\n", 1)[1] + "\n")
    parts.append(f'''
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
''')
    return "".join(parts)

