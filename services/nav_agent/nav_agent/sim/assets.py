"""The shipped ProcTHOR asset size table (made by ``convert_assets``)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

from .errors import SceneError

ASSET_TABLE_RESOURCE = "data/asset_sizes.json"


@dataclass(frozen=True)
class AssetTable:
    assets: dict[str, tuple[str, tuple[float, float, float]]]
    type_sizes: dict[str, tuple[float, float, float]]

    def lookup(self, asset_id: str | None) -> tuple[str, tuple[float, float, float]] | None:
        """(objectType, size) of a known asset, else None."""
        if asset_id is None:
            return None
        return self.assets.get(asset_id)


def parse_asset_table(raw: object, source: str | Path) -> AssetTable:
    try:
        assets = {
            str(k): (str(v[0]), (float(v[1]), float(v[2]), float(v[3])))
            for k, v in raw["assets"].items()  # type: ignore[index]
        }
        types = {
            str(k): (float(v[0]), float(v[1]), float(v[2]))
            for k, v in raw["type_sizes"].items()  # type: ignore[index]
        }
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise SceneError(source, f"malformed asset size table ({exc!r})") from exc
    return AssetTable(assets, types)


def load_asset_table_file(path: str | Path) -> AssetTable:
    try:
        raw = json.loads(Path(path).read_text())
    except FileNotFoundError as exc:
        raise SceneError(path, "asset size table not found") from exc
    except (OSError, json.JSONDecodeError) as exc:
        raise SceneError(path, f"cannot read asset size table: {exc}") from exc
    return parse_asset_table(raw, path)


@lru_cache(maxsize=1)
def load_asset_table() -> AssetTable:
    """The table packaged in nav_agent/data (cached)."""
    resource = resources.files("nav_agent").joinpath(ASSET_TABLE_RESOURCE)
    return load_asset_table_file(str(resource))
