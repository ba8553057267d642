"""The package's import graph has no cycle, and no module imports from a layer above its own: every ``import`` of a liescrew module by another, at the top of a file
or inside a function (a deferred import that breaks a cycle at run time still ties the two files together), read
from the source with :mod:`ast`.

Imports that close a cycle today, in files another change owns, are listed in :data:`KNOWN`: the test takes them
out and fails on any cycle left, and on an entry of :data:`KNOWN` that no longer closes a cycle (so that the list
shrinks as they are fixed).
"""

from __future__ import annotations

import ast
import json
import os
import pickle
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "liescrew"
ROOT = PACKAGE.parents[1]

# (importer, imported) edges that close a cycle and are waiting to be fixed: none now
KNOWN: set[tuple[str, str]] = set()


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The liescrew modules that module ``name`` imports, anywhere in its source."""
    is_package = path.name == "__init__.py"
    here = name if is_package else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "liescrew"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.rsplit(".", node.level - 1)[0] if node.level > 1 else here
                target = f"{base}.{node.module}" if node.module else base
            elif (node.module or "").split(".")[0] == "liescrew":
                target = node.module
            else:
                continue
            # `from . import a` imports the module a; `from .x import f` the module x
            subs = {f"{target}.{a.name}" for a in node.names} & known
            out |= subs or {target}
    return {m for m in out if m in known and m != name}


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports(name, path, known) for name, path in mods.items()}


def cycles(g: dict[str, set[str]]) -> set[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: set[frozenset[str]] = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.add(frozenset(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    g = graph()
    assert len(g) > 20
    assert (
        "liescrew.lie.soa" in g["liescrew.algorithms.rnea"]
        and "liescrew.multibody.kinematics" in g["liescrew.algorithms.crba"]
    )


#: the layers, bottom first (docs/architecture.md): a module may import from its own layer and those below
LAYERS = [
    {"errors", "_version"},
    {"lie"},
    {"multibody"},
    {"algorithms"},
    {"codegen"},
    {"api"},
    {"tools"},
    {"cli"},
    {"__main__", ""},
]


def layer(module: str) -> int:
    """The layer of a module: its subpackage of liescrew (``liescrew`` itself, the package, is the top)."""
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else ""
    return next(i for i, names in enumerate(LAYERS) if top in names)


def upward(g: dict[str, set[str]]) -> set[tuple[str, str]]:
    return {(m, t) for m, ts in g.items() for t in ts if layer(t) > layer(m)}


def test_every_module_has_a_layer():
    for m in graph():
        assert any(m.split(".")[1:2] in ([n], [] if n == "" else [n]) for names in LAYERS for n in names), m


def test_imports_go_down_the_layers():
    found = upward(graph())
    assert not found, "imports from a higher layer: " + "; ".join(f"{a} -> {b}" for a, b in sorted(found))


def test_an_upward_import_is_found():
    g = {"liescrew.lie.so3": {"liescrew.api.robot"}, "liescrew.api.robot": {"liescrew.lie.so3"}}
    assert upward(g) == {("liescrew.lie.so3", "liescrew.api.robot")}


def test_cycles_are_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == {frozenset("abc")}
    assert cycles({"a": {"b"}, "b": set()}) == set()


def test_no_import_cycle():
    g = graph()
    found = cycles({m: {t for t in ts if (m, t) not in KNOWN} for m, ts in g.items()})
    assert not found, "import cycles: " + "; ".join(" <-> ".join(sorted(c)) for c in sorted(found, key=sorted))
    on_cycle = {c for c in cycles(g) for c in [c]}
    stale = {(a, b) for a, b in KNOWN if b not in g.get(a, set()) or not any({a, b} <= c for c in on_cycle)}
    assert not stale, f"these imports no longer close a cycle: remove them from KNOWN: {sorted(stale)}"


@pytest.mark.filterwarnings("ignore:liescrew.*deprecated alias:DeprecationWarning")  # the old names, on purpose
def test_the_flat_names_still_import_as_the_same_modules():
    import importlib

    import liescrew

    for old, new in liescrew.MOVED.items():
        if old == "sweep":
            continue  # liescrew.sweep is the function (from liescrew import sweep); the module is tools.sweep
        module = importlib.import_module(f"liescrew.{old}")
        assert module is importlib.import_module(f"liescrew.{new}"), old
        assert getattr(liescrew, old) is module, old
        assert module.__spec__.name == f"liescrew.{new}", old  # the real module keeps its own name
    from liescrew import compiled, model  # the from-import form

    assert compiled.METHODS is importlib.import_module("liescrew.codegen.compiled").METHODS
    assert model.Robot is liescrew.Robot
    assert liescrew.codegen.Program is importlib.import_module("liescrew.codegen.tracer").Program
    assert callable(liescrew.sweep) and importlib.import_module("liescrew.sweep").sweep is liescrew.sweep
    assert callable(liescrew.sweep)  # importing the module by its old name did not replace the function


def test_every_moved_name_points_to_a_module_of_the_layout():
    import liescrew

    mods = modules()
    assert {f"liescrew.{new}" for new in liescrew.MOVED.values()} <= set(mods)
    flat = {n.split(".")[-1] for n in mods}
    assert set(liescrew.MOVED) <= flat | {"model", "codegen", "identify_cli"}


# ---------------------------------------------------------------- the old names are deprecated (issue 31)


def run_fresh(code: str, tmp_path: Path, *args: str) -> dict:
    """Runs ``code`` (a script in ``tmp_path``) in a fresh interpreter, where no old name was used yet, on this
    tree's package: the JSON of its last line of output."""
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(code))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(PACKAGE.parent), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.run(
        [sys.executable, str(script), *args], capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


#: the three ways of using an old name; ``liescrew.X`` and ``from liescrew import X`` are the package's own
#: names for X in ``__all__`` (``so3``, ``sweep``, …), which stay: those old names are used by ``import`` only
FORMS = ("import liescrew.{old}", "from liescrew import {old}", "liescrew.{old}")


def test_each_old_name_warns_once_at_its_use_naming_the_new_module(tmp_path):
    import liescrew

    lines, where = [], {}
    for k, old in enumerate(liescrew.MOVED):
        form = FORMS[0] if old in liescrew.__all__ else FORMS[k % 3]
        where[old] = len(lines) + 1
        lines.append(form.format(old=old))
    again = [f.format(old=old) for old in liescrew.MOVED for f in FORMS if old not in liescrew.__all__ or f == FORMS[0]]
    uses = tmp_path / "uses.py"
    uses.write_text("\n".join(lines + again) + "\n")  # then each name used once more, in every form
    out = run_fresh(
        """
        import json, sys, warnings
        from pathlib import Path
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")  # the library's own once per name is checked, not Python's per line
            import liescrew
            from liescrew import Robot, inertia, robots, se3, so3, sweep  # the package's own names: no warning
            first = len(seen)
            exec(compile(Path(sys.argv[1]).read_text(), sys.argv[1], "exec"))
        print(json.dumps(dict(first=first, seen=[(w.category.__name__, str(w.message), w.filename, w.lineno)
                                                 for w in seen], sweep=callable(liescrew.sweep))))
        """,
        tmp_path,
        str(uses),
    )
    assert out["first"] == 0 and out["sweep"], out
    seen = out["seen"]
    assert len(seen) == len(liescrew.MOVED), [m for _, m, _, _ in seen]  # one per name, not one per use
    for (category, message, filename, lineno), (old, new) in zip(seen, liescrew.MOVED.items()):
        assert category == "DeprecationWarning", message
        assert message.startswith(f"liescrew.{old} is a deprecated alias of liescrew.{new}:"), message
        assert f"import liescrew.{new} instead" in message and "next release" in message, message
        assert (Path(filename), lineno) == (uses, where[old]), (old, message, filename, lineno)


def old_pickle(robot) -> bytes:
    """``pickle.dumps(robot)`` as liescrew 0.1.0 wrote it: every class and function named by its module of the flat
    layout (``liescrew.model._rebuild``, ``liescrew.model.Robot``, ``liescrew.mimic.MimicRobot``, …). Protocol 0
    writes a global as ``c<module>\\n<name>\\n``, so the module can be replaced in the bytes."""
    import liescrew

    data = pickle.dumps(robot, protocol=0)
    for old, new in liescrew.MOVED.items():
        data = data.replace(f"cliescrew.{new}\n".encode(), f"cliescrew.{old}\n".encode())
    assert b"cliescrew.model\n_rebuild\n" in data and not re.search(rb"cliescrew\.(api|multibody)\.", data)
    return data


def test_a_pickle_that_names_the_old_modules_still_loads_with_the_warning(tmp_path, arm3r):
    from liescrew import Robot, robots

    panda = Robot.from_urdf(robots.find("panda"), mimic=True, backend="generic")
    (tmp_path / "arm.pkl").write_bytes(old_pickle(arm3r))
    (tmp_path / "panda.pkl").write_bytes(old_pickle(panda))
    assert b"cliescrew.mimic\nMimicRobot\n" in (tmp_path / "panda.pkl").read_bytes()
    q3, qp = [0.1, -0.4, 0.7], panda.random_configuration(0)
    code = textwrap.dedent("""
        import json, pickle, sys, warnings
        from pathlib import Path
        import numpy as np
        arm, panda = Path("arm.pkl").read_bytes(), Path("panda.pkl").read_bytes()
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            arm = pickle.loads(arm)
            panda = pickle.loads(panda)
        q3, qp = json.loads(sys.argv[1]), np.array(json.loads(sys.argv[2]))
        print(json.dumps(dict(types=[type(arm).__module__ + "." + type(arm).__name__, type(panda).__name__],
                              M3=arm.mass_matrix(q3).tolist(), Mp=panda.mass_matrix(qp).tolist(),
                              seen=[(w.category.__name__, str(w.message), w.lineno) for w in seen])))
        """)
    out = run_fresh(
        code,
        tmp_path,
        json.dumps(q3),
        json.dumps(qp.tolist()),
    )
    assert out["types"] == ["liescrew.api.robot.Robot", "MimicRobot"]
    np.testing.assert_allclose(out["M3"], arm3r.mass_matrix(q3), rtol=1e-14, atol=1e-15)  # the same robots
    np.testing.assert_allclose(out["Mp"], panda.mass_matrix(qp), rtol=1e-14, atol=1e-15)
    # one warning per old module the pickles name, at the user's pickle.loads line
    loads = [k for k, line in enumerate(code.splitlines(), 1) if "pickle.loads(" in line]
    assert {m.split(" ")[0] for _, m, _ in out["seen"]} == {"liescrew.model", "liescrew.mimic", "liescrew.space"}
    assert all(c == "DeprecationWarning" and "pickle it again" in m and n in loads for c, m, n in out["seen"])


def test_the_library_itself_uses_no_old_name(tmp_path):
    # its main paths, in a fresh process where the first use of an old name would raise
    out = run_fresh(
        """
        import importlib, io, json, pickle, pkgutil, warnings
        from contextlib import redirect_stdout
        warnings.filterwarnings("error", r"liescrew\\.\\w+ is a deprecated alias", DeprecationWarning)
        import liescrew
        from liescrew import Robot, robots
        from liescrew.tools import simulate
        from liescrew.cli import main

        names = [m.name for m in pkgutil.walk_packages(liescrew.__path__, "liescrew.") if m.name != "liescrew.__main__"]
        for name in names:  # every module by its own name
            importlib.import_module(name)
        arm = Robot.from_urdf(robots.find("3r"), backend="generic")
        q = arm.random_configuration(0)
        arm.mass_matrix(q), arm.inverse_dynamics(q, q, q), arm.forward_dynamics(q, q, q), arm.regressor(q, q, q)
        pickle.loads(pickle.dumps(arm)).coriolis_matrix(q, q)
        panda = Robot.from_urdf(robots.find("panda"), mimic=True, backend="generic")
        pickle.loads(pickle.dumps(panda)).mass_matrix(panda.neutral())
        simulate.simulate(arm, q, 0 * q, 0.01, 0.005)
        with redirect_stdout(io.StringIO()):
            main(["info", str(robots.find("3r"))])
        print(json.dumps(dict(modules=len(names), warned=sorted(liescrew._WARNED))))
        """,
        tmp_path,
    )
    assert out["modules"] > 60 and out["warned"] == [], out


OLD_USE = r"import liescrew\.({all})\b|from liescrew\.({all}) import|\bliescrew\.({aliases})\b"


def old_uses(text: str, all_old: set[str], aliases: set[str]) -> list[str]:
    """The uses of an old name in a piece of code: ``import liescrew.X`` or ``from liescrew.X import`` for any X of
    MOVED, ``liescrew.X`` or ``from liescrew import X`` for the X that are no names of the package's own (the
    whole ``from`` import: ``from liescrew import Robot, validate``)."""
    pattern = OLD_USE.format(all="|".join(sorted(all_old)), aliases="|".join(sorted(aliases)))
    found = [m.group(0) for m in re.finditer(pattern, text)]
    for m in re.finditer(r"from liescrew import (?:\(([^)]*)\)|([\w ,]+))", text):
        names = [n for n in re.split(r"[\s,]+", m.group(1) or m.group(2)) if n]
        if set(names) & aliases:
            found.append(f"from liescrew import {', '.join(names)}")
    return found


def code_of(path: Path) -> list[str]:
    """The code in a file: a Markdown page's fenced blocks; a Python file's imports and ``liescrew.X`` attributes,
    written out, and its strings (the scripts of subprocesses) but not its docstrings (they may mention old names)."""
    text = path.read_text()
    if path.suffix == ".md":
        return re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.M | re.S)
    tree = ast.parse(text)
    docs = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and node.body
        and isinstance(node.body[0], ast.Expr)
    }
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out += [f"import {a.name}" for a in n.names]
        elif isinstance(n, ast.ImportFrom) and not n.level:
            out.append(f"from {n.module} import {', '.join(a.name for a in n.names)}")
        elif isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "liescrew":
            out.append(f"liescrew.{n.attr}")
        elif isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs:
            out.append(n.value)
    return out


#: the one use left, on purpose: regression.py's child runs in the source trees of two commits, and one from before
#: the layers has only the flat name (it tries the new path first)
ALLOWED = {"benchmarks/regression.py": ["from liescrew import validate"]}


def test_the_sources_tests_docs_and_benchmarks_use_no_old_name():
    import liescrew

    all_old = set(liescrew.MOVED)
    aliases = all_old - set(liescrew.__all__)
    assert old_uses(
        "import liescrew.so3\nfrom liescrew import (Robot,\n    compiled)\nliescrew.model.Robot", all_old, aliases
    ) == [
        "import liescrew.so3",
        "liescrew.model",
        "from liescrew import Robot, compiled",
    ]
    assert not old_uses(
        "from liescrew import Robot, so3, sweep\nimport liescrew.lie.so3\nliescrew.sweep(", all_old, aliases
    )
    this = Path(__file__).resolve()
    files = [p for d in ("src", "tests", "benchmarks") for p in sorted((ROOT / d).rglob("*.py"))]
    files += [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    found = {}
    for path in files:
        if path in (this, PACKAGE / "__init__.py"):  # the aliases themselves, and their test
            continue
        uses = [u for code in code_of(path) for u in old_uses(code, all_old, aliases)]
        if uses:
            found[str(path.relative_to(ROOT))] = sorted(set(uses))
    assert found == ALLOWED, f"old names of liescrew.MOVED (deprecated): use the new modules instead: {found}"
