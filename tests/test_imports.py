"""The package's import graph has no cycle, and no module imports from a layer above its own: every ``import`` of a liescrew module by another, at the top of a file
or inside a function (a deferred import that breaks a cycle at run time still ties the two files together), read
from the source with :mod:`ast`.

Imports that close a cycle today, in files another change owns, are listed in :data:`KNOWN`: the test takes them
out and fails on any cycle left, and on an entry of :data:`KNOWN` that no longer closes a cycle (so that the list
shrinks as they are fixed).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "liescrew"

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
