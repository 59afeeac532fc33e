"""Can the frontier's geometry predict the same-room / new-room truth better than the call's
base rate? A logistic model over nine features, cross-validated on the tuning houses only.

    .venv/bin/python docs/results/2026-12-22-calibrated-call/call_features.py

Frontiers as in bench/eval_frontier_rooms.py (`nearest` episodes of procthor-dev train, 20,
and procthor-large, 58; a snapshot every 25 steps; truth from the room polygons 1-2 m past the
frontier; frontiers without a truth dropped). Features, from the agent's map only: the opening
width, the region's area and frontier share, the frontier's length (log of the three lengths
and areas), the wall and explored shares of the 1 m disc around the frontier point, the free
run along the outward direction (to the first wall, at most 2.5 m), the distance from the
frontier point to the region's centre over sqrt(area), the region's neighbour count. An
L2-penalised (1.0) logistic regression on standardised features, 5 folds by episode; log loss
against the fold's base rate. Writes call_features.json next to this script.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2] / "bench"))

import eval_frontier_rooms as efr  # noqa: E402
import room_seg_episodes as eps  # noqa: E402

from nav_agent.eval.room_truth import room_grid  # noqa: E402
from nav_agent.mapping.frontier_rooms import frontier_rooms  # noqa: E402
from nav_agent.room_beyond import outward_direction  # noqa: E402
from nav_agent.sim import load_houses  # noqa: E402

CELL = efr.CELL_M
SHARED = HERE.parents[2] / ".." / "shared" / "data"
TUNING = (("houses/procthor-dev/train.jsonl.gz", 20), ("houses/procthor-large/train.jsonl.gz", 58))
FEATURES = ("width", "area", "share", "length", "walls", "explored", "run", "centre", "neighbours")
LOGGED = ("width", "area", "length")


def free_run(walls: np.ndarray, point: tuple[int, int], d: np.ndarray, max_m: float = 2.5) -> float:
    """Metres from the point along d to the first wall cell (or the window's edge)."""
    for k in range(1, int(max_m / CELL) + 1):
        r, c = round(float(point[0] + d[0] * k)), round(float(point[1] + d[1] * k))
        if not (0 <= r < walls.shape[0] and 0 <= c < walls.shape[1]) or walls[r, c]:
            return k * CELL
    return max_m


def features(snap: Any, graph: Any, front: Any, call: Any) -> dict[str, float]:
    walls, explored = snap.walls, snap.explored
    k, (r, c) = round(1.0 / CELL), front.point
    r0, r1 = max(r - k, 0), min(r + k + 1, walls.shape[0])
    c0, c1 = max(c - k, 0), min(c + k + 1, walls.shape[1])
    yy, xx = np.mgrid[r0:r1, c0:c1]
    disc = (yy - r) ** 2 + (xx - c) ** 2 <= k * k
    d = outward_direction(explored, front.point, k)
    region = graph.region(call.region)
    cr, cc = region.centroid[0] - graph.origin[0], region.centroid[1] - graph.origin[1]
    return {
        "width": call.width_m,
        "area": region.area_m2,
        "share": region.frontier_share,
        "length": len(front.cells) * CELL,
        "walls": float(walls[r0:r1, c0:c1][disc].mean()),
        "explored": float(explored[r0:r1, c0:c1][disc].mean()),
        "run": free_run(walls, front.point, d) if d is not None else 2.5,
        "centre": float(np.hypot(r - cr, c - cc) * CELL / np.sqrt(max(region.area_m2, 0.1))),
        "neighbours": float(len(graph.neighbours(region.id))),
    }


def snapshot_rows(snap: Any, grid: Any, scene: Any, episode: Any) -> list[dict[str, Any]]:
    """(features, truth) of the snapshot's frontiers that border a region and have a truth."""
    found = efr.snapshot_frontiers(snap, grid, scene, episode)
    calls = frontier_rooms(found.graph, snap.walls, found.cells, CELL)
    out = []
    for front, call in zip(found.frontiers, calls, strict=True):
        label = efr.frontier_truth(snap, found, front, call.region, grid, scene, episode)
        if label != "skip":
            out.append(
                {**features(snap, found.graph, front, call), "new": float(label == "new-room")}
            )
    return out


def fit(x: np.ndarray, y: np.ndarray, lam: float = 1.0) -> np.ndarray:
    """Newton steps of the L2-penalised logistic log loss (intercept unpenalised)."""
    b = np.zeros(x.shape[1])
    penalty = lam * np.diag(np.r_[0.0, np.ones(x.shape[1] - 1)])
    for _ in range(50):
        p = 1 / (1 + np.exp(-x @ b))
        grad = x.T @ (p - y) + penalty @ b
        b -= np.linalg.solve((x * (p * (1 - p))[:, None]).T @ x + penalty, grad)
    return b


def log_loss(p: np.ndarray, y: np.ndarray) -> float:
    p = np.clip(p, 1e-9, 1 - 1e-9)
    return float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))


def main() -> None:
    rows, groups = [], []
    for file, count in TUNING:
        for i, (scene, episode) in enumerate(
            eps.pick_episodes(load_houses(SHARED / file), count, 0)
        ):
            grid = room_grid(scene)
            for snap in eps.run_snapshots(scene, episode, every=25, layers=True):
                found = snapshot_rows(snap, grid, scene, episode)
                rows += found
                groups += [f"{file}:{i}"] * len(found)
            scene.drop_caches()
        print(f"{file}: {len(rows)} frontiers so far", flush=True)
    raw = np.array([[r[f] for f in FEATURES] for r in rows], dtype=np.float64)
    for j, name in enumerate(FEATURES):
        if name in LOGGED:
            raw[:, j] = np.log(np.maximum(raw[:, j], 0.05))
    y = np.array([r["new"] for r in rows])
    names = sorted(set(groups))
    order = np.random.default_rng(0).permutation(len(names))
    fold_of = {names[i]: k % 5 for k, i in enumerate(order)}
    fold = np.array([fold_of[g] for g in groups])
    p_model, p_base = np.zeros(len(y)), np.zeros(len(y))
    for k in range(5):
        tr = fold != k
        mu, sd = raw[tr].mean(0), raw[tr].std(0) + 1e-9
        design = np.c_[np.ones(len(y)), (raw - mu) / sd]
        b = fit(design[tr], y[tr])
        p_model[~tr] = 1 / (1 + np.exp(-design[~tr] @ b))
        p_base[~tr] = y[tr].mean()
    out = {
        "frontiers": len(y),
        "episodes": len(names),
        "new_share": float(y.mean()),
        "log_loss_model": log_loss(p_model, y),
        "log_loss_base_rate": log_loss(p_base, y),
        "features": list(FEATURES),
    }
    (HERE / "call_features.json").write_text(json.dumps(out, indent=1) + "\n")
    print(out)


if __name__ == "__main__":
    main()
