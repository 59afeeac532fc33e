"""Are today's `nearest` episodes the record's? Compares OUT/SET/nearest_first20 with the first
episodes of REC/SET/runs/nearest, field by field (all but the wall time).

    .venv/bin/python docs/results/2026-12-22-rooms-policy/same_records.py OUT REC
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

FIELDS = ("success", "spl", "steps", "path_length", "failure", "collisions", "stop_reason", "dts")


def rows(path: Path) -> dict[tuple[str, str], dict[str, object]]:
    out = {}
    for line in path.read_text().splitlines():
        rec = json.loads(line)
        out[(rec["scene"], rec["episode_id"])] = {f: rec.get(f) for f in FIELDS}
    return out


def main(out: Path, rec: Path) -> int:
    report, same_all = {}, True
    for name in ("dev", "apache", "gibson"):
        new_file = out / name / "nearest_first20" / "episodes.jsonl"
        if not new_file.exists():
            continue
        new, old = rows(new_file), rows(rec / name / "runs" / "nearest" / "episodes.jsonl")
        differ = [list(k) for k, v in new.items() if old.get(k) != v]
        report[name] = {"episodes": len(new), "differ": differ}
        same_all &= not differ and all(k in old for k in new)
    report["identical"] = same_all
    (out / "nearest_check.json").write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))
    return 0 if same_all else 1


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
