"""Convert the ProcTHOR asset database into the compact size table shipped with HRO.

    python -m nav_agent.sim.convert_assets ASSET_DATABASE.json OUT.json

The database maps objectType -> list of assets with ``assetId`` and ``boundingBox`` (metres).
The table keeps, per assetId, its objectType and box size, and per objectType the median size
(the fallback for houses whose assets are not in the database).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .errors import SceneError

SIZE_DECIMALS = 3  # millimetre precision is plenty for boxes


def convert_asset_database(raw: object, source: str | Path) -> dict[str, object]:
    if not isinstance(raw, dict):
        raise SceneError(source, "asset database must be a JSON object objectType -> assets")
    assets: dict[str, list[object]] = {}
    type_sizes: dict[str, list[float]] = {}
    for object_type, entries in sorted(raw.items()):
        if not isinstance(entries, list):
            raise SceneError(source, f"objectType {object_type!r}: expected a list of assets")
        sizes = []
        for entry in entries:
            try:
                asset_id = str(entry["assetId"])
                box = entry["boundingBox"]
                size = [round(float(box[k]), SIZE_DECIMALS) for k in ("x", "y", "z")]
            except (KeyError, TypeError, ValueError) as exc:
                raise SceneError(
                    source, f"objectType {object_type!r}: asset without assetId/boundingBox ({exc})"
                ) from exc
            assets[asset_id] = [object_type, *size]
            sizes.append(size)
        if sizes:
            median = np.median(np.asarray(sizes), axis=0)
            type_sizes[object_type] = [round(float(v), SIZE_DECIMALS) for v in median]
    return {
        "_comment": "Made by nav_agent.sim.convert_assets from the ProcTHOR asset database "
        "(allenai/procthor, Apache-2.0). assets: assetId -> [objectType, x, y, z] metres; "
        "type_sizes: objectType -> median [x, y, z].",
        "assets": assets,
        "type_sizes": type_sizes,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("database", type=Path)
    parser.add_argument("out", type=Path)
    args = parser.parse_args(argv)
    try:
        raw = json.loads(args.database.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        print(f"error: {args.database}: cannot read asset database: {exc}", file=sys.stderr)
        return 2
    try:
        table = convert_asset_database(raw, args.database)
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.write_text(json.dumps(table, separators=(",", ":"), sort_keys=True))
    n_assets, n_types = (len(table[k]) for k in ("assets", "type_sizes"))  # type: ignore[arg-type]
    print(f"{args.out}: {n_assets} assets, {n_types} object types")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
