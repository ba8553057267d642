"""Without Pinocchio, `liescrew validate` says how to install it; the library itself never needs it."""

from __future__ import annotations

import subprocess
import sys

BLOCK = "import sys; sys.modules['pinocchio'] = None\n"  # makes `import pinocchio` raise ImportError


def test_validate_explains_how_to_install_pinocchio():
    code = BLOCK + "from liescrew.cli import main; raise SystemExit(main(['validate']))"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert 'pip install -e ".[test]"' in p.stderr and "pin" in p.stderr


def test_library_works_without_pinocchio():
    code = BLOCK + (
        "import numpy as np, liescrew\n"
        "from liescrew import robots\n"
        "r = liescrew.Robot.from_urdf(robots.find('3r'))\n"
        "print(r.mass_matrix(np.zeros(3)).shape)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "(3, 3)" in p.stdout
