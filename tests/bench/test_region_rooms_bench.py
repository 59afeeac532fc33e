"""bench/eval_region_rooms.py's pieces on hand-made grids: the true room's objects, the
region's true room, the rows of a snapshot, the scores and the episode bootstrap."""

from __future__ import annotations

import eval_region_rooms as ev
import numpy as np
import pytest

from nav_agent.config import RoomSegmentationConfig
from nav_agent.mapping.room_graph import build_room_graph
from nav_agent.mapping.room_segmentation import segment_rooms

RES = 0.05
NAMES = ["none", "bed", "sofa", "toilet"]
ROOMS = ["living room", "bedroom", "bathroom"]


def test_config_text_gives_settings_overrides() -> None:
    assert ev.parse_config("default=") == ("default", {})
    name, over = ev.parse_config("lm=backend:packaged,label_weights:false")
    assert name == "lm" and over == {"backend": "packaged", "label_weights": False}
    with pytest.raises(ValueError, match="NAME=KEY:VALUE"):
        ev.parse_config("no-equals-sign")
    with pytest.raises(ValueError, match="expected KEY:VALUE"):
        ev.parse_config("x=backend")


def test_true_room_objects_by_cells_in_each_polygon() -> None:
    truth = np.zeros((4, 6), dtype=np.int32)
    truth[:, :3], truth[:, 3:] = 1, 2
    channels = np.zeros((3, 4, 6), dtype=np.uint8)
    channels[0, 0, 0] = 1  # one bed cell in room 1
    channels[1, :, 1] = 1  # four sofa cells in room 1
    channels[2, 0:2, 4] = 1  # two toilet cells in room 2
    channels[0, 3, 5] = 1  # one bed cell in room 2
    out = ev.true_room_objects(truth, channels, NAMES, limit=16)
    assert out == {1: ("sofa", "bed"), 2: ("toilet", "bed")}
    assert ev.true_room_objects(truth, channels, NAMES, limit=1)[1] == ("sofa",)


def test_majority_room_ignores_cells_outside_every_room() -> None:
    assert ev.majority_room(np.array([0, 0, 0, 2, 2, 1])) == (2, pytest.approx(2 / 3))
    assert ev.majority_room(np.array([0, 0])) == (0, 0.0)


def test_snapshot_rows_give_each_region_and_each_seen_true_room() -> None:
    free = np.zeros((90, 170), dtype=bool)  # two 4 m rooms joined by a 0.9 m door
    free[5:85, 5:85] = True
    free[5:85, 87:167] = True
    free[36:54, 85:87] = True
    seg = segment_rooms(free, RoomSegmentationConfig(), RES)
    channels = np.zeros((3, *free.shape), dtype=np.uint8)
    channels[0, 40:44, 20:24] = 1  # a bed in the left room
    channels[2, 40:44, 150:154] = 1  # a toilet in the right room
    truth = np.zeros(free.shape, dtype=np.int32)
    truth[:, :86] = 1  # the left polygon is a bedroom, the right one a bathroom
    truth[:, 86:] = 2
    truth[0:3, :] = 3  # a third polygon with too little mapped floor to count
    explored = np.ones(free.shape, dtype=bool)
    explored[:, 160:] = False  # the right room's far side is unexplored: it is open
    graph = build_room_graph(seg, explored, channels, NAMES, RES)
    rows = ev.snapshot_rows(
        graph, truth, free, explored, channels, NAMES, ["bedroom", "bathroom", "kitchen"], RES,
        ("s", 0, 5, "bed"),
    )  # fmt: skip
    agent = sorted((r.truth, r.objects, r.open) for r in rows if r.kind == "agent region")
    assert agent == [("bathroom", ("toilet",), True), ("bedroom", ("bed",), False)]
    true = sorted((r.truth, r.objects, r.open) for r in rows if r.kind == "true room")
    assert true == [("bathroom", ("toilet",), True), ("bedroom", ("bed",), False)]
    assert all(r.step == 5 and r.target == "bed" for r in rows)


def test_frontier_share_counts_boundary_cells_next_to_the_unknown() -> None:
    mask = np.zeros((10, 10), dtype=bool)
    mask[2:8, 2:8] = True  # a 6 x 6 room: 20 boundary cells
    near = np.zeros_like(mask)
    near[:, 7:] = True  # its right column touches the unknown: 6 of 20
    assert ev.frontier_share(mask, near) == pytest.approx(6 / 20)
    assert ev.frontier_share(np.zeros_like(mask), near) == 0.0


def test_request_view_follows_the_rule() -> None:
    opened, closed = (
        row(("bed",), "bedroom"),
        ev.Row("s", 0, 1, "true room", ("bed",), "bedroom", 1.0, "bed", False),
    )
    assert [ev.request_view(r, "partial-while-open") for r in (opened, closed)] == [
        "partial",
        "whole",
    ]
    assert (
        ev.request_view(closed, "partial") == "partial"
        and ev.request_view(opened, "whole") == "whole"
    )
    with pytest.raises(ValueError, match="view must be one of"):
        ev.request_view(opened, "half")


def row(objects: tuple[str, ...], truth: str, episode: int = 0, target: str = "bed") -> ev.Row:
    return ev.Row("s", episode, 1, "agent region", objects, truth, 1.0, target)


def test_score_counts_hits_values_and_empty_lists() -> None:
    probs = {("bed",): [0.1, 0.8, 0.1], ("sofa",): [0.7, 0.2, 0.1]}
    rows = [
        row(("bed",), "bedroom"),  # right, value 0.8 against 1
        row(("sofa",), "bedroom", episode=1),  # wrong, value 0.2 against 1
        row(("sofa",), "living room", episode=1),  # right, value 0.2 against 0
        row((), "bathroom"),  # no objects: counted apart
    ]
    dists = [probs.get(r.objects) for r in rows]
    res = ev.score(rows, dists, ROOMS, {"bed": ["bedroom"]})
    assert res["n"] == 3 and res["empty"] == pytest.approx(0.25)
    assert res["top1"] == pytest.approx(2 / 3)
    assert res["p_true"] == pytest.approx((0.8 + 0.2 + 0.7) / 3)
    assert res["value_mae"] == pytest.approx((0.2 + 0.8 + 0.2) / 3)
    assert res["nll"] == pytest.approx(-(np.log(0.8) + np.log(0.2) + np.log(0.7)) / 3)
    assert res["recall"] == {"living room": 1.0, "bedroom": 0.5}
    assert ev.score([row((), "bedroom")], [None], ROOMS, {})["n"] == 0


def test_episode_bootstrap_resamples_whole_episodes() -> None:
    # every episode all right or all wrong, the mean is between 0 and 1 and the interval too
    episodes = np.repeat(np.arange(20), 5)
    hits = np.repeat(np.arange(20) % 2 == 0, 5)
    lo, hi = ev.episode_bootstrap(episodes, hits)
    assert 0.2 < lo < 0.5 < hi < 0.8
    same = ev.episode_bootstrap(np.zeros(10, int), np.ones(10, bool))
    assert same == [1.0, 1.0]
