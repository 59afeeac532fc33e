"""Size limits of the repository's code (services/nav_agent, services/room_reasoner, bench/ and
scripts/), so that no module, class or function grows into one a newcomer cannot read at once:
no module over 450 lines, no class over 250, no function over 60.

A definition's lines run from its first decorator (or its ``def``/``class`` line) to its last
line, docstring, comments and blank lines included: what a reader scrolls through.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from repo_sources import REPO, repo_modules

MAX_MODULE_LINES = 450
MAX_CLASS_LINES = 250
MAX_FUNCTION_LINES = 60
# Each checked tree and the fewest modules it must yield (so that a moved folder fails here).
TREES = {
    "services/nav_agent/nav_agent": 40,
    "services/room_reasoner/room_reasoner": 10,
    "bench": 20,
    "scripts": 5,
}


def definition_lines(node: ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
    assert node.end_lineno is not None
    return node.end_lineno - first + 1


def oversized(text: str, name: str) -> list[str]:
    """What in this module's source breaks a limit, one line per breach."""
    out = []
    lines = len(text.splitlines())
    if lines > MAX_MODULE_LINES:
        out.append(f"{name}: module of {lines} lines (limit {MAX_MODULE_LINES})")
    for node in ast.walk(ast.parse(text, name)):
        if isinstance(node, ast.ClassDef):
            kind, limit = "class", MAX_CLASS_LINES
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            kind, limit = "function", MAX_FUNCTION_LINES
        else:
            continue
        if definition_lines(node) > limit:
            out.append(f"{name}:{node.lineno}: {kind} {node.name} of {definition_lines(node)} "
                       f"lines (limit {limit})")  # fmt: skip
    return out


def tree_files(tree: str) -> list[Path]:
    root = REPO / tree
    return sorted(p for p in repo_modules().values() if p.is_relative_to(root))


@pytest.mark.parametrize("tree", list(TREES))
def test_code_stays_within_the_size_limits(tree: str) -> None:
    files = tree_files(tree)
    assert len(files) >= TREES[tree], f"expected at least {TREES[tree]} modules under {tree}"
    problems = [p for f in files for p in oversized(f.read_text(), str(f.relative_to(REPO)))]
    assert not problems, "\n".join(problems)


def test_the_check_reports_each_kind_of_breach() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    long_function = f"@staticmethod\ndef f():\n{body}\n"  # decorator + def + 60 = 62 lines
    assert oversized(long_function, "m.py") == [
        f"m.py:2: function f of {MAX_FUNCTION_LINES + 2} lines (limit {MAX_FUNCTION_LINES})"
    ]
    method_body = "\n".join(f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES - 1))
    method = f"class Big:\n    async def f(self):\n{method_body}\n"  # def + 59 = 60: at the limit
    assert oversized(method, "b.py") == []
    assert oversized(method + "        return 1\n", "b.py") == [
        f"b.py:2: function f of {MAX_FUNCTION_LINES + 1} lines (limit {MAX_FUNCTION_LINES})"
    ]
    methods = "\n".join(f"    def m{i}(self):\n        return {i}\n" for i in range(90))
    (message,) = oversized(f"class C:\n{methods}", "c.py")
    assert message.startswith("c.py:1: class C of ") and f"(limit {MAX_CLASS_LINES})" in message
    module = "\n".join(f"v{i} = {i}" for i in range(MAX_MODULE_LINES + 1))
    assert oversized(module, "big.py") == [
        f"big.py: module of {MAX_MODULE_LINES + 1} lines (limit {MAX_MODULE_LINES})"
    ]
    assert oversized("def small():\n    return 1\n", "ok.py") == []


def test_every_checked_tree_is_one_of_the_repository_modules() -> None:
    """The trees above cover every module the import-cycle test sees, and nothing else."""
    covered = {f for tree in TREES for f in tree_files(tree)}
    assert covered == set(repo_modules().values())
