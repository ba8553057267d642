"""``jax.jit`` of liescrew's generated JAX computations, with their XLA executables kept in liescrew's disk cache.

XLA's compilation is nearly all of a kernel's first call (Panda's ABA: ~1 s of tracing and lowering, the rest
XLA compiling ~22 stages; ``benchmarks/JAX.md``), and every new process paid it again. :func:`jit` compiles a
generated function once per input signature and writes the executable (``jax.experimental.serialize_executable``)
to ``$LIESCREW_CACHE_DIR/jax-xla/``, named by a SHA-256 of everything it depends on: the function's source
(the generated lines, the robot's constants in them), the input shapes and dtypes, this module's and
:mod:`liescrew.codegen.jaxgen`'s source, the JAX and jaxlib versions, the platform and the CPU's feature flags. A
later process with the same signature loads the executable and neither traces nor compiles.

Scope: liescrew's own computations only; JAX's global settings (``jax_compilation_cache_dir`` and the others)
are not touched. JAX's persistent cache, where a user turns it on, would not do this job: it keeps only
computations that took ≥ 1 s to compile (``jax_persistent_cache_min_compile_time_secs``) and still traces and
lowers each one. The disk cache is used when the function is called with concrete arrays on a one-device CPU
(the only setup tested here); under a caller's ``jax.jit``/``vmap``/``grad`` (tracers), on other platforms or
with several devices, it is plain ``jax.jit``. A file whose checksum does not match, or that this JAX cannot
load, is removed (one :class:`~liescrew.errors.CacheWarning`) and compiled again; a folder that cannot be written
leaves the executables in memory, as liescrew's code cache does.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import platform
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
from jax.experimental import serialize_executable

from liescrew.codegen import compiled

FOLDER = "jax-xla"  # under liescrew's cache_dir()
_LOCK = threading.Lock()


@functools.cache
def _environment() -> bytes:
    """What an executable depends on besides its computation: versions, platform, CPU features, code."""
    flags = ""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line for line in f if line.startswith("flags")), "")
    except OSError:
        pass
    here = Path(__file__)
    parts = [
        f"jax {jax.__version__} jaxlib {jax.lib.__version__}",  # type: ignore[attr-defined]
        platform.machine(),
        platform.processor(),
        flags,
        here.read_text(),
        (here.parent / "jaxgen.py").read_text(),
    ]
    dev = jax.devices()[0]
    parts.append(f"{dev.platform} {dev.device_kind} {dev.client.platform_version}")
    return "\n".join(parts).encode()


@functools.cache
def _usable() -> bool:
    """The disk cache applies: one CPU device (see the module)."""
    return jax.default_backend() == "cpu" and jax.device_count() == 1


def _key(source: str, signature: tuple) -> str:
    h = hashlib.sha256(_environment())
    h.update(f"\nx64 {jax.config.jax_enable_x64}\n{signature!r}\n".encode())
    h.update(source.encode())
    return h.hexdigest()


def _load(path: Path):
    """The executable in ``path``, or ``None`` (missing; damaged or not loadable: removed, with a warning)."""
    try:
        data = path.read_bytes()
    except OSError:  # missing, or not readable: compiled again
        return None
    digest, body = data[:32], data[32:]
    try:
        if hashlib.sha256(body).digest() != digest:
            raise ValueError("its checksum does not match")
        payload, in_tree, out_tree = pickle.loads(body)
        return serialize_executable.deserialize_and_load(payload, in_tree, out_tree)
    except Exception as e:  # damaged, or written by another JAX: compiled again
        compiled._damaged(path, e)
        return None


def _store(path: Path, exe) -> None:
    """Writes ``exe`` behind its checksum, atomically (a reader sees no file or a whole one)."""
    try:
        body = pickle.dumps(serialize_executable.serialize(exe))
    except Exception:  # an executable this JAX cannot serialize: kept in memory only
        return
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".xla-", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(hashlib.sha256(body).digest() + body)
        os.replace(tmp, path)
        tmp = None
    except OSError as e:
        compiled._unusable(path.parent, e)
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def jit(f: Callable, source: str) -> Callable:
    """``jax.jit(f)``, its executables cached on disk per input signature (see the module). ``source`` must
    determine ``f``'s computation (its generated lines, the constants it closes over)."""
    jf = jax.jit(f)
    done: dict[tuple, Callable] = {}

    def call(*xs):
        leaves, tree = jax.tree_util.tree_flatten(xs)
        if not _usable() or any(isinstance(x, jax.core.Tracer) for x in leaves):
            return jf(*xs)
        if not all(isinstance(x, jax.Array) for x in leaves):
            xs = jax.tree_util.tree_unflatten(tree, [x if isinstance(x, jax.Array) else jnp.asarray(x) for x in leaves])
            leaves = jax.tree_util.tree_leaves(xs)
        signature = (str(tree), tuple((x.shape, str(x.dtype), x.weak_type) for x in leaves))
        exe = done.get(signature)
        if exe is None:
            with _LOCK:
                exe = done.get(signature)
                if exe is None:
                    exe = _executable(jf, xs, source, signature)
                    done[signature] = exe
        return exe(*xs)

    return call


def _executable(jf, xs, source: str, signature: tuple):
    folder = compiled.cache_dir() / FOLDER
    path = folder / f"{_key(source, signature)}.xla"
    exe = _load(path)
    if exe is None:
        exe = jf.lower(*xs).compile()
        if compiled._usable(folder):
            _store(path, exe)
    return exe
