"""The package map of the README holds: imports flow one way, downwards."""

from __future__ import annotations

import ast
from pathlib import Path

from support import ROOT

# package -> the lmopt packages (and top-level modules) it may import
ALLOWED: dict[str, set[str]] = {
    "devices": {"devices", "errors", "formatting"},
    "dynamics": {"dynamics", "devices", "model.location", "errors", "formatting"},
    "railway": {"railway", "dynamics", "devices", "errors", "formatting"},
    "config": {"config", "dynamics", "devices", "railway", "errors", "formatting"},
    "io": {"io", "config", "devices", "dynamics", "railway", "errors", "formatting", "__version__"},
    "model": {"model", "io", "config", "dynamics", "devices", "railway", "errors"},
}


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lmopt"):
            parts = node.module.split(".")
            if len(parts) == 1:
                found |= {a.name for a in node.names}
            else:
                found.add(".".join(parts[1:3]) if parts[1] == "model" else parts[1])
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("lmopt."):
                    found.add(a.name.split(".")[1])
    return found


def test_numerics_and_lower_layers_import_only_downwards():
    bad = []
    for pkg, allowed in ALLOWED.items():
        for path in sorted((ROOT / "lmopt" / pkg).glob("*.py")):
            for imp in _imports(path):
                top = imp.split(".")[0]
                if imp not in allowed and top not in allowed:
                    bad.append(f"{path.relative_to(ROOT)} imports lmopt.{imp}")
    assert not bad, "\n".join(bad)


def test_no_package_imports_the_cli():
    bad = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "lmopt").rglob("*.py")
        if "cli" not in p.parts and "cli" in {i.split(".")[0] for i in _imports(p)}
    ]
    assert not bad
