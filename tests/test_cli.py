"""The command line, driven as a user would: in a subprocess."""

from __future__ import annotations

import subprocess
import sys

from liescrew import robots


def run(*args: str, check_rc: int | None = 0) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-m", "liescrew", *args], capture_output=True, text=True, timeout=300)
    if check_rc is not None:
        assert p.returncode == check_rc, p.stdout + p.stderr
    return p


def test_help_documents_validate():
    out = run("--help").stdout
    assert "validate" in out
    out = run("validate", "--help").stdout
    assert "--samples" in out and "Pinocchio" in out


def test_validate_standard_robots():
    out = run("validate", "--samples", "3").stdout
    for label, _ in robots.STANDARD:
        assert label in out
    assert "4 robots: 4 pass, 0 fail, 0 not checked" in out and "FAIL" not in out


def test_validate_given_files(random_files):
    path = random_files(5, 600, tree=True)
    out = run("validate", str(robots.find("3r")), path, "--samples", "2").stdout
    assert "2 robots: 2 pass, 0 fail" in out


def test_validate_fails_on_a_bad_file_without_traceback(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        "<robot name='x'><link name='a'/><joint name='j' type='planar'><parent link='a'/>"
        "<child link='b'/></joint><link name='b'/></robot>"
    )
    p = run("validate", str(bad), check_rc=1)
    assert "Traceback" not in p.stdout + p.stderr
    assert "'j'" in p.stdout and "planar" in p.stdout
    assert "1 robots: 0 pass, 0 fail, 1 not checked" in p.stdout


def test_validate_fails_when_a_term_is_off(random_files):
    """An impossible tolerance makes every robot fail: the exit status says so."""
    p = run("validate", str(robots.find("3r")), "--samples", "2", "--tolerance", "1e-30", check_rc=1)
    assert "FAIL" in p.stdout


def test_console_script_is_installed():
    """The installed package's ``liescrew`` entry point is ``liescrew.cli:main``, and the script pip wrote for it
    in this interpreter's scripts folder runs: found through sysconfig, never through ``PATH`` (emptied here)."""
    import os
    import sysconfig
    from importlib.metadata import entry_points
    from pathlib import Path

    from liescrew import cli

    (entry,) = entry_points(group="console_scripts", name="liescrew")
    assert entry.value == "liescrew.cli:main" and entry.load() is cli.main
    scripts = Path(sysconfig.get_path("scripts"))
    exe = next((scripts / n for n in ("liescrew", "liescrew.exe") if (scripts / n).is_file()), None)
    assert exe is not None, f"no liescrew script in {scripts} (is the package installed? pip install -e .)"
    p = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=60, env={**os.environ, "PATH": ""})
    assert p.returncode == 0 and "validate" in p.stdout, p.stderr


def test_simulate_prints_energy_and_plots(tmp_path):
    png = tmp_path / "sim.png"
    p = run(
        "simulate", str(robots.find("3r")), "--t", "0.3", "--q0", "joint2=0.5", "--qd0", "0.1,0,0", "--plot", str(png)
    )
    assert "energy K + P" in p.stdout and "q[joint2]" in p.stdout
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert "\r" not in p.stderr and "simulating" not in p.stderr  # not a terminal: no progress frames


def test_simulate_with_friction_and_degrees():
    p = run("simulate", str(robots.find("3r")), "--t", "0.2", "--q0", "10,20,30", "--deg", "--friction", "--quiet")
    assert "friction on" in p.stdout
    # nothing on stderr but the library's notices of a first compile (their timing depends on the machine)
    assert all(line.startswith("liescrew: compiled ") for line in p.stderr.splitlines()), p.stderr


def test_simulate_rejects_bad_states():
    p = run("simulate", str(robots.find("3r")), "--q0", "1,2", check_rc=2)
    assert "expected 3 values" in p.stderr and "joint1" in p.stderr and "Traceback" not in p.stderr
    p = run("simulate", str(robots.find("3r")), "--q0", "elbow=1", check_rc=2)
    assert "no moving joint named 'elbow'" in p.stderr


def test_dzhanibekov_measures_the_flip_and_plots(tmp_path):
    png = tmp_path / "flip.png"
    p = run("dzhanibekov", "--t", "14", "--dt", "4e-3", "--perturbation", "1e-2", "--plot", str(png))
    assert "closed form" in p.stdout and "relative difference" in p.stdout
    assert png.stat().st_size > 10_000
