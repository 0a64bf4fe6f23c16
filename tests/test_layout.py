"""The package map of the README holds: imports flow one way, downwards, and close no loop.

The layers, from the bottom (a module imports its own package and the layers below it):

1. ``_version``, ``errors``, ``formatting``: what every module may name;
2. ``devices``: networks, admittances, passivity;
3. ``dynamics``: location matrices, state space, the frequency and stability engines,
   time responses; generic linear-system numerics that know nothing of railways;
4. ``railway``: track spectra, comfort weighting, the vehicle, curving, critical speed;
   applications of ``dynamics`` to rail vehicles (the comfort filter's time series uses
   the exact discretisation of ``dynamics.responses``);
5. ``config``: the YAML schema and its loading, in the vocabulary of the numerics;
6. ``io``: matrix files, tables, network files, the results file;
7. ``model``: the exported model and the prepared setup;
8. ``optimisation``: cost terms, the evaluator, searches, the run and its executors;
9. ``report`` and ``api``: figures and pages of a results file; the public functions;
10. the package root ``lmopt`` (its ``__init__`` re-exports the public API);
11. ``examples``: example writers and test models;
12. ``cli``: one thin module per command.

Imports inside functions count for the layers (an arrow up the layers is one wherever it
is written). No cycle is allowed among the imports a module runs when it is imported.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

from support import ROOT

LAYERS: list[set[str]] = [
    {"_version", "errors", "formatting"},
    {"devices"},
    {"dynamics"},
    {"railway"},
    {"config"},
    {"io"},
    {"model"},
    {"optimisation"},
    {"report", "api"},
    {"lmopt"},
    {"examples"},
    {"cli"},
]
"""The layers from the bottom; a package is a top-level name under ``lmopt`` (``lmopt`` is
the package root itself)."""

LAZY_CYCLES_LEFT: set[frozenset[str]] = set()
"""Loops that close only through imports inside functions, still to be broken (issue 25):
remove each one here when it is gone."""


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    mods = {}
    for f in sorted((ROOT / "lmopt").rglob("*.py")):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return mods


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def _import_nodes(body: list[ast.stmt], at_import: bool):
    """``(node, runs_at_import)`` for every import statement under ``body``."""
    for node in body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node, at_import
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            yield from _import_nodes(node.body, False)
        elif isinstance(node, ast.If) and _is_type_checking(node):
            yield from _import_nodes(node.body, False)
            yield from _import_nodes(node.orelse, at_import)
        else:  # class bodies, try, if, with, loops: run when the module runs
            for field in ("body", "orelse", "finalbody", "handlers"):
                yield from _import_nodes(getattr(node, field, []) or [], at_import)


def _edges() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """The lmopt modules each module imports: ``(when imported, anywhere)``."""
    mods = _modules()
    at_import: dict[str, set[str]] = {m: set() for m in mods}
    anywhere: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        pkg = m if f.name == "__init__.py" else m.rpartition(".")[0]
        for node, now in _import_nodes(ast.parse(f.read_text()).body, True):
            targets = set()
            if isinstance(node, ast.Import):
                targets = {a.name for a in node.names if a.name in mods}
            else:
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                for a in node.names:
                    t = f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                    if t in mods:
                        targets.add(t)
            targets.discard(m)
            anywhere[m] |= targets
            if now:
                at_import[m] |= targets
    return at_import, anywhere


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(edges)))
    try:
        for v in sorted(edges):
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


def _path(edges: dict[str, set[str]], comp: list[str]) -> str:
    """One loop through the first module of ``comp``, for the message."""
    start, members = comp[0], set(comp)
    prev: dict[str, str] = {}
    todo = [start]
    while todo:
        v = todo.pop(0)
        for w in sorted(edges[v] & members):
            if w == start:
                loop = [v]
                while loop[-1] != start:
                    loop.append(prev[loop[-1]])
                return " -> ".join([start, *reversed(loop[:-1]), start])
            if w not in prev:
                prev[w] = v
                todo.append(w)
    return ", ".join(comp)


def _layer(module: str) -> int:
    parts = module.split(".")
    pkg = parts[1] if len(parts) > 1 else "lmopt"
    return next(i for i, layer in enumerate(LAYERS) if pkg in layer)


def test_every_package_has_a_layer():
    pkgs = {m.split(".")[1] if "." in m else "lmopt" for m in _modules()}
    placed = set().union(*LAYERS)
    assert pkgs == placed, f"without a layer: {pkgs - placed}; gone: {placed - pkgs}"


def test_imports_run_down_the_layers():
    _, anywhere = _edges()
    bad = []
    for m, targets in sorted(anywhere.items()):
        pkg = m.split(".")[1] if "." in m else "lmopt"
        for t in sorted(targets):
            tpkg = t.split(".")[1] if "." in t else "lmopt"
            if tpkg != pkg and _layer(t) >= _layer(m):
                bad.append(f"{m} imports {t}")
    assert not bad, "imports up or across the layers:\n" + "\n".join(bad)


def test_no_module_level_import_cycle():
    at_import, _ = _edges()
    loops = [_path(at_import, c) for c in _cycles(at_import)]
    assert not loops, "module-level import cycles:\n" + "\n".join(loops)


def test_no_import_cycle_through_functions_beyond_the_listed_ones():
    _, anywhere = _edges()
    found = {frozenset(c): _path(anywhere, c) for c in _cycles(anywhere)}
    new = [loop for comp, loop in found.items() if comp not in LAZY_CYCLES_LEFT]
    gone = [sorted(c) for c in LAZY_CYCLES_LEFT if c not in found]
    assert not new, "import cycles (through imports inside functions):\n" + "\n".join(new)
    assert not gone, f"no longer a cycle, remove from LAZY_CYCLES_LEFT: {gone}"


def test_the_cycle_check_finds_a_loop():
    """The checks above see a loop, a lazy import and a layer crossing when there is one."""
    g = {
        "lmopt.a.x": {"lmopt.a.y"},
        "lmopt.a.y": {"lmopt.a.z"},
        "lmopt.a.z": {"lmopt.a.x"},
        "lmopt.b": set(),
    }
    assert _cycles(g) == [["lmopt.a.x", "lmopt.a.y", "lmopt.a.z"]]
    assert (
        _path(g, ["lmopt.a.x", "lmopt.a.y", "lmopt.a.z"])
        == "lmopt.a.x -> lmopt.a.y -> lmopt.a.z -> lmopt.a.x"
    )
    g["lmopt.a.z"] = set()
    assert _cycles(g) == []
    body = ast.parse(
        "import lmopt.io\nif TYPE_CHECKING:\n    import lmopt.cli\ndef f():\n    import lmopt.api\n"
        "try:\n    import lmopt.model\nexcept ImportError:\n    pass\n"
    ).body
    seen = [(n.names[0].name, now) for n, now in _import_nodes(body, True)]
    assert seen == [
        ("lmopt.io", True),
        ("lmopt.cli", False),
        ("lmopt.api", False),
        ("lmopt.model", True),
    ]
    assert _layer("lmopt.cli.main") > _layer("lmopt.dynamics.location") > _layer("lmopt.errors")
