"""The generated kernels as LLVM IR, for the ``"numba"`` backend: numba compiles the thin loops around a kernel,
LLVM compiles the kernel itself.

A kernel is a straight-line program of ``+ − × ÷``, negation, ``sin``, ``cos`` and ``sqrt`` on doubles
(:class:`liescrew.codegen.tracer.Program`). Written as Python source, numba types and lowers it line by line
in Python, 2-10 ms a line (UR5's CRBA, 256 lines: 2.7 s; its derivatives, 4,367 lines: 19.8 s). Written as
LLVM IR, it goes straight to LLVM: the same kernels compile in 0.2 s and 2.1 s (``benchmarks/NUMBA_COMPILE.md``). The IR is emitted from the same
program as the Python forms (one definition: the tracer's), and the numba-compiled functions of the generated
module (``{name}_loop``, ``{name}_single``) call it through :func:`kernel`, an intrinsic that
links the IR into whatever numba compiles (and caches) around it.

The function is ``void @symbol(double* a_0, …, double* a_k, double* out)``, its symbol named by a hash of its
IR (:func:`named_ir`): the kernel's argument arrays (the data of C-contiguous 1-D float64 arrays, read from
index 0 on) and the output array, written at indices ``0 … n_out − 1``. Arithmetic is IEEE with no fast-math flags: the same operations in the same order as the
Python forms, so the same numbers.
"""

from __future__ import annotations

import hashlib
import re
import struct
import threading
from collections.abc import Callable, Iterable, Sequence

from liescrew.codegen import tracer

# the intrinsics the instructions of tracer.OPERATIONS call, declared once at the top of every module
_DECLARE = "".join(
    f"declare double @{f}(double)\n" for o in tracer.OPERATIONS.values() for f in re.findall(r"@([\w.]+)\(", o.llvm)
)


def _double(x: float) -> str:
    """An LLVM double constant: its exact bits in hexadecimal."""
    return f"0x{struct.unpack('<Q', struct.pack('<d', float(x)))[0]:016X}"


def _for_this_llvm(source: str) -> str:
    """``source`` (written with typed pointers, ``double*``: emitting it needs no llvmlite) as this llvmlite
    spells a pointer to double (``ptr`` where its pointers are opaque)."""
    import llvmlite.ir as ir

    ptr = str(ir.DoubleType().as_pointer())
    return source if ptr == "double*" else source.replace("double*", ptr)


def ir_source(p: tracer.Program, symbol: str, args: Sequence[str], outputs: Iterable) -> str:
    """LLVM IR of ``void @symbol(*args, out)`` computing ``outputs`` (Syms or floats, flattened) of ``p``: input
    ``(a, i)`` is read from ``a[i]``, output ``k`` written to ``out[k]``."""
    outs = list(outputs)
    ptr = "double*"
    names: dict[int, str] = {}
    body: list[str] = []
    for i in sorted(p._live(outs)):
        key = p.ops[i]
        op = key[0]
        if op == "in":
            body += [
                f"%p{i} = getelementptr inbounds double, {ptr} %{key[1]}, i64 {key[2]}",
                f"%t{i} = load double, {ptr} %p{i}",
            ]
        else:
            r = [names[a] if type(a) is int else _double(a[1]) for a in key[1:]]
            body.append(f"%t{i} = " + tracer.OPERATIONS[op].llvm.format(*r))
        names[i] = f"%t{i}"
    for k, o in enumerate(outs):
        value = names[o.i] if isinstance(o, tracer.Sym) else _double(o)
        body += [f"%o{k} = getelementptr inbounds double, {ptr} %out, i64 {k}", f"store double {value}, {ptr} %o{k}"]
    params = ", ".join([f"{ptr} noalias %{a}" for a in args] + [f"{ptr} noalias %out"])
    return (
        _DECLARE + f"define void @{symbol}({params}) nounwind {{\nentry:\n  " + "\n  ".join(body) + "\n  ret void\n}\n"
    )


def named_ir(p: tracer.Program, prefix: str, args: Sequence[str], outputs: Iterable) -> tuple[str, str]:
    """``(symbol, source)``: :func:`ir_source` under the name ``{prefix}_{hash of the IR}``. A symbol is defined
    once in numba's JIT per process (:func:`kernel`), so two different kernels must never share a name, and the
    same kernel keeps its name in every process (numba's cached loops hold it)."""
    body = ir_source(p, _PLACEHOLDER, args, outputs)
    symbol = f"{prefix}_{hashlib.sha256(body.encode()).hexdigest()[:20]}"
    return symbol, body.replace(f"@{_PLACEHOLDER}(", f"@{symbol}(", 1)


_PLACEHOLDER = "liescrew.kernel"


_LIBRARIES: dict[str, object] = {}  # symbol -> numba's code library holding it (once per process: a symbol is
_LOCK = threading.Lock()  # defined once in numba's JIT, and the symbol names the model's hash and the kernel)


def _library(context, source: str, symbol: str):
    """numba's code library of the IR ``source`` defining ``symbol``, compiled once per process."""
    with _LOCK:
        lib = _LIBRARIES.get(symbol)
        if lib is None:
            import llvmlite.binding as llvm

            module = llvm.parse_assembly(_for_this_llvm(source))
            module.verify()
            lib = context.codegen().create_library(f"liescrew.{symbol}")
            lib.add_llvm_module(module)
            lib.finalize()
            _LIBRARIES[symbol] = lib
        return lib


def kernel(source: str, symbol: str, nargs: int) -> Callable:
    """A numba intrinsic ``f(a_1, …, a_nargs, out)`` on C-contiguous float64 arrays (any shape: their data are
    read and written flat) that runs ``@symbol`` of
    the IR ``source`` (:func:`ir_source`): callable from numba-compiled code only (and cached with it)."""
    import llvmlite.ir as ir
    from numba.core import cgutils, types
    from numba.core.typing import signature
    from numba.extending import intrinsic

    def typer(typingctx, *arrays):
        for a in arrays:
            if not (isinstance(a, types.Array) and a.dtype == types.float64 and a.layout == "C"):
                return None  # not typed: numba reports the call with the argument types it got
        return signature(types.none, *arrays), codegen

    def codegen(context, builder, sig, args):
        context.add_linking_libs([_library(context, source, symbol)])
        pointer = ir.DoubleType().as_pointer()
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [pointer] * len(args)), symbol
        )
        data = [context.make_array(t)(context, builder, a).data for t, a in zip(sig.args, args)]
        builder.call(fn, [builder.bitcast(d, pointer) for d in data])
        return context.get_dummy_value()

    xs = ", ".join(f"x{i}" for i in range(nargs + 1))  # an intrinsic's arity is that of its typing function
    ns: dict = {"typer": typer}
    exec(f"def {symbol}(typingctx, {xs}):\n    return typer(typingctx, {xs})\n", ns)
    return intrinsic(ns[symbol])
