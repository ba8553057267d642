"""The README and the documentation stay true: every ```python and ```bash block of README.md and of every page
under docs/ (``docs/**/*.md``) is executed, and what it shows as printed output is checked to the digits shown.
The cases are parametrised by file and block (``docs/sweeps.md:python@L12``).

- A ```python block runs on its own, in a fresh namespace (blocks must be self-contained), from the repository
  root. An expression statement whose line ends in ``# -> value`` or ``# … -> value``, or that is followed by
  comment lines ``# [[…]]`` (NumPy's print), or whose comment starts with a tuple ``# (1000, 3, 3)``, is
  evaluated and compared with the numbers shown.
- A ```bash block runs as one ``bash -e`` script in a scratch folder, one per file (``robots/`` linked in, an
  empty ``docs/``, so figures never overwrite the repository's), with ``liescrew`` on the PATH; every command
  must exit 0.
- A plain ``` block right after a ```bash block is that block's output; a plain block whose first line is
  ``$ command`` runs the command. Each shown line (``…`` skips any number of lines) must appear in order;
  numbers agree to the digits shown, except timings (a number followed by ``s``) and rounding-level numbers
  in e-notation (|shown| < 1e-10, e.g. an error of 1.3e-15: the actual one must be at most 100× it, and not an
  exact 0). A zero's sign is what NumPy or the program printed: ``-0.`` is shown as ``-0.``, ``0`` as ``0``.
- A block that truly cannot run here (it installs packages, runs this very suite, or needs far more time or
  machines than the suite has) is preceded by the line ``<!-- readme-test: skip (reason) -->``; the reason is
  required, and the test lists every skipped block.

The same file checks what the README and the site must hold: the README's length, no placeholder paths, no
link outside the repository, and an API page for every public module.
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
import re
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
FILES = [README, *sorted(DOCS.rglob("*.md"))]
SKIP = re.compile(r"<!--\s*readme-test:\s*skip\s*\((.+?)\)\s*-->")
NUMBER = re.compile(r"[-+]?(?:\b(?:nan|inf)\b|(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)")


@dataclass
class Block:
    lang: str
    text: str
    line: int  # 1-based line of the opening fence
    skip: str | None
    file: str = "README.md"  # relative to the repository root


def blocks(path: Path = README) -> list[Block]:
    name = path.relative_to(ROOT).as_posix()
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        prev = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        s = SKIP.search(prev)
        out.append(Block(m.group(1), "\n".join(lines[i + 1 : j]), i + 1, s.group(1) if s else None, name))
        i = j + 1
    return out


BLOCKS = {path.relative_to(ROOT).as_posix(): blocks(path) for path in FILES}


def ident(b: Block) -> str:
    return f"{b.file}:{b.lang or 'output'}@L{b.line}"


# ---------------------------------------------------------------------------- comparing shown numbers
def digits_tolerance(token: str) -> float:
    mant, _, exp = token.lower().partition("e")
    if "n" in mant:  # nan, inf
        return 0.0
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (int(exp or 0) - decimals) * (1 + 1e-9) + 1e-300


def number_agrees(shown: str, actual: float) -> bool:
    x = float(shown)
    if not np.isfinite(x):
        return bool(np.isnan(x) and np.isnan(actual) or x == actual)
    if x == 0 and actual == 0:  # a zero as printed: "-0." where the sign bit is set, "0." where not
        return bool(np.signbit(x) == np.signbit(actual))
    if "e" in shown.lower() and abs(x) < 1e-10:  # rounding-level errors, e.g. 1.3e-15: machine-dependent
        return 0 < abs(actual) <= 100 * abs(x)  # but not an exact 0 shown as 2.8e-17
    return abs(actual - x) <= digits_tolerance(shown)


def line_agrees(shown: str, actual: str) -> bool:
    a_tok, s_tok = actual.split(), shown.split()
    if len(a_tok) != len(s_tok):
        return False
    for k, (s, a) in enumerate(zip(s_tok, a_tok)):
        timing = k + 1 < len(s_tok) and s_tok[k + 1].startswith("s")
        s_nums, a_nums = NUMBER.findall(s), NUMBER.findall(a)
        if NUMBER.sub("#", s) != NUMBER.sub("#", a) or len(s_nums) != len(a_nums):
            return False
        if not timing and not all(number_agrees(x, float(y)) for x, y in zip(s_nums, a_nums)):
            return False
    return True


def check_output(shown: str, actual: str, where: str) -> None:
    """Every shown line appears in order; ``…`` lines skip."""
    out = [x for x in actual.splitlines() if x.strip()]
    k = 0
    for line in shown.splitlines():
        if not line.strip() or line.strip() == "…":
            continue
        while k < len(out) and not line_agrees(line, out[k]):
            k += 1
        assert k < len(out), f"{where} shows {line!r}, not printed (in order) in:\n{actual}"
        k += 1


def numbers_in(text: str) -> list[str]:
    return NUMBER.findall(text)


def check_value(value, shown: str, where: str) -> None:
    shown = shown.strip()
    if shown.startswith("(") and not shown.startswith("(["):  # a tuple: its repr, e.g. (1000, 3, 3)
        depth, end = 0, len(shown) - 1
        for k, ch in enumerate(shown):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0:
                end = k
                break
        assert repr(value) == shown[: end + 1], f"{where}: shows {shown[: end + 1]}, got {value!r}"
        return
    nums = numbers_in(shown)
    vals = np.ravel(np.asarray(value, dtype=float))
    assert len(nums) == vals.size, f"{where}: shows {len(nums)} numbers ({shown!r}), the value has {vals.size}"
    for s, a in zip(nums, vals):
        assert number_agrees(s, float(a)), f"{where}: shows {s}, got {a!r}"


# ---------------------------------------------------------------------------- running the blocks
def run_python(block: Block) -> str:
    src = block.text
    tree = ast.parse(src)
    lines = src.splitlines()
    ns: dict = {"__name__": "__readme__"}
    buf = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(buf):
            for node in tree.body:
                piece = ast.Module(body=[node], type_ignores=[])
                if isinstance(node, ast.Expr):
                    value = eval(compile(ast.Expression(node.value), f"<{block.file}>", "eval"), ns)
                    shown = shown_for(lines, node)
                    if shown is not None:
                        check_value(value, shown, f"{block.file} line {block.line + node.lineno}")
                else:
                    exec(compile(piece, f"<{block.file}>", "exec"), ns)
    finally:
        os.chdir(cwd)
    return buf.getvalue()


def shown_for(lines: list[str], node: ast.Expr) -> str | None:
    last = lines[node.end_lineno - 1]
    comment = last.split("#", 1)[1] if "#" in last else ""
    if "->" in comment:
        return comment.split("->", 1)[1]
    if comment.strip().startswith("(") and re.match(r"\s*\(\d", comment):
        return comment
    follow = []
    for line in lines[node.end_lineno :]:
        m = re.match(r"^#\s?(\s*\[.*)$", line)
        if not m:
            break
        follow.append(m.group(1))
    return " ".join(follow) if follow else None


@pytest.fixture(scope="module")
def scratches(tmp_path_factory):
    """One scratch folder per documentation file: a file's blocks may build on each other's outputs, and two
    files never see each other's (a Zarr store written with other arguments is refused, rightly)."""
    made: dict[str, Path] = {}

    def scratch(file: str) -> Path:
        if file not in made:
            d = tmp_path_factory.mktemp(re.sub(r"\W", "_", file))
            (d / "robots").symlink_to(ROOT / "robots")
            (d / "docs").mkdir()
            made[file] = d
        return made[file]

    return scratch


def shell_env() -> dict:
    env = dict(os.environ)
    # the `liescrew` script of this interpreter's installation first (its scripts folder, from sysconfig), whatever
    # the caller's PATH holds
    bindir = sysconfig.get_path("scripts")
    env["PATH"] = bindir + os.pathsep + str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    src = str(ROOT / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    return env


def run_bash(script: str, cwd: Path, where: str) -> str:
    p = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", script],
        cwd=cwd,
        env=shell_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, f"{where}: exit {p.returncode}\n{script}\n{p.stdout}\n{p.stderr}"
    assert "Traceback" not in p.stderr, f"{where}: {p.stderr}"
    return p.stdout


def runnable(bl: list[Block]) -> list[tuple[Block, Block | None]]:
    """Each python/bash block with the output block that follows it (if any)."""
    out = []
    for k, b in enumerate(bl):
        if b.lang in ("python", "bash"):
            nxt = bl[k + 1] if k + 1 < len(bl) else None
            shows = (
                nxt
                if nxt is not None
                and nxt.lang == ""
                and not nxt.text.startswith("$ ")
                and nxt.line <= b.line + b.text.count("\n") + 4
                else None
            )
            out.append((b, shows))
        elif b.lang == "" and b.text.startswith("$ "):
            out.append((b, None))
    return out


CASES = [case for bl in BLOCKS.values() for case in runnable(bl)]


@pytest.mark.parametrize("block, shows", CASES, ids=[ident(b) for b, _ in CASES])
def test_readme_block(block, shows, scratches):
    if block.skip:
        pytest.skip(f"marked in {block.file}: {block.skip}")
    where = ident(block)
    if block.lang == "python":
        printed = run_python(block)
    elif block.lang == "bash":
        printed = run_bash(block.text, scratches(block.file), where)
    else:  # "$ command" then its output
        cmd, _, shown = block.text.partition("\n")
        printed = run_bash(cmd[2:], ROOT, where)
        check_output(shown, printed, where)
        return
    if shows is not None:
        check_output(shows.text, printed, where)


def test_the_readme_and_docs_have_blocks_and_few_skips():
    langs = [b.lang for b in BLOCKS["README.md"]]
    assert langs.count("python") >= 1 and langs.count("bash") >= 2
    every = [b for bl in BLOCKS.values() for b in bl]
    assert sum(b.lang == "python" for b in every) >= 10 and sum(b.lang == "bash" for b in every) >= 10
    skipped = [(ident(b), b.skip) for b in every if b.skip]
    # a skip needs a reason that holds: it installs, runs this suite, or needs a cluster or minutes
    assert len([s for s in skipped if s[0].startswith("README")]) <= 1, skipped
    assert len(skipped) <= 6, skipped


# ---------------------------------------------------------------------------- what the README and the site hold
def test_the_readme_is_short_and_self_contained():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"https?://", target):
            continue
        path = target.split("#")[0]
        assert not path.startswith(("../", "/")), f"README links outside the repository: {target}"
        assert (ROOT / path).exists(), f"README links to {target}, which the repository does not have"


def test_no_placeholder_paths_or_outside_references():
    for path in FILES:
        text = path.read_text()
        assert "path/to/" not in text, f"{path.name}: a placeholder path (use robots.find or a shipped file)"
        assert "../shared" not in text, f"{path.name} refers to a file outside the repository"


#: modules that are not part of the API reference: the command line (every module of cli/) is documented in docs/cli.md
NOT_IN_API = {"cli"} | {f"cli.{p.stem}" for p in (ROOT / "src" / "liescrew" / "cli").glob("*.py")}


def test_every_public_module_has_an_api_page():
    documented = set()
    for page in (DOCS / "api").glob("*.md"):
        documented |= set(re.findall(r"^::: liescrew\.([\w.]+)", page.read_text(), flags=re.M))
    src = ROOT / "src" / "liescrew"
    modules = {
        ".".join(p.relative_to(src).with_suffix("").parts)
        for p in [*src.glob("*.py"), *src.glob("*/*.py")]
        if not p.stem.startswith("_")
    } - NOT_IN_API
    # `::: liescrew.api.robot.Robot` documents the module api.robot
    documented = {d if d in modules else d.rpartition(".")[0] for d in documented}
    assert modules - documented == set(), "modules without an API page (docs/api/*.md, `::: liescrew.X.Y`)"
    assert documented - modules == set(), "API pages for modules that do not exist"
    import liescrew

    for name in liescrew.__all__:  # every top-level name: a module documented above, or a class/function in one
        obj = getattr(liescrew, name)
        module = getattr(obj, "__module__", None) or obj.__name__
        assert module.removeprefix("liescrew.") in documented or obj.__name__.removeprefix("liescrew.") in documented, (
            name
        )


def test_the_checker_can_fail():
    # the comparison itself: a changed digit, a missing line, a wrong shape are caught
    assert line_agrees("joint2  -14.0448", "joint2  -14.04484")
    assert not line_agrees("joint2  -14.0448", "joint2  -14.0458")
    assert line_agrees("PASS  [0.94 s]", "PASS  [3.10 s]")  # timings are not pinned
    assert line_agrees("M 1.3e-15", "M 9.9e-14") and not line_agrees("M 1.3e-15", "M 2.0e-12")
    assert not line_agrees("joint3 2.7756e-17", "joint3 0")  # an exact zero is shown as one
    assert not line_agrees("joint1 0", "joint1 -0") and line_agrees("joint1 -0", "joint1 -0")
    with pytest.raises(AssertionError):
        check_value(np.array([-0.0, 1.0]), "[ 0. 1.]", "x")  # NumPy prints "-0."
    check_value(np.array([-0.0, 1.0]), "[-0. 1.]", "x")
    with pytest.raises(AssertionError):
        check_output("a 1\nb 2", "a 1\nc 2", "x")
    with pytest.raises(AssertionError):
        check_value(np.array([1.0, 2.0]), "[1. 2.5]", "x")
    with pytest.raises(AssertionError):
        check_value((3, 3), "(1000, 3, 3)", "x")
    with pytest.raises(AssertionError):
        check_value(np.array([np.nan, 1.0]), "[1. nan]", "x")
    check_value(np.array([[0.25471306, 1.0], [np.nan, np.nan]]), "[[ 0.25471306 1. ]  [ nan nan]]", "x")
