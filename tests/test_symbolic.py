"""The symbolic path: closed forms from SymPy, checked symbolically and against the numeric path."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp

from liescrew import Robot, robots, symbolic, validate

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


def test_cli(tmp_path):
    def run(*args, rc=0):
        p = subprocess.run([sys.executable, "-m", "liescrew", "symbolic", *args], capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == rc, p.stderr
        return p

    urdf = str(robots.find("3r"))
    out = run(urdf, "--symbols", "all").stdout
    assert "M[3,3] = I_3yy" in out and "# derived in" in out
    assert "\\begin{pmatrix}" in run(urdf, "--latex", "--symbols", "mass,lengths").stdout or "left(" in \
        run(urdf, "--latex", "--symbols", "mass,lengths").stdout
    module = tmp_path / "gen.py"
    assert "wrote" in run(urdf, "--python", str(module)).stdout
    assert "def mass_matrix(q):" in module.read_text()
    err = run(urdf, "--symbols", "colour", rc=2).stderr
    assert "unknown symbols" in err and "Traceback" not in err
