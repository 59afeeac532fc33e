"""How many objects of each category lie wholly inside another object's box.

    python scripts/hidden_objects.py NAME,NAME,... HOUSE_FILE [HOUSE_FILE ...]

The simulator draws every object as its bounding box, so an object inside another box (a book
inside a shelf's box, a remote inside a sofa's) can never be seen by the camera: no policy can
find that instance. A diagnostic for the open-vocabulary evaluation (docs/EVALUATION.md).
"""

from __future__ import annotations

import math
import sys
from collections import Counter

from nav_agent.categories import load_categories
from nav_agent.sim.assets import load_asset_table
from nav_agent.sim.procthor import BoxSpec, LoadReport, _parse_objects, read_house_file

TOLERANCE_M = 0.02  # an edge up to 2 cm outside the other box still counts as inside


def inside(a: BoxSpec, b: BoxSpec, tol: float = TOLERANCE_M) -> bool:
    """a within b: a's centre in b's yawed frame, a's larger horizontal half-extent (a's own
    yaw ignored, so a conservative test) and a's vertical extent all inside b."""
    dx, dz = a.center[0] - b.center[0], a.center[2] - b.center[2]
    c, s = math.cos(-b.yaw), math.sin(-b.yaw)
    lx, lz = c * dx - s * dz, s * dx + c * dz
    half = max(a.size[0], a.size[2]) / 2
    low_a, high_a = a.center[1] - a.size[1] / 2, a.center[1] + a.size[1] / 2
    low_b, high_b = b.center[1] - b.size[1] / 2, b.center[1] + b.size[1] / 2
    return (
        abs(lx) + half <= b.size[0] / 2 + tol
        and abs(lz) + half <= b.size[2] / 2 + tol
        and low_a >= low_b - tol
        and high_a <= high_b + tol
    )


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    table, assets = load_categories(), load_asset_table()
    names = [table.canonical(n) for n in argv[0].split(",")]
    total: Counter[str] = Counter()
    hidden: Counter[str] = Counter()
    for path in argv[1:]:
        for _, house in read_house_file(path):
            boxes = _parse_objects(house, path, assets, LoadReport())
            for a in boxes:
                name = table.name_of(a.category) if a.category else ""
                if name in names:
                    total[name] += 1
                    hidden[name] += any(b is not a and inside(a, b) for b in boxes)
    for name in names:
        print(f"{name}: {hidden[name]} of {total[name]} instances inside another object's box")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
