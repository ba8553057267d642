"""Every example the command line shows runs (issue 30): the lines after ``example:`` in ``liescrew --help`` and in
each command's ``--help``, as a user would copy them, in an empty folder outside the checkout (an example names a
robot as any installed liescrew finds it), in-process through :func:`liescrew.cli.main`: each exits 0 and writes
the files it names. A command's examples run in order in one folder (the second may read what the first wrote).
Examples that take long are marked slow (``SLOW``, with the reason). The ```bash blocks of README.md and docs/ are
run by tests/test_readme.py (each, or marked ``<!-- readme-test: skip (reason) -->``)."""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from liescrew import cli

# example → why it is slow (run by the full suite, deselected by -m "not slow")
SLOW = {
    "sweep": "starts a Dask cluster",
    "compile": "compiles with numba where it is installed",
    "simulate": "2000 RK4 steps and a figure",
    "dzhanibekov": "30 000 steps and a figure",
    "identify": "simulates 20 s of measurements, then fits them",
    "symbolic": "derives M, C and N with SymPy",
}


def help_texts() -> dict[str, str]:
    """``--help`` of ``liescrew`` ("") and of each command, as printed."""
    parser = cli.build_parser()
    subs = next(a for a in parser._subparsers._group_actions).choices
    return {"": parser.format_help(), **{name: sub.format_help() for name, sub in subs.items()}}


def examples(text: str) -> list[str]:
    """The ``liescrew …`` commands of a help text's examples: the paragraph after each ``example:`` (or
    ``Example:``, in a description too), one a line or ``;``-separated."""
    lines = []
    for m in re.finditer(r"\b[Ee]xamples?:(.*?)(?:\n\s*\n|\Z)", text, flags=re.S):
        lines += [part.strip() for line in m.group(1).splitlines() for part in line.split(";")]
    return [line for line in lines if line.startswith("liescrew ") and "<COMMAND>" not in line]


EXAMPLES = {command: examples(text) for command, text in help_texts().items()}


def slow(command: str, lines: list[str]) -> str | None:
    for prefix, why in SLOW.items():
        if any(line.removeprefix("liescrew ").startswith(prefix) for line in lines):
            return why
    return None


CASES = [
    pytest.param(command, lines, id=command or "liescrew", marks=[pytest.mark.slow] if slow(command, lines) else [])
    for command, lines in EXAMPLES.items()
]


def run(line: str, folder: Path) -> tuple[int, str]:
    """One example line, in-process: ``liescrew ARGS [> FILE]`` → (exit status, stderr)."""
    words = shlex.split(line)
    assert words[0] == "liescrew" and "|" not in words, line
    out_file = None
    if ">" in words:
        k = words.index(">")
        words, out_file = words[:k], words[k + 1]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(words[1:])
    if out_file:
        (folder / out_file).write_text(out.getvalue())
    return rc, err.getvalue()


def test_every_command_shows_an_example():
    assert all(EXAMPLES.values()), {c: e for c, e in EXAMPLES.items() if not e}
    assert set(EXAMPLES) >= {"", "validate", "simulate", "identify", "sweep"}


@pytest.mark.parametrize("command, lines", CASES)
def test_the_help_examples_run(command, lines, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outside the checkout: no robots/ folder here
    monkeypatch.setenv("MPLBACKEND", "Agg")
    if command == "cache":  # `--clear` removes a robot's folder: never the one the suite's other worker reads
        monkeypatch.setenv("LIESCREW_CACHE_DIR", str(tmp_path / "cache"))
    for line in lines:
        rc, err = run(line, tmp_path)
        assert rc == 0, f"`{line}` (from `liescrew {command} --help`) exits {rc}: {err}"
        assert "Traceback" not in err, err
        written = [w for w in shlex.split(line) if re.search(r"\.(png|py|csv|urdf|json|zarr|md)$", w)]
        for name in written:  # the files it names: written by it, or by the example before it
            assert (tmp_path / name).exists(), f"`{line}` did not leave {name}"
