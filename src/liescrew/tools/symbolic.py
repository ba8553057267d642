"""Symbolic ``M(q)``, ``C(q, q̇)``, ``N(q)``, ``K``, ``P``, ``τ`` and ``q̈``: the package's own kernels run on symbols.

Nothing here derives the dynamics. The kernels the numeric path runs — CRBA (:mod:`liescrew.algorithms.crba`), the Coriolis
recursion (:mod:`liescrew.algorithms.coriolis`), RNEA and ``N`` (:mod:`liescrew.algorithms.rnea`), ABA (:mod:`liescrew.algorithms.aba`), the ones
:data:`liescrew.codegen.compiled.KERNELS` generates code from — are traced once into a :class:`liescrew.codegen.tracer.Program`
(a DAG of scalar operations, equal subexpressions shared), with the joint coordinates and rates as the program's
inputs and, where asked, the robot's parameters too: masses, centres of mass, inertias, joint offsets, gravity,
or the ten inertial parameters of each body. That program is then evaluated with SymPy scalars as its inputs.
Its DAG is already a common-subexpression form (:meth:`Dynamics.cse`, in the format of ``sympy.cse``), so the
cost grows with the program, not with the size of the expanded closed forms: UR5's or Panda's ``M``, ``C``,
``N`` come out in a few seconds (``simplify=False``), a floating base included. With ``simplify=True`` (small
fixed-base robots) every entry is expanded and reduced to one canonical form, the text's closed forms.

A convention fixed in a kernel is fixed here too; the one independent route is the Lagrangian one
(``method="lagrange"`` of the robot's methods, :mod:`liescrew.algorithms.lagrange`), which the tests compare.
Needs SymPy (the ``symbolic`` extra); the generated module (:func:`python_module`) needs NumPy alone.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

try:
    import sympy as sp
    from sympy.core.parameters import distribute
except ImportError as e:  # pragma: no cover - exercised by the install, not the tests
    raise ImportError('liescrew.tools.symbolic needs SymPy: pip install -e ".[symbolic]"') from e

from liescrew.algorithms.regressor import armature_joints, inertia_of, parameters_of, rotational_inertia_at_com
from liescrew.api.mimic import MimicRobot
from liescrew.api.robot import Robot
from liescrew.codegen import compiled, tracer
from liescrew.lie import inertia, soa
from liescrew.multibody import checks, kinematics

log = logging.getLogger("liescrew")

SYMBOLS = ("mass", "com", "inertia", "lengths", "gravity")  # the text's parameters (``--symbols all``)
KINDS = SYMBOLS + ("parameters",)  # "parameters": π of Robot.inertial_parameters (ten a body, then the rotors)
_TEN = ("m", "h_{}x", "h_{}y", "h_{}z", "J_{}xx", "J_{}xy", "J_{}yy", "J_{}xz", "J_{}yz", "J_{}zz")
_ZERO = 1e-15  # a parameter this small is the number 0 (no symbol)
# The cost is the traced program's: measured on a shared 2-core machine, SymPy evaluates it at ~300 µs a
# node and the text, LaTeX or module of the result takes as long again (a 40-joint chain, 71,000 nodes: 24 s
# for dynamics() and 20 s for to_text; an 80-joint chain, 274,000 nodes: 74 s and more; UR5 2,700 nodes 0.3 s).
# Above MAX_OPS nodes (minutes of work) the functions refuse before SymPy starts, unless max_ops=None.
MAX_OPS = 100_000
# simplify=True expands every node in a polynomial ring, at a cost that grows far faster than the program and
# is not known before: a 6-joint random chain 0.7-1.5 s, an 8-joint one 24-37 s, UR5 (6 joints, every parameter a
# symbol) half done after 145 s. Its work is counted as it goes, in terms of the expanded products formed (the
# 3R arm with every parameter a symbol: 8,800; the 8-joint chain 67,500; UR5 past 70,000 at 40 s). Past
# MAX_TERMS it stops with a refusal (measured: UR5 after 7 s, Panda after 21 s), unless max_terms=None.
MAX_TERMS = 30_000
PROGRESS_OPS = 20_000  # evaluating this many nodes or more is logged (INFO, logger "liescrew") at each quarter
SIMPLIFY_PROGRESS_OPS = 1_000  # simplifying costs far more a node


def _number(x: float, exact: bool):
    """A float as SymPy sees it; with ``exact``, exact integers where the float is one to rounding (the joint
    axes and the rotations of a model's frames: ``cos(π/2) = 6e-17`` is 0)."""
    x = float(x)
    r = round(x)
    if x == r or (exact and abs(x - r) < 1e-12):
        return sp.Integer(r)
    if exact:  # the kernels' own ½ and 2: exact fractions of a small power of two stay exact
        f = sp.Rational(x)
        if f.q <= 1024:
            return f
    return sp.Float(x)


# ------------------------------------------------------------------ the robot with symbols for some of its numbers
class _Model:
    """What the kernels read of a :class:`~liescrew.Robot`, with the parameters of ``kinds`` as inputs of program
    ``p`` (tracer scalars, :class:`liescrew.codegen.tracer.Sym`) and the others as numbers; ``params`` lists
    ``(input index, SymPy symbol, value, kind)``. The constants derived from them are the robot's own
    (:func:`liescrew.multibody.kinematics.joint_constants`). With ``"parameters"`` the rotors' armature are
    symbols too (``Ia_j``, :class:`_Rotor`); ``pi`` (``(10 b + a,)``, :meth:`~liescrew.Robot.inertial_parameters`'
    order) replaces the bodies' inertias and the rotors' armature by other numbers."""

    def __init__(self, robot, p: tracer.Program, kinds: tuple[str, ...], pi: np.ndarray | None = None):
        self.robot, self.p, self.kinds = robot, p, kinds
        self.params: list[tuple[int, sp.Symbol, float, str]] = []
        self.columns: dict = {}  # a symbol of π (a body's ten, a rotor's Ia_j) -> its column of Robot.regressor
        for a in (
            "name",
            "joint_names",
            "joint_types",
            "parent",
            "screw",
            "floating",
            "ancestor",
            "ancestors",
            "dof",
            "nq",
            "nv",
            "has_prismatic",
        ):
            setattr(self, a, getattr(robot, a))
        ten = "parameters" in kinds
        bodies = ([robot.base_inertia] if robot.floating else []) + list(robot.inertia)
        rotors = armature_joints(robot)
        armature = np.array(robot.armature, dtype=float)
        if pi is not None:  # other inertial parameters, numbers (Robot.inertial_parameters' order: the rotors last)
            pi = np.asarray(pi, dtype=float)
            bodies = list(inertia_of(pi[: 10 * len(bodies)].reshape(len(bodies), 10)))
            armature[list(rotors)] = pi[10 * len(bodies) :]
        nb = 10 * len(bodies)
        bodies = [self._body(I6, i + (not robot.floating), ten, 10 * i) for i, I6 in enumerate(bodies)]
        I = _plain(np.array(bodies, dtype=object).reshape(len(bodies), 6, 6))
        self.base_inertia, self.inertia = (I[0], I[1:]) if robot.floating else (None, I)
        # a rotor's inertia is one of the parameters too (Robot.inertial_parameters: Ia_j after the bodies)
        arm = armature.astype(object)
        for c, j in enumerate(rotors):
            x = self._param(f"Ia_{j + 1}", armature[j], "parameters", nb + c)
            arm[j] = _Rotor(self.p, x.i) if isinstance(x, tracer.Sym) else x
        self.armature = _plain(arm)
        origin = np.array(robot.origin, dtype=object)
        for i in range(robot.dof):
            nonzero = [k for k in range(3) if abs(robot.origin[i, k, 3]) > _ZERO]
            for k in range(3):
                name = f"l_{i + 1}" if len(nonzero) == 1 else f"l_{i + 1}{'xyz'[k]}"
                origin[i, k, 3] = self._param(name, robot.origin[i, k, 3], "lengths")
        self.origin = _plain(origin)
        g = np.asarray(robot.gravity, dtype=float)
        gnorm = float(np.linalg.norm(g))
        gs = self._param("g", gnorm, "gravity") if gnorm > 0 else 0.0
        self.gravity = _plain(np.array([float(u) * gs for u in (g / gnorm if gnorm > 0 else g)], dtype=object))
        self.constants = kinematics.joint_constants(self)

    def _param(self, name: str, value: float, kind: str, column: int | None = None):
        if kind not in self.kinds or (abs(value) <= _ZERO and column is None):
            return 0.0 if abs(value) <= _ZERO else float(value)
        k = len(self.params)
        s = sp.Symbol(name, real=True)
        self.params.append((k, s, float(value), kind))
        if column is not None:
            self.columns[s] = column
        return self.p.input("theta", k)

    def _body(self, I6: np.ndarray, i: int, ten: bool, column: int) -> np.ndarray:
        """Body ``i``'s 6x6 inertia from its mass, centre of mass and rotational inertia there (the text's), or
        from its ten numbers ``π_i`` (``ten``: ``τ`` is then linear in them; ``column``: the first of them in
        :meth:`~liescrew.Robot.regressor`)."""
        if ten:
            pi = parameters_of(I6)
            x = [
                self._param(f"m_{i}" if k == 0 else n.format(i), v, "parameters", column + k)
                for k, (n, v) in enumerate(zip(_TEN, pi))
            ]
            J = np.array([[x[4], x[5], x[7]], [x[5], x[6], x[8]], [x[7], x[8], x[9]]], dtype=object)
            return soa.inertia_matrix(x[0], np.array(x[1:4], dtype=object)[:, None], J[..., None])[..., 0]
        if not set(self.kinds) & {"mass", "com", "inertia"}:
            return np.asarray(I6, dtype=float)  # numbers: the robot's own
        m_val = float(I6[5, 5])
        c_val = inertia.com_of(I6)
        Jc_val = rotational_inertia_at_com(parameters_of(I6))  # J_c = J_o + m c̃ c̃
        m = self._param(f"m_{i}", m_val, "mass")
        c = np.array([self._param(f"c_{i}{ax}", c_val[k], "com") for k, ax in enumerate("xyz")], dtype=object)
        Jc = np.empty((3, 3), dtype=object)
        for a in range(3):
            for b in range(a, 3):
                Jc[a, b] = Jc[b, a] = self._param(f"I_{i}{'xyz'[a]}{'xyz'[b]}", Jc_val[a, b], "inertia")
        return inertia.spatial(np.array(m, dtype=object), c, Jc)


class _Rotor(tracer.Sym):
    """The symbol ``Ia_j`` of a joint's armature. The kernels ask which joints have a rotor
    (``np.flatnonzero(robot.armature)``, ``if robot.armature[i]``): a joint whose armature is a symbol has one
    (it is one only where the robot's armature is not zero, :func:`liescrew.algorithms.regressor.armature_joints`).
    The kernels combine it with arrays (``armature_i * qdd[i]``, ``M[j, j] + armature_j``: a batch of one), entry
    by entry as a float would be; what is computed from it is a plain :class:`~liescrew.codegen.tracer.Sym`."""

    __slots__ = ()

    def __bool__(self) -> bool:
        return True

    def _each(self, o, op):
        s = tracer.Sym(self.p, self.i)
        return np.frompyfunc(lambda x: op(s, x), 1, 1)(o) if isinstance(o, np.ndarray) else op(s, o)

    def __add__(self, o):
        return self._each(o, lambda s, x: s + x)

    def __radd__(self, o):
        return self._each(o, lambda s, x: x + s)

    def __sub__(self, o):
        return self._each(o, lambda s, x: s - x)

    def __rsub__(self, o):
        return self._each(o, lambda s, x: x - s)

    def __mul__(self, o):
        return self._each(o, lambda s, x: s * x)

    def __rmul__(self, o):
        return self._each(o, lambda s, x: x * s)

    def __truediv__(self, o):
        return self._each(o, lambda s, x: s / x)

    def __rtruediv__(self, o):
        return self._each(o, lambda s, x: x / s)


def _plain(a: np.ndarray) -> np.ndarray:
    """An object array without a symbol as a float array: the kernels then fold it in as the numeric path does."""
    return a if any(isinstance(x, tracer.Sym) for x in a.reshape(-1)) else a.astype(float)


def _coordinates(robot) -> tuple[tuple, tuple]:
    """The symbols of ``q`` and ``q̇``: ``q1 … qn`` and ``qd1 … qdn``; a floating base's first: its position
    ``(px, py, pz)``, quaternion ``(qw, qx, qy, qz)`` and body twist ``(wx, wy, wz, vx, vy, vz)``."""
    n = robot.dof
    q = sp.symbols(f"q1:{n + 1}", real=True) if n else ()
    qd = sp.symbols(f"qd1:{n + 1}", real=True) if n else ()
    if robot.floating:
        q = sp.symbols("px py pz qw qx qy qz", real=True) + tuple(q)
        qd = sp.symbols("wx wy wz vx vy vz", real=True) + tuple(qd)
    return tuple(q), tuple(qd)


class _Trace:
    """The kernels of one robot traced into one program, and its nodes evaluated on SymPy scalars."""

    def __init__(self, robot, kinds: tuple[str, ...], exact: bool, max_ops: int | None = MAX_OPS):
        self.p = tracer.Program(limit=max_ops)
        self.max_ops = max_ops
        self.model = _Model(robot, self.p, kinds)
        self.exact = exact
        self.q, self.qd = _coordinates(robot)
        nv = robot.nv
        self.inputs = {
            "q": self.q,
            "qd": self.qd,
            "qdd": tuple(sp.symbols(f"qdd1:{nv + 1}", real=True)),
            "tau": tuple(sp.symbols(f"tau1:{nv + 1}", real=True)),
            "theta": tuple(s for _, s, _, _ in self.model.params),
        }
        self.value: dict[int, object] = {}

    def outputs(self, name: str, model: "_Model | None" = None) -> list:
        """The flattened outputs (tracer nodes or floats) of kernel ``name``: one of
        :data:`liescrew.codegen.compiled.KERNELS` or ``"potential"`` (:func:`liescrew.multibody.kinematics.potential`), run on
        ``model`` (default: the trace's own; another one on the same program shares its nodes)."""
        fn, args = (kinematics.potential, ("q",)) if name == "potential" else compiled.KERNELS[name]
        m = self.model if model is None else model
        try:
            arrays = [self.p.inputs_array(a, (m.nq if a == "q" else m.nv,)) for a in args]
            return tracer.flatten(fn(m, *arrays))
        except tracer.TooLarge:
            raise _too_large(m, len(self.p.ops), False, self.max_ops) from None

    def _operands(self, key: tuple, val: dict) -> list:
        return [val[a] if type(a) is int else _number(a[1], self.exact) for a in key[1:]]

    def full(self, outs: list) -> list:
        """The outputs as SymPy expressions, each operation of the program one unevaluated SymPy operation
        (subexpressions shared in memory, nothing expanded: SymPy's evaluation of products asks costly questions
        of large operands)."""
        val = self.value
        todo = sorted(self.p._live(outs) - val.keys())
        progress = _Progress(f"{self.model.name!r}: the expressions", len(todo))
        with distribute(False):  # c (a + b) stays a product: no term is copied into every sum it multiplies
            for k, i in enumerate(todo):
                progress(k)
                key = self.p.ops[i]
                val[i] = (
                    self.inputs[key[1]][key[2]] if key[0] == "in" else _UNEVALUATED[key[0]](*self._operands(key, val))
                )
        return [val[o.i] if isinstance(o, tracer.Sym) else _number(o, self.exact) for o in outs]

    def expanded(self, outs: list, canonical: "_Canonical", max_terms: int | None = MAX_TERMS) -> list:
        """The outputs in canonical form (:class:`_Canonical`): the program evaluated in a polynomial ring over the
        rationals (exact coefficients; floats with ``exact=False``) in ``sin q_i``, ``cos q_i``, ``q_i``, ``q̇_i`` and the parameter symbols,
        each product reduced modulo ``sin² q_i + cos² q_i − 1`` as it is made. Every node is expanded once, so a
        shared subexpression is not expanded again at each use. Programs that divide by a symbol (a floating
        base's quaternion) have no such form: ``ValueError``; so are those whose expansion would form more than
        ``max_terms`` (:data:`MAX_TERMS`; ``None``: no bound), refused as soon as it passes it."""
        from sympy.polys.domains import QQ, RR
        from sympy.polys.orderings import lex
        from sympy.polys.rings import ring

        live = sorted(self.p._live(outs))
        gens = [g for S, C in zip(canonical.S, canonical.C) for g in (S, C)]
        gens += list(self.q) + list(self.qd) + list(self.inputs["theta"])
        K = QQ if self.exact else RR  # exact rationals, or (numbers folded in: exact=False) floats
        Rg, *G = ring(gens, K, lex)
        poly = dict(zip(gens, G))
        ideal = [poly[S] ** 2 + poly[C] ** 2 - 1 for S, C in zip(canonical.S, canonical.C)]
        trig = {("sin", s): poly[S] for s, S in zip(self.q, canonical.S)}
        trig.update({("cos", s): poly[C] for s, C in zip(self.q, canonical.C)})
        number = lambda x: K.convert(sp.Rational(_number(x, True)) if self.exact else _number(x, False))  # noqa: E731
        const = lambda x: Rg(number(x))  # noqa: E731
        val: dict = {}
        progress = _Progress(f"{self.model.name!r}: simplifying", len(live), SIMPLIFY_PROGRESS_OPS)
        work = 0  # the terms of the products formed (see MAX_TERMS)
        for k, i in enumerate(live):
            progress(k, f"work {work:,} of max_terms={max_terms:,}" if max_terms else "")
            key = self.p.ops[i]
            op = key[0]
            if op == "in":
                val[i] = poly[self.inputs[key[1]][key[2]]]
                continue
            args = [val[a] if type(a) is int else const(a[1]) for a in key[1:]]
            if op in ("sin", "cos"):
                arg = self.p.ops[key[1]]
                if arg[0] != "in" or arg[1] != "q":
                    raise ValueError("simplify=True needs sin and cos of the joint coordinates alone")
                val[i] = trig[(op, self.inputs["q"][arg[2]])]
            elif op == "div":
                if type(key[2]) is int:
                    raise ValueError(f"robot {self.model.name!r}: its terms divide by a symbol; use simplify=False")
                val[i] = args[0] * (1 / number(key[2][1]))
            elif op == "mul":
                val[i] = (args[0] * args[1]).rem(ideal)
                work += len(val[i])
                if max_terms is not None and work > max_terms:
                    raise _too_long(self.model, k, len(live), max_terms)
            elif op == "sqrt":
                raise ValueError(f"robot {self.model.name!r}: its terms take a square root; use simplify=False")
            else:
                val[i] = _RING_OPS[op](*args)
        back = {
            **{S: sp.sin(s) for s, S in zip(self.q, canonical.S)},
            **{C: sp.cos(s) for s, C in zip(self.q, canonical.C)},
        }
        return [
            val[o.i].as_expr().xreplace(back) if isinstance(o, tracer.Sym) else _number(o, self.exact) for o in outs
        ]

    def cse(self, outs: list) -> tuple[list, list]:
        """``(replacements, reduced)`` as ``sympy.cse`` gives them, read off the program: a node used more than
        once is a symbol ``x_k``, one used once is written into its use."""
        live = self.p._live(outs)
        uses = self.p._uses(live, outs)
        val: dict[int, object] = {}
        reps: list = []
        xs = sp.numbered_symbols("x")
        progress = _Progress(f"{self.model.name!r}: the common subexpressions", len(live))
        with distribute(False):
            for k, i in enumerate(sorted(live)):
                progress(k)
                key = self.p.ops[i]
                e = self.inputs[key[1]][key[2]] if key[0] == "in" else _OPS[key[0]](*self._operands(key, val))
                if key[0] != "in" and uses.get(i, 0) > 1 and not e.is_Atom:
                    x = next(xs)
                    reps.append((x, e))
                    e = x
                val[i] = e
        return reps, [val[o.i] if isinstance(o, tracer.Sym) else _number(o, self.exact) for o in outs]


# the program's operations (tracer.OPERATIONS) on SymPy's expressions: an operator as Python's, a function SymPy's
_OPS = {name: o.apply or getattr(sp, o.function) for name, o in tracer.OPERATIONS.items()}


_UNEVALUATED = {
    "add": lambda a, b: sp.Add(a, b, evaluate=False),
    "sub": lambda a, b: sp.Add(a, -b, evaluate=False),
    "mul": lambda a, b: sp.Mul(a, b, evaluate=False),
    "div": lambda a, b: sp.Mul(a, 1 / b, evaluate=False),
    "neg": lambda a: sp.Mul(-1, a, evaluate=False),
    "sin": sp.sin,
    "cos": sp.cos,
    "sqrt": sp.sqrt,
}
_RING_OPS = {name: _OPS[name] for name in ("add", "sub", "neg")}


class _Canonical:
    """Exact simplification: every term is a polynomial in the parameters and in ``sin q_i``, ``cos q_i``; reducing
    it modulo ``sin² q_i + cos² q_i − 1`` (degree ≤ 1 in each ``sin q_i``) gives one canonical form, in which
    whatever cancels has cancelled. (Far faster than ``trigsimp``; angle sums stay expanded.)"""

    def __init__(self, q):
        self.S = sp.symbols(f"S1:{len(q) + 1}", cls=sp.Dummy)
        self.C = sp.symbols(f"C1:{len(q) + 1}", cls=sp.Dummy)
        self.to_poly = {**{sp.sin(x): s for x, s in zip(q, self.S)}, **{sp.cos(x): c for x, c in zip(q, self.C)}}
        self.back = {v: k for k, v in self.to_poly.items()}

    def __call__(self, e):
        return self.reduce(sp.expand(sp.sympify(e).xreplace(self.to_poly)))

    def reduce(self, e):
        """An expanded polynomial in the dummies ``S_i``, ``C_i``, reduced and written back in ``sin``, ``cos``."""
        return self.rem(e).xreplace(self.back)

    def rem(self, e):
        """An expanded polynomial in the dummies, of degree ≤ 1 in each ``S_i``."""
        for s, c in zip(self.S, self.C):
            if e.has(s):
                e = sp.rem(e, s**2 + c**2 - 1, s)
        return sp.expand(e)


# ------------------------------------------------------------------ the equations
@dataclass
class Dynamics:
    """The symbolic terms, in the robot's velocity coordinates (a floating base's six first). ``q``, ``qd``: the
    coordinate symbols (:func:`dynamics`); ``params``: the parameter symbols with their numeric values (to
    substitute back); ``simplified``: whether ``M``, ``C``, ``N`` are canonical closed forms (else unexpanded
    expressions sharing their subexpressions, best used through :meth:`cse`)."""

    robot_name: str
    joint_names: tuple[str, ...]
    q: tuple
    qd: tuple
    M: "sp.Matrix"
    C: "sp.Matrix"
    N: "sp.Matrix"
    K: "sp.Expr"
    P: "sp.Expr"
    params: dict = field(default_factory=dict)
    seconds: float = 0.0
    simplified: bool = True
    _cse: tuple | None = field(default=None, repr=False)

    def cse(self) -> tuple[list, list]:
        """``(replacements, [M, C, N])`` in the format of ``sympy.cse``: ``replacements`` a list of
        ``(x_k, expression)`` in order, the three matrices in terms of them, read off the traced program: every
        value the kernels compute once and use more than once is one ``x_k``. (For the simplified closed forms
        ``sympy.cse([dyn.M, dyn.C, dyn.N])`` gives another.)"""
        if self._cse is None:
            self._cse = sp.cse([self.M, self.C, self.N], symbols=sp.numbered_symbols("x"))
        return self._cse

    def christoffel(self) -> list:
        """``Γ[i][j][k] = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`` (eq. 6.11; fixed-base robots)."""
        n = len(self.q)
        d = [[[sp.diff(self.M[i, j], self.q[k]) for k in range(n)] for j in range(n)] for i in range(n)]
        return [[[(d[i][j][k] + d[i][k][j] - d[j][k][i]) / 2 for k in range(n)] for j in range(n)] for i in range(n)]

    def mass_matrix_rate(self) -> "sp.Matrix":
        """``Ṁ = Σ_k ∂M/∂q_k q̇_k`` (fixed-base robots)."""
        return sum((sp.diff(self.M, qk) * qdk for qk, qdk in zip(self.q, self.qd)), sp.zeros(*self.M.shape))

    def numeric(self) -> "Dynamics":
        """The same equations with every parameter symbol replaced by its value."""
        if not self.params:
            return self
        sub = lambda e: e.xreplace(self.params)  # noqa: E731
        reps, red = self.cse()
        with distribute(False):
            cse = ([(x, sub(e)) for x, e in reps], [sub(e) for e in red])
            return Dynamics(
                self.robot_name,
                self.joint_names,
                self.q,
                self.qd,
                sub(self.M),
                sub(self.C),
                sub(self.N),
                sub(self.K),
                sub(self.P),
                {},
                self.seconds,
                self.simplified,
                cse,
            )


# ------------------------------------------------------------------ the arguments, the cost, the progress
class _Progress:
    """INFO lines (logger ``liescrew``) at each quarter of ``total`` nodes, for work of at least ``least`` nodes
    (default :data:`PROGRESS_OPS`):
    counted in nodes, not seconds, so the same work logs the same lines."""

    def __init__(self, what: str, total: int, least: int | None = None):
        self.what, self.total = what, total
        self.on = total >= (PROGRESS_OPS if least is None else least)
        self.step = max(1, total // 4)
        self.next = self.step
        if self.on:
            log.info("symbolic %s: %s nodes of the traced program to evaluate on SymPy", what, f"{total:,}")

    def __call__(self, k: int, more: str = "") -> None:
        if self.on and k >= self.next:
            self.next += self.step
            extra = f", {more}" if more else ""
            log.info(
                "symbolic %s: %d%% (%s of %s nodes%s)",
                self.what,
                100 * k // self.total,
                f"{k:,}",
                f"{self.total:,}",
                extra,
            )


def _too_large(robot, nodes: int, lower: bool, max_ops: int | None) -> ValueError:
    """The refusal of a program above ``max_ops`` nodes (see :data:`MAX_OPS`); ``lower``: ``nodes`` is a lower
    estimate (else the trace stopped there)."""
    minutes = nodes * 3e-4 / 60
    return ValueError(
        f"robot {robot.name!r} ({robot.nv} coordinates): its traced program has "
        f"{'at least' if lower else 'more than'} {nodes:,} nodes, above max_ops={max_ops:,}: at ~300 µs a node "
        f"SymPy would take {'at least' if lower else 'over'} {minutes:.1f} min, and printing the result as long again. "
        "Ask for less (one kernel: symbolic.kernel(robot, 'gravity'), a smaller robot or sub-chain), "
        "or pass max_ops=None (liescrew symbolic --force) to go ahead anyway"
    )


def _too_long(robot, k: int, n: int, max_terms: int) -> ValueError:
    """The refusal of a simplification past ``max_terms`` units of work (see :data:`MAX_TERMS`)."""
    return ValueError(
        f"robot {robot.name!r} ({robot.nv} joints): simplify=True stopped past max_terms={max_terms:,} terms "
        f"(of the expanded products formed), at node {k:,} of {n:,}: its closed forms are too large to expand in "
        "reasonable time. Use simplify=False (the common-subexpression form, Dynamics.cse(); liescrew symbolic "
        "--cse), a smaller robot, or max_terms=None (liescrew symbolic --force) to go ahead anyway"
    )


def _bounded(robot, kernels: list[str], max_ops: int | None) -> None:
    """Refuses before tracing where the kernels' programs are larger than ``max_ops`` nodes even by
    :func:`liescrew.codegen.compiled.estimate_ops` (a lower estimate from the tree; the trace itself stops at
    ``max_ops``)."""
    if max_ops is None:
        return
    estimate = sum(compiled.estimate_ops(robot, k) for k in kernels)
    if estimate > max_ops:
        raise _too_large(robot, estimate, True, max_ops)


def _robot(robot) -> Robot:
    """``robot`` as a :class:`~liescrew.Robot`: a URDF path or robot file is loaded (``Robot.from_urdf``, fixed
    base); a mimic robot is refused, naming why and what to do instead."""
    if isinstance(robot, (str, os.PathLike)):
        return Robot.from_urdf(Path(robot))
    if isinstance(robot, MimicRobot):
        raise ValueError(
            f"robot {robot.full.name!r} has mimic joints ({', '.join(robot.mimics)}), whose terms are the full "
            "tree's projected by G (M_r = Gᵀ M G, C_r = Gᵀ C G, N_r = Gᵀ N with q_full = G q + b): the symbolic "
            "forms are not made in the reduced coordinates. Use symbolic.dynamics(robot.full) (every joint "
            "independent) and project with robot.G, or load the URDF with mimic=False"
        )
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a liescrew Robot or a URDF path, got {type(robot).__name__}: {robot!r:.80}")
    return robot


def _limit(value, name: str) -> int | None:
    """A bound on the work (``max_ops``, ``max_terms``): a positive whole number, or ``None`` for no bound."""
    return None if value is None else checks.integer(value, name, minimum=1)


def _dynamics_arg(dyn, fn: str) -> "Dynamics":
    if not isinstance(dyn, Dynamics):
        raise TypeError(f"{fn} takes the Dynamics of symbolic.dynamics(robot), got {type(dyn).__name__}")
    return dyn


def _check_kinds(robot, symbols) -> tuple[str, ...]:
    """``symbols`` as a tuple of :data:`KINDS`: a sequence of names, or one string (one name, or names separated
    by commas; ``"all"``: :data:`SYMBOLS`)."""
    if isinstance(symbols, str):
        symbols = SYMBOLS if symbols.strip() == "all" else tuple(x.strip() for x in symbols.split(",") if x.strip())
    try:
        symbols = tuple(symbols)
    except TypeError:
        raise TypeError(
            f"symbols must be a tuple of names from {', '.join(KINDS)} (or one name), got {symbols!r}"
        ) from None
    bad = [x for x in symbols if not isinstance(x, str)]
    if bad:
        raise TypeError(f"symbols must be names (strings) from {', '.join(KINDS)}, got {bad[0]!r}")
    unknown = set(symbols) - set(KINDS)
    if unknown:
        raise ValueError(f"unknown symbols {sorted(unknown)}; choose from {', '.join(KINDS)}")
    if "parameters" in symbols and set(symbols) & {"mass", "com", "inertia"}:
        raise ValueError(
            'symbols: "parameters" (each body\'s ten numbers) replaces "mass", "com" and "inertia"; ask for one form'
        )
    return symbols


def dynamics(
    robot,
    symbols: tuple[str, ...] = (),
    simplify: bool | None = None,
    exact: bool = True,
    max_ops: int | None = MAX_OPS,
    max_terms: int | None = MAX_TERMS,
) -> Dynamics:
    """``M, C, N, K, P`` of a :class:`~liescrew.Robot` by running its kernels on symbols.

    ``symbols`` may name ``"mass"`` (``m_i``), ``"com"`` (``c_i = (c_ix, c_iy, c_iz)`` in body i's frame),
    ``"inertia"`` (``I_i``: the rotational inertia at the centre of mass, body axes; its non-zero entries),
    ``"lengths"`` (the non-zero components of each joint's offset ``l_i``) and ``"gravity"`` (``g``, along the
    robot's gravity direction), or ``"parameters"``: the numbers of :meth:`~liescrew.Robot.inertial_parameters`,
    each body's ten (``m_i``, ``h_i = m_i c_i``, ``J_i`` about the body's origin) and the armature ``Ia_j`` of each
    joint ``j`` that has one (:meth:`~liescrew.Robot.with_armature`), in which ``τ`` is linear. Body 0 is a
    floating robot's base. The rest stay numbers (the armature too, without ``"parameters"``).

    ``simplify`` (default: for fixed-base robots of at most 4 joints) expands every entry and reduces it to its
    canonical form (see :class:`_Canonical`). Without it the entries are the kernels' expressions, unexpanded,
    and :meth:`Dynamics.cse` is the program itself. ``exact`` (with ``simplify``) traces with every parameter a
    symbol and puts the numbers back after simplifying, so that terms cancel exactly (the readable closed forms);
    ``exact=False`` folds the numbers in while tracing (faster; exact up to rounding in the coefficients).

    ``robot`` may be a URDF path (loaded with a fixed base). Work that would take minutes is refused with a
    ``ValueError`` saying what to do: a traced program above ``max_ops`` nodes (:data:`MAX_OPS`; estimated from
    the tree before tracing, and the trace stops there), a simplification past ``max_terms`` products of terms
    (:data:`MAX_TERMS`); ``None`` lifts a bound. Work of more than :data:`PROGRESS_OPS` nodes logs its progress
    (INFO, logger ``liescrew``; the command line shows it).
    """
    robot = _robot(robot)
    symbols = _check_kinds(robot, symbols)
    simplify = checks.flag(simplify, "simplify", none=True)
    exact = bool(checks.flag(exact, "exact"))
    max_ops, max_terms = _limit(max_ops, "max_ops"), _limit(max_terms, "max_terms")
    if simplify is None:
        simplify = not robot.floating and robot.dof <= 4
    if simplify and robot.floating:
        raise ValueError(
            f"robot {robot.name!r} has a floating base: its terms are rational in the quaternion and "
            f"are not simplified; use simplify=False (and Dynamics.cse())"
        )
    t0 = time.perf_counter()
    n = robot.nv
    # with simplify and exact, every parameter is a symbol while deriving, so that what cancels cancels exactly;
    # the numbers of the kinds not asked for go back in at the end
    every = ("parameters", "lengths", "gravity") if "parameters" in symbols else SYMBOLS
    kinds = every if simplify and exact else symbols
    _bounded(robot, ["crba", "coriolis", "gravity"], max_ops)
    tr = _Trace(robot, kinds, exact=simplify and exact, max_ops=max_ops)
    outs = {k: tr.outputs(k) for k in ("crba", "coriolis", "gravity", "potential")}
    qdv = sp.Matrix(tr.qd)
    reps, red = tr.cse(outs["crba"] + outs["coriolis"] + outs["gravity"])  # the program: M, C, N's cse form
    cse = (
        reps,
        [sp.Matrix(n, n, red[: n * n]), sp.Matrix(n, n, red[n * n : 2 * n * n]), sp.Matrix(n, 1, red[2 * n * n :])],
    )
    if simplify:
        canonical = _Canonical(tr.q)
        full = {k: tr.expanded(o, canonical, max_terms) for k, o in outs.items()}
        M, C, N = sp.Matrix(n, n, full["crba"]), sp.Matrix(n, n, full["coriolis"]), sp.Matrix(n, 1, full["gravity"])
        M = (M + M.T) / 2  # CRBA fills the lower triangle from the upper one: equal entries, the same forms
        P = full["potential"][0]
        K = (qdv.T * M * qdv)[0, 0] / 2
    else:
        M = sp.Matrix(n, n, tr.full(outs["crba"]))
        C = sp.Matrix(n, n, tr.full(outs["coriolis"]))
        N = sp.Matrix(n, 1, tr.full(outs["gravity"]))
        P = tr.full(outs["potential"])[0]
        # ½ q̇ᵀ M q̇ left unevaluated: SymPy's products of these unexpanded entries ask costly questions of them
        K = sp.Mul(
            sp.Rational(1, 2),
            sp.Add(
                *(
                    sp.Mul(tr.qd[i], M[i, j], tr.qd[j], evaluate=False)
                    for i in range(n)
                    for j in range(n)
                    if M[i, j] != 0
                ),
                evaluate=False,
            ),
            evaluate=False,
        )
    params = {s: _number(v, True) for _, s, v, _ in tr.model.params}
    numbers = {s: params[s] for _, s, _, kind in tr.model.params if kind not in symbols}
    if numbers:  # the parameters not asked for as symbols become numbers again
        M, C, N = (X.xreplace(numbers).applyfunc(sp.expand) for X in (M, C, N))
        K, P = sp.expand(K.xreplace(numbers)), sp.expand(P.xreplace(numbers))
        with distribute(False):
            cse = ([(x, e.xreplace(numbers)) for x, e in cse[0]], [X.xreplace(numbers) for X in cse[1]])
    params = {s: v for s, v in params.items() if s not in numbers}
    names = (("base",) * 6 if robot.floating else ()) + tuple(robot.joint_names)
    return Dynamics(robot.name, names, tr.q, tr.qd, M, C, N, K, P, params, time.perf_counter() - t0, simplify, cse)


@dataclass
class Kernel:
    """One kernel on symbols: ``out`` its outputs (a SymPy matrix), ``inputs`` the symbols of each argument
    (``{"q": …, "qd": …, "qdd"/"tau": …}``), ``params`` the parameter symbols with their values, and ``cse`` the
    traced program as ``(replacements, [out])`` (``sympy.cse``'s format)."""

    name: str
    out: "sp.Matrix"
    inputs: dict
    params: dict
    cse: tuple
    seconds: float = 0.0
    columns: dict = field(default_factory=dict)


def kernel(robot, name: str, symbols: tuple[str, ...] = (), max_ops: int | None = MAX_OPS) -> Kernel:
    """Kernel ``name`` of :data:`liescrew.codegen.compiled.KERNELS` (``"rnea"``: ``τ``; ``"aba"``: ``q̈`` with its pivots,
    rows ``(q̈, D, scale)``; ``"crba"``, ``"coriolis"``, ``"gravity"``) on symbols, unexpanded; ``robot``,
    ``symbols`` and ``max_ops`` as :func:`dynamics`."""
    robot = _robot(robot)
    if not isinstance(name, str) or name not in compiled.KERNELS or name == "rnea_derivatives":
        raise ValueError(f"kernel must be one of rnea, gravity, crba, coriolis, aba; got {name!r}")
    symbols = _check_kinds(robot, symbols)
    max_ops = _limit(max_ops, "max_ops")
    t0 = time.perf_counter()
    _bounded(robot, [name], max_ops)
    tr = _Trace(robot, symbols, exact=False, max_ops=max_ops)
    outs = tr.outputs(name)
    shape = {"crba": (robot.nv, robot.nv), "coriolis": (robot.nv, robot.nv), "aba": (3, robot.nv)}.get(
        name, (robot.nv, 1)
    )
    reps, red = tr.cse(outs)
    out = sp.Matrix(*shape, tr.full(outs))
    inputs = {a: tr.inputs[a] for a in compiled.KERNELS[name][1]}
    params = {s: _number(v, True) for _, s, v, _ in tr.model.params}
    return Kernel(
        name, out, inputs, params, (reps, [sp.Matrix(*shape, red)]), time.perf_counter() - t0, tr.model.columns
    )


def inverse_dynamics(robot, symbols: tuple[str, ...] = (), max_ops: int | None = MAX_OPS) -> Kernel:
    """``τ(q, q̇, q̈)`` by RNEA on symbols (:func:`kernel`)."""
    return kernel(robot, "rnea", symbols, max_ops)


def regressor(robot, max_ops: int | None = MAX_OPS) -> tuple["sp.Matrix", tuple, Kernel, tuple]:
    """``(Y, π, τ, cse)``: the regressor with ``τ = Y π``, ``Y`` ``(nv, 10 b + a)`` in the columns of
    :meth:`~liescrew.Robot.regressor`, ``π`` its ``10 b + a`` symbols as :meth:`~liescrew.Robot.inertial_parameters`
    orders them (``m_i``, ``h_ix`` …, ``J_izz`` of each of the ``b`` bodies, body 0 a floating base, every one a
    symbol, zeros of the model included; then ``Ia_j``, the armature of each of the ``a`` joints that have one,
    ``j`` 1-based as in :func:`liescrew.tools.identify.parameter_names`), ``τ`` RNEA on those symbols
    (:func:`inverse_dynamics` with ``("parameters",)``: linear in ``π``, the rotors included), and ``cse`` the
    program of ``Y`` as ``(replacements, [Y])``. Column ``k`` is RNEA itself, traced with ``π = e_k`` (τ is
    linear and homogeneous in ``π``; the other parameters, the armature included, zero): a coefficient read off,
    no derivative taken — a rotor's column is ``q̈_j`` on joint ``j``'s row (never a floating base's). ``robot``
    and ``max_ops`` (the bound on the program of all the columns) as :func:`dynamics`."""
    robot = _robot(robot)
    max_ops = _limit(max_ops, "max_ops")
    _bounded(robot, ["rnea"], max_ops)  # the columns (RNEA at π = e_k) fold most of it away: the trace is bounded
    tr = _Trace(robot, (), exact=False, max_ops=max_ops)  # the columns first: their trace stops at max_ops
    outs = []
    n_pi = 10 * len(robot.parameter_bodies) + len(armature_joints(robot))
    for k in range(n_pi):
        e = np.zeros(n_pi)
        e[k] = 1.0
        outs.append(tr.outputs("rnea", _Model(robot, tr.p, (), pi=e)))
    tau = inverse_dynamics(robot, ("parameters",), max_ops)
    pi = tuple(sorted(tau.columns, key=tau.columns.get))
    flat = [x for i in range(robot.nv) for x in (col[i] for col in outs)]  # row-major (nv, 10 b + a)
    reps, red = tr.cse(flat)
    Y = sp.Matrix(robot.nv, len(pi), tr.full(flat))
    return Y, pi, tau, (reps, [sp.Matrix(robot.nv, len(pi), red)])


# ------------------------------------------------------------------ output
def to_latex(dyn: Dynamics) -> str:
    """``M``, ``C``, ``N`` as LaTeX equations; unsimplified, in their common-subexpression form (:meth:`Dynamics.cse`:
    one equation ``x_k = …`` per shared value, then the matrices in terms of them — the entries written out in
    full would repeat each shared value at every use, exponentially many times)."""
    dyn = _dynamics_arg(dyn, "to_latex")
    M, C, N = dyn.M, dyn.C, dyn.N
    out = []
    if not dyn.simplified:
        reps, (M, C, N) = dyn.cse()
        out += [f"{sp.latex(x)} = {sp.latex(e)}" for x, e in reps]
    for name, mat in (("M(q)", M), ("C(q, \\dot q)", C), ("N(q)", N)):
        out.append(f"{name} = {sp.latex(mat, mat_delim='(')}")
    return "\n\n".join(_rename_latex(s, dyn) for s in out)


def _rename_latex(text: str, dyn: Dynamics) -> str:
    for k in range(len(dyn.q), 0, -1):
        text = text.replace(f"qd_{{{k}}}", f"\\dot q_{{{k}}}").replace(f"qd{k}", f"\\dot q_{{{k}}}")
    return text


def to_text(dyn: Dynamics) -> str:
    """``M``, ``C``, ``N`` entry by entry, as plain text (or, unsimplified, the common subexpressions first)."""
    dyn = _dynamics_arg(dyn, "to_text")
    n = len(dyn.qd)
    lines = [
        f"# {dyn.robot_name}: q = ({', '.join(map(str, dyn.q))}) for joints {', '.join(dict.fromkeys(dyn.joint_names))}"
    ]
    if dyn.params:
        lines.append("# parameters: " + ", ".join(f"{s} = {v}" for s, v in sorted(dyn.params.items(), key=str)))
    M, C, N = dyn.M, dyn.C, dyn.N
    if not dyn.simplified:
        reps, (M, C, N) = dyn.cse()
        lines += [f"{x} = {e}" for x, e in reps]
    for name, mat in (("M", M), ("C", C)):
        for i in range(n):
            for j in range(n):
                if mat[i, j] != 0 and (name == "C" or j >= i):
                    lines.append(f"{name}[{i + 1},{j + 1}] = {mat[i, j]}")
    for i in range(n):
        lines.append(f"N[{i + 1}] = {N[i]}")
    return "\n".join(lines)


def lambdify(dyn: Dynamics):
    """NumPy functions ``(mass_matrix, coriolis_matrix, gravity_vector)`` of the numeric equations, batched like
    :class:`~liescrew.Robot`: ``q`` of shape ``(..., nq)``."""
    dyn = _dynamics_arg(dyn, "lambdify")
    namespace: dict = {}
    exec(compile(python_module(dyn), "<liescrew.tools.symbolic>", "exec"), namespace)
    return namespace["mass_matrix"], namespace["coriolis_matrix"], namespace["gravity_vector"]


def python_module(dyn: Dynamics) -> str:
    """Source of a standalone Python module (NumPy only) defining ``mass_matrix(q)``, ``coriolis_matrix(q, qd)``
    and ``gravity_vector(q)`` in the robot's coordinate order, batched over leading axes, with common
    subexpressions (:meth:`Dynamics.cse`) computed once."""
    num = _dynamics_arg(dyn, "python_module").numeric()
    reps, (M, C, N) = num.cse()
    q, qd = ("q", num.q), ("qd", num.qd)
    src = [
        f'"""M, C, N of the robot {num.robot_name!r}, generated by liescrew.tools.symbolic (NumPy only).',
        "",
        "Every function takes leading batch axes: q of shape (..., nq) gives M of shape (..., nv, nv).",
        '"""',
        "",
        "import numpy as np",
        "from numpy import cos, sin, sqrt  # noqa: F401",
        "",
        f"JOINT_NAMES = {tuple(dict.fromkeys(n for n in num.joint_names if n != 'base'))!r}",
        f"COORDINATES = {tuple(str(s) for s in num.q)!r}",
        "",
        "",
    ]
    src += _function("mass_matrix", [q], reps, M, "M(q), (..., nq) -> (..., nv, nv)") + ["", ""]
    src += _function("coriolis_matrix", [q, qd], reps, C, "C(q, q̇), (..., nq), (..., nv) -> (..., nv, nv)") + ["", ""]
    src += _function("gravity_vector", [q], reps, N, "N(q), (..., nq) -> (..., nv)") + [""]
    return "\n".join(src)


def numpy_function(args: list, cse: tuple):
    """A NumPy function of arrays ``args = [(name, symbols), …]`` (each ``(..., len(symbols))``, leading batch
    axes broadcast) computing the one matrix of ``cse = (replacements, [matrix])``, e.g. a :class:`Kernel`'s
    ``cse`` with its ``inputs``, or :func:`regressor`'s. Every symbol left in it must be one of ``args``'."""
    args, reps, mat = _function_args(args, cse)
    src = ["import numpy as np", "from numpy import cos, sin, sqrt  # noqa: F401", ""]
    src += _function("f", args, reps, mat, "generated by liescrew.tools.symbolic.numpy_function")
    namespace: dict = {}
    exec(compile("\n".join(src), "<liescrew.tools.symbolic>", "exec"), namespace)
    return namespace["f"]


def _function_args(args, cse) -> tuple[list, list, "sp.Matrix"]:
    """:func:`numpy_function`'s arguments checked: ``args`` pairs of a name and its symbols, ``cse`` a pair of
    replacements and a one-matrix list; every free symbol of the matrix one of ``args``' (else named)."""
    form = "a list of (name, symbols) pairs, e.g. [(a, kernel.inputs[a]) for a in ('q', 'qd', 'qdd')]"
    try:
        args = [(a, tuple(syms)) for a, syms in args]
    except (TypeError, ValueError):
        raise TypeError(f"numpy_function: args must be {form}, got {args!r:.80}") from None
    if not args or not all(isinstance(a, str) and a.isidentifier() for a, _ in args):
        raise TypeError(f"numpy_function: args must be {form} with names that are identifiers, got {args!r:.80}")
    try:
        reps, (mat,) = cse
        reps = list(reps)
    except (TypeError, ValueError):
        raise TypeError(
            "numpy_function: cse must be (replacements, [matrix]), as a Kernel's cse or regressor()'s fourth item"
        ) from None
    if not isinstance(mat, sp.MatrixBase):
        raise TypeError(f"numpy_function: cse must be (replacements, [matrix]); its matrix is a {type(mat).__name__}")
    known = {s for _, syms in args for s in syms} | {x for x, _ in reps}
    free = set().union(mat.free_symbols, *(e.free_symbols for _, e in reps)) - known
    if free:
        raise ValueError(
            f"numpy_function: symbols {', '.join(sorted(map(str, free))[:8])} are in no argument of args "
            f"({', '.join(a for a, _ in args)})"
        )
    return args, reps, mat


def _function(name: str, args: list, reps: list, mat, doc: str) -> list[str]:
    """The lines of ``def name(*args)`` computing ``mat`` from the replacements it needs (NumPy, batched: the
    first argument's leading axes)."""
    from sympy.printing.numpy import NumPyPrinter

    printer = NumPyPrinter({"fully_qualified_modules": False})
    entries = [(i, j, mat[i, j]) for i in range(mat.rows) for j in range(mat.cols)]
    needed = _needed(reps, set().union(*(e.free_symbols for _, _, e in entries)) if entries else set())
    first, n0 = args[0][0], len(args[0][1])
    lines = [
        f"def {name}({', '.join(a for a, _ in args)}):",
        f'    """{doc}."""',
        f"    {first} = np.asarray({first}, dtype=float)",
        f"    if {first}.shape[-1:] != ({n0},):",
        f'        raise ValueError(f"{first} must have shape (..., {n0}), got {{{first}.shape}}")',
    ]
    for a, syms in args[1:]:
        lines.append(f"    {a} = np.broadcast_to(np.asarray({a}, dtype=float), {first}.shape[:-1] + ({len(syms)},))")
    for a, syms in args:
        lines += [f"    {s} = {a}[..., {k}]" for k, s in enumerate(syms)]
    lines += [f"    {s} = {printer.doprint(e)}" for s, e in reps if s in needed]
    shape = (mat.rows, mat.cols) if mat.cols > 1 else (mat.rows,)
    lines.append(f"    out = np.zeros({first}.shape[:-1] + {shape})")
    for i, j, e in entries:
        if e != 0:
            lines.append(f"    out[..., {f'{i}, {j}' if mat.cols > 1 else i}] = {printer.doprint(e)}")
    lines.append("    return out")
    return lines


def _needed(reps: list, free: set) -> set:
    """The replacement symbols that expressions with these free symbols depend on, directly or not."""
    need = set(free)
    for s, e in reversed(reps):
        if s in need:
            need |= e.free_symbols
    return need
