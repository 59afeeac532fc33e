"""The oracle-room reasoner: true room types of a frontier's window from room polygons."""

from __future__ import annotations

import numpy as np
import pytest
from oracle_scenes import episode, house

from nav_agent.eval.oracle import (
    ORACLE_SMOOTHING,
    OracleRoomReasoner,
    OracleUnavailable,
    room_distribution,
)
from nav_agent.reasoner_client import ReasonerRequestError, check_affinity_response
from nav_agent.sim import Episode, Scene


def body(*centres: tuple[float, float], target: str = "bed") -> dict:
    return {
        "target": target,
        "method": "room",
        "frontiers": [
            {"objects": [], "window": {"centre_m": list(c), "size_m": [3.0, 3.0]}} for c in centres
        ],
    }


def test_window_inside_one_room_is_near_one_hot_and_mixed_windows_split():
    oracle = OracleRoomReasoner()
    oracle.begin_episode(house(), episode())
    req = body((7.0, 0.0), (0.0, 0.0), (4.0, 0.0), (40.0, 0.0))
    out = oracle.affinity(req)
    check_affinity_response(req, out)
    labels = out["labels"]
    bed, kitchen = labels.index("bedroom"), labels.index("kitchen")
    eps = ORACLE_SMOOTHING / len(labels)
    d_bed, d_kitchen, d_both, d_out = out["distributions"]
    assert d_bed[bed] == pytest.approx(1 - ORACLE_SMOOTHING + eps)
    assert d_kitchen[kitchen] == pytest.approx(1 - ORACLE_SMOOTHING + eps)
    assert 0.3 < d_both[bed] < 0.7 and 0.3 < d_both[kitchen] < 0.7
    assert d_out == pytest.approx([1 / len(labels)] * len(labels))  # outside the house
    assert out["evidence"] == [True, True, True, False]
    assert out["target_rooms"] == ["bedroom"]
    assert out["affinities"][0] == pytest.approx(d_bed[bed])  # eq. 7
    assert out["affinities"][0] > out["affinities"][2] > out["affinities"][1]


def test_the_heading_turns_the_window():
    oracle = OracleRoomReasoner()
    # heading pi/2: forward f -> x = -f; the bedroom lies at z < -4, i.e. to the right
    oracle.begin_episode(house(), Episode("e", "h", 3, (0.0, 0.0, 0.0), np.pi / 2))
    counts = oracle.window_rooms([0.0, -7.0], [1.0, 1.0])
    assert set(counts) == {"bedroom"}


def test_gibson_scenes_and_missing_windows_are_clear_errors():
    oracle = OracleRoomReasoner()
    gibson = Scene("g", "gibson", "maps.pbz2", build=lambda: None)  # type: ignore[arg-type,return-value]
    with pytest.raises(OracleUnavailable, match="Gibson"):
        oracle.begin_episode(gibson, episode())
    with pytest.raises(ReasonerRequestError, match="begin_episode"):
        oracle.affinity(body((0.0, 0.0)))
    oracle.begin_episode(house(), episode())
    with pytest.raises(ReasonerRequestError, match="no window"):
        oracle.affinity({"target": "bed", "method": "room", "frontiers": [{"objects": []}]})
    with pytest.raises(ReasonerRequestError, match="method"):
        oracle.affinity({**body((0.0, 0.0)), "method": "object"})


def test_room_distribution_formula():
    d = room_distribution({"a": 3, "b": 1}, ["a", "b", "c", "d"], eps=0.2)
    assert d == pytest.approx([0.8 * 0.75 + 0.05, 0.8 * 0.25 + 0.05, 0.05, 0.05])
    assert sum(d) == pytest.approx(1.0)


def house_with_a_bed() -> Scene:
    """`house()` with one bed instance: a 1 m x 1 m footprint at x in [-0.5, 0.5), z in
    [-6, -5) (inside the bedroom, 5-6 m ahead of the start), on a 5 cm grid over the house."""
    from types import SimpleNamespace

    from nav_agent.categories import load_categories
    from nav_agent.sim.geometry import GridFrame

    frame = GridFrame(x0=-5.0, z0=-10.0, res=0.05, shape=(200, 280))
    bed = np.zeros(frame.shape, dtype=bool)
    bed[90:110, 80:100] = True  # x = -5 + 0.05 * [90, 110), z = -10 + 0.05 * [80, 100)
    bed_index = load_categories().target_index("bed")
    geo = SimpleNamespace(frame=frame, goal_cells={bed_index: bed}, navigable=~bed)
    base = house()
    return Scene("h", "procthor", "test", build=lambda: geo, rooms=base.rooms)  # type: ignore[arg-type,return-value]


def test_objects_source_answers_from_the_rooms_of_the_listed_objects_only():
    oracle = OracleRoomReasoner("objects")
    oracle.begin_episode(house_with_a_bed(), episode())
    # a window centred on the bedroom/kitchen wall (forward 4 m) that holds the bed, listing it
    req = body((4.0, 0.0), (4.0, 0.0), (7.0, 0.0))
    req["frontiers"][0]["objects"] = ["bed"]
    req["frontiers"][1]["objects"] = ["toilet"]  # no toilet in the house: no evidence
    req["frontiers"][2]["objects"] = []
    out = oracle.affinity(req)
    check_affinity_response(req, out)
    labels = out["labels"]
    bed = labels.index("bedroom")
    uniform = [1 / len(labels)] * len(labels)
    assert out["distributions"][0][bed] == pytest.approx(
        1 - ORACLE_SMOOTHING + ORACLE_SMOOTHING / 7
    )
    assert out["distributions"][1] == pytest.approx(uniform)
    assert out["distributions"][2] == pytest.approx(uniform)  # no objects, no evidence
    assert out["evidence"] == [True, False, False]
    # the window source sees both rooms in the same window, the objects source only the bed's
    window = OracleRoomReasoner("window")
    window.begin_episode(house_with_a_bed(), episode())
    both = window.affinity(body((4.0, 0.0)))["distributions"][0]
    assert 0.3 < both[bed] < 0.7
    with pytest.raises(ValueError, match="oracle source"):
        OracleRoomReasoner("rooms")
