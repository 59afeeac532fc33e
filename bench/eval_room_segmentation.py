"""Rooms on the agent's map against the ProcTHOR room polygons.

    .venv/bin/python bench/eval_room_segmentation.py [--data ../shared/data] [--out DIR]
        [--episodes 12] [--no-sweep]

Segmentation: nav_agent.mapping.room_segmentation; truth and matching:
nav_agent.eval.room_truth (per true room the best region's IoU; precision and recall at
IoU >= 0.5; rooms count from `MIN_ROOM_M2` of evaluated free floor).

1. Fully explored maps: every house's swept free space (room_truth.swept_free_space, 5 cm
   cells, the agent's map resolution) segmented whole, as the agent segments its map
   (`segment_explored_rooms`, every cell explored).
2. Parameters: a grid over room_max_area_m2 x room_min_area_m2 x max_erosion_m on the tuning
   houses only (procthor-dev train + procthor-large), fully explored; the choice is the
   highest F1 of pooled precision and recall among the settings with tuning recall >= 0.8
   (the goal), else the highest F1. The script fails when the choice is not the config's
   default (the defaults must be what the tuning set chose). This grid chose them at the
   map's 5 cm, before the agent segmented on coarser cells (`rooms.downsample`) and counted
   unexplored floor as possibly free; `--no-sweep` reports the defaults as they are.
3. Along episodes (bench/room_seg_episodes.py): `nearest` episodes, the agent's own map at 25
   / 50 / 100 % of the steps.
4. A PNG of segmented maps beside the true rooms (held-out houses, fully explored, and the
   agent's map at the end of held-out episodes).

Pooled: recall = matched rooms / rooms, precision = matched regions / regions over a set's
houses (or episodes); IoU = mean best IoU over its rooms.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent))

import room_seg_episodes as eps

from nav_agent.config import RoomSegmentationConfig
from nav_agent.eval.room_truth import RoomMatch, match_rooms, room_grid, swept_free_space
from nav_agent.mapping.room_segmentation import segment_explored_rooms
from nav_agent.sim import Scene, load_houses

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-room-segmentation"
CELL_M = 0.05  # the agent's map resolution (MapConfig.cell_size_m) = the scene grid's
TUNING = eps.TUNING_SETS
HELD_OUT = tuple(name for name in eps.HOUSE_SETS if name not in TUNING)
SET_FILES = eps.HOUSE_SETS
EPISODE_SETS = ("procthor-dev/train", *HELD_OUT)
GRID = {
    "room_max_area_m2": (3.0, 4.0, 5.0, 6.0, 8.0, 12.0),
    "room_min_area_m2": (0.5, 1.0, 1.5, 2.0),
    "max_erosion_m": (0.6, 1.0),
}
GOAL_RECALL = 0.8
PNG_HOUSES = 3
PNG_EPISODES = 3


def pooled(matches: Iterable[RoomMatch]) -> dict[str, float]:
    ms = list(matches)
    rooms = sum(m.rooms for m in ms)
    regions = sum(m.regions for m in ms)
    ious = [v for m in ms for v in m.best_iou]
    rec = sum(m.matched_rooms for m in ms) / rooms if rooms else float("nan")
    prec = sum(m.matched_regions for m in ms) / regions if regions else float("nan")
    f1 = 2 * rec * prec / (rec + prec) if rec + prec > 0 else 0.0
    return {
        "cases": len(ms),
        "rooms": rooms,
        "regions": regions,
        "mean_iou": float(np.mean(ious)) if ious else float("nan"),
        "recall": rec,
        "precision": prec,
        "f1": f1,
    }


def min_room_cells() -> int:
    return round(eps.MIN_ROOM_M2 / (CELL_M * CELL_M))


FULL_PAD = 40  # cells of known non-free floor put around a fully explored map


def full_segmentation(free: np.ndarray, config: RoomSegmentationConfig) -> np.ndarray:
    """The agent's segmentation (`segment_explored_rooms`) of a fully explored map: every cell
    explored, and `FULL_PAD` explored non-free cells around it, so nothing may be free."""
    k = FULL_PAD
    padded = np.pad(free, k, constant_values=False)
    seg = segment_explored_rooms(padded, np.ones(padded.shape, dtype=bool), config, CELL_M)
    out: np.ndarray = seg.labels[k:-k, k:-k]
    return out


def full_match(free: np.ndarray, rooms: np.ndarray, config: RoomSegmentationConfig) -> RoomMatch:
    return match_rooms(full_segmentation(free, config), rooms, free, min_room_cells())


def truth_maps(scenes: Sequence[Scene]) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for scene in scenes:
        out.append((swept_free_space(scene), room_grid(scene)))
        scene.drop_caches()
    return out


def sweep(tuning: list[tuple[np.ndarray, np.ndarray]]) -> tuple[list[dict[str, Any]], dict]:
    """Every grid setting on the tuning maps, and the chosen one (module docstring)."""
    rows = []
    for values in itertools.product(*GRID.values()):
        params = dict(zip(GRID, values, strict=True))
        if params["room_max_area_m2"] < params["room_min_area_m2"]:
            continue
        config = dataclasses.replace(RoomSegmentationConfig(), **params)
        rows.append({**params, **pooled(full_match(f, r, config) for f, r in tuning)})
    ok = [r for r in rows if r["recall"] >= GOAL_RECALL] or rows
    best = max(ok, key=lambda r: (r["f1"], r["recall"]))
    return rows, {k: best[k] for k in GRID}


def palette(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    colours = rng.integers(70, 250, size=(max(n, 1) + 1, 3)).astype(np.uint8)
    colours[0] = (25, 25, 25)
    return colours


def pair_image(regions: np.ndarray, rooms: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Segmented regions (left) beside the true rooms on the same free cells (right)."""
    left = palette(int(regions.max()))[regions]
    right = palette(int(rooms.max()) + 40)[np.where(free, rooms + 40 * (rooms > 0), 0)]
    gap = np.full((regions.shape[0], 6, 3), 255, dtype=np.uint8)
    return np.concatenate([left, gap, right], axis=1)


def stack(images: list[np.ndarray]) -> np.ndarray:
    width = max(im.shape[1] for im in images)
    padded = [
        np.pad(im, ((0, 8), (0, width - im.shape[1]), (0, 0)), constant_values=255) for im in images
    ]
    return np.concatenate(padded, axis=0)


def episode_rows(
    sets: dict[str, list[Scene]], count: int, config: RoomSegmentationConfig, seed: int
) -> tuple[dict, list[np.ndarray]]:
    out: dict[str, dict[str, dict[str, float]]] = {}
    images: list[np.ndarray] = []
    for name in EPISODE_SETS:
        per_frac: dict[float, list[RoomMatch]] = {f: [] for f in eps.FRACTIONS}
        for scene, episode in eps.pick_episodes(sets[name], count, seed):
            snaps = eps.run_snapshots(scene, episode)
            grid = room_grid(scene)
            for frac in eps.FRACTIONS:
                if not snaps:
                    continue
                snap = snaps[max(0, round(frac * len(snaps)) - 1)]
                match, labels, truth = eps.snapshot_match(
                    snap, grid, scene, episode, config, CELL_M
                )
                per_frac[frac].append(match)
                if (
                    frac == 1.0
                    and name in HELD_OUT
                    and len(images) < PNG_EPISODES
                    and len(snaps) > 100
                ):
                    images.append(pair_image(labels, truth, snap.free))
            scene.drop_caches()
        out[name] = {f"{int(f * 100)}%": pooled(ms) for f, ms in per_frac.items()}
        print(f"episodes {name}: {out[name]['100%']}", flush=True)
    return out, images


def fmt(row: dict[str, float]) -> str:
    return (
        f"{row['cases']} | {row['rooms']} | {row['regions']} | {row['mean_iou']:.3f} | "
        f"{row['precision']:.3f} | {row['recall']:.3f}"
    )


def table(full: dict[str, dict], episodes: dict[str, dict], chosen: dict) -> str:
    lines = [
        f"Chosen on the tuning houses ({' + '.join(TUNING)}), fully explored: {chosen}",
        "",
        "Fully explored maps (cases = houses):",
        "",
        "| set | role | houses | rooms | regions | mean best IoU | precision | recall |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, row in full.items():
        role = "tuning" if name in TUNING else "held-out"
        lines.append(f"| {name} | {role} | {fmt(row)} |")
    lines += [
        "",
        "Along `nearest` episodes, the agent's own map (cases = episodes):",
        "",
        "| set | role | steps | episodes | rooms | regions | mean best IoU | precision | recall |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, per in episodes.items():
        role = "tuning" if name in TUNING else "held-out"
        for frac, row in per.items():
            lines.append(f"| {name} | {role} | {frac} | {fmt(row)} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--episodes", type=int, default=8, help="episodes per set")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-sweep", action="store_true", help="use the defaults, no grid")
    args = parser.parse_args(argv)
    missing = [str(args.data / f) for f in SET_FILES.values() if not (args.data / f).exists()]
    if missing:
        print(f"error: house data not found: {missing} (--data names the shared data folder)")
        return 1
    sets = {name: load_houses(args.data / f) for name, f in SET_FILES.items()}
    maps = {name: truth_maps(scenes) for name, scenes in sets.items()}
    defaults = RoomSegmentationConfig()
    rows: list[dict[str, Any]] = []
    chosen = {k: getattr(defaults, k) for k in GRID}
    if not args.no_sweep:
        rows, chosen = sweep([m for name in TUNING for m in maps[name]])
        current = {k: getattr(defaults, k) for k in GRID}
        if chosen != current:
            print(f"error: the tuning set chose {chosen}, the config's defaults are {current}")
            return 1
    full = {name: pooled(full_match(f, r, defaults) for f, r in maps[name]) for name in SET_FILES}
    for name, row in full.items():
        print(f"fully explored {name}: {row}", flush=True)
    episodes, ep_images = episode_rows(sets, args.episodes, defaults, args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    images = []
    for name in HELD_OUT:
        for free, rooms in maps[name][:1]:
            images.append(pair_image(full_segmentation(free, defaults), rooms, free))
    Image.fromarray(stack(images[:PNG_HOUSES] + ep_images)).save(args.out / "segmented.png")
    (args.out / "table.md").write_text(table(full, episodes, chosen))
    result = {
        "config": dataclasses.asdict(defaults),
        "chosen_on": list(TUNING),
        "chosen": chosen,
        "fully_explored": full,
        "episodes": episodes,
        "sweep": rows,
        "min_room_m2": eps.MIN_ROOM_M2,
        "episodes_per_set": args.episodes,
        "seed": args.seed,
    }
    (args.out / "results.json").write_text(json.dumps(result, indent=1) + "\n")
    print((args.out / "table.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
