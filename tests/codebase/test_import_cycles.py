"""No two modules of the repository's own code (the service packages, bench/, scripts/) import
each other, directly or through a cycle of imports.

Every import statement counts, wherever it stands: one inside a function or under
``if TYPE_CHECKING:`` still ties the two modules together. An import names the most specific
module of the repository it reaches (``from nav_agent.eval import compare`` the module
``nav_agent.eval.compare``, ``from nav_agent.sim import load_houses`` the package
``nav_agent.sim``); the parent packages an import runs first are not counted, so a package's
``__init__`` that re-exports its submodules makes no cycle with them. Imports of anything
outside the repository's code are left out.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from pathlib import Path

from repo_sources import PACKAGE_PARENTS, package_modules, repo_modules, script_modules


def _known(name: str, modules: Iterable[str]) -> str | None:
    """The longest prefix of the dotted `name` that is one of `modules`."""
    known = set(modules)
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        if ".".join(parts[:end]) in known:
            return ".".join(parts[:end])
    return None


def imported_modules(name: str, path: Path, modules: Mapping[str, Path]) -> set[str]:
    """The modules among `modules` that the module `name` (source at `path`) imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str | None] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(_known(alias.name, modules) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            for alias in node.names:
                found.add(_known(f"{source}.{alias.name}", modules) or _known(source, modules))
    return {m for m in found if m is not None and m != name}


def import_graph(modules: Mapping[str, Path]) -> dict[str, set[str]]:
    return {name: imported_modules(name, path, modules) for name, path in modules.items()}


def import_cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """Each group of modules that import one another (a strongly connected component of more
    than one module, Tarjan's algorithm without recursion), each group sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    group = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        group.append(member)
                        if member == node:
                            break
                    if len(group) > 1:
                        groups.append(sorted(group))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return sorted(groups)


def cycle_report(graph: Mapping[str, set[str]], group: list[str]) -> str:
    """One line per import inside the group: who imports whom."""
    members = set(group)
    return "\n".join(f"  {a} imports {b}" for a in group for b in sorted(graph[a] & members))


def test_the_repository_has_no_import_cycle() -> None:
    modules = repo_modules()
    graph = import_graph(modules)
    assert len(modules) > 100 and sum(map(len, graph.values())) > 300, "the imports were read"
    assert "nav_agent.eval.paired" in graph["nav_agent.eval.compare"]
    assert "room_sets" in graph["eval_real_rooms"], "bench scripts import each other by file name"
    groups = import_cycles(graph)
    assert not groups, "modules that import each other:\n" + "\n\n".join(
        cycle_report(graph, g) for g in groups
    )


def test_a_planted_cycle_is_found(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from pkg.a import A\n")  # re-export: not a cycle
    (pkg / "a.py").write_text("import os\nfrom pkg.sub import b\nA = 1\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from . import c\nfrom .. import d\n")
    (pkg / "sub" / "c.py").write_text("def f():\n    from pkg.a import A\n    return A\n")
    (pkg / "d.py").write_text("import pkg.sub\n")
    scripts = tmp_path / "scripts"
    scripts.mkdir()
    (scripts / "one.py").write_text("import two\n")
    (scripts / "two.py").write_text("from one import x\nimport numpy\n")
    (scripts / "three.py").write_text("import one\n")
    modules = {**package_modules(tmp_path, "pkg"), **script_modules(scripts)}
    graph = import_graph(modules)
    assert graph["pkg"] == {"pkg.a"}
    assert graph["pkg.a"] == {"pkg.sub.b"}
    assert graph["pkg.sub.b"] == {"pkg.sub.c", "pkg.d"}
    assert graph["pkg.sub.c"] == {"pkg.a"}
    assert graph["pkg.d"] == {"pkg.sub"}
    assert graph["two"] == {"one"}
    assert import_cycles(graph) == [["one", "two"], ["pkg.a", "pkg.sub.b", "pkg.sub.c"]]
    assert cycle_report(graph, ["one", "two"]) == "  one imports two\n  two imports one"
    (pkg / "sub" / "c.py").write_text("A = 2\n")
    (scripts / "two.py").write_text("import three\n")  # three imports one: still a cycle
    assert import_cycles(import_graph(modules)) == [["one", "three", "two"]]
    (scripts / "two.py").write_text("import numpy\n")
    assert import_cycles(import_graph(modules)) == []


def test_the_repository_modules_are_named_as_they_are_imported() -> None:
    modules = repo_modules()
    assert modules["nav_agent"] == PACKAGE_PARENTS[0] / "nav_agent" / "__init__.py"
    assert modules["room_reasoner.domain.equations"].parts[-3:] == (
        "room_reasoner",
        "domain",
        "equations.py",
    )
    assert (
        modules["run_all"].parent.name == "bench" and modules["load_test"].parent.name == "scripts"
    )
    assert modules["survivors"].parent.name == "mutation"
