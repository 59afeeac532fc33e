"""Top-1 accuracy and mean P(true room) of every scoring mode on real rooms.

Data (read-only, outside the repository; the script exits with a message when absent):
- ../shared/data/rooms/dev_rooms.json: rooms with ground-truth type and object list
  (types outside the 7 rooms are mapped where the meaning is clear, otherwise skipped).
- ../shared/data/houses/procthor-dev/*.jsonl.gz: every ProcTHOR room's roomType vs. the object
  types whose position lies inside its floorPolygon (types from the asset database by assetId),
  in two views: all object types (CamelCase split into words) and only the objects that the
  agent's category table knows (what the agent sends).

Usage: python bench/eval_scoring_modes.py [--backend packaged] [--model ...]
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from room_sets import PROCTHOR_ROOM_MAP, inside_polygon, walk_objects
from room_sets import dev_rooms as labelled_dev_rooms

from room_reasoner.config import DEFAULT_ROOMS, PREFIX_ONLY_SCORING_MODES, SCORING_MODES, Settings
from room_reasoner.domain.labels import normalize_label
from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.domain.reasoner import Reasoner
from room_reasoner.domain.schemas import RoomDistributionRequest
from room_reasoner.runtime.assemble import build_reasoner
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.factory import build_backend

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HRO_SHARED_DATA") or REPO / ".." / "shared" / "data")
CATEGORIES = REPO / "services" / "nav_agent" / "nav_agent" / "data" / "categories.json"
# Frontiers per request when evaluating (the agent's request size is ~4).
REQUEST_FRONTIERS = 16

Room = tuple[set[str], list[str]]  # acceptable true rooms, objects


def dev_rooms(path: Path) -> list[Room]:
    """room_sets.dev_rooms as (true rooms, objects) pairs."""
    return [(set(r.truth), list(r.objects)) for r in labelled_dev_rooms(path)]


def dev_data_paths(shared: Path) -> tuple[Path, Path, Path] | None:
    """dev_rooms.json, the procthor-dev houses and the asset database under `shared`; None,
    said on stderr, when any of them is missing."""
    dev = shared / "rooms" / "dev_rooms.json"
    houses = shared / "houses" / "procthor-dev"
    assets = shared / "procthor" / "asset-database.json"
    if dev.is_file() and houses.is_dir() and assets.is_file():
        return dev, houses, assets
    print(
        f"data not found under {shared.resolve()}; nothing to evaluate (set HRO_SHARED_DATA)",
        file=sys.stderr,
    )
    return None


def procthor_rooms(folder: Path, assets: Path, agent_view: bool) -> list[Room]:
    type_of = {
        a["assetId"]: t for t, items in json.loads(assets.read_text()).items() for a in items
    }
    table = json.loads(CATEGORIES.read_text())["procthor_types"] if agent_view else {}
    rooms = []
    for file in sorted(folder.glob("*.jsonl.gz")):
        with gzip.open(file, "rt") as fh:
            for line in fh:
                house = json.loads(line)
                objs = [
                    (o["position"]["x"], o["position"]["z"], type_of.get(o["assetId"]))
                    for o in walk_objects(house.get("objects", []))
                ]
                for room in house["rooms"]:
                    truth = PROCTHOR_ROOM_MAP.get(room["roomType"])
                    if truth is None:
                        continue
                    names = []
                    for x, z, t in objs:
                        if t is None or not inside_polygon(x, z, room["floorPolygon"]):
                            continue
                        if agent_view:
                            if t in table:
                                names.append(table[t])
                        else:
                            names.append(normalize_label(t))
                    if names:
                        rooms.append(({truth}, names))
    return rooms


class MemoBackend(ScoringBackend):
    """Wraps a loaded backend and remembers every prompt's score: all modes derive from the
    same per-prompt log-likelihoods, so each sentence is scored once for all modes."""

    def __init__(self, inner: ScoringBackend) -> None:
        self.inner = inner
        self.name = inner.name
        self.memo: dict[Prompt, PromptScore] = {}

    @property
    def model_id(self) -> str:
        return self.inner.model_id

    def load(self) -> None:
        self.inner.load()

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        todo = [p for p in prompts if p not in self.memo]
        if todo:
            # Whole-sentence scores for every mode: the prefix-only mode, run on the inner
            # backend itself, leaves it set to first-token scoring without totals.
            self.inner.need_totals = True
            self.inner.first_token_only = False
            self.memo.update(zip(todo, self.inner.score(todo), strict=True))
        return [self.memo[p] for p in prompts]


def evaluate(engine: Reasoner, rooms: list[Room]) -> tuple[float, float]:
    correct = 0
    p_true = 0.0
    labels = list(DEFAULT_ROOMS)
    for i in range(0, len(rooms), REQUEST_FRONTIERS):
        chunk = rooms[i : i + REQUEST_FRONTIERS]
        req = RoomDistributionRequest(frontiers=[{"objects": objs[:64]} for _, objs in chunk])
        for (truth, _), dist in zip(
            chunk, engine.room_distribution(req).distributions, strict=True
        ):
            top = labels[max(range(len(dist)), key=dist.__getitem__)]
            correct += top in truth
            p_true += sum(p for lab, p in zip(labels, dist, strict=True) if lab in truth)
    return correct / len(rooms), p_true / len(rooms)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="packaged")
    parser.add_argument("--model", default=None)
    args = parser.parse_args()
    paths = dev_data_paths(SHARED)
    if paths is None:
        return 1
    dev, houses, assets = paths
    sets = {
        "dev_rooms": dev_rooms(dev),
        "procthor (all types)": procthor_rooms(houses, assets, agent_view=False),
        "procthor (agent categories)": procthor_rooms(houses, assets, agent_view=True),
    }
    base = Settings.from_env().with_overrides(backend=args.backend, model=args.model)
    backend = MemoBackend(build_backend(base))
    backend.load()
    print(f"backend={backend.name} model={backend.model_id}")
    print("rooms per set: " + ", ".join(f"{k}={len(v)}" for k, v in sets.items()))
    print()
    header = "| mode | " + " | ".join(f"{k} top-1 | {k} P(true)" for k in sets) + " |"
    print(header)
    print("|" + "---|" * (1 + 2 * len(sets)))
    for mode in SCORING_MODES:
        # the prefix-only mode needs the real backend's first-token pass (not the memo)
        scorer = backend.inner if mode in PREFIX_ONLY_SCORING_MODES else backend
        engine = build_reasoner(base.with_overrides(scoring=mode), scorer)
        start = time.perf_counter()
        cells = []
        for rooms in sets.values():
            acc, pt = evaluate(engine, rooms)
            cells += [f"{acc:.3f}", f"{pt:.3f}"]
        engine.close()
        print(f"| {mode} | " + " | ".join(cells) + f" |  ({time.perf_counter() - start:.0f} s)")
    chance = 1 / len(DEFAULT_ROOMS)
    print(f"\nchance: top-1 {chance:.3f} (uniform P(true) {chance:.3f} per single-label room)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
