"""The command line never ends in a traceback: user errors are one line naming the argument, exit status 2;
values are checked against hand-computed numbers (issue 12, sections 3 and 5)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from liescrew import robots

R3 = str(robots.find("3r"))
PENDULUM = str(robots.find("double_pendulum"))


def run(*args: str, rc: int | None = 0) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-m", "liescrew", *args], capture_output=True, text=True, timeout=300)
    assert "Traceback" not in p.stderr, p.stderr
    if rc is not None:
        assert p.returncode == rc, (p.returncode, p.stdout, p.stderr)
    return p


def one_line(p: subprocess.CompletedProcess, *fragments: str) -> str:
    lines = [x for x in p.stderr.splitlines() if x.strip()]
    assert len(lines) == 1, p.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


@pytest.mark.parametrize(
    "args, fragments",
    [
        (("simulate", R3, "--dt", "0"), ("--dt", "> 0")),
        (("simulate", R3, "--dt", "-1e-3"), ("--dt",)),
        (("simulate", R3, "--dt", "nan"), ("--dt", "finite")),
        (("simulate", R3, "--t", "-1"), ("--t", "≥ 0")),
        (("simulate", R3, "--t", "inf"), ("--t", "finite")),
        (("simulate", R3, "--t", "1e9"), ("--t", "--yes")),
        (("simulate", R3, "--t", "abc"), ("--t", "invalid float")),
        (("simulate", R3, "--q0", "nan,0,0"), ("--q0", "not a finite number")),
        (("simulate", R3, "--q0", "1,x,0"), ("--q0", "'x' is not a number")),
        (("simulate", R3, "--plot", "/no/such/folder/run.png"), ("--plot", "/no/such/folder", "does not exist")),
        (("simulate", "/no/such.urdf"), ("not found",)),
        (("dzhanibekov", "--spin", "0"), ("--spin", "non-zero")),
        (("dzhanibekov", "--spin", "inf"), ("--spin", "finite")),
        (("dzhanibekov", "--dt", "0"), ("--dt",)),
        (("dzhanibekov", "--t", "1e12"), ("--t", "--yes")),
        (("dzhanibekov", "--plot", "/no/such/folder/f.png"), ("--plot",)),
        (("validate", R3, "--samples", "0"), ("--samples",)),
        (("validate", R3, "--tolerance", "nan"), ("--tolerance",)),
        (("validate", R3, "--markdown", "/no/such/folder/r.md"), ("--markdown", "does not exist")),
        (("symbolic", R3, "--python", "/no/such/folder/m.py"), ("--python", "does not exist")),
        (("dynamics", R3, "--q", "inf,0,0"), ("--q", "finite")),
        (("dynamics", R3, "--qd", "1,2"), ("--qd", "expected 3 values")),
        (("dynamics", R3, "--bogus"), ("unrecognized arguments: --bogus",)),
        (("frobnicate",), ("invalid choice",)),
        (("info", str(robots.find("3r").parent)), ("folder",)),
    ],
)
def test_a_user_error_is_one_line_and_exit_2(args, fragments):
    one_line(run(*args, rc=2), *fragments)


def test_a_folder_given_as_output_file(tmp_path):
    one_line(run("simulate", R3, "--plot", str(tmp_path), rc=2), "--plot", "is a folder")


def test_no_command_prints_help_and_exits_2():
    p = run(rc=2)
    assert "usage: liescrew" in p.stderr and "validate" in p.stderr


def test_version():
    import liescrew

    assert run("--version").stdout.strip() == f"liescrew {liescrew.__version__}"


@pytest.mark.parametrize("command", ["validate", "info", "dynamics", "simulate", "dzhanibekov", "symbolic"])
def test_each_help_has_an_example_and_the_units(command):
    out = run(command, "--help").stdout
    assert "example:" in out and "liescrew " + command in out and "units:" in out and "N·m" in out


def test_negative_values_are_values_not_options(arm3r):
    p = run("dynamics", R3, "--q", "-0.3,0.5,-0.8", "--qd", "-1,-2,-3", "--json")
    d = json.loads(p.stdout)
    q, qd = np.array([-0.3, 0.5, -0.8]), np.array([-1.0, -2.0, -3.0])
    np.testing.assert_allclose(d["tau"], arm3r.inverse_dynamics(q, qd, np.zeros(3)), rtol=1e-12)
    p = run("dynamics", R3, "--q", "-.5,0,0", "--json")
    np.testing.assert_allclose(json.loads(p.stdout)["M"], arm3r.mass_matrix(np.array([-0.5, 0, 0])), rtol=1e-12)


def test_dynamics_deg_converts_angles_and_rates_to_radians():
    # degrees in must equal radians in, for q, q̇ and q̈ alike (a --deg that left rates in degrees fails)
    rad = json.loads(run("dynamics", PENDULUM, "--q", "0.5,-0.25", "--qd", "1,-2", "--qdd", "0.5,3", "--json").stdout)
    deg_args = [f"{math.degrees(x)!r}" for x in (0.5, -0.25, 1, -2, 0.5, 3)]
    deg = json.loads(
        run(
            "dynamics",
            PENDULUM,
            "--deg",
            "--q",
            ",".join(deg_args[:2]),
            "--qd",
            ",".join(deg_args[2:4]),
            "--qdd",
            ",".join(deg_args[4:]),
            "--json",
        ).stdout
    )
    for key in ("M", "C", "N", "tau"):
        np.testing.assert_allclose(deg[key], rad[key], rtol=1e-12, atol=1e-12)


def test_dynamics_values_match_the_closed_form_of_a_point_mass_pendulum(tmp_path):
    # one revolute joint about y moving a point mass m at distance l: M = m l², C = 0, N = m g l sin q
    m, l, g = 2.0, 0.7, 9.81
    path = tmp_path / "pendulum.urdf"
    path.write_text(f"""<robot name="p"><link name="base"/><link name="bob"><inertial><origin xyz="0 0 {-l}"/>
      <mass value="{m}"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
      <joint name="j" type="continuous"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/></joint></robot>""")
    q, qd, qdd = 0.4, -1.3, 0.9
    d = json.loads(run("dynamics", str(path), "--q", str(q), "--qd", str(qd), "--qdd", str(qdd), "--json").stdout)
    assert d["M"][0] == pytest.approx([m * l * l], rel=1e-12) and d["C"][0] == pytest.approx([0.0], abs=1e-15)
    assert d["N"] == pytest.approx([m * g * l * math.sin(q)], rel=1e-12)
    assert d["tau"] == pytest.approx([m * l * l * qdd + m * g * l * math.sin(q)], rel=1e-12)
    d = json.loads(run("dynamics", str(path), "--deg", "--q", str(math.degrees(q)), "--tau", "1.5", "--json").stdout)
    assert d["qdd"] == pytest.approx([(1.5 - m * g * l * math.sin(q)) / (m * l * l)], rel=1e-12)


def test_simulate_deg_converts_rates(tmp_path):
    # the same run given in radians and in degrees ends in the same state
    a = run("simulate", PENDULUM, "--t", "0.05", "--q0", "0.5,-0.25", "--qd0", "1,-2", "--quiet").stdout
    degs = lambda xs: ",".join(repr(math.degrees(x)) for x in xs)  # noqa: E731
    b = run(
        "simulate", PENDULUM, "--t", "0.05", "--deg", "--q0", degs((0.5, -0.25)), "--qd0", degs((1, -2)), "--quiet"
    ).stdout
    finals = lambda out: [float(x.rsplit(":", 1)[1]) for x in out.splitlines() if x.strip().startswith("q[")]  # noqa
    assert finals(a) and finals(a) == pytest.approx(finals(b), rel=1e-9, abs=1e-12)


def test_json_has_null_for_non_finite_numbers():
    from liescrew.cli import _json

    text = _json({"a": [1.0, float("nan")], "b": float("inf")})
    assert json.loads(text) == {
        "a": [1.0, None],
        "b": None,
        "note": "2 non-finite numbers (NaN or ±inf) written as null",
    }
    json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))


def test_validate_json_is_strict_json():
    p = run("validate", R3, "--samples", "2", "--json")
    json.loads(p.stdout, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))


def test_a_zero_dof_robot_is_not_silently_passed(tmp_path):
    path = tmp_path / "still.urdf"
    path.write_text(
        '<robot name="s"><link name="a"/><link name="b"/><joint name="w" type="fixed"><parent link="a"/>'
        '<child link="b"/></joint></robot>'
    )
    p = run("validate", str(path), "--samples", "2", rc=1)
    assert "NOT CHECKED" in p.stdout and "nothing to compare" in p.stdout


def test_an_internal_error_is_one_line_and_exit_1(monkeypatch, capsys):
    from liescrew import cli

    def boom(args):
        raise KeyError("bug")

    monkeypatch.setattr(cli, "_info", boom)
    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with(parser(), "info", boom))
    assert cli.main(["info", R3]) == 1
    err = capsys.readouterr().err
    assert "internal error (KeyError" in err and len(err.strip().splitlines()) == 1


def _with(parser, command, func):
    for action in parser._subparsers._group_actions:
        action.choices[command].set_defaults(func=func)
    return parser


def test_validate_skips_the_lagrangian_C_of_a_large_robot(random_files):
    from liescrew.tools import validate as V

    path = random_files(12, 7)
    rep = V.compare(path, samples=2, lagrange_max_dof=10)
    assert "C:lagrange" not in rep.errors and "M:lagrange" in rep.errors and rep.passed
    assert "12 dof > 10" in rep.note
    full = V.compare(path, samples=2, lagrange_max_dof=0)
    assert "C:lagrange" in full.errors and full.note is None


def test_an_internal_error_in_validate_is_an_error_never_a_pass_nor_not_checked(monkeypatch):
    from liescrew.tools import validate as V

    def crash(*a, **k):
        raise IndexError("a bug in the loader")

    monkeypatch.setattr(V, "compare", crash)
    rep = V.check("3r", R3, samples=2)
    assert rep.reason is None and not rep.passed and "IndexError: a bug in the loader" in rep.error
    assert rep.as_dict()["passed"] is False and "error" in rep.as_dict()
    assert rep.status == "ERROR" and rep.as_dict()["status"] == "ERROR"  # could not run: not a verdict (FAIL)
    # while the file's own defect is "not checked", with its reason
    monkeypatch.undo()
    bad = V.check("x", R3 + ".missing", samples=2)
    assert bad.reason and "not found" in bad.reason and bad.error is None


# ---------------------------------------------------------------------------------------------- issue 24: the draws
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

BAD = ["nan", "inf", "-inf", "-1", "0", "1e300", "abc", "", "1,2", "2.5", "-0"]
# per command: its fixed arguments and the options drawn, each with values that run quickly when valid
DRAWS = {
    "validate": (
        [R3],
        {
            "--samples": ["2", "1000000000", "1e9"] + BAD,
            "--seed": ["3", "-5", "2.5", "abc"],
            "--tolerance": ["1e-6", "2", "-1e-9"] + BAD,
            "--lagrange-max-dof": ["-1", "0", "abc"],
        },
    ),
    "simulate": (
        [R3, "--quiet"],
        {
            "--t": ["0.01", "1e300"] + BAD,
            "--dt": ["1e-3", "1e300"] + BAD,
            "--q0": ["0.1,0.2,0.3", "nan,0,0", "1,2", "joint9=1", "abc"],
            "--gravity": ["0,0,0", "0,nan,0", "1,2", "x,y,z"],
        },
    ),
    "dynamics": (
        [R3, "--json"],
        {
            "--q": ["0.1,0.2,0.3", "nan,0,0", "inf,0,0", "1,2", "joint2=1", "joint9=1", "a,b,c"],
            "--qd": ["1,2,3", "1,2", "1e300,0,0"],
            "--tau": ["0,0,0", "1", "nan,0,0"],
            "--base-pose": ["0,0,0,1,0,0,0"],
        },
    ),
    "dzhanibekov": (
        ["--quiet", "--t", "0.05"],
        {"--spin": ["5"] + BAD, "--perturbation": ["1e-3"] + BAD, "--dt": ["1e-3"] + BAD},
    ),
    "identify": (
        [R3, "--simulate", "--duration", "2"],
        {
            "--noise": ["0.01"] + BAD,
            "--rate": ["50", "1e9"] + BAD,
            "--order": ["3", "-1", "1", "abc"],
            "--window": ["11", "4", "-3", "1e9"],
            "--seed": ["1", "-1", "2.5"],
        },
    ),
    "sweep": (
        [R3, "--samples=20", "--reduce", "max_abs_tau", "--scheduler", "synchronous", "--json"],
        {
            "--samples": ["20", "1000000000000", "10000000000000"] + BAD,
            "--chunk": ["10"] + BAD,
            "--seed": ["1", "-1", "18446744073709551616", "abc"],
            "--range": ["qd=0.5", "qd=nan", "qx=1", "qd"],
            "--terms": ["ID,M", "Q"],
        },
    ),
    "info": ([], {"urdf-name": ["3r", "pandaa", "/no/such.urdf"]}),
}


def _main(argv):
    from liescrew import cli

    try:
        return cli.main(argv)
    except SystemExit as e:  # argparse's own usage errors
        return e.code


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(sorted(DRAWS)))
    fixed, options = DRAWS[command]
    chosen = draw(st.lists(st.sampled_from(sorted(options)), min_size=1, max_size=2, unique=True))
    argv = [command] + list(fixed)
    for option in chosen:
        value = draw(st.sampled_from(options[option]))
        argv += [value] if option == "urdf-name" else [f"{option}={value}"]
    return argv


@settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(argv=command_lines())
def test_the_cli_under_bad_draws_is_one_line_exit_2_or_a_result(argv, capsys):
    rc = _main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    lines = [x for x in err.splitlines() if x.strip() and not x.startswith("liescrew: compiled ")]
    if rc == 2:  # a usage error: one line naming the command and what is wrong
        assert len(lines) == 1 and lines[0].startswith("liescrew"), (argv, err)
        named = [a.split("=", 1)[0] for a in argv[1:] if a.startswith("--")]
        named += [n.lstrip("-") for n in named] + argv[1:]  # "gravity" names --gravity (the API's word for it)
        assert any(n in lines[0] for n in named if n) or "robot" in lines[0], (argv, lines[0])
        return
    assert rc in (0, 1), (argv, rc, err)  # 1: validate's FAIL (an impossible tolerance)
    if "--json" in argv:
        json.loads(out, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON: {argv}"))


# ---------------------------------------------------------------------------------------------- issue 23: one program
BROKEN_INERTIA = """<robot name="odd"><link name="base"/><link name="b"><inertial><origin xyz="0.1 0 0"/>
  <mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="b"/><axis xyz="0 1 0"/>
  <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


@pytest.mark.parametrize(
    "argv",
    [
        ["info", "3r"],
        ["dynamics", "3r", "--q", "0.1,0.2,0.3", "--json"],
        ["validate", "3r", "--samples", "2"],
        ["simulate", "double_pendulum", "--t", "0.01", "--quiet"],
        ["compile", "3r", "--backend", "compiled"],
        ["identify", "3r", "--simulate", "--duration", "2", "--noise", "0"],
        ["sweep", "3r", "--samples", "20", "--reduce", "max_abs_tau", "--scheduler", "synchronous"],
    ],
)
def test_every_command_takes_a_robot_name(argv, capsys):
    assert _main(argv) == 0, capsys.readouterr().err


@pytest.mark.parametrize("command", ["info", "dynamics", "simulate", "compile", "identify", "sweep"])
def test_backend_and_strict_are_shared_options(command, capsys):
    from liescrew import cli

    parser = cli.build_parser()
    sub = next(a for a in parser._subparsers._group_actions).choices[command]
    options = {o for a in sub._actions for o in a.option_strings}
    assert {"--backend", "--strict"} <= options


def test_strict_refuses_and_a_warning_is_one_line(tmp_path, capsys):
    path = tmp_path / "odd.urdf"
    path.write_text(BROKEN_INERTIA)
    assert _main(["info", str(path)]) == 0
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("liescrew info: warning: ") and "triangle inequality" in lines[0]
    assert ".py:" not in err  # never Python's file.py:174: URDFWarning form
    for argv in (
        ["info", str(path), "--strict"],
        ["dynamics", str(path), "--strict"],
        ["simulate", str(path), "--strict", "--t", "0.01", "--quiet"],
    ):
        assert _main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "triangle inequality" in err, err


def test_backend_option_selects_the_backend(capsys):
    assert _main(["info", "3r", "--backend", "generic"]) == 0
    assert "backend 'generic'" in capsys.readouterr().out
    import os

    assert os.environ.get("LIESCREW_BACKEND") == "compiled"  # restored after the call (conftest's)


@pytest.mark.parametrize("kind", ["continuous", "prismatic", "fixed", "revolute"])
def test_info_aligns_its_table_for_every_joint_kind(kind, tmp_path, capsys):
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind in ("prismatic", "revolute") else ""
    path = tmp_path / "k.urdf"
    path.write_text(f"""<robot name="k"><link name="base"/><link name="a_link_with_a_rather_long_name_indeed">
      <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <link name="m"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
      </inertial></link>
      <joint name="j" type="{"revolute" if kind == "fixed" else kind}"><parent link="base"/>
      <child link="a_link_with_a_rather_long_name_indeed"/><axis xyz="0 0 1"/>{limit or '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind == "fixed" else limit}</joint>
      <joint name="mimicking_joint" type="{kind}"><parent link="a_link_with_a_rather_long_name_indeed"/>
      <child link="m"/><axis xyz="0 1 0"/>{limit}{'<mimic joint="j"/>' if kind != "fixed" else ""}</joint></robot>""")
    assert _main(["info", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    start = next(k for k, x in enumerate(out) if x.strip().startswith("name") and "type" in x)
    table = out[start : start + 3]
    header = table[0]
    # every column starts where its header starts, whatever the joint kind and name lengths
    for col in ("type", "axis", "parent", "child"):
        at = header.index(col)
        for row in table[1:]:
            assert row[at - 1] == " " and row[at] != " ", (col, header, row)
    for col in ("lower", "upper", "effort", "friction"):
        end = header.index(col) + len(col)
        for row in table[1:]:
            assert row[end - 1] != " " and (end == len(row) or row[end] == " "), (col, header, row)


def test_a_memory_error_is_one_line_never_a_verdict(monkeypatch, capsys):
    from liescrew import cli

    def greedy(args):
        raise MemoryError()

    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with(parser(), "info", greedy))
    assert cli.main(["info", R3]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of memory" in err and "internal error" not in err


# ------------------------------------------------------------------------------------------------- issue 30
def _commands_taking_a_urdf() -> list[str]:
    from liescrew import cli

    subs = next(a for a in cli.build_parser()._subparsers._group_actions).choices
    return sorted(name for name, sub in subs.items() if any(a.dest == "urdf" for a in sub._actions))


@pytest.mark.parametrize("command", _commands_taking_a_urdf())
@pytest.mark.parametrize("name", ["missing.urdf", "missing.urdf.xacro", "no_such_folder/robot"])
def test_a_missing_file_exits_2_in_every_command(command, name, tmp_path, capsys):
    """validate included: a file that is not there is a user error (exit 2, one line naming it), before any run."""
    from liescrew import cli

    path = str(tmp_path / name)
    extra = {"sweep": ["--samples", "1"]}.get(command, [])
    rc = cli.main([command, path, *extra])
    out = capsys.readouterr()
    lines = [x for x in out.err.splitlines() if x.strip()]
    assert rc == 2 and len(lines) == 1, (rc, out.out, out.err)
    assert lines[0].startswith(f"liescrew {command}: ") and "not found" in lines[0] and path in lines[0], lines[0]
    assert "Traceback" not in out.err and "pass" not in out.out


@pytest.mark.parametrize("command", ["info", "validate", "sweep"])
def test_an_unknown_robot_name_lists_the_closest_few_not_all(command, capsys):
    from liescrew import cli

    known = {*robots.example_robots(), "3r"}
    assert len(known) > 20  # else the test cannot tell a few from all
    for name, close in (("pandaa", "panda"), ("ur5_robo", "ur5_robot"), ("qqqzzz", None)):
        rc = cli.main([command, name, *(["--samples", "1"] if command == "sweep" else [])])
        err = capsys.readouterr().err
        named = set(re.findall(r"[\w.]+", err)) & known
        assert rc == 2 and f"{name!r}" in err and len(named) <= 5, (len(named), err)
        assert close is None or f"{close!r}" in err, err
    with pytest.raises(FileNotFoundError) as e:  # the library's own lookup says the same
        robots.find("pandaa")
    assert "'panda'" in str(e.value) and len(set(re.findall(r"[\w.]+", str(e.value))) & known) <= 5


def test_no_hint_installs_liescrew_from_a_package_index():
    """liescrew is not on PyPI (a package of that name there could be anyone's): every how-to names the extra from
    the checkout (pip install -e ".[xacro]") or the package itself (pip install xacro)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    files = [*(root / "src").rglob("*.py"), *(root / "docs").rglob("*.md"), root / "README.md"]
    pypi = re.compile(r"""pip install\s+(?:-U\s+|--upgrade\s+)?["']?liescrew\b""")
    found = [f"{f.relative_to(root)}: {m.group(0)}" for f in files for m in pypi.finditer(f.read_text())]
    assert found == []
    assert pypi.search('pip install "liescrew[xacro]"') and pypi.search("pip install 'liescrew[plot]'")
    assert not pypi.search('pip install -e ".[xacro]"')
