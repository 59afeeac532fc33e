"""Size limits of the service's code, so no module, class or function grows into
one a newcomer cannot read at once."""

from __future__ import annotations

import ast
from pathlib import Path

from reasoner_paths import REPO

SERVICE = REPO / "services" / "room_reasoner"
# Most lines of one module, one class and one function (a function or a class counts from its
# `def`/`class` line to its last line, docstring and comments included).
MAX_MODULE_LINES = 450
MAX_CLASS_LINES = 250
MAX_FUNCTION_LINES = 60


def oversized(path: Path, root: Path = REPO) -> list[str]:
    """One line per limit the module at `path` exceeds (named relative to `root`)."""
    text = path.read_text()
    where = path.relative_to(root)
    found = []
    if len(text.splitlines()) > MAX_MODULE_LINES:
        found.append(f"{where}: {len(text.splitlines())} lines > {MAX_MODULE_LINES}")
    for node in ast.walk(ast.parse(text, str(path))):
        if isinstance(node, ast.ClassDef):
            limit = MAX_CLASS_LINES
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            limit = MAX_FUNCTION_LINES
        else:
            continue
        lines = (node.end_lineno or node.lineno) - node.lineno + 1
        if lines > limit:
            found.append(f"{where}:{node.lineno} {node.name}: {lines} lines > {limit}")
    return found


def test_service_code_stays_within_the_limits() -> None:
    modules = sorted(SERVICE.rglob("*.py"))
    assert len(modules) > 10, f"no service modules found under {SERVICE}"
    problems = [p for path in modules for p in oversized(path)]
    assert problems == [], "\n".join(problems)


def test_the_limits_are_measured(tmp_path) -> None:
    """The checker finds a function one line over the limit (so the test above can fail)."""
    body = "\n".join(f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    module = tmp_path / "big.py"
    module.write_text(f"class Big:\n    def f(self):\n{body}\n")
    assert oversized(module, tmp_path) == [
        f"big.py:2 f: {MAX_FUNCTION_LINES + 1} lines > {MAX_FUNCTION_LINES}"
    ]
    module.write_text("x = 1\n" * (MAX_MODULE_LINES + 1))
    assert oversized(module, tmp_path) == [
        f"big.py: {MAX_MODULE_LINES + 1} lines > {MAX_MODULE_LINES}"
    ]
