"""Print a Markdown table of SR / SPL / DTS from hro-eval output folders.

    python scripts/summaries_table.py LABEL=DIR [LABEL=DIR ...]

Each DIR is an ``hro-eval --out`` folder (its ``summary.json`` is read); LABEL names the row.
Used for the scoring-mode ablation table of docs/results/HISTORY.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def row(label: str, folder: Path) -> str:
    path = folder / "summary.json"
    try:
        s = json.loads(path.read_text())
        return (
            f"| {label} | {s['policy']} | {s['model']} | {s['episodes']} | "
            f"{100 * s['sr']:.1f} | {100 * s['spl']:.1f} | {s['dts']:.2f} |"
        )
    except (OSError, ValueError, KeyError) as exc:
        raise SystemExit(f"error: {path}: {exc}") from exc


def main(argv: list[str]) -> int:
    if not argv or any("=" not in arg for arg in argv):
        print(__doc__, file=sys.stderr)
        return 2
    print("| run | policy | LM | episodes | SR (%) | SPL (%) | DTS (m) |")
    print("|---|---|---|---:|---:|---:|---:|")
    for arg in argv:
        label, _, folder = arg.partition("=")
        print(row(label, Path(folder)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
