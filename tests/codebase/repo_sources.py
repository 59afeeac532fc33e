"""The repository's own Python code, as the code-quality tests see it: the two service
packages, bench/ and scripts/, each file with the module name it is imported under.

The packages are imported by their dotted names (``nav_agent.eval.cli``); the bench and script
files are not a package, each puts its own folder (scripts/load_test.py: bench/) on sys.path and
imports the others by file name (``import room_sets``), so their module name is the file's stem.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# The folders that go on sys.path for each package, then the folders of plain scripts.
PACKAGE_PARENTS = (REPO / "services" / "nav_agent", REPO / "services" / "room_reasoner")
PACKAGES = ("nav_agent", "room_reasoner")
SCRIPT_FOLDERS = (REPO / "bench", REPO / "scripts")


def package_modules(parent: Path, package: str) -> dict[str, Path]:
    """{dotted module name: file} of the package `package` inside the folder `parent`."""
    out = {}
    for path in sorted((parent / package).rglob("*.py")):
        parts = list(path.relative_to(parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def script_modules(folder: Path) -> dict[str, Path]:
    """{file stem: file} of the scripts under `folder` (its subfolders included)."""
    return {path.stem: path for path in sorted(folder.rglob("*.py"))}


def repo_modules() -> dict[str, Path]:
    """Every module of the repository's own code; a file name used twice among the scripts
    (two modules behind one ``import`` name) is an error."""
    out: dict[str, Path] = {}
    for parent, package in zip(PACKAGE_PARENTS, PACKAGES, strict=True):
        out.update(package_modules(parent, package))
    for folder in SCRIPT_FOLDERS:
        for name, path in script_modules(folder).items():
            if name in out:
                raise ValueError(f"two modules named {name!r}: {out[name]} and {path}")
            out[name] = path
    return out
