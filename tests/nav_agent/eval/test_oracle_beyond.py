"""The oracle-beyond reasoner: the true room type at the points past each frontier."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nav_agent.eval.harness import make_reasoner_client
from nav_agent.eval.oracle import ORACLE_SMOOTHING
from nav_agent.eval.oracle_beyond import OracleBeyondReasoner
from nav_agent.eval.run_spec import OutputSettings, RunSpec
from nav_agent.reasoner_client import ReasonerRequestError, check_affinity_response
from nav_agent.sim import Episode, Scene


def square(x0: float, z0: float, x1: float, z1: float) -> np.ndarray:
    return np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]], dtype=float)


def house() -> Scene:
    # heading 0 looks along -z: forward f -> z = -f; the bedroom lies 4-10 m ahead
    rooms = [("Bedroom", square(-5, -10, 5, -4)), ("Kitchen", square(-5, -4, 5, 4))]
    return Scene("h", "procthor", "test", build=lambda: None, rooms=rooms)  # type: ignore[arg-type,return-value]


def episode() -> Episode:
    return Episode("e", "h", goal=3, start_position=(0.0, 0.0, 0.0), start_heading=0.0)


def test_points_past_a_frontier_give_the_room_there():
    oracle = OracleBeyondReasoner()
    oracle.begin_episode(house(), episode())
    body = {
        "frontiers": [
            {"points_m": [[5.0, 0.0], [6.0, 0.0]]},  # inside the bedroom
            {"points_m": [[3.0, 0.0], [5.0, 0.0]]},  # one point each side of the wall
            {"points_m": [[40.0, 0.0]]},  # outside the house
            {"points_m": []},  # no outward direction
        ]
    }
    out = oracle.room_beyond(body)
    bed, kitchen = out["rooms"].index("bedroom"), out["rooms"].index("kitchen")
    n = len(out["rooms"])
    assert out["distributions"][0][bed] == pytest.approx(
        1 - ORACLE_SMOOTHING + ORACLE_SMOOTHING / n
    )
    mixed = out["distributions"][1]
    assert mixed[bed] == pytest.approx(mixed[kitchen])
    assert out["distributions"][2] == pytest.approx([1 / n] * n)
    assert out["evidence"] == [True, True, False, False]
    with pytest.raises(ReasonerRequestError, match="points_m"):
        oracle.room_beyond({"frontiers": [{"points_m": [1.0, 2.0]}]})


def test_target_rooms_without_windows_and_the_harness_builds_it():
    oracle = OracleBeyondReasoner()
    with pytest.raises(ReasonerRequestError, match="begin_episode"):
        oracle.room_beyond({"frontiers": [{"points_m": [[1.0, 0.0]]}]})
    oracle.begin_episode(house(), episode())
    body = {"target": "bed", "method": "room", "frontiers": [{"objects": []}]}
    out = oracle.affinity(body)
    check_affinity_response(body, out)
    assert out["target_rooms"] == ["bedroom"] and out["evidence"] == [False]
    assert oracle.info()["backend"] == "oracle"
    spec = RunSpec(OutputSettings(Path("unused")), policy="oracle-beyond")
    client = make_reasoner_client(spec)
    assert isinstance(client, OracleBeyondReasoner)
