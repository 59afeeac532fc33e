"""Keep a seeded random sample of a cosmic-ray session's pending mutants, marking the rest
skipped (for a module whose every mutant would take too long on a small machine).

    python bench/mutation/sample.py SESSION.sqlite N [SEED]
"""

from __future__ import annotations

import random
import sys

from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import WorkerOutcome, WorkResult


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    path, keep = argv[0], int(argv[1])
    seed = int(argv[2]) if len(argv) == 3 else 20261222
    with use_db(path, WorkDB.Mode.open) as db:
        pending = sorted(item.job_id for item in db.pending_work_items)
        kept = set(random.Random(seed).sample(pending, min(keep, len(pending))))
        for job_id in pending:
            if job_id not in kept:
                result = WorkResult(output="not sampled", worker_outcome=WorkerOutcome.SKIPPED)
                db.set_result(job_id, result)
    print(f"{path}: kept {len(kept)} of {len(pending)} pending mutants (seed {seed})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
