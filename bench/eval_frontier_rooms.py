"""Same room or new room past each frontier (nav_agent.mapping.frontier_rooms) against the
ProcTHOR room polygons.

    .venv/bin/python bench/eval_frontier_rooms.py [--data ../shared/data] [--out DIR]
        [--episodes 8] [--tuning-episodes 16] [--every 25]

`nearest` episodes as in bench/room_seg_episodes.py; every `--every` steps (and at the end)
the agent's map is segmented with the default RoomSegmentationConfig, its frontiers extracted
as the agent does (nav_agent.frontiers, default FrontierConfig) and each frontier called.
Truth: the region's true room is the most frequent true room under its cells; the room
beyond is the most frequent true room of the points 1.0, 1.25, ..., 2.0 m past the frontier
point, along the direction from it to the mean of the unexplored cells within 1 m of it. A
frontier is "truly same-room" when the two agree; frontiers with no region, or with no true
room at either end, are counted apart (skipped).

The passage width is chosen on the tuning episodes (procthor-dev train + procthor-large,
`--tuning-episodes` each) by the balanced accuracy (mean of the two classes' recalls) over
PASSAGE_WIDTHS_M, and reported on the held-out sets; the script fails when the choice is not
frontier_rooms.PASSAGE_WIDTH_M. Per call it also reports the share of truly new rooms (how
often a narrow / wide call opens into a new room): the pooled tuning shares at the chosen
width, rounded to 0.01, are frontier_rooms.P_NEW_IF_NARROW / P_NEW_IF_WIDE when measured with
--tuning-episodes 58 (20 procthor-dev train houses, 58 procthor-large ones); --check-calibration
fails otherwise. The pooled tuning frontiers are a row of their own (POOLED).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import room_seg_episodes as eps

from nav_agent.config import FrontierConfig, RoomSegmentationConfig
from nav_agent.eval.room_truth import agent_cells_rooms, room_grid
from nav_agent.frontiers import Frontier, extract_frontiers
from nav_agent.mapping.frontier_rooms import (
    P_NEW_IF_NARROW,
    P_NEW_IF_WIDE,
    PASSAGE_WIDTH_M,
    frontier_rooms,
)
from nav_agent.mapping.room_graph import RoomGraph, build_room_graph
from nav_agent.mapping.room_segmentation import RoomSegmentation, segment_explored_rooms
from nav_agent.sim import Episode, Scene, load_houses

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-room-segmentation" / "frontier_rooms"
CELL_M = 0.05
SETS = eps.HOUSE_SETS
TUNING = eps.TUNING_SETS
PASSAGE_WIDTHS_M = (0.8, 1.0, 1.2, 1.5, 2.0, 2.5)
POOLED = "tuning sets pooled"
BEYOND_M = (1.0, 1.25, 1.5, 1.75, 2.0)
LOOK_M = 1.0  # unexplored cells this close to the frontier point give the outward direction


def majority(values: np.ndarray) -> int:
    values = values[values > 0]
    return int(np.bincount(values).argmax()) if values.size else 0


def beyond_points(
    snap: eps.Snapshot, point: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray] | None:
    """Start-frame (forward, left) metres of the points past a frontier point (window cell):
    along the direction to the mean of the unexplored cells within LOOK_M (outside the window
    is unexplored)."""
    k = round(LOOK_M / CELL_M)
    unknown = np.pad(~snap.explored, k, constant_values=True)
    r, c = point
    rows, cols = np.nonzero(unknown[r : r + 2 * k + 1, c : c + 2 * k + 1])
    if rows.size == 0:
        return None
    d = np.array([rows.mean() - k, cols.mean() - k])
    if np.linalg.norm(d) < 1e-6:
        return None
    d /= np.linalg.norm(d)
    dist = np.array(BEYOND_M) / CELL_M
    prow, pcol = r + d[0] * dist, c + d[1] * dist
    fwd = snap.fwd[0] + pcol * CELL_M
    left = snap.left[0] - prow * CELL_M
    return fwd, left


@dataclass(frozen=True)
class SnapshotFrontiers:
    """One snapshot segmented and its frontiers extracted as the agent does, with the true room
    (ProcTHOR polygon id, 0 outside) under every window cell."""

    seg: RoomSegmentation
    graph: RoomGraph
    frontiers: list[Frontier]
    cells: list[np.ndarray]  # each frontier's cells in map coordinates
    truth: np.ndarray


def snapshot_frontiers(
    snap: eps.Snapshot, grid: np.ndarray, scene: Scene, episode: Episode
) -> SnapshotFrontiers:
    assert snap.walls is not None
    seg = segment_explored_rooms(snap.free, snap.explored, RoomSegmentationConfig(), CELL_M)
    r0, _, c0, _ = snap.window
    seg = RoomSegmentation(seg.labels, seg.count, snap.window)
    channels = np.zeros((1, *snap.free.shape), dtype=np.uint8)
    graph = build_room_graph(seg, snap.explored, channels, ["none", "x"], CELL_M)
    fronts = extract_frontiers(snap.explored, snap.walls, FrontierConfig(), CELL_M)
    fwd = np.broadcast_to(snap.fwd[None, :], snap.free.shape).ravel()
    left = np.broadcast_to(snap.left[:, None], snap.free.shape).ravel()
    truth = agent_cells_rooms(grid, scene, episode, fwd, left).reshape(snap.free.shape)
    cells = [f.cells + np.array([r0, c0]) for f in fronts]
    return SnapshotFrontiers(seg, graph, fronts, cells, truth)


def frontier_truth(
    snap: eps.Snapshot,
    found: SnapshotFrontiers,
    front: Frontier,
    region: int,
    grid: np.ndarray,
    scene: Scene,
    episode: Episode,
) -> str:
    """ "same-room" / "new-room": the region's true room against the one past the frontier;
    "skip" without a region or without a true room at either end."""
    pts = beyond_points(snap, front.point)
    here = majority(found.truth[found.seg.labels == region]) if region else 0
    there = majority(agent_cells_rooms(grid, scene, episode, *pts)) if pts else 0
    if not (region and here and there):
        return "skip"
    return "same-room" if here == there else "new-room"


def snapshot_calls(
    snap: eps.Snapshot, grid: np.ndarray, scene: Scene, episode: Episode, widths: Sequence[float]
) -> list[tuple[str, list[str]]]:
    """(truth, [call at each width]) per frontier with a truth; "skip" truths for the rest."""
    assert snap.walls is not None
    found = snapshot_frontiers(snap, grid, scene, episode)
    per_width = [
        frontier_rooms(found.graph, snap.walls, found.cells, CELL_M, passage_width_m=w)
        for w in widths
    ]
    out = []
    for i, front in enumerate(found.frontiers):
        label = frontier_truth(snap, found, front, per_width[0][i].region, grid, scene, episode)
        out.append((label, [calls[i].opening for calls in per_width]))
    return out


def scores(rows: list[tuple[str, list[str]]], k: int) -> dict[str, Any]:
    kept = [(t, c[k]) for t, c in rows if t != "skip"]
    same = [c for t, c in kept if t == "same-room"]
    new = [c for t, c in kept if t == "new-room"]
    rec_same = sum(c == "same-room" for c in same) / len(same) if same else float("nan")
    rec_new = sum(c == "new-room" for c in new) / len(new) if new else float("nan")
    acc = sum(t == c for t, c in kept) / len(kept) if kept else float("nan")
    narrow = [t == "new-room" for t, c in kept if c == "new-room"]
    wide = [t == "new-room" for t, c in kept if c == "same-room"]
    return {
        "frontiers": len(rows),
        "skipped": len(rows) - len(kept),
        "truly_same": len(same),
        "truly_new": len(new),
        "accuracy": acc,
        "recall_same": rec_same,
        "recall_new": rec_new,
        "balanced_accuracy": (rec_same + rec_new) / 2,
        # how often each call is right: the calibrated call's q (frontier_rooms.P_NEW_IF_*)
        "p_new_if_narrow": sum(narrow) / len(narrow) if narrow else float("nan"),
        "p_new_if_wide": sum(wide) / len(wide) if wide else float("nan"),
    }


def write_outputs(args: argparse.Namespace, table: dict[str, Any], chosen: float) -> None:
    """table.md and results.json in --out; the table is printed too."""
    args.out.mkdir(parents=True, exist_ok=True)
    lines = [
        f"Passage width chosen on {' + '.join(TUNING)} (balanced accuracy): {chosen} m",
        "",
        "| set | role | passage width m | frontiers | skipped | truly same | truly new "
        "| accuracy | recall same | recall new | balanced | P(new) if narrow | P(new) if wide |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, per in table.items():
        role = "tuning" if name in TUNING or name == POOLED else "held-out"
        for w, s in per.items():
            mark = " (chosen)" if float(w) == chosen else ""
            counts = f"{s['frontiers']} | {s['skipped']} | {s['truly_same']} | {s['truly_new']}"
            rates = (
                f"{s['accuracy']:.3f} | {s['recall_same']:.3f} | {s['recall_new']:.3f} | "
                f"{s['balanced_accuracy']:.3f} | {s['p_new_if_narrow']:.3f} | "
                f"{s['p_new_if_wide']:.3f}"
            )
            lines.append(f"| {name} | {role} | {w}{mark} | {counts} | {rates} |")
    (args.out / "table.md").write_text("\n".join(lines) + "\n")
    (args.out / "results.json").write_text(
        json.dumps(
            {
                "chosen_passage_width_m": chosen,
                "sets": table,
                "episodes_per_set": args.episodes,
                "tuning_episodes_per_set": args.tuning_episodes,
                "every": args.every,
                "seed": args.seed,
            },
            indent=1,
        )
        + "\n"
    )
    print("\n".join(lines))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--episodes", type=int, default=8, help="episodes per held-out set")
    parser.add_argument("--tuning-episodes", type=int, default=16, help="per tuning set")
    parser.add_argument("--every", type=int, default=25, help="steps between snapshots")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--check-calibration",
        action="store_true",
        help="fail unless the tuning shares are frontier_rooms.P_NEW_IF_* (--tuning-episodes 58)",
    )
    args = parser.parse_args(argv)
    missing = [str(args.data / f) for f in SETS.values() if not (args.data / f).exists()]
    if missing:
        print(f"error: house data not found: {missing} (--data names the shared data folder)")
        return 1
    rows: dict[str, list[tuple[str, list[str]]]] = {}
    for name, file in SETS.items():
        rows[name] = []
        count = args.tuning_episodes if name in TUNING else args.episodes
        for scene, episode in eps.pick_episodes(load_houses(args.data / file), count, args.seed):
            grid = room_grid(scene)
            for snap in eps.run_snapshots(scene, episode, every=args.every, layers=True):
                rows[name].extend(snapshot_calls(snap, grid, scene, episode, PASSAGE_WIDTHS_M))
            scene.drop_caches()
        print(f"{name}: {len(rows[name])} frontiers", flush=True)
    tuned = [row for name in TUNING for row in rows[name]]
    tuning = [scores(tuned, k) for k in range(len(PASSAGE_WIDTHS_M))]
    best = max(range(len(PASSAGE_WIDTHS_M)), key=lambda k: tuning[k]["balanced_accuracy"])
    chosen = PASSAGE_WIDTHS_M[best]
    table = {
        name: {str(w): scores(r, k) for k, w in enumerate(PASSAGE_WIDTHS_M)}
        for name, r in rows.items()
    }
    table[POOLED] = {str(w): tuning[k] for k, w in enumerate(PASSAGE_WIDTHS_M)}
    write_outputs(args, table, chosen)
    if chosen != PASSAGE_WIDTH_M:
        print(f"error: the tuning set chose {chosen} m, PASSAGE_WIDTH_M is {PASSAGE_WIDTH_M}")
        return 1
    calibration = tuning[best]["p_new_if_narrow"], tuning[best]["p_new_if_wide"]
    print(f"tuning P(new room | narrow, wide call): {calibration[0]:.3f}, {calibration[1]:.3f}")
    bad = (round(calibration[0], 2), round(calibration[1], 2)) != (P_NEW_IF_NARROW, P_NEW_IF_WIDE)
    if args.check_calibration and bad:
        print(f"error: frontier_rooms has {P_NEW_IF_NARROW}, {P_NEW_IF_WIDE}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
