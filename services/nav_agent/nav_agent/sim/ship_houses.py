"""Copy ProcTHOR houses into the repository in a compact form (the shipped examples).

    python -m nav_agent.sim.ship_houses OUT_DIR HOUSE_FILE...

Each house is validated by the loader, stripped to the fields the simulator reads (rooms,
walls, doors, windows, objects with their children) and written minified as
``OUT_DIR/{name}.json``; ``OUT_DIR/SOURCES.md`` records where each one came from.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import SceneError
from .procthor import read_house_file, scene_from_house

ROOM_KEYS = ("id", "roomType", "floorPolygon")
WALL_KEYS = ("id", "roomId", "polygon")
HOLE_KEYS = ("id", "assetId", "wall0", "wall1", "holePolygon", "room0", "room1")
OBJECT_KEYS = ("id", "assetId", "objectType", "position", "rotation")
COORD_DECIMALS = 4  # 0.1 mm


def _round(value: object) -> object:
    if isinstance(value, float):
        return round(value, COORD_DECIMALS)
    if isinstance(value, dict):
        return {k: _round(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_round(v) for v in value]
    return value


def _object(obj: dict) -> dict:
    out = {k: obj[k] for k in OBJECT_KEYS if k in obj}
    if obj.get("children"):
        out["children"] = [_object(c) for c in obj["children"]]
    return out


def compact_house(house: dict) -> dict:
    return _round(
        {
            "rooms": [{k: r[k] for k in ROOM_KEYS if k in r} for r in house["rooms"]],
            "walls": [{k: w[k] for k in WALL_KEYS if k in w} for w in house.get("walls", [])],
            "doors": [{k: d[k] for k in HOLE_KEYS if k in d} for d in house.get("doors", [])],
            "windows": [{k: d[k] for k in HOLE_KEYS if k in d} for d in house.get("windows", [])],
            "objects": [_object(o) for o in house.get("objects", [])],
        }
    )  # type: ignore[return-value]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("houses", type=Path, nargs="+")
    parser.add_argument("--origin", default="ProcTHOR house (Apache-2.0)", help="origin note")
    args = parser.parse_args(argv)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    lines = [
        "# Example houses shipped with HRO",
        "",
        "Converted by `python -m nav_agent.sim.ship_houses` (fields the simulator reads, "
        f"coordinates rounded to {COORD_DECIMALS} decimals).",
        "",
        "| file | source | origin |",
        "|---|---|---|",
    ]
    try:
        for path in args.houses:
            for name, house in read_house_file(path):
                scene = scene_from_house(house, name, path)
                scene.build()
                out = args.out_dir / f"{name}.json"
                out.write_text(json.dumps(compact_house(house), separators=(",", ":")))
                lines.append(f"| {out.name} | {path.name} | {args.origin} |")
                print(f"{out}: {out.stat().st_size} bytes, goals {scene.goals_present()}")
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    (args.out_dir / "SOURCES.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
