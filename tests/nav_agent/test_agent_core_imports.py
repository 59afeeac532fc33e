"""The agent core never imports the simulator or the harness: the simulator's truth (room
polygons, goal instances) reaches the oracles only through the harness's clients."""

from __future__ import annotations

import ast
from pathlib import Path

import nav_agent

PACKAGE = Path(nav_agent.__file__).resolve().parent
OUTSIDE_THE_CORE = ("sim", "eval")  # the simulator and the harness may import the core
FORBIDDEN = tuple(f"nav_agent.{name}" for name in OUTSIDE_THE_CORE)


def imported_modules(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{alias.name}" for alias in node.names)
    return out


def forbidden_imports(root: Path) -> dict[str, list[str]]:
    bad: dict[str, list[str]] = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] in OUTSIDE_THE_CORE:
            continue
        hits = sorted(m for m in imported_modules(path) if m.startswith(FORBIDDEN))
        if hits:
            bad[str(rel)] = hits
    return bad


def test_the_agent_core_never_imports_the_simulator_or_the_harness():
    assert (PACKAGE / "room_beyond.py").exists() and (PACKAGE / "beyond_policy.py").exists()
    assert forbidden_imports(PACKAGE) == {}


def test_the_check_finds_a_forbidden_import(tmp_path):
    (tmp_path / "agent").mkdir()
    (tmp_path / "agent" / "bad.py").write_text("from nav_agent.sim import Scene\n")
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "fine.py").write_text("import nav_agent.sim.env\n")
    (tmp_path / "ok.py").write_text("from nav_agent.frontiers import Frontier\n")
    assert forbidden_imports(tmp_path) == {"agent/bad.py": ["nav_agent.sim", "nav_agent.sim.Scene"]}
