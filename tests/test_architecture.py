"""The package structure: which first-party packages import which (every import, function-level
ones included), and which still form import loops.

A loop between two packages means neither can be understood, tested or replaced without the
other. The loops that remain are listed in ``KNOWN_LOOPS`` (issue 15 removes them); a new loop
fails this test, and so does a listed one that has gone (shrink the list).
"""

import ast
from pathlib import Path

import quietsky

SRC = Path(quietsky.__file__).resolve().parent

#: package-level loops (strongly connected sets of packages) that still exist (none since the
#: composition root, quietsky.compose; pyproject.toml's import-linter contracts check the layers)
KNOWN_LOOPS: set[frozenset] = set()

#: leaf modules: they import no other first-party module
LEAVES = {"units", "errors", "npd"}


def package_graph() -> dict[str, set[str]]:
    """First-party package -> the first-party packages it imports (a top-level module counts
    as a package of its own)."""
    graph: dict[str, set[str]] = {}
    for f in SRC.rglob("*.py"):
        parts = f.relative_to(SRC).with_suffix("").parts
        pkg = parts[0] if parts[0] != "__init__" else ""
        deps = graph.setdefault(pkg, set())
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for name in names:
                if name.startswith("quietsky."):
                    target = name.split(".")[1]
                    if target != pkg:
                        deps.add(target)
    return graph


def loops(graph: dict[str, set[str]]) -> set[frozenset]:
    """Strongly connected sets of more than one package (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), set()

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def test_no_new_package_loops():
    found = loops(package_graph())
    assert found == KNOWN_LOOPS, (
        f"new: {[sorted(c) for c in found - KNOWN_LOOPS]}, "
        f"gone (shrink KNOWN_LOOPS): {[sorted(c) for c in KNOWN_LOOPS - found]}"
    )


def test_the_core_layers_do_not_import_upwards():
    graph = package_graph()
    above = {"env", "agent", "policies", "experiments", "cli", "viz", "bluesky", "bench", "compose"}
    for low in ("sim", "network", "scenario", "noise", "npd", "energy", "metrics", "atmosphere",
                "geometry", "segments", "dcb"):  # fmt: skip
        assert not graph[low] & above, f"{low} imports {sorted(graph[low] & above)}"
    for leaf in LEAVES:
        assert not graph[leaf], f"{leaf} imports {sorted(graph[leaf])}"


def test_the_loop_finder_finds_loops():
    assert loops({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == {frozenset("abc")}
    assert loops({"a": {"b"}, "b": set()}) == set()
