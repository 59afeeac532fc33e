"""Shared helpers for the simulator tests: synthetic houses and the ../shared data path."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from nav_agent.sim.assets import load_asset_table

# ../shared/data beside the checkout; HRO_SHARED_DATA points elsewhere (e.g. from a worktree)
SHARED = Path(
    os.environ.get("HRO_SHARED_DATA")
    or Path(__file__).resolve().parents[3] / ".." / "shared" / "data"
)
WALL_HEIGHT = 2.5


def shared_path(*parts: str) -> Path:
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not present: {path}")
    return path


def first_asset(object_type: str) -> str:
    table = load_asset_table()
    return sorted(a for a, (t, _) in table.assets.items() if t == object_type)[0]


def box_room(x1: float, z1: float, objects: list[dict] | None = None) -> dict:
    """A one-room house covering [0, x1] x [0, z1] with four walls."""
    corners = [(0.0, 0.0), (0.0, z1), (x1, z1), (x1, 0.0)]
    walls = []
    for k in range(4):
        (ax, az), (bx, bz) = corners[k], corners[(k + 1) % 4]
        walls.append(
            {
                "id": f"wall|{k}",
                "roomId": "room|0",
                "polygon": [
                    {"x": ax, "y": 0.0, "z": az},
                    {"x": bx, "y": 0.0, "z": bz},
                    {"x": ax, "y": WALL_HEIGHT, "z": az},
                    {"x": bx, "y": WALL_HEIGHT, "z": bz},
                ],
            }
        )
    return {
        "rooms": [
            {
                "id": "room|0",
                "roomType": "LivingRoom",
                "floorPolygon": [{"x": x, "y": 0.0, "z": z} for x, z in corners],
            }
        ],
        "walls": walls,
        "doors": [],
        "windows": [],
        "objects": objects or [],
    }


def placed(asset_id: str, x: float, y: float, z: float, yaw: float = 0.0, **extra) -> dict:
    return {
        "id": f"{asset_id}|0",
        "assetId": asset_id,
        "position": {"x": x, "y": y, "z": z},
        "rotation": {"x": 0.0, "y": yaw, "z": 0.0},
        **extra,
    }
