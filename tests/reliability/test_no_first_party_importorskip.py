"""No first-party module behind `pytest.importorskip`: a broken import of room_reasoner or
nav_agent must fail the suite, not turn into a skip. Optional third-party packages (ray,
uvicorn) may still be skipped on."""

from __future__ import annotations

import ast
from pathlib import Path

FIRST_PARTY = ("room_reasoner", "nav_agent")
TESTS = Path(__file__).resolve().parents[1]  # tests/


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


def test_no_test_module_or_conftest_directly_in_tests() -> None:
    """pytest (rootdir-based `prepend` imports) puts the folder of a test module or conftest
    that is not in a package on sys.path. For tests/ itself that folder holds nav_agent/ and
    room_reasoner/ (the test folders), which then shadow the installed packages as namespace
    packages in every process started later (Ray workers failed with "No module named
    nav_agent.eval.executors"). Shared helpers live in tests/support (pytest `pythonpath`)."""
    stray = sorted(p.name for p in TESTS.glob("*.py"))
    assert stray == [], f"move {stray} into a subfolder of tests/ (see this test's docstring)"


def test_the_packages_are_the_installed_ones() -> None:
    import nav_agent
    import room_reasoner

    for module in (nav_agent, room_reasoner):
        assert module.__file__ is not None, f"{module.__name__} is a namespace package here"
        assert "services" in Path(module.__file__).parts, module.__file__
