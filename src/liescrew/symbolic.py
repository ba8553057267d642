"""Symbolic ``M(q)``, ``C(q, q̇)``, ``N(q)``, ``K``, ``P``: the chapter's closed forms, derived by SymPy with the
same screw construction as the numeric path — products of exponentials of joint twists (``sin``/``cos``),
world twists ``T_i = Ad_{H_i^0} s_i``, ``M = Σ_i J_iᵀ Ad_{H_0^i}ᵀ I_i Ad_{H_0^i} J_i`` (eq. 6.9), Christoffel
symbols by exact differentiation (6.11), ``P = −Σ m_i g⃗·p_{c_i}``. ``N`` is built from the joint twists
(``N_k = −g⃗·(ω_k × Σ m_i c_i + v_k Σ m_i)`` over the subtree of k), so that ``N = ∂P/∂q`` is a real check.

Parameters stay numbers or become symbols: ``dynamics(robot, symbols=("mass", "com", "inertia", "lengths",
"gravity"))`` gives the 3R arm's equations in ``m_1, l_2, …`` as the text would write them. Needs SymPy (the
``symbolic`` extra); the generated module (:func:`python_module`) needs NumPy alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

try:
    import sympy as sp
except ImportError as e:  # pragma: no cover - exercised by the install, not the tests
    raise ImportError('liescrew.symbolic needs SymPy: pip install -e ".[symbolic]"') from e

SYMBOLS = ("mass", "com", "inertia", "lengths", "gravity")


# ------------------------------------------------------------------ primitives, as in so3/se3, on SymPy matrices
def hat(w) -> "sp.Matrix":
    """``w̃`` with ``w̃ y = w × y``."""
    return sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def exp_joint(screw, q) -> "sp.Matrix":
    """``exp(ŝ q)`` for a unit joint screw: revolute ``(a, 0)`` by Rodrigues, ``1 + sin q â + (1 − cos q) â²``;
    prismatic ``(0, a)`` a translation ``a q``."""
    w, v = sp.Matrix(screw[:3]), sp.Matrix(screw[3:])
    H = sp.eye(4)
    if any(x != 0 for x in w):
        A = hat(w)
        H[:3, :3] = sp.eye(3) + sp.sin(q) * A + (1 - sp.cos(q)) * A * A
    else:
        H[:3, 3] = v * q
    return H


def Ad(H) -> "sp.Matrix":
    """``Ad_H = [[R, 0], [p̃ R, R]]`` (twists ``(ω, v)``)."""
    R, p = H[:3, :3], H[:3, 3]
    X = sp.zeros(6, 6)
    X[:3, :3] = R
    X[3:, 3:] = R
    X[3:, :3] = hat(p) * R
    return X


def inv(H) -> "sp.Matrix":
    """``H⁻¹ = [[Rᵀ, −Rᵀ p], [0, 1]]``."""
    R, p = H[:3, :3], H[:3, 3]
    out = sp.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T * p
    return out


def _number(x: float):
    """A float as SymPy sees it: exact 0, ±1 and integers where the float is one to rounding."""
    r = round(float(x))
    return sp.Integer(r) if abs(float(x) - r) < 1e-12 else sp.Float(float(x), 15)


def _matrix(a) -> "sp.Matrix":
    a = np.asarray(a, dtype=float)
    return sp.Matrix(a.shape[0], a.shape[1] if a.ndim > 1 else 1, [_number(x) for x in a.ravel()])


# ------------------------------------------------------------------ the equations
@dataclass
class Dynamics:
    """The symbolic terms, in ``robot.joint_names`` order. ``q``, ``qd``: the coordinate symbols; ``params``:
    the parameter symbols with their numeric values (to substitute back)."""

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

    def christoffel(self) -> list:
        """``Γ[i][j][k] = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`` (eq. 6.11)."""
        n = len(self.q)
        d = [[[sp.diff(self.M[i, j], self.q[k]) for k in range(n)] for j in range(n)] for i in range(n)]
        return [[[(d[i][j][k] + d[i][k][j] - d[j][k][i]) / 2 for k in range(n)] for j in range(n)] for i in range(n)]

    def mass_matrix_rate(self) -> "sp.Matrix":
        """``Ṁ = Σ_k ∂M/∂q_k q̇_k``."""
        return sum((sp.diff(self.M, qk) * qdk for qk, qdk in zip(self.q, self.qd)), sp.zeros(*self.M.shape))

    def numeric(self) -> "Dynamics":
        """The same equations with every parameter symbol replaced by its value."""
        sub = lambda e: e.xreplace(self.params) if self.params else e  # noqa: E731
        return Dynamics(self.robot_name, self.joint_names, self.q, self.qd, sub(self.M), sub(self.C), sub(self.N),
                        sub(self.K), sub(self.P), {}, self.seconds)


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
        e = sp.expand(sp.sympify(e).xreplace(self.to_poly))
        for s, c in zip(self.S, self.C):
            if e.has(s):
                e = sp.rem(e, s**2 + c**2 - 1, s)
        return sp.expand(e).xreplace(self.back)


def dynamics(robot, symbols: tuple[str, ...] = (), simplify: bool = True, exact: bool = True) -> Dynamics:
    """Derives ``M, C, N, K, P`` of a :class:`~liescrew.Robot` in closed form.

    ``symbols`` may name ``"mass"`` (``m_i``), ``"com"`` (``c_i = (c_ix, c_iy, c_iz)`` in body i's frame),
    ``"inertia"`` (``I_i``: the rotational inertia at the centre of mass, body axes; its non-zero entries),
    ``"lengths"`` (the non-zero components of each joint's offset ``l_i``) and ``"gravity"`` (``g``, along the
    robot's gravity direction); the rest stay numbers. ``simplify`` reduces every entry to its canonical form
    (see :class:`_Canonical`); without it, entries are only expanded.

    ``exact=True`` derives with every parameter a symbol and puts the numbers back at the end, so that terms
    cancel exactly (the readable closed forms); ``exact=False`` uses the numbers from the start — much faster for
    robots of 6 or more joints, exact up to rounding in the coefficients.
    """
    unknown = set(symbols) - set(SYMBOLS)
    if unknown:
        raise ValueError(f"unknown symbols {sorted(unknown)}; choose from {', '.join(SYMBOLS)}")
    if getattr(robot, "floating", False):
        raise ValueError(f"robot {robot.name!r} has a floating base: the symbolic path derives fixed-base robots "
                         f"only (load it without floating=True)")
    t0 = time.perf_counter()
    n = robot.dof
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    params: dict = {}

    kinds: dict = {}  # symbol -> which of SYMBOLS it is

    # Every parameter is a symbol while deriving, so that what cancels cancels exactly; the numbers of the
    # kinds not asked for go back in at the end.
    def param(name: str, value: float, kind: str):
        if abs(value) <= 1e-15:
            return sp.Integer(0)
        if not exact and kind not in symbols:
            return _number(value)
        s = sp.Symbol(name, real=True)
        params[s] = _number(value)
        kinds[s] = kind
        return s

    # gravity: g times the robot's gravity direction
    gvec = np.asarray(robot.gravity, dtype=float)
    gnorm = float(np.linalg.norm(gvec))
    gravity = _matrix(gvec / gnorm) * param("g", gnorm, "gravity") if gnorm > 0 else sp.zeros(3, 1)
    # bodies: mass, first moment and rotational inertia at the centre of mass, in the body frame
    bodies = []
    for i in range(n):
        I6 = robot.inertia[i]
        m_val = float(I6[5, 5])
        c_val = np.array([I6[2, 4], I6[0, 5], I6[1, 3]]) / m_val if m_val > 0 else np.zeros(3)  # m c̃ block
        Jc_val = I6[:3, :3] + m_val * (np.outer(c_val, c_val) - c_val @ c_val * np.eye(3))  # J_c = J_o + m c̃ c̃
        m = param(f"m_{i + 1}", m_val, "mass")
        c = sp.Matrix([param(f"c_{i + 1}{ax}", c_val[k], "com") for k, ax in enumerate("xyz")])
        J = sp.zeros(3, 3)
        for a in range(3):
            for b in range(a, 3):
                J[a, b] = J[b, a] = param(f"I_{i + 1}{'xyz'[a]}{'xyz'[b]}", Jc_val[a, b], "inertia")
        bodies.append((m, c, J))
    # joint placements: rotation numeric, offset numbers or lengths
    origins = []
    for i in range(n):
        H = sp.eye(4)
        H[:3, :3] = _matrix(robot.origin[i, :3, :3])
        p = robot.origin[i, :3, 3]
        nonzero = [k for k in range(3) if abs(p[k]) > 1e-15]
        for k in range(3):
            name = f"l_{i + 1}" if len(nonzero) == 1 else f"l_{i + 1}{'xyz'[k]}"
            H[k, 3] = param(name, p[k], "lengths")
        origins.append(H)
    # every product is brought to canonical form as soon as it is made: unexpanded nests of 4x4 products
    # grow combinatorially with the number of joints
    canonical = _Canonical(q) if simplify else sp.expand
    # forward kinematics by products of exponentials: L_i = H_i^λ(0) exp(ŝ_i q_i), H_i^0 = H_λ^0 L_i
    L = [origins[i] * exp_joint([_number(x) for x in robot.screw[i]], q[i]) for i in range(n)]
    Hs, T = [], []
    for i in range(n):
        lam = int(robot.parent[i])
        Hs.append(L[i] if lam < 0 else (Hs[lam] * L[i]).applyfunc(canonical))
        T.append((Ad(Hs[i]) * _matrix(robot.screw[i])).applyfunc(canonical))  # T_i = Ad_{H_i^0} s_i (eq. 6.8)
    # M = Σ_i J_iᵀ Ad_{H_0^i}ᵀ I_i Ad_{H_0^i} J_i (eq. 6.9), with I_i the body inertia in its own frame.
    # Ad_{H_0^i} J_i is evaluated column by column: Ad_{H_0^i} T_j = Ad_{(H_i^j)⁻¹} s_j, where H_i^j is the product
    # of the L's from j down to i — only the joints between j and i appear, so nothing has to cancel.
    M = sp.zeros(n, n)
    for i in range(n):
        m, c, J = bodies[i]
        ct = hat(c)
        I_body = sp.zeros(6, 6)
        I_body[:3, :3] = J - m * ct * ct
        I_body[:3, 3:] = m * ct
        I_body[3:, :3] = -m * ct
        I_body[3:, 3:] = m * sp.eye(3)
        Jb = sp.zeros(6, n)  # the body Jacobian Ad_{H_0^i} J_i
        Hij = sp.eye(4)  # H_i^j, starting at j = i
        j = i
        while j >= 0:
            Jb[:, j] = (Ad(inv(Hij)) * _matrix(robot.screw[j])).applyfunc(canonical)
            Hij = (L[j] * Hij).applyfunc(canonical)  # H_i^{λ(j)} = L_j H_i^j
            j = int(robot.parent[j])
        M += (Jb.T * I_body * Jb).applyfunc(canonical)
    # centres of mass in the world, and P = −Σ m_i g⃗ · p_{c_i}^0 (eq. 6.10)
    pc = [Hs[i][:3, :3] * bodies[i][1] + Hs[i][:3, 3] for i in range(n)]
    P = -sum((bodies[i][0] * (gravity.T * pc[i])[0, 0] for i in range(n)), sp.Integer(0))
    # N from the joint twists: N_k = −g⃗ · Σ_{i in subtree(k)} m_i (ω_k × p_{c_i} + v_k)
    N = sp.zeros(n, 1)
    for k in range(n):
        w, v = T[k][:3, 0], T[k][3:, 0]
        for i in range(n):
            if robot.ancestor[k, i]:
                N[k] += -bodies[i][0] * (gravity.T * (w.cross(pc[i]) + v))[0, 0]
    M = M.applyfunc(canonical)
    N = N.applyfunc(canonical)
    P = canonical(P)
    # C_ij = Σ_k Γ_ijk q̇_k, Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)
    dM = [sp.diff(M, qk) for qk in q]
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = canonical(sum(((dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) / 2 * qd[k] for k in range(n)),
                                    sp.Integer(0)))
    qdv = sp.Matrix(qd)
    K = (qdv.T * M * qdv)[0, 0] / 2
    # the parameters not asked for as symbols become numbers again
    numbers = {s: v for s, v in params.items() if kinds[s] not in symbols}
    if numbers:
        M, C, N = (X.xreplace(numbers).applyfunc(sp.expand) for X in (M, C, N))
        K, P = sp.expand(K.xreplace(numbers)), sp.expand(P.xreplace(numbers))
    params = {s: v for s, v in params.items() if s not in numbers}
    return Dynamics(robot.name, robot.joint_names, q, qd, M, C, N, K, P, params, time.perf_counter() - t0)


# ------------------------------------------------------------------ output
def to_latex(dyn: Dynamics) -> str:
    """``M``, ``C``, ``N`` as LaTeX equations."""
    out = []
    for name, mat in (("M(q)", dyn.M), ("C(q, \\dot q)", dyn.C), ("N(q)", dyn.N)):
        out.append(f"{name} = {sp.latex(mat, mat_delim='(')}")
    return "\n\n".join(_rename_latex(s, dyn) for s in out)


def _rename_latex(text: str, dyn: Dynamics) -> str:
    for k in range(len(dyn.q), 0, -1):
        text = text.replace(f"qd_{{{k}}}", f"\\dot q_{{{k}}}").replace(f"qd{k}", f"\\dot q_{{{k}}}")
    return text


def to_text(dyn: Dynamics) -> str:
    """``M``, ``C``, ``N`` entry by entry, as plain text."""
    n = len(dyn.q)
    lines = [f"# {dyn.robot_name}: q = ({', '.join(map(str, dyn.q))}) for joints {', '.join(dyn.joint_names)}"]
    if dyn.params:
        lines.append("# parameters: " + ", ".join(f"{s} = {v}" for s, v in sorted(dyn.params.items(), key=str)))
    for name, mat in (("M", dyn.M), ("C", dyn.C)):
        for i in range(n):
            for j in range(n):
                if mat[i, j] != 0 and (name == "C" or j >= i):
                    lines.append(f"{name}[{i + 1},{j + 1}] = {mat[i, j]}")
    for i in range(n):
        lines.append(f"N[{i + 1}] = {dyn.N[i]}")
    return "\n".join(lines)


def lambdify(dyn: Dynamics):
    """NumPy functions ``(mass_matrix, coriolis_matrix, gravity_vector)`` of the numeric equations, batched like
    :class:`~liescrew.Robot`: ``q`` of shape ``(..., n)``."""
    namespace: dict = {}
    exec(compile(python_module(dyn), "<liescrew.symbolic>", "exec"), namespace)
    return namespace["mass_matrix"], namespace["coriolis_matrix"], namespace["gravity_vector"]


def python_module(dyn: Dynamics) -> str:
    """Source of a standalone Python module (NumPy only) defining ``mass_matrix(q)``, ``coriolis_matrix(q, qd)``
    and ``gravity_vector(q)`` in ``robot.joint_names`` order, batched over leading axes, with common
    subexpressions computed once."""
    from sympy.printing.numpy import NumPyPrinter

    num = dyn.numeric()
    n = len(num.q)
    printer = NumPyPrinter({"fully_qualified_modules": False})

    def body(name: str, mat, args: str, shape: str) -> list[str]:
        entries = [(i, j, mat[i, j]) for i in range(mat.rows) for j in range(mat.cols)]
        subs, reduced = sp.cse([e for _, _, e in entries], symbols=sp.numbered_symbols("x"))
        lines = [f"def {name}({args}):", f'    """{shape}, joints in the order of JOINT_NAMES."""']
        lines.append("    q = np.asarray(q, dtype=float)")
        lines.append(f"    if q.shape[-1:] != ({n},):")
        lines.append(f'        raise ValueError(f"q must have shape (..., {n}), got {{q.shape}}")')
        if "qd" in args:
            lines.append("    qd = np.broadcast_to(np.asarray(qd, dtype=float), q.shape)")
        for k in range(n):
            lines.append(f"    q{k + 1} = q[..., {k}]")
            if "qd" in args:
                lines.append(f"    qd{k + 1} = qd[..., {k}]")
        for s, e in subs:
            lines.append(f"    {s} = {printer.doprint(e)}")
        cols = mat.cols
        lines.append(f"    out = np.zeros(q.shape[:-1] + {(mat.rows, cols) if cols > 1 else (mat.rows,)})")
        for (i, j, _), e in zip(entries, reduced):
            if e != 0:
                index = f"..., {i}, {j}" if cols > 1 else f"..., {i}"
                lines.append(f"    out[{index}] = {printer.doprint(e)}")
        lines.append("    return out")
        return lines

    src = [
        f'"""M, C, N of the robot {num.robot_name!r}, generated by liescrew.symbolic (NumPy only).',
        "",
        "Every function takes leading batch axes: q of shape (..., n) gives M of shape (..., n, n).",
        '"""',
        "",
        "import numpy as np",
        "from numpy import cos, sin  # noqa: F401",
        "",
        f"JOINT_NAMES = {tuple(num.joint_names)!r}",
        "",
        "",
    ]
    src += body("mass_matrix", num.M, "q", "M(q), (..., n) -> (..., n, n)") + ["", ""]
    src += body("coriolis_matrix", num.C, "q, qd", "C(q, q̇), (..., n) -> (..., n, n)") + ["", ""]
    src += body("gravity_vector", num.N, "q", "N(q), (..., n) -> (..., n)") + [""]
    return "\n".join(src)
