"""Choose `RoomSegmentationConfig.unknown_margin_m` on the tuning houses' episodes.

    .venv/bin/python docs/results/2026-12-22-partial-map-rooms/sweep_margin.py [EPISODES]

`nearest` episodes of the tuning sets (procthor-dev train, procthor-large train; EPISODES per
set, default 30, one per house, bench/room_seg_episodes.py), their maps at 25 / 50 / 100 % of
the steps segmented by `segment_explored_rooms` with each margin (room_max_area_m2 and the
downsampling factor beside it) and matched with the true rooms. Pooled over the three
snapshots: mean best IoU, precision, recall and F1 per set. Writes margin_sweep.json next to
this script. Rule: among the settings whose cost keeps `hro-rooms` within 1.3x the wall time of
`nearest` (downsample 2, or the map's 5 cm cells without margin: the 5 cm segmentation with a
margin measured 1.46x), the highest mean F1 over the two sets; room_max_area_m2 kept (5)
unless another beats it on both.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(REPO / "bench"))

import room_seg_episodes as eps  # noqa: E402
from eval_room_segmentation import CELL_M, SET_FILES, TUNING, pooled  # noqa: E402

from nav_agent.config import RoomSegmentationConfig  # noqa: E402
from nav_agent.eval.room_truth import RoomMatch, room_grid  # noqa: E402
from nav_agent.sim import load_houses  # noqa: E402

VARIANTS = (  # (unknown_margin_m, room_max_area_m2, downsample)
    (0.0, 5.0, 1), (0.25, 5.0, 1), (0.5, 5.0, 1), (1.0, 5.0, 1), (1.5, 5.0, 1), (2.0, 5.0, 1),
    (1.0, 4.0, 1), (1.0, 6.0, 1), (1.0, 8.0, 1), (1.5, 4.0, 1), (1.5, 6.0, 1), (1.5, 8.0, 1),
    (2.0, 6.0, 1), (2.0, 8.0, 1),
    (0.0, 5.0, 2), (1.0, 5.0, 2), (1.5, 5.0, 2), (2.0, 5.0, 2), (1.5, 4.0, 2), (1.5, 6.0, 2),
    (1.5, 8.0, 2),
)  # fmt: skip


def main(argv: list[str]) -> int:
    count = int(argv[0]) if argv else 30
    data = REPO / ".." / "shared" / "data"
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name in TUNING:
        found: dict[tuple[float, float, int], list[RoomMatch]] = {v: [] for v in VARIANTS}
        for scene, episode in eps.pick_episodes(load_houses(data / SET_FILES[name]), count, 0):
            snaps = eps.run_snapshots(scene, episode)
            grid = room_grid(scene)
            for frac in eps.FRACTIONS:
                snap = snaps[max(0, round(frac * len(snaps)) - 1)]
                for margin, max_area, factor in VARIANTS:
                    config = dataclasses.replace(
                        RoomSegmentationConfig(),
                        unknown_margin_m=margin,
                        room_max_area_m2=max_area,
                        downsample=factor,
                    )
                    match = eps.snapshot_match(snap, grid, scene, episode, config, CELL_M)[0]
                    found[(margin, max_area, factor)].append(match)
            scene.drop_caches()
        out[name] = {f"{m}:{a}:{f}": pooled(ms) for (m, a, f), ms in found.items()}
        for key, row in out[name].items():
            print(
                f"{name} margin:max_area:downsample {key}: IoU {row['mean_iou']:.3f} "
                f"P {row['precision']:.3f} R {row['recall']:.3f} F1 {row['f1']:.3f}",
                flush=True,
            )
    (HERE / "margin_sweep.json").write_text(
        json.dumps({"episodes_per_set": count, "sets": out}, indent=1) + "\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
