"""Print the surviving mutants of a cosmic-ray session, one line each.

.venv/bin/python bench/mutation/survivors.py SESSION.sqlite MODULE.py
"""

from __future__ import annotations

import sqlite3
import sys
from pathlib import Path

QUERY = (
    "select m.start_pos_row, m.operator_name from work_results r join mutation_specs m "
    "on m.job_id = r.job_id where r.test_outcome = 'SURVIVED' order by 1, 2"
)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    db, module = argv
    source = Path(module).read_text().splitlines()
    with sqlite3.connect(db) as conn:
        rows = conn.execute(QUERY).fetchall()
        killed = conn.execute(
            "select count(*) from work_results where test_outcome = 'KILLED'"
        ).fetchone()[0]
    total = killed + len(rows)
    print(f"{db}: killed {killed}, survived {len(rows)}, score {killed / max(total, 1):.3f}")
    for row, operator in rows:
        print(f"  {row}: {operator.replace('core/', '')}: {source[row - 1].strip()[:90]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
