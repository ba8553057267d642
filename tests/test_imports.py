"""The package's import graph has no cycle: every ``import`` of a liescrew module by another, at the top of a file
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
    assert "liescrew.soa" in g["liescrew.rnea"] and "liescrew.kinematics" in g["liescrew.crba"]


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
