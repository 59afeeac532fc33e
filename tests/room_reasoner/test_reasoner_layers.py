"""The service's layers import downwards only (docs/ARCHITECTURE.md): domain uses none of
runtime, http, launch; runtime none of http, launch; http not launch."""

from __future__ import annotations

import ast

import pytest
from reasoner_paths import REPO

PACKAGE = REPO / "services" / "room_reasoner" / "room_reasoner"
# What each layer must not import.
FORBIDDEN = {
    "domain": ("room_reasoner.runtime", "room_reasoner.http", "room_reasoner.launch"),
    "runtime": ("room_reasoner.http", "room_reasoner.launch"),
    "http": ("room_reasoner.launch",),
}


def imported_modules(source: str) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_go_downwards(layer: str) -> None:
    modules = sorted((PACKAGE / layer).rglob("*.py"))
    assert modules, f"no modules in {PACKAGE / layer}"
    bad = [
        f"{path.relative_to(PACKAGE)} imports {name}"
        for path in modules
        for name in sorted(imported_modules(path.read_text()))
        if name.startswith(FORBIDDEN[layer])
    ]
    assert bad == []


def test_the_checker_sees_imports() -> None:
    found = imported_modules("import a.b\nfrom room_reasoner.http import create_app\n")
    assert {"a.b", "room_reasoner.http", "room_reasoner.http.create_app"} <= found
