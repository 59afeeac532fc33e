"""Golden responses of the reasoner: requests whose answers (HTTP and in-process) with the
tiny seeded GPT-2 were recorded before the service was restructured into layers, so a
refactoring that changes any answer fails tests/room_reasoner/test_reasoner_golden.py.

Re-record only for an intended change of behaviour, and say so in the commit:

    .venv/bin/python tests/room_reasoner/golden_cases.py --write
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

sys.path.insert(0, str(Path(__file__).resolve().parent))

from reasoner_fakes import CountingBackend, make_tiny_gpt2

from room_reasoner.config import DEFAULT_SCORING, SCORING_MODES, Settings
from room_reasoner.errors import ReasonerError
from room_reasoner.http import create_app
from room_reasoner.inprocess import InProcessReasoner

GOLDEN = Path(__file__).resolve().parent / "data" / "golden_responses.json"

MANY_OBJECTS = [f"object {chr(ord('a') + i)}" for i in range(14)] + ["object a", "object b"]
FRONTIERS = [
    {"objects": ["bed", "lamp"]},
    {"objects": ["toilet", "Potted_Plant", "sink", "sink"]},
    {"objects": []},
    {"objects": MANY_OBJECTS},  # 14 distinct: the 13th and 14th are dropped by the cap
]
# (name, path, body) of the requests answered in every scoring mode.
EVERY_MODE = [
    ("rooms", "/room-distribution", {"frontiers": FRONTIERS}),
    ("target_lm", "/affinity", {"target": "grand piano stool", "frontiers": FRONTIERS[:2]}),
]
# (name, path, body) of the requests answered in the default modes only (see cases()).
DEFAULT_MODE = [
    (
        "rooms_override",
        "/room-distribution",
        {"frontiers": FRONTIERS[:2], "rooms": ["Attic", "garage", "living_room"]},
    ),
    ("target_kb", "/affinity", {"target": "bed", "frontiers": FRONTIERS}),
    ("target_multi_room", "/affinity", {"target": "tv_monitor", "frontiers": FRONTIERS}),
    ("target_alias_plural", "/affinity", {"target": "Couches", "frontiers": FRONTIERS[:2]}),
    (
        "target_kb_outside_rooms",
        "/affinity",
        {"target": "bed", "frontiers": FRONTIERS[:2], "rooms": ["attic", "garage"]},
    ),
    ("no_evidence", "/affinity", {"target": "toilet", "frontiers": [{"objects": []}] * 2}),
    (
        "object_method",
        "/affinity",
        {"target": "couch", "frontiers": FRONTIERS, "method": "object"},
    ),
    (
        "object_unlisted_goal",
        "/affinity",
        {
            "target": "fridge",
            "frontiers": FRONTIERS[:2],
            "method": "object",
            "goals": ["chair", "bed"],
        },
    ),
    ("bad_field", "/room-distribution", {"frontiers": [{"objects": ["bed", 3]}], "x": 1}),
    ("bad_override", "/affinity", {"target": "bed", "frontiers": FRONTIERS, "goals": ["a", "b"]}),
    ("bad_rooms", "/room-distribution", {"frontiers": FRONTIERS, "rooms": ["kitchen", "Kitchen"]}),
    ("not_an_object", "/affinity", [1, 2]),
    (
        "adjacency",
        "/room-adjacency",
        {"from_rooms": ["kitchen", "Hallway", "kitchen"], "seen_rooms": ["kitchen"]},
    ),
    (
        "adjacency_override",
        "/room-adjacency",
        {"from_rooms": ["Attic"], "rooms": ["attic", "garage", "living_room"]},
    ),
    ("adjacency_unknown_room", "/room-adjacency", {"from_rooms": ["kitchen", "garage"]}),
]


def cases() -> list[tuple[str, str, str, Any]]:
    """(case id, scoring mode, path, body) of every golden request."""
    out = [
        (f"{name}[{mode}]", mode, path, body)
        for mode in SCORING_MODES
        for name, path, body in EVERY_MODE
    ]
    # The requests of DEFAULT_MODE in the old default (calibrated, recorded first) and in the
    # default since the room-classifier study (object_nb).
    for mode in ("calibrated", DEFAULT_SCORING):
        out += [(f"{name}[{mode}]", mode, path, body) for name, path, body in DEFAULT_MODE]
    return out


def _in_process(reasoner: InProcessReasoner, path: str, body: Any) -> dict[str, Any]:
    methods = {"/room-distribution": reasoner.room_distribution, "/affinity": reasoner.affinity}
    method = methods.get(path, reasoner.room_adjacency)
    try:
        return {"status": 200, "body": method(body)}
    except ReasonerError as exc:
        return {"status": exc.status, "body": exc.envelope()}


@contextmanager
def reasoners(mode: str) -> Iterator[tuple[TestClient, InProcessReasoner]]:
    """The HTTP app and an in-process reasoner, each with its own tiny GPT-2 backend."""
    model, tokenizer = make_tiny_gpt2()
    settings = Settings(backend="hf", scoring=mode)  # type: ignore[arg-type]
    app = create_app(settings, backend=CountingBackend(model, tokenizer), load_in_background=False)
    reasoner = InProcessReasoner(settings, backend=CountingBackend(model, tokenizer))
    try:
        with TestClient(app) as client:
            yield client, reasoner
    finally:
        reasoner.close()


def answers() -> dict[str, dict[str, Any]]:
    """Every case answered over HTTP and in-process."""
    out: dict[str, dict[str, Any]] = {}
    for mode in SCORING_MODES:
        todo = [c for c in cases() if c[1] == mode]
        with reasoners(mode) as (client, reasoner):
            for case_id, _, path, body in todo:
                resp = client.post(path, json=body)
                out[case_id] = {
                    "http": {"status": resp.status_code, "body": resp.json()},
                    "in_process": _in_process(reasoner, path, body),
                }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description="record the golden reasoner responses")
    parser.add_argument("--write", action="store_true", help=f"write {GOLDEN}")
    args = parser.parse_args()
    text = json.dumps(answers(), indent=1, sort_keys=True) + "\n"
    if args.write:
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(text)
        print(f"wrote {GOLDEN}")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
