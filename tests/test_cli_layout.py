"""The command line is one program (issue 23): every command that takes a URDF takes a robot name too, the shared
robot options reach every load, a warning is one line, no number is printed as ``-0``, ``sweep --floating`` sets
the base's ranges, ``info`` aligns its table for every joint kind; and the package's layout (issue 20): one module
per command, the shared option groups in ``cli/options.py``."""

from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest

from liescrew import cli, robots
from liescrew.cli import options, output, parser

R3 = str(robots.find("3r"))
NEGATIVE_ZERO = re.compile(r"(?<![\w.])-0(?:\.0*)?(?:e[+-]?\d+)?(?![\w.])")
INERTIA = '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
BROKEN = (
    '<robot name="odd"><link name="base"/><link name="a"><inertial><mass value="1"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    '<joint name="j" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)


def subcommands() -> dict:
    p = cli.build_parser()
    return dict(next(a for a in p._subparsers._group_actions).choices)


def takes_urdf(sub) -> bool:
    return any(a.dest == "urdf" for a in sub._actions)


def main(capsys, *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


# ------------------------------------------------------------------------------------------------- layout
def test_one_module_per_command_and_main_alone_in_the_package():
    commands = subcommands()
    assert {m.__name__.rsplit(".", 1)[1] for m in parser.COMMANDS} == set(commands)
    for name, sub in commands.items():
        assert sub.get_default("func").__module__ == f"liescrew.cli.{name}", name
    import inspect

    functions = [n for n, f in vars(cli).items() if inspect.isfunction(f) and f.__module__ == "liescrew.cli"]
    assert functions == ["main"]


# ------------------------------------------------------------------------------------------------- robot names
def test_names_resolve_like_sweeps_including_the_standard_labels():
    assert options.urdf_path("ur5") == options.urdf_path("ur5_robot") == str(robots.find("ur5_robot"))
    assert options.urdf_path("panda") == str(robots.find("panda")) and options.urdf_path(R3) == R3
    with pytest.raises(FileNotFoundError, match="did you mean 'ur5'"):
        options.urdf_path("ur55")


def test_every_command_that_takes_a_urdf_takes_a_name(capsys, monkeypatch):
    seen = {}

    def record(args):
        seen[args.command] = args.urdf
        return 0

    base = cli.build_parser

    def patched():
        p = base()
        for sub in next(a for a in p._subparsers._group_actions).choices.values():
            sub.set_defaults(func=record)
        return p

    monkeypatch.setattr(cli, "build_parser", patched)
    extra = {"sweep": ["--samples", "1"]}
    commands = [n for n, s in subcommands().items() if takes_urdf(s)]
    assert set(commands) == {
        "validate",
        "info",
        "compile",
        "cache",
        "dynamics",
        "simulate",
        "symbolic",
        "identify",
        "sweep",
    }
    for name in commands:
        assert cli.main([name, "ur5", *extra.get(name, [])]) == 0
    want = str(robots.find("ur5_robot"))
    assert seen == {n: [want] if n == "validate" else want for n in commands}


def test_a_name_runs_for_real(capsys):
    rc, out, err = main(capsys, "info", "ur5")
    assert rc == 0 and out.startswith("ur5: 6 dof"), err
    rc, out, err = main(capsys, "dynamics", "ur5", "--json")
    assert rc == 0 and len(json.loads(out)["M"]) == 6, err


# ------------------------------------------------------------------------------------------------- --backend, --strict
def test_backend_and_strict_are_offered_where_the_api_has_them():
    for name, sub in subcommands().items():
        have = {o for a in sub._actions for o in a.option_strings}
        wanted = options.ROBOT_OPTIONS.get(name, ())
        assert takes_urdf(sub) == (name in options.ROBOT_OPTIONS), name
        for option in ("backend", "strict", "floating"):
            if option in wanted:
                assert f"--{option}" in have, (name, option)
    assert "--strict" not in {o for a in subcommands()["validate"]._actions for o in a.option_strings}


def test_the_shared_options_are_listed_as_groups_in_every_help():
    for name, sub in subcommands().items():
        groups = {
            g.title: {o for a in g._group_actions for o in (a.option_strings or [a.dest])} for g in sub._action_groups
        }
        if takes_urdf(sub):
            wanted = {f"--{o}" for o in options.ROBOT_OPTIONS[name]}
            own = {
                "validate": {"--backend", "--floating"},
                "compile": {"--backend", "--floating"},
                "symbolic": {"--floating"},
                "sweep": {"--floating"},
            }.get(name, set())
            assert {"urdf"} | (wanted - own) <= groups[options.ROBOT], name
        for flag in ("--q", "--qd", "--q0", "--base-pose", "--deg"):
            if any(flag in a.option_strings for a in sub._actions):
                assert flag in groups[options.STATE], (name, flag)
        for flag in ("--json", "--quiet", "--plot"):
            if any(flag in a.option_strings for a in sub._actions):
                assert flag in groups[options.OUTPUT], (name, flag)
        if any("--dt" in a.option_strings for a in sub._actions):
            assert {"--t", "--dt", "--yes"} <= groups[options.TIME], name


@pytest.mark.parametrize(
    "argv",
    [
        ["info"],
        ["dynamics"],
        ["simulate", "--t", "0.001", "--quiet"],
        ["compile"],
        ["identify", "--simulate"],
        ["sweep", "--samples", "2", "--reduce", "max_abs_tau"],
        ["symbolic"],
    ],
)
def test_every_load_gets_backend_and_strict(argv, monkeypatch, capsys):
    from liescrew.api.robot import Robot

    calls = []

    def load(cls, path, *a, **kw):
        calls.append(kw)
        raise KeyError("stop here")

    monkeypatch.setattr(Robot, "from_urdf", classmethod(load))
    has_backend = "backend" in options.ROBOT_OPTIONS[argv[0]]
    flags = ["--strict"] + (["--backend", "compiled"] if has_backend else [])
    assert cli.main([argv[0], R3, *argv[1:], *flags]) == 1  # the KeyError: "internal error"
    assert "internal error (KeyError" in capsys.readouterr().err
    assert calls and calls[0]["strict"] is True
    if has_backend:
        assert calls[0]["backend"] == "compiled"


@pytest.mark.parametrize(
    "argv",
    [
        ["info"],
        ["dynamics"],
        ["compile", "--python", "{tmp}/a.py"],
        ["symbolic"],
        ["identify", "--simulate"],
        ["sweep", "--samples", "2", "--reduce", "max_abs_tau"],
    ],
)
def test_strict_refuses_on_every_command(argv, tmp_path, capsys):
    path = tmp_path / "odd.urdf"
    path.write_text(BROKEN)
    rc, out, err = main(capsys, argv[0], str(path), *[a.format(tmp=tmp_path) for a in argv[1:]], "--strict")
    assert rc == 2 and err.count("\n") == 1 and "triangle inequality" in err, err


# ------------------------------------------------------------------------------------------------- warnings
def test_a_warning_is_one_line_whatever_its_text(monkeypatch, capsys):
    def noisy(args):
        warnings.warn("first line\nsecond line", UserWarning, stacklevel=1)
        warnings.warn("", RuntimeWarning, stacklevel=1)
        return 0

    base = cli.build_parser

    def patched():
        p = base()
        next(a for a in p._subparsers._group_actions).choices["info"].set_defaults(func=noisy)
        return p

    monkeypatch.setattr(cli, "build_parser", patched)
    rc, out, err = main(capsys, "info", R3)
    assert rc == 0 and err.splitlines() == [
        "liescrew info: warning: first line",
        "liescrew info: warning: RuntimeWarning",
    ]


@pytest.mark.parametrize("command", ["dynamics", "compile", "sweep"])
def test_a_urdf_warning_is_one_line_on_every_command(command, tmp_path, capsys):
    path = tmp_path / "odd.urdf"
    path.write_text(BROKEN)
    extra = {
        "compile": ["--python", str(tmp_path / "a.py")],
        "sweep": ["--samples", "2", "--reduce", "max_abs_tau", "--quiet"],
    }
    rc, out, err = main(capsys, command, str(path), *extra.get(command, []))
    assert rc == 0, err
    lines = [x for x in err.splitlines() if "warning" in x]
    assert len(lines) == 1 and lines[0].startswith(f"liescrew {command}: warning: ") and ".py:" not in err, err


# ------------------------------------------------------------------------------------------------- no -0
def test_num_never_shows_a_negative_zero():
    assert output.num(-0.0) == "0" and output.num(-0.0, ">8.3g") == "       0"
    assert output.num(-1e-4, ".2f") == "0.00" and output.num(-1e-4, ".1e") == "-1.0e-04"
    assert output.num(-2.5) == "-2.5" and output.num(float("nan")) == "nan" and output.num(-0.0, ".1e") == "0.0e+00"
    assert output.plain(np.array([-0.0, 1.0])) == [0.0, 1.0] and str(output.plain(-0.0)) == "0.0"
    assert json.loads(output.to_json({"x": [-0.0]})) == {"x": [0.0]} and "-0" not in output.to_json([-0.0])
    assert NEGATIVE_ZERO.search("joint1  -0") and NEGATIVE_ZERO.search("(-0, 1)") and NEGATIVE_ZERO.search("-0.0]")
    assert not NEGATIVE_ZERO.search("-0.5 1e-05 -0.01 x-0")


def test_every_vector_option_takes_a_negative_first_value():
    for flag in ("--q", "--qd0", "--gravity", "--base-pose", "--base-twist", "--base-acc", "--base-wrench"):
        assert parser.negative_values([flag, "-1,0,0", "--quiet"]) == [f"{flag}=-1,0,0", "--quiet"], flag
    assert parser.negative_values(["--t", "-1"]) == ["--t", "-1"]  # argparse itself takes one negative number


def test_dynamics_prints_zero_not_minus_zero(capsys):
    # joint 1 of the 3R arm turns about the vertical: N[0] is -0.0 in the library
    from liescrew import Robot

    assert np.signbit(Robot.from_urdf(R3).gravity_vector(np.array([0.3, -0.5, 0.8]))[0])
    for argv in (
        ["--q", "0.3,-0.5,0.8", "--qd", "0.5,-1,2"],
        ["--q", "0.3,-0.5,0.8", "--tau", "0,0,0"],
        ["--link", "link3"],
        ["--json"],
    ):
        rc, out, err = main(capsys, "dynamics", R3, *argv)
        assert rc == 0, err
        assert not NEGATIVE_ZERO.search(out), out
    rc, out, _ = main(capsys, "dynamics", R3, "--q", "0.3,-0.5,0.8")
    assert re.search(r"^joint1 +0$", out.split("N(q)")[1], re.M), out


def test_info_and_simulate_print_zero_not_minus_zero(tmp_path, capsys):
    path = tmp_path / "z.urdf"
    path.write_text(
        '<robot name="z"><link name="base"/><link name="a"><inertial><origin xyz="-0 0 -0"/>'
        '<mass value="1"/><inertia ixx="0.01" ixy="-0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
        '</link><joint name="j" type="continuous"><parent link="base"/><child link="a"/>'
        '<axis xyz="-0 0 1"/></joint></robot>'
    )
    rc, out, err = main(capsys, "info", str(path))
    assert rc == 0 and "(0, 0, 1)" in out and not NEGATIVE_ZERO.search(out), out
    rc, out, err = main(capsys, "simulate", str(path), "--t", "0.002", "--quiet", "--gravity", "-0,0,-0")
    assert rc == 0 and not NEGATIVE_ZERO.search(out), out


# ------------------------------------------------------------------------------------------------- sweep --floating
def test_sweep_floating_sets_the_base_ranges(capsys):
    nv = 6 + 3
    low = ",".join(["0.5"] * 6 + ["-0.1"] * 3)
    high = ",".join(["0.75"] * 6 + ["0.1"] * 3)
    rc, out, err = main(
        capsys,
        "sweep",
        "3r",
        "--floating",
        "--samples",
        "30",
        "--chunk",
        "15",
        "--reduce",
        "max_abs_tau",
        "--range",
        "base_position=-3:-2",
        "--range",
        f"qd={low}:{high}",
        "--scheduler",
        "synchronous",
        "--json",
    )
    assert rc == 0, err
    red = json.loads(out)["reductions"]["max_abs_tau"]
    q, qd = np.array(red["q"]), np.array(red["qd"])
    assert q.shape[1] == 7 + 3 and qd.shape[1] == nv
    assert np.all((q[:, :3] >= -3) & (q[:, :3] <= -2))
    assert np.all((qd[:, :6] >= 0.5) & (qd[:, :6] <= 0.75)) and np.all(np.abs(qd[:, 6:]) <= 0.1)
    assert "--range base_position" in subcommands()["sweep"].format_help()


# ------------------------------------------------------------------------------------------------- info's table
def test_info_aligns_every_joint_kind_with_a_floating_joint(tmp_path, capsys):
    path = tmp_path / "kinds.urdf"
    path.write_text(f"""<robot name="kinds"><link name="world"/><link name="a_rather_long_base_link_name">{INERTIA}</link>
      <link name="m">{INERTIA}</link><link name="f">{INERTIA}</link><link name="p">{INERTIA}</link>
      <link name="r">{INERTIA}</link>
      <joint name="free" type="floating"><parent link="world"/><child link="a_rather_long_base_link_name"/></joint>
      <joint name="c" type="continuous"><parent link="a_rather_long_base_link_name"/><child link="m"/>
        <axis xyz="0 0 1"/></joint>
      <joint name="welded" type="fixed"><parent link="m"/><child link="f"/></joint>
      <joint name="slide" type="prismatic"><parent link="f"/><child link="p"/><axis xyz="1 0 0"/>
        <limit lower="-0.5" upper="0.5" effort="10" velocity="1"/></joint>
      <joint name="mimicking" type="revolute"><parent link="p"/><child link="r"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="c"/></joint></robot>""")
    rc, out, err = main(capsys, "info", str(path), "--floating")
    assert rc == 0, err
    lines = out.splitlines()
    start = next(k for k, x in enumerate(lines) if x.strip().startswith("name") and "type" in x)
    header, rows = lines[start], lines[start + 1 : start + 6]
    kinds = [r.split()[1] for r in rows]
    assert kinds == ["floating", "continuous", "fixed", "prismatic", "revolute"], rows
    assert "5 joints" in lines[0]
    for col in ("type", "axis", "parent", "child"):
        at = header.index(col)
        for row in rows:
            assert row[at - 1] == " " and row[at] != " ", (col, header, row)
    for col in ("lower", "upper", "velocity", "effort", "damping", "friction"):
        end = header.index(col) + len(col)
        for row in rows:
            assert row[end - 1] != " " and (end == len(row) or row[end] == " "), (col, header, row)


# ------------------------------------------------------------------------------------------------- package data
def test_the_shipped_robots_are_package_data_and_the_checkout_links_to_them(monkeypatch):
    """A wheel has the robots `liescrew validate` and `robots.find("3r")` need (issue 30): they live inside the
    package, are listed as package data, and the checkout's robots/3r.urdf is the same file (a link, no copy
    that could drift), so `Robot.from_urdf("robots/3r.urdf")` keeps working from a checkout."""
    import fnmatch
    from pathlib import Path

    import liescrew
    from liescrew import Robot

    root = Path(__file__).resolve().parents[1]
    package = Path(liescrew.__file__).resolve().parent
    shipped = robots.find("3r").resolve()
    assert package in shipped.parents, f"{shipped} is outside the package {package}: a wheel would not have it"
    text = (root / "pyproject.toml").read_text()
    section = text.split("[tool.setuptools.package-data]", 1)[1].split("\n[", 1)[0]
    patterns = re.findall(r'"([^"]+)"', section.split("liescrew =", 1)[1].split("]", 1)[0])
    relative = shipped.relative_to(package).as_posix()
    assert any(fnmatch.fnmatch(relative, p) for p in patterns), (relative, patterns)
    checkout = root / "robots" / "3r.urdf"
    assert checkout.resolve() == shipped and checkout.is_symlink()
    monkeypatch.chdir(root)
    assert Robot.from_urdf("robots/3r.urdf").nq == 3
