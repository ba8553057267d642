"""The symbolic path: the package's kernels run on SymPy symbols (liescrew.tools.symbolic), checked symbolically, against
the numeric path (3R, UR5, Panda, a floating Solo-12) and against the independent Lagrangian route."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp

from liescrew import Robot, robots
from liescrew.tools import identify, symbolic, validate

ALL = symbolic.SYMBOLS


@pytest.fixture(scope="module")
def arm3r_symbolic():
    robot = Robot.from_urdf(robots.find("3r"))
    t = time.perf_counter()
    dyn = symbolic.dynamics(robot, symbols=ALL)
    print(f"\n3R arm: M, C, N with every parameter a symbol, derived in {time.perf_counter() - t:.2f} s")
    return robot, dyn


@pytest.mark.parametrize("name", ["3r", "double_pendulum"])
def test_lambdified_terms_equal_the_numeric_path(name):
    robot = Robot.from_urdf(robots.find(name))
    dyn = symbolic.dynamics(robot)
    M, C, N = symbolic.lambdify(dyn)
    q, qd, _ = validate.random_states(robot, 20, seed=3)
    assert validate.relative_error(M(q), robot.mass_matrix(q)) <= 1e-12
    assert validate.relative_error(C(q, qd), robot.coriolis_matrix(q, qd)) <= 1e-12
    assert validate.relative_error(N(q), robot.gravity_vector(q)) <= 1e-12
    assert M(q[0]).shape == (robot.dof, robot.dof)  # one state, one matrix


def test_numbers_folded_in_give_float_coefficients(arm3r):
    """``exact=False`` (``--fast``): the numbers enter while tracing, the simplification runs over floats."""
    dyn = symbolic.dynamics(arm3r, symbols=("mass",), exact=False)
    atoms = set().union(*(e.atoms(sp.Rational) for e in list(dyn.M) + list(dyn.N)))
    assert all(abs(r.q) < 1000 for r in atoms)  # no float written as a huge exact fraction
    M, C, N = symbolic.lambdify(dyn)
    q, qd, _ = validate.random_states(arm3r, 10, seed=12)
    assert validate.relative_error(M(q), arm3r.mass_matrix(q)) <= 1e-12
    assert validate.relative_error(C(q, qd), arm3r.coriolis_matrix(q, qd)) <= 1e-12
    assert validate.relative_error(N(q), arm3r.gravity_vector(q)) <= 1e-12


def test_symbolic_parameters_put_back_give_the_numbers(arm3r_symbolic):
    robot, dyn = arm3r_symbolic
    assert {"m_1", "l_2", "l_3", "g", "c_2x", "I_3yy"} <= {str(s) for s in dyn.params}
    M, C, N = symbolic.lambdify(dyn)  # lambdify substitutes the parameters' values
    q, qd, _ = validate.random_states(robot, 10, seed=4)
    assert validate.relative_error(M(q), robot.mass_matrix(q)) <= 1e-12
    assert validate.relative_error(C(q, qd), robot.coriolis_matrix(q, qd)) <= 1e-12
    assert validate.relative_error(N(q), robot.gravity_vector(q)) <= 1e-12
    # the kinetic and potential energy too
    x = validate.random_states(robot, 1, seed=5)
    subs = {**dict(zip(dyn.q, x[0][0])), **dict(zip(dyn.qd, x[1][0])), **dyn.params}
    assert float(dyn.K.xreplace(subs)) == pytest.approx(float(robot.kinetic_energy(x[0][0], x[1][0])), rel=1e-12)
    assert float(dyn.P.xreplace(subs)) == pytest.approx(float(robot.potential_energy(x[0][0])), rel=1e-12)


def test_identities_hold_symbolically(arm3r_symbolic):
    _, dyn = arm3r_symbolic
    canonical = symbolic._Canonical(dyn.q)
    n = len(dyn.q)
    zero = sp.zeros(n, n)
    # M is symmetric
    assert (dyn.M - dyn.M.T).applyfunc(canonical) == zero
    # Ṁ − 2C is skew-symmetric
    S = dyn.mass_matrix_rate() - 2 * dyn.C
    assert (S + S.T).applyfunc(canonical) == zero
    assert S.applyfunc(canonical) != zero  # and not trivially zero
    # N, built from the joint twists, is the gradient of P
    gradP = sp.Matrix([sp.diff(dyn.P, qk) for qk in dyn.q])
    assert (dyn.N - gradP).applyfunc(canonical) == sp.zeros(n, 1)
    # C from the Christoffel symbols, and C(q, 0) = 0
    G = dyn.christoffel()
    C = sp.Matrix(n, n, lambda i, j: sum(G[i][j][k] * dyn.qd[k] for k in range(n)))
    assert (C - dyn.C).applyfunc(canonical) == zero
    assert dyn.C.xreplace({x: 0 for x in dyn.qd}) == zero


# lines of the README's `liescrew symbolic robots/3r.urdf --symbols all`: the text's closed forms, exactly
README_LINES = (
    "M[2,2] = I_2yy + I_3yy + c_2x**2*m_2 + c_2z**2*m_2 + c_3x**2*m_3 + 2*c_3x*l_3*m_3*cos(q3) + c_3z**2*m_3 + "
    "2*c_3z*l_3*m_3*sin(q3) + l_3**2*m_3",
    "M[2,3] = I_3yy + c_3x**2*m_3 + c_3x*l_3*m_3*cos(q3) + c_3z**2*m_3 + c_3z*l_3*m_3*sin(q3)",
    "M[3,3] = I_3yy + c_3x**2*m_3 + c_3z**2*m_3",
    "C[2,2] = -c_3x*l_3*m_3*qd3*sin(q3) + c_3z*l_3*m_3*qd3*cos(q3)",
    "C[2,3] = -c_3x*l_3*m_3*qd2*sin(q3) - c_3x*l_3*m_3*qd3*sin(q3) + c_3z*l_3*m_3*qd2*cos(q3) + "
    "c_3z*l_3*m_3*qd3*cos(q3)",
    "C[3,2] = c_3x*l_3*m_3*qd2*sin(q3) - c_3z*l_3*m_3*qd2*cos(q3)",
    "N[1] = 0",
    "N[2] = -c_2x*g*m_2*cos(q2) - c_2z*g*m_2*sin(q2) + c_3x*g*m_3*sin(q2)*sin(q3) - c_3x*g*m_3*cos(q2)*cos(q3) - "
    "c_3z*g*m_3*sin(q2)*cos(q3) - c_3z*g*m_3*sin(q3)*cos(q2) - g*l_3*m_3*cos(q2)",
    "N[3] = c_3x*g*m_3*sin(q2)*sin(q3) - c_3x*g*m_3*cos(q2)*cos(q3) - c_3z*g*m_3*sin(q2)*cos(q3) - "
    "c_3z*g*m_3*sin(q3)*cos(q2)",
)


def test_the_closed_forms_come_out_of_simplify(arm3r_symbolic):
    _, dyn = arm3r_symbolic
    assert dyn.simplified
    lines = symbolic.to_text(dyn).splitlines()
    for line in README_LINES:
        assert line in lines


def test_the_text_reads_as_the_textbook(arm3r_symbolic):
    _, dyn = arm3r_symbolic
    m3, l3, g = (sp.Symbol(s, real=True) for s in ("m_3", "l_3", "g"))
    c3x, c3z, I3yy = (sp.Symbol(s, real=True) for s in ("c_3x", "c_3z", "I_3yy"))
    q3 = dyn.q[2]
    assert sp.expand(dyn.M[2, 2] - (I3yy + m3 * (c3x**2 + c3z**2))) == 0
    assert sp.expand(dyn.M[1, 2] - dyn.M[2, 2] - m3 * l3 * (c3x * sp.cos(q3) + c3z * sp.sin(q3))) == 0
    assert dyn.N[0] == 0  # joint 1 turns about the vertical: no gravity torque
    latex = symbolic.to_latex(dyn)
    assert "M(q) =" in latex and "\\dot q" in latex and "m_{3}" in latex
    text = symbolic.to_text(dyn)
    assert "M[3,3] = I_3yy" in text and "N[3] = " in text


def test_generated_module_runs_with_numpy_alone(tmp_path):
    robot = Robot.from_urdf(robots.find("3r"))
    path = tmp_path / "arm3r_dynamics.py"
    path.write_text(symbolic.python_module(symbolic.dynamics(robot)))
    q, qd, _ = validate.random_states(robot, 6, seed=6)
    np.save(tmp_path / "q.npy", q)
    np.save(tmp_path / "qd.npy", qd)
    code = (
        "import sys; sys.modules['sympy'] = None; sys.modules['liescrew'] = None\n"
        f"sys.path.insert(0, {str(tmp_path)!r})\n"
        "import numpy as np, arm3r_dynamics as d\n"
        f"q = np.load({str(tmp_path / 'q.npy')!r}); qd = np.load({str(tmp_path / 'qd.npy')!r})\n"
        f"np.save({str(tmp_path / 'M.npy')!r}, d.mass_matrix(q))\n"
        f"np.save({str(tmp_path / 'C.npy')!r}, d.coriolis_matrix(q, qd))\n"
        f"np.save({str(tmp_path / 'N.npy')!r}, d.gravity_vector(q))\n"
        "print(d.JOINT_NAMES)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "joint1" in p.stdout
    assert validate.relative_error(np.load(tmp_path / "M.npy"), robot.mass_matrix(q)) <= 1e-12
    assert validate.relative_error(np.load(tmp_path / "C.npy"), robot.coriolis_matrix(q, qd)) <= 1e-12
    assert validate.relative_error(np.load(tmp_path / "N.npy"), robot.gravity_vector(q)) <= 1e-12


def test_unknown_symbols_are_refused(arm3r):
    with pytest.raises(ValueError, match="unknown symbols"):
        symbolic.dynamics(arm3r, symbols=("lengths", "colour"))
    with pytest.raises(ValueError, match="one form"):
        symbolic.dynamics(arm3r, symbols=("parameters", "mass"))
    with pytest.raises(ValueError, match="kernel must be one of"):
        symbolic.kernel(arm3r, "rnea_derivatives")


# ------------------------------------------------------------------ the kernels on symbols, any robot
@pytest.fixture(scope="module")
def robots_by_name():
    cache: dict = {}

    def get(name: str) -> Robot:
        if name not in cache:
            cache[name] = Robot.from_urdf(robots.find(name), floating=name == "solo12")
        return cache[name]

    return get


@pytest.mark.parametrize("name", ["ur5_robot", "panda", "solo12"])
def test_unsimplified_terms_equal_the_numeric_path(name, robots_by_name):
    """UR5, Panda and a floating Solo-12: M, C, N as the traced program (sympy.cse's format) and as a generated
    module, at random states to 1e-12; K and P too."""
    robot = robots_by_name(name)
    dyn = symbolic.dynamics(robot)  # the default for more than 4 joints or a free base: not simplified
    assert not dyn.simplified and len(dyn.q) == robot.nq and len(dyn.qd) == robot.nv
    reps, (M, C, N) = dyn.cse()
    assert reps and all(isinstance(x, sp.Symbol) for x, _ in reps)
    assert M.shape == C.shape == (robot.nv, robot.nv) and N.shape == (robot.nv, 1)
    Mf, Cf, Nf = symbolic.lambdify(dyn)
    q, qd, _ = validate.random_states(robot, 6, seed=7)
    assert validate.relative_error(Mf(q), robot.mass_matrix(q)) <= 1e-12
    assert validate.relative_error(Cf(q, qd), robot.coriolis_matrix(q, qd)) <= 1e-12
    assert validate.relative_error(Nf(q), robot.gravity_vector(q)) <= 1e-12
    # the full expressions (not the cse form) and the energies, at one state
    subs = {**dict(zip(dyn.q, q[0])), **dict(zip(dyn.qd, qd[0]))}
    i, j = robot.nv - 1, robot.nv - 2
    assert float(dyn.M[i, j].xreplace(subs)) == pytest.approx(robot.mass_matrix(q[0])[i, j], rel=1e-12, abs=1e-12)
    P0 = float(robot.potential_energy(q[0]))
    assert float(dyn.P.xreplace(subs)) == pytest.approx(P0, rel=1e-12, abs=1e-12)
    if name == "ur5_robot":  # K = ½ q̇ᵀ M q̇ over the full entries (seconds on the larger robots)
        assert float(dyn.K.xreplace(subs)) == pytest.approx(float(robot.kinetic_energy(q[0], qd[0])), rel=1e-12)


def test_the_kernels_agree_with_the_lagrangian_route(robots_by_name):
    """The one independent route: eq. 6.9 and the Christoffel symbols (liescrew.algorithms.lagrange) against the traced CRBA
    and C, on UR5."""
    robot = robots_by_name("ur5_robot")
    Mf, Cf, _ = symbolic.lambdify(symbolic.dynamics(robot))
    q, qd, _ = validate.random_states(robot, 5, seed=8)
    assert validate.relative_error(Mf(q), robot.mass_matrix(q, method="lagrange")) <= 1e-12
    assert validate.relative_error(Cf(q, qd), robot.coriolis_matrix(q, qd, method="lagrange")) <= 1e-12


@pytest.mark.parametrize("name", ["rnea", "aba"])
def test_rnea_and_aba_on_symbols(name, robots_by_name):
    robot = robots_by_name("ur5_robot")
    k = symbolic.kernel(robot, name)
    third = "qdd" if name == "rnea" else "tau"
    f = symbolic.numpy_function([(a, k.inputs[a]) for a in ("q", "qd", third)], k.cse)
    q, qd, x = validate.random_states(robot, 5, seed=9)
    if name == "rnea":
        assert validate.relative_error(f(q, qd, x), robot.inverse_dynamics(q, qd, x)) <= 1e-12
    else:
        assert validate.relative_error(f(q, qd, x)[..., 0, :], robot.forward_dynamics(q, qd, x)) <= 1e-12


@pytest.mark.parametrize("name", ["3r", "ur5_robot", "solo12"])
def test_the_symbolic_regressor_is_the_numeric_one(name, robots_by_name):
    """τ by RNEA with each body's ten inertial parameters as symbols is linear in them, with the coefficients of
    Robot.regressor (a floating base's ten first)."""
    robot = robots_by_name(name) if name != "3r" else Robot.from_urdf(robots.find("3r"))
    Y, pi, tau, cse = symbolic.regressor(robot)
    assert Y.shape == (robot.nv, 10 * len(robot.parameter_bodies)) == (robot.nv, len(pi))
    args = [(a, tau.inputs[a]) for a in ("q", "qd", "qdd")]
    q, qd, qdd = validate.random_states(robot, 5, seed=10)
    assert validate.relative_error(symbolic.numpy_function(args, cse)(q, qd, qdd), robot.regressor(q, qd, qdd)) <= 1e-12
    # τ(π) at the robot's own parameters and at random ones: τ = Y π, π any ten numbers a body
    tau_f = symbolic.numpy_function(args + [("pi", pi)], tau.cse)
    Yq = robot.regressor(q, qd, qdd)
    for p in (robot.inertial_parameters(), np.random.default_rng(11).normal(size=len(pi))):
        assert validate.relative_error(tau_f(q, qd, qdd, p), Yq @ p) <= 1e-12
    if name == "3r":  # linear: no product of two parameters, every coefficient free of π
        expanded = [sp.expand(e) for e in tau.out]
        assert all(sp.Poly(e, *pi).total_degree() <= 1 for e in expanded)
        assert all(not (Y[i, k].free_symbols & set(pi)) for i in range(Y.rows) for k in range(Y.cols))


@pytest.mark.parametrize("floating", [False, True], ids=["fixed", "floating"])
def test_the_symbolic_regressor_has_a_rotor_column_per_joint_with_armature(floating):
    """With armature on joints 1 and 3 (not 2), Y is Robot.regressor's (nv, 10 b + 2): the bodies' columns without
    the armature, then one column q̈_j per rotor on joint j's row (never a floating base's), and π ends with the
    rotors Ia_1, Ia_3 (identification's names), so that τ = Y π is inverse_dynamics at the robot's own π."""
    robot = Robot.from_urdf(robots.find("3r"), floating=floating).with_armature({"joint1": 0.03, "joint3": 0.01})
    Y, pi, tau, cse = symbolic.regressor(robot)
    nb, o = 10 * len(robot.parameter_bodies), 6 * floating
    assert Y.shape == (robot.nv, nb + 2) == (robot.nv, len(pi)) == (robot.nv, len(robot.inertial_parameters()))
    assert [str(s) for s in pi[nb:]] == ["Ia_1", "Ia_3"]
    if not floating:  # identification's names (it is for fixed-base robots)
        assert [str(s) for s in pi[nb:]] == list(identify.parameter_names(robot)[nb:])
    qdd_s = tau.inputs["qdd"]
    rotor_columns = [[Y[i, nb + c] for i in range(robot.nv)] for c in range(2)]
    assert rotor_columns == [[qdd_s[r] if i == r else 0 for i in range(robot.nv)] for r in (o, o + 2)]
    args = [(a, tau.inputs[a]) for a in ("q", "qd", "qdd")]
    q, qd, qdd = validate.random_states(robot, 6, seed=31)
    Yn = symbolic.numpy_function(args, cse)(q, qd, qdd)
    assert validate.relative_error(Yn, robot.regressor(q, qd, qdd)) <= 1e-12
    tau_f = symbolic.numpy_function(args + [("pi", pi)], tau.cse)  # τ(q, q̇, q̈, π), the rotors in π
    own = robot.inertial_parameters()
    assert validate.relative_error(tau_f(q, qd, qdd, own), robot.inverse_dynamics(q, qd, qdd)) <= 1e-12
    assert validate.relative_error(np.einsum("...ik,k->...i", Yn, own), robot.inverse_dynamics(q, qd, qdd)) <= 1e-12
    other = np.random.default_rng(32).normal(size=len(pi))
    assert validate.relative_error(tau_f(q, qd, qdd, other), np.einsum("...ik,k->...i", Yn, other)) <= 1e-12
    if not floating:  # symbolically: τ − Y π expands to zero; M has the rotor's symbol on its diagonal alone
        assert [sp.expand(tau.out[i] - (Y[i, :] * sp.Matrix(pi))[0]) for i in range(robot.nv)] == [0] * robot.nv
        M = symbolic.kernel(robot, "crba", ("parameters",)).out
        assert [[sp.expand(M[i, j]).coeff(pi[nb]) for j in range(3)] for i in range(3)] == [[1, 0, 0], [0] * 3, [0] * 3]


def test_floating_and_simplify_are_refused_clearly(robots_by_name):
    with pytest.raises(ValueError, match="floating base.*simplify=False"):
        symbolic.dynamics(robots_by_name("solo12"), simplify=True)


def test_cli(tmp_path, capsys):
    """One run as a process (the installed command), the others in this process (``cli.main``: SymPy is
    imported once)."""
    from liescrew import cli

    urdf = str(robots.find("3r"))
    p = subprocess.run(
        [sys.executable, "-m", "liescrew", "symbolic", urdf, "--symbols", "all"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "M[3,3] = I_3yy" in p.stdout and "# derived in" in p.stdout

    def run(*args, rc=0):
        assert cli.main(["symbolic", *args]) == rc
        return capsys.readouterr()

    latex = run(urdf, "--latex", "--symbols", "mass,lengths").out
    assert "\\begin{pmatrix}" in latex or "left(" in latex
    module = tmp_path / "gen.py"
    assert "wrote" in run(urdf, "--python", str(module)).out
    assert "def mass_matrix(q):" in module.read_text()
    err = run(urdf, "--symbols", "colour", rc=2).err
    assert "unknown symbols" in err and "Traceback" not in err
    cse = run(urdf, "--cse").out  # the traced program: its common subexpressions, then the entries
    assert "x0 = " in cse and "M[3,3] = " in cse
    free = run(urdf, "--floating").out  # a free base: not simplified, its coordinates first
    assert "q = (px, py, pz, qw, qx, qy, qz, q1, q2, q3)" in free and "M[9,9] = " in free


# ------------------------------------------------------------------ long work: a refusal up front, or progress
def test_a_program_above_max_ops_is_refused_before_sympy_runs(monkeypatch, random_files):
    """The size is estimated from the tree before tracing (a 120-joint chain: refused at once, whatever SymPy would
    do), and the trace itself stops at max_ops; each refusal names the bound and the way to go ahead anyway."""
    big = Robot.from_urdf(random_files(120, 1))

    def evaluated(self, outs):
        raise AssertionError("SymPy ran on a program above max_ops")

    monkeypatch.setattr(symbolic._Trace, "full", evaluated)
    monkeypatch.setattr(symbolic._Trace, "cse", evaluated)
    for call in (
        lambda: symbolic.dynamics(big),
        lambda: symbolic.kernel(big, "coriolis"),
        lambda: symbolic.regressor(big),  # 10 RNEAs a body
    ):
        with pytest.raises(
            ValueError, match=r"(at least|more than) [\d,]+ nodes, above max_ops=100,000.*max_ops=None.*--force"
        ):
            call()
    arm = Robot.from_urdf(robots.find("3r"))  # its estimate passes 400, its program does not
    assert symbolic.compiled.estimate_ops(arm, "crba") + symbolic.compiled.estimate_ops(arm, "coriolis") < 400
    with pytest.raises(ValueError, match="more than [\\d,]+ nodes, above max_ops=400"):
        symbolic.dynamics(arm, max_ops=400, simplify=False)


def test_a_simplification_past_max_terms_stops_with_what_to_do(arm3r):
    with pytest.raises(
        ValueError, match="simplify=True stopped past max_terms=100 terms.*simplify=False.*max_terms=None"
    ):
        symbolic.dynamics(arm3r, symbols=ALL, simplify=True, max_terms=100)
    assert symbolic.dynamics(arm3r, simplify=True, max_terms=None).simplified  # no bound: done


def test_long_work_logs_its_progress(monkeypatch, caplog):
    """Work above PROGRESS_OPS nodes logs each quarter (counted in nodes: the same lines every run); the command
    line shows the liescrew logger."""
    import logging

    from liescrew import cli

    monkeypatch.setattr(symbolic, "PROGRESS_OPS", 100)
    with caplog.at_level(logging.INFO, logger="liescrew"):
        symbolic.dynamics(Robot.from_urdf(robots.find("3r")), simplify=False)
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("symbolic '3r'")]
    assert any("nodes of the traced program to evaluate" in m for m in lines)
    assert any("25% (" in m for m in lines) and any("75% (" in m for m in lines)
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="liescrew"):
        assert cli.main(["symbolic", str(robots.find("3r")), "--cse"]) == 0
    assert any(r.getMessage().startswith("symbolic '3r': the common subexpressions: ") for r in caplog.records)
    shown = [h for h in logging.getLogger("liescrew").handlers if getattr(h, "_liescrew_cli", False)]
    assert shown and shown[0].level <= logging.INFO  # the command shows them (on stderr)


@pytest.fixture(scope="module")
def dyn3r():
    return symbolic.dynamics(Robot.from_urdf(robots.find("3r")), simplify=False)


def test_latex_of_unsimplified_terms_is_their_common_subexpression_form(dyn3r):
    """Written out in full, unsimplified entries repeat every shared value at each use (a 6-joint arm: minutes);
    their LaTeX is the cse form, one equation per shared value, and the matrices in terms of them."""
    dyn = dyn3r
    latex = symbolic.to_latex(dyn)
    reps, _ = dyn.cse()
    assert latex.startswith("x_{0} = ") and f"x_{{{len(reps) - 1}}} = " in latex
    assert "M(q) = " in latex and "N(q) = " in latex
    assert len(latex) < 100 * len(reps) + 100_000  # linear in the program


# ------------------------------------------------------------------ arguments of each kind
def test_a_urdf_path_is_loaded_and_a_non_robot_refused(arm3r):
    path = robots.find("3r")
    for robot in (str(path), path):
        dyn = symbolic.dynamics(robot, symbols=("mass",))
        assert dyn.robot_name == arm3r.name and set(map(str, dyn.params)) == {"m_1", "m_2", "m_3"}
    assert symbolic.kernel(str(path), "gravity").out.shape == (3, 1)
    for f in (symbolic.dynamics, symbolic.regressor, symbolic.inverse_dynamics, lambda r: symbolic.kernel(r, "rnea")):
        with pytest.raises(TypeError, match="robot must be a liescrew Robot or a URDF path, got int"):
            f(3)
    with pytest.raises(FileNotFoundError):
        symbolic.dynamics("no/such/robot.urdf")


def test_a_mimic_robot_is_refused_naming_why():
    robot = Robot.from_urdf(robots.find("panda"), mimic=True)
    for f in (symbolic.dynamics, symbolic.regressor, lambda r: symbolic.kernel(r, "rnea")):
        with pytest.raises(ValueError, match=r"mimic joints \(panda_finger_joint2\).*Gᵀ M G.*robot\.full"):
            f(robot)


def test_symbols_as_one_name_or_a_list_and_wrong_kinds(arm3r):
    one = symbolic.dynamics(arm3r, symbols="mass")
    assert set(map(str, one.params)) == {"m_1", "m_2", "m_3"}
    assert set(symbolic.dynamics(arm3r, symbols="mass, gravity").params) == set(one.params) | {
        sp.Symbol("g", real=True)
    }
    for bad, match in ((5, "symbols must be a tuple of names"), (("mass", 1), "symbols must be names")):
        for f in (symbolic.dynamics, symbolic.inverse_dynamics):
            with pytest.raises(TypeError, match=match):
                f(arm3r, symbols=bad)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(simplify="yes"), TypeError, "simplify must be True or False or None"),
        (dict(exact=None), TypeError, "exact must be True or False"),
        (dict(max_ops=0), ValueError, "max_ops must be a positive whole number"),
        (dict(max_ops="many"), TypeError, "max_ops must be a whole number"),
        (dict(max_terms=-1), ValueError, "max_terms must be a positive whole number"),
    ],
)
def test_flags_and_bounds_of_the_wrong_kind(arm3r, kwargs, error, match):
    with pytest.raises(error, match=match):
        symbolic.dynamics(arm3r, **kwargs)


def test_functions_of_dynamics_refuse_anything_else(arm3r):
    for f in (symbolic.to_latex, symbolic.to_text, symbolic.lambdify, symbolic.python_module):
        with pytest.raises(TypeError, match=f"{f.__name__} takes the Dynamics of symbolic.dynamics"):
            f(arm3r)
    with pytest.raises(ValueError, match="kernel must be one of"):
        symbolic.kernel(arm3r, 3)


def test_numpy_function_names_what_is_wrong(arm3r):
    k = symbolic.kernel(arm3r, "gravity")
    f = symbolic.numpy_function([("q", k.inputs["q"])], k.cse)
    q = np.zeros((2, 3))
    assert validate.relative_error(f(q), arm3r.gravity_vector(q)) <= 1e-12
    with pytest.raises(TypeError, match="args must be a list of \\(name, symbols\\) pairs"):
        symbolic.numpy_function(k.inputs["q"], k.cse)
    with pytest.raises(TypeError, match="cse must be \\(replacements, \\[matrix\\]\\)"):
        symbolic.numpy_function([("q", k.inputs["q"])], k.out)
    rnea = symbolic.kernel(arm3r, "rnea")
    with pytest.raises(ValueError, match="symbols .*qd1.* are in no argument of args \\(q\\)"):
        symbolic.numpy_function([("q", rnea.inputs["q"])], rnea.cse)


def test_cli_refuses_long_work_and_force_lifts_the_bounds(monkeypatch, capsys, random_files):
    from liescrew import cli

    assert cli.main(["symbolic", random_files(120, 1)]) == 2
    err = capsys.readouterr().err
    assert "above max_ops=100,000" in err and "--force" in err and "Traceback" not in err
    seen = {}
    real = symbolic.dynamics

    def spy(robot, **kw):
        seen.update(kw)
        return real(robot, **kw)

    monkeypatch.setattr(symbolic, "dynamics", spy)
    assert cli.main(["symbolic", str(robots.find("3r")), "--cse", "--force"]) == 0
    assert seen["max_ops"] is None and seen["max_terms"] is None
