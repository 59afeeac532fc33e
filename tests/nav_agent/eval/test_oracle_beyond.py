"""The oracle-beyond reasoner: the true room type at the points past each frontier."""

from __future__ import annotations

from pathlib import Path

import pytest
from oracle_scenes import episode, house

from nav_agent.eval.harness import make_reasoner_client
from nav_agent.eval.oracle import ORACLE_SMOOTHING
from nav_agent.eval.oracle_beyond import OracleBeyondReasoner
from nav_agent.eval.run_spec import OutputSettings, RunSpec
from nav_agent.reasoner_client import ReasonerRequestError, check_affinity_response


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
