"""No first-party module behind `pytest.importorskip`: a broken import of room_reasoner or
nav_agent must fail the suite, not turn into a skip. Optional third-party packages (ray,
uvicorn) may still be skipped on."""

from __future__ import annotations

import ast
from pathlib import Path

FIRST_PARTY = ("room_reasoner", "nav_agent")
TESTS = Path(__file__).resolve().parent


def first_party_importorskips(source: str) -> list[str]:
    """'line: module' for each importorskip of a first-party module (or of a name that is not
    a string literal, which cannot be checked) in the Python source."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
        if name != "importorskip":
            continue
        arg = node.args[0] if node.args else None
        if not (isinstance(arg, ast.Constant) and isinstance(arg.value, str)):
            found.append(f"{node.lineno}: <not a string literal>")
        elif arg.value.split(".")[0] in FIRST_PARTY:
            found.append(f"{node.lineno}: {arg.value}")
    return found


def test_the_scanner_finds_first_party_importorskips() -> None:
    src = (
        "import pytest\nfrom pytest import importorskip\n"
        'a = pytest.importorskip("nav_agent.sim")\nb = importorskip("room_reasoner")\n'
        'c = pytest.importorskip("ray")\nd = pytest.importorskip(NAME)\n'
    )
    assert first_party_importorskips(src) == [
        "3: nav_agent.sim",
        "4: room_reasoner",
        "6: <not a string literal>",
    ]


def test_no_test_skips_on_a_first_party_import() -> None:
    offenders = {
        str(path.relative_to(TESTS)): hits
        for path in sorted(TESTS.rglob("*.py"))
        if path.resolve() != Path(__file__).resolve()
        and (hits := first_party_importorskips(path.read_text()))
    }
    assert offenders == {}, f"import first-party modules plainly: {offenders}"
