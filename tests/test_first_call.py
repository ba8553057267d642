"""First use: the default backend never makes a call wait for numba, start-up does not pay for meshes, and the
library does not print. Each case runs a fresh process with its own cache; none measures time (the times are
in benchmarks/first_call.py): they check which tier served a call, and what was imported or printed.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from liescrew import Robot, robots

SRC = Path(__file__).resolve().parents[1] / "src"
UR5, ARM = str(robots.find("ur5_robot")), str(robots.find("3r"))


def fresh(code: str, cache, env: dict | None = None, check: bool = True) -> subprocess.CompletedProcess:
    """``code`` in a fresh process as a user's: no backend chosen, no wait asked for, its own cache."""
    e = {k: v for k, v in os.environ.items() if k not in ("LIESCREW_BACKEND", "LIESCREW_WAIT_FOR_NUMBA")}
    e.update(LIESCREW_CACHE_DIR=str(cache), PYTHONPATH=f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    e.update(env or {})
    res = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=e, capture_output=True, text=True, timeout=1800
    )
    if check:
        assert res.returncode == 0, res.stderr
    return res


FIVE = """
import json
import numpy as np
from liescrew import Robot
r = Robot.from_urdf({path!r})
q = r.neutral() + 0.3
v = np.linspace(-1, 1, r.nv)
out = {{}}
kernel = dict(M="crba", C="coriolis", N="gravity", ID="rnea", FD="aba")
for term, f in [("M", lambda: r.mass_matrix(q)), ("C", lambda: r.coriolis_matrix(q, v)),
                ("N", lambda: r.gravity_vector(q)), ("ID", lambda: r.inverse_dynamics(q, v, v)),
                ("FD", lambda: r.forward_dynamics(q, v, v))]:
    value = f()
    out[term] = dict(value=np.asarray(value).tolist(), tier=r._compiled.tier(kernel[term]))
{after}
queued = r._compiled._pending | {{k for k in kernel.values() if r._compiled.tier(k) == "numba"}}  # being made, or made
print(json.dumps(dict(backend=r.backend, out=out, pending=sorted(r._compiled._pending), queued=sorted(queued))))
"""


def check_five(path: str, got: dict) -> None:
    r = Robot.from_urdf(path, backend="generic")
    q = r.neutral() + 0.3
    v = np.linspace(-1, 1, r.nv)
    want = dict(
        M=r.mass_matrix(q),
        C=r.coriolis_matrix(q, v),
        N=r.gravity_vector(q),
        ID=r.inverse_dynamics(q, v, v),
        FD=r.forward_dynamics(q, v, v),
    )
    for term, w in want.items():
        err = np.abs(np.array(got[term]["value"]) - w).max() / max(1.0, np.abs(w).max())
        assert err < 1e-12, (term, err)


def test_the_first_calls_do_not_wait_for_numba(tmp_path):
    after = "from liescrew.codegen import compiled\ncompiled._start_no_builds()  # no build left behind"
    res = fresh(FIVE.format(path=UR5, after=after), tmp_path)
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["backend"] == "numba"  # the default backend, with numba installed
    tiers = {term: v["tier"] for term, v in got["out"].items()}
    assert set(tiers.values()) <= {"generic", "compiled"}, tiers  # none of them waited for numba
    assert got["queued"] == ["aba", "coriolis", "crba", "gravity", "rnea"]  # numba is being made meanwhile
    check_five(UR5, got["out"])


def test_waiting_for_numba_is_asked_for_by_the_environment():
    shared = os.environ["LIESCREW_CACHE_DIR"]  # the suite's cache: the 3R arm's numba is compiled once for all
    res = fresh(FIVE.format(path=ARM, after=""), shared, env={"LIESCREW_WAIT_FOR_NUMBA": "1"})
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert {v["tier"] for v in got["out"].values()} == {"numba"} and got["pending"] == []
    check_five(ARM, got["out"])


SWITCH = """
import json, logging, sys
import numpy as np
from liescrew import Robot
from liescrew.codegen import compiled
logging.basicConfig(stream=sys.stderr, level=logging.INFO)
r = Robot.from_urdf({path!r})
q = np.array([0.4, -0.2, 1.0])
first = r.mass_matrix(q)
tiers = [compiled.served_by(r, "M")]
assert compiled.wait_for_numba(r, timeout=1500)
later = r.mass_matrix(q)
tiers.append(compiled.served_by(r, "M"))
print(json.dumps(dict(tiers=tiers, first=first.tolist(), later=later.tolist())))
"""


@pytest.mark.slow
def test_the_robot_switches_to_numba_once_it_is_ready(tmp_path):
    want = Robot.from_urdf(ARM, backend="generic").mass_matrix([0.4, -0.2, 1.0])
    got = json.loads(fresh(SWITCH.format(path=ARM), tmp_path).stdout.strip().splitlines()[-1])
    assert got["tiers"] == ["generic", "numba"]  # nothing was cached: the generic kernels, then numba
    assert np.abs(np.array(got["first"]) - want).max() < 1e-12 and np.abs(np.array(got["later"]) - want).max() < 1e-12
    assert [f.name for f in tmp_path.rglob("*.numba")] == ["crba.numba"]  # marked whole in numba's cache
    # a second process finds numba's cache whole: numba (loaded, nothing compiled) serves its first call, and
    # no notice says anything was compiled (a process that ends first: tests/test_first_use.py)
    res = fresh(SWITCH.format(path=ARM), tmp_path)
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["tiers"] == ["numba", "numba"]
    assert np.abs(np.array(got["later"]) - want).max() < 1e-12
    assert "compiled crba" not in res.stderr and "in the background in" not in res.stderr, res.stderr


BOX = """<robot name="box"><link name="base"><visual><geometry><box size="1 2 3"/></geometry></visual>
<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""


def test_start_up_does_not_import_trimesh(tmp_path):
    box = tmp_path / "box.urdf"
    box.write_text(BOX)
    code = f"""
        import sys
        import liescrew
        r = liescrew.Robot.from_urdf({UR5!r})
        print(sorted(m for m in ("trimesh", "trimesh.base", "scipy.optimize", "networkx", "numba", "dask")
                     if m in sys.modules))
        import yourdfpy  # yourdfpy's meshes and scenes still work: trimesh is imported at their first use
        u = yourdfpy.URDF.load({str(box)!r})
        print(type(u.scene).__module__, len(u.scene.geometry))
        import trimesh
        print(trimesh.Trimesh.__module__, trimesh.transformations.__name__)
    """
    out = fresh(code, tmp_path).stdout.splitlines()
    assert out[0] == "[]", out
    assert out[1] == "trimesh.scene.scene 1", out
    assert out[2] == "trimesh.base trimesh.transformations", out


def test_library_code_does_not_print():
    """Notices go through logging (logger "liescrew") or warnings; the command line decides what to show."""
    cli = {"cli.py", "identify_cli.py", "__main__.py"}
    found = []
    for f in sorted((SRC / "liescrew").glob("*.py")):
        if f.name in cli:
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                found.append(f"{f.name}:{node.lineno}")
            if (
                isinstance(node, ast.Attribute)
                and node.attr in ("stderr", "stdout")
                and isinstance(node.value, ast.Name)
                and node.value.id == "sys"
            ):
                found.append(f"{f.name}:{node.lineno} sys.{node.attr}")
    # the progress bars of the long commands (simulate, dzhanibekov) draw on the terminal they are given
    allowed = {"simulate.py"}
    assert [x for x in found if x.split(":")[0] not in allowed] == [], found
