"""Size limits of the navigation agent's code, so that they stay true: in
services/nav_agent/nav_agent no class over 250 lines, no function over 60, no module over 450.

A definition's lines run from its first decorator to its last line, docstring, comments and
blank lines included: what a reader scrolls through.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "services" / "nav_agent" / "nav_agent"
MAX_CLASS_LINES = 250
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 450


def _lines(node: ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
    assert node.end_lineno is not None
    return node.end_lineno - first + 1


def oversized(text: str, name: str) -> list[str]:
    """What in this module's source breaks a limit, one line per breach."""
    out = []
    lines = len(text.splitlines())
    if lines > MAX_MODULE_LINES:
        out.append(f"{name}: module of {lines} lines (limit {MAX_MODULE_LINES})")
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ClassDef):
            kind, limit = "class", MAX_CLASS_LINES
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            kind, limit = "function", MAX_FUNCTION_LINES
        else:
            continue
        if _lines(node) > limit:
            out.append(f"{name}:{node.lineno}: {kind} {node.name} of {_lines(node)} lines "
                       f"(limit {limit})")  # fmt: skip
    return out


def test_nav_agent_code_stays_within_the_size_limits() -> None:
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 40, f"expected the nav_agent sources under {PACKAGE}"
    problems = [p for f in files for p in oversized(f.read_text(), str(f.relative_to(PACKAGE)))]
    assert not problems, "\n".join(problems)


def test_the_check_reports_each_kind_of_breach() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    long_function = f"@staticmethod\ndef f():\n{body}\n"  # decorator + def + 60 = 62 lines
    assert oversized(long_function, "m.py") == [
        f"m.py:2: function f of {MAX_FUNCTION_LINES + 2} lines (limit {MAX_FUNCTION_LINES})"
    ]
    methods = "\n".join(f"    def m{i}(self):\n        return {i}\n" for i in range(90))
    (message,) = oversized(f"class C:\n{methods}", "c.py")
    assert message.startswith("c.py:1: class C of ") and f"(limit {MAX_CLASS_LINES})" in message
    module = "\n".join(f"v{i} = {i}" for i in range(MAX_MODULE_LINES + 1))
    assert oversized(module, "big.py") == [
        f"big.py: module of {MAX_MODULE_LINES + 1} lines (limit {MAX_MODULE_LINES})"
    ]
    assert oversized("def small():\n    return 1\n", "ok.py") == []
