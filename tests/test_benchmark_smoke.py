"""The benchmark script runs (a smoke run: nothing here asserts a speed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_quick_run_writes_its_tables(tmp_path):
    out = tmp_path / "RESULTS.md"
    out.write_text("# old\n\n## Chunk size\nold chunks\n\n## Cold start\nfrom first_call.py\n")
    p = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    for heading in (
        "## Per configuration, side by side",
        "## Scaling with dof",
        "## Chunk size",
        "## Targets",
        "## Generated symbolic module",
    ):
        assert heading in text
    assert "Pinocchio" in text and "3R arm" in text and "NumPy" in text
    # the sections other scripts write stay (benchmarks/first_call.py's cold start); its own are replaced
    assert text.count("## Cold start") == 1 and "from first_call.py" in text and "old chunks" not in text
