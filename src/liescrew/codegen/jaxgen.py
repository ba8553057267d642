"""The generated kernels on an array namespace: ``jax.numpy`` (jit, vmap, grad, GPU), or any Array API namespace.

:func:`liescrew.codegen.compiled.module_source` writes each kernel of :data:`liescrew.codegen.compiled.KERNELS` once per robot as
straight-line code, and ``{name}_tuple(*args)`` is its one-configuration form: it reads input ``k`` of argument
``a`` as ``a[k]``, computes with ``+ − * /``, unary minus and the globals ``sin``, ``cos``, ``sqrt``, and returns
its outputs as a tuple — nothing else (:func:`program` checks the names it uses). Run with those three names bound
to a namespace's functions and with ``a[k]`` an array of any shape (one array per component), it is the kernel
on that namespace: no algorithm is written a second time. On ``jax.numpy`` the whole program is one pure,
traceable function (no NumPy call, no host transfer), so ``jax.jit`` compiles it for CPU or GPU and ``jax.vmap``,
``jax.grad``, ``jax.jacfwd`` and ``jax.lax.scan`` go through it.

The code object comes from the robot's module in liescrew's disk cache (:func:`liescrew.codegen.compiled.load_module`): a
second process reads it there and traces nothing of liescrew's. The Robot backend and :mod:`liescrew.codegen.jax`
compile through :func:`liescrew.codegen.jaxcache.jit`, which keeps each computation's XLA executable in the same
cache: a second process calling a kernel at a shape it has run before loads the executable and neither traces
nor compiles it (``benchmarks/JAX.md`` has the times). JAX's own settings (``jax_compilation_cache_dir``) are
the user's and never set here.

This module imports JAX only in :func:`robot_kernel` (the ``"jax"`` backend of :class:`liescrew.Robot`).
"""

from __future__ import annotations

import ast
import inspect
import threading
import types
from collections.abc import Callable, Sequence

from liescrew.codegen import compiled, tracer
from liescrew.multibody import kinematics

NAMES = frozenset(tracer.FUNCTIONS)  # every global the generated straight-line code may read
POTENTIAL = "potential"  # the extra kernel of P(q) (not in compiled.KERNELS: no other backend needs it)


def potential(robot, q):
    """P's kernel, ``(nq, B) -> (1, B)``: :func:`liescrew.multibody.kinematics.potential` (its one definition),
    the value of :meth:`liescrew.Robot.potential_energy`."""
    return kinematics.potential(robot, q)[None]


_LOCK = threading.Lock()
_POTENTIAL: dict[str, tuple[types.CodeType, int]] = {}  # model hash -> code (traced in memory: a few ms)
_SOURCES: dict[types.CodeType, str] = {}  # the potential's code -> its source (no file: linecache has none)


def program(robot, name: str) -> tuple[types.CodeType, tuple[str, ...], int]:
    """The straight-line code of kernel ``name`` for this robot: ``(code object of {name}_tuple, its
    arguments, number of outputs)``. ``ValueError`` if the kernel is above :data:`liescrew.codegen.compiled.MAX_OPS`
    (or divides by a zero constant)."""
    if name == POTENTIAL:
        key = compiled.model_hash(robot)
        with _LOCK:
            if key not in _POTENTIAL:
                p = tracer.Program()
                outs = tracer.flatten(potential(robot, p.inputs_array("q", (robot.nq,))))
                src = p.source(f"{name}_tuple", ["q"], outs)
                scope: dict = {}
                exec(compile(src, f"<liescrew {robot.name} potential>", "exec"), scope)
                _POTENTIAL[key] = (scope[f"{name}_tuple"].__code__, len(outs))
                _SOURCES[_POTENTIAL[key][0]] = src
            code, n_out = _POTENTIAL[key]
        return code, ("q",), n_out
    args = compiled.KERNELS[name][1]
    try:
        mod, path, ops, n_out, _ = compiled.load_module(robot, name, compiled.MAX_OPS)
    except ArithmeticError:
        raise ValueError(
            f"{robot.name}: kernel {name} divides by a zero constant (a body that moves no mass); "
            "the generic backend names it"
        ) from None
    if mod is None:
        raise ValueError(
            f"{robot.name}: kernel {name} has {ops} operations or more, above "
            f"liescrew.codegen.compiled.MAX_OPS = {compiled.MAX_OPS}: too large to generate"
        )
    code = getattr(mod, f"{name}_tuple").__code__
    extra = set(code.co_names) - NAMES
    if extra:  # the contract above: the generated code reads nothing but its inputs and sin, cos, sqrt
        raise RuntimeError(f"generated code of {name} reads {sorted(extra)}: liescrew.codegen.jaxgen cannot rebind it")
    return code, args, n_out


def _scope(xp) -> dict:
    """The generated code's globals: each function of the program's operations (:data:`tracer.FUNCTIONS`) from
    namespace ``xp``, and no builtins."""
    return {**{f: getattr(xp, f) for f in tracer.FUNCTIONS}, "__builtins__": {}}


def bind(code: types.CodeType, xp) -> Callable:
    """The straight-line code with ``sin``, ``cos``, ``sqrt`` from namespace ``xp`` and no builtins: a function
    of one indexable per argument (``a[k]``: component ``k``) returning the outputs as a tuple (an output the
    program folded to a constant is a Python float)."""
    return types.FunctionType(code, _scope(xp))


def _broadcast(shapes: Sequence[tuple[int, ...]]) -> tuple[int, ...]:
    """The broadcast of batch shapes (NumPy's rule, on tuples: no array is touched)."""
    nd = max((len(s) for s in shapes), default=0)
    out = []
    for k in range(nd):
        dims = {s[len(s) - nd + k] for s in shapes if len(s) - nd + k >= 0} - {1}
        if len(dims) > 1:
            raise ValueError(f"batch shapes {list(shapes)} do not broadcast")
        out.append(dims.pop() if dims else 1)
    return tuple(out)


def on_arrays(code: types.CodeType, xp, tail: tuple[int, ...]) -> Callable:
    """Kernel ``code`` on namespace ``xp``, batch first: ``f(*xs)`` with ``xs[j]`` of shape ``(..., n_j)`` (batch
    shapes broadcast) gives ``(...,) + tail``, in the inputs' floating dtype. Component ``k`` of an argument is
    ``x[..., k]``; the outputs are stacked on the last axis and reshaped to ``tail``. No checks (shapes, finite
    values, quaternion norms): the caller's."""
    f = bind(code, xp)

    def run(*xs):
        lead = _broadcast([tuple(x.shape[:-1]) for x in xs])
        dtype = xp.result_type(*xs)
        outs = f(*(_Components(x) for x in xs))
        cols = [xp.broadcast_to(xp.asarray(o, dtype=dtype), lead) for o in outs]
        return xp.reshape(xp.stack(cols, axis=-1), lead + tuple(tail))

    return run


class _Components:
    """``a[k]`` is ``x[..., k]``: the generated code's view of one argument, batch first."""

    __slots__ = ("x",)

    def __init__(self, x) -> None:
        self.x = x

    def __getitem__(self, k: int):
        return self.x[..., k]


# ---------------------------------------------------------------------------------------------------------
# stages: the straight-line code cut into consecutive pieces, each its own jax.jit computation

STAGE_OPS = 200  # arithmetic operations per stage (see staged)


def staged(code: types.CodeType, xp, jit: Callable, k: int | None = None, stage_ops: int = STAGE_OPS) -> Callable:
    """Kernel ``code`` component first as :func:`on_rows` (``xs[j]`` of shape ``(n_j, B)`` -> the tuple of its
    first ``k`` outputs, each ``(B,)``), run as consecutive stages of about ``stage_ops`` operations, each
    stage ``jit(stage, source)`` (:func:`liescrew.codegen.jaxcache.jit`, or ``lambda f, s: jax.jit(f)``;
    ``source`` is the stage's own source, which determines it): the same lines in the same order, cut where the count is reached; a
    stage takes the values earlier lines made that it reads and returns those later lines (or the outputs) read.

    Why: XLA's CPU compiler gives every output of a computation its own loop and copies into it every cheap
    value it depends on (UR5's ABA: 3,007 HLO lines became 18,415 after fusion, 6 outputs each recomputing
    nearly all of it), so one computation per kernel costs compile time and run time in proportion to the
    outputs. Stages materialise their results, so each loop recomputes at most one stage. Called directly, each
    stage is its own compiled computation; inside a caller's ``jax.jit`` JAX inlines them into one again (the
    same values, XLA's fusion as before)."""
    tree = next(n for n in ast.parse(_source(code)).body if isinstance(n, ast.FunctionDef) and n.name == code.co_name)
    args = [a.arg for a in tree.args.args]
    body, ret = tree.body[:-1], tree.body[-1]
    outs = list(ret.value.elts)[: len(ret.value.elts) if k is None else k]
    defs = [st.targets[0].id for st in body]
    reads = [{n.id for n in ast.walk(st.value) if isinstance(n, ast.Name)} - NAMES for st in body]
    last: dict[str, int] = {}  # name -> the last line that reads it (len(body): an output)
    for i, names in enumerate(reads):
        for n in names:
            last[n] = i
    for o in outs:
        if isinstance(o, ast.Name):
            last[o.id] = len(body)
    cuts, count = [0], 0
    for i, st in enumerate(body):
        count += sum(isinstance(n, (ast.BinOp, ast.UnaryOp, ast.Call)) for n in ast.walk(st.value))
        if count >= stage_ops:
            cuts.append(i + 1)
            count = 0
    cuts.append(len(body))
    scope = _scope(xp)
    stages = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        if a == b:
            continue
        need = sorted(set().union(*reads[a:b]) - set(defs[a:b]))
        made = [d for d in defs[a:b] if last.get(d, -1) >= b]
        src = (
            f"def stage({', '.join(need)}):\n"
            + "".join(f"    {ast.unparse(st)}\n" for st in body[a:b])
            + f"    return ({''.join(m + ', ' for m in made)})\n"
        )
        env: dict = {}
        exec(compile(src, f"<{code.co_name} stage {len(stages)}>", "exec"), scope, env)
        stages.append((need, made, jit(env["stage"], src)))
    names = [o.id for o in outs if isinstance(o, ast.Name)]
    consts = [None if isinstance(o, ast.Name) else float(ast.literal_eval(o)) for o in outs]

    def finish(xs, vals):  # the outputs in order, each (B,) in the inputs' dtype (a folded constant broadcast)
        dtype, shape, it = xp.result_type(*xs), tuple(xs[0].shape[1:]), iter(vals)
        return tuple(xp.broadcast_to(xp.asarray(next(it) if c is None else c, dtype=dtype), shape) for c in consts)

    finish = jit(finish, f"finish {consts!r}")

    def run(*xs):
        values = dict(zip(args, xs))
        for need, made, f in stages:
            values.update(zip(made, f(*(values[n] for n in need))))
        return finish(xs, tuple(values[n] for n in names))

    run.stages = len(stages)
    return run


WHOLE = frozenset({"rnea", "gravity", POTENTIAL})  # kernels run as one computation (see compiled_rows)


def compiled_rows(code: types.CodeType, name: str, xp, jit: Callable, k: int | None = None) -> Callable:
    """Kernel ``name`` component first (:func:`on_rows`' arguments, its first ``k`` outputs), compiled by
    ``jit(f, source)`` (as in :func:`staged`):
    the kernels of :data:`WHOLE` as one computation, the others in :func:`staged` form. Measured on UR5 and Panda
    at B = 10,000 (``benchmarks/JAX.md``, "one computation vs stages"): RNEA, whose few outputs share little, ran
    fastest as one fused loop; ABA, whose every q̈ depends on nearly all of the code, ran 2.8x (UR5) and 5.2x
    (Panda) faster in stages; CRBA's many outputs 1.7x faster on Panda, 1.4x slower on UR5. C and the derivatives
    (many outputs, as CRBA) follow CRBA, not measured in both forms."""
    if name in WHOLE:
        whole = on_rows(code, xp)
        return jit(lambda *xs: whole(*xs)[:k], f"{_source(code)}\nfirst {k}")
    return staged(code, xp, jit, k)


def _source(code: types.CodeType) -> str:
    """The source of the generated function ``code`` (from its module file in the disk cache, or in memory)."""
    if code in _SOURCES:
        return _SOURCES[code]
    return inspect.getsource(code)


# ---------------------------------------------------------------------------------------------------------
# the "jax" backend of Robot (liescrew.codegen.compiled.Compiled._build)

BUCKET_MIN = 64  # a batch is padded to the next power of two from here: one XLA compile per size class


def bucket(B: int) -> int:
    """The batch size a ``B``-configuration batch is padded to (at most 2 B): ``jax.jit`` compiles once per
    shape, so a Robot method called with many batch sizes compiles ``log2`` of them, not each one."""
    b = BUCKET_MIN
    while b < B:
        b *= 2
    return b


def on_rows(code, xp) -> Callable:
    """Kernel ``code`` on namespace ``xp``, component first: ``f(*xs)`` with ``xs[j]`` of shape ``(n_j, B)``
    gives the tuple of its ``n_out`` outputs, each ``(B,)`` (the layout XLA fuses best on CPU: contiguous rows
    in, one multi-output loop; stacking the outputs inside the same computation makes XLA's CPU fusion recompute
    shared values per output, ~5-20x slower in ``benchmarks/JAX.md``'s measurements)."""
    f = bind(code, xp)

    def run(*xs):
        dtype, shape = xp.result_type(*xs), tuple(xs[0].shape[1:])
        return tuple(xp.broadcast_to(xp.asarray(o, dtype=dtype), shape) for o in f(*xs))

    return run


def robot_kernel(robot, name: str, path, ops: int, n_out: int) -> "compiled.Kernel":
    """Kernel ``name`` on ``jax.numpy``, ``jax.jit``-compiled, as a :class:`liescrew.codegen.compiled.Kernel`: ``single``
    ``(n,)`` and ``batch`` ``(B, n)`` take NumPy arrays (the Robot's methods convert JAX arrays) and give float64
    NumPy arrays, computed in float32 unless ``jax_enable_x64`` is on. The Robot's checks run before, outside the
    compiled function; the batch is sent component first (:func:`compiled_rows`) and padded to :func:`bucket` sizes,
    so one configuration is a batch of :data:`BUCKET_MIN` (one compiled shape for both)."""
    import jax.numpy as jnp
    import numpy as np

    from liescrew.codegen import jaxcache

    code, _, _ = program(robot, name)
    f = compiled_rows(code, name, jnp, jaxcache.jit)  # one computation or stages: see compiled_rows

    def batch(*xs):
        B = xs[0].shape[0]
        b = bucket(B)
        rows = []
        for x in xs:  # (B, n) -> (n, b): rows, the batch padded with copies of the first (finite) configuration
            r = np.empty((x.shape[1], b))
            r[:, :B] = x.T
            r[:, B:] = x[:1].T
            rows.append(r)
        outs = f(*rows)
        return np.stack([np.asarray(o, dtype=np.float64)[:B] for o in outs], axis=1)

    def single(*xs):
        return batch(*(x[None] for x in xs))[0]

    return compiled.Kernel(
        name, n_out, single, batch, path, ops, "jax", None, compiled.ROWS_CHUNK, robot.dof + robot.floating
    )


compiled.BUILDERS["jax"] = robot_kernel  # backend="jax" (liescrew/__init__ imports this module)
