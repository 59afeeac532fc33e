"""The oracle-beyond reasoner (the true room type at the points past each frontier, and under
each region) and the stage oracles' client (that truth beside the service)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from oracle_scenes import episode, house

from nav_agent.eval.harness import make_reasoner_client
from nav_agent.eval.oracle import ORACLE_SMOOTHING
from nav_agent.eval.oracle_beyond import OracleBeyondReasoner
from nav_agent.eval.oracle_stages import StageOracleClient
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


def test_region_rooms_and_the_majority_polygon_of_each_entry():
    oracle = OracleBeyondReasoner()
    oracle.begin_episode(house(), episode())  # polygon 0: the bedroom, 1: the kitchen
    body = {
        "regions": [
            {"points_m": [[5.0, 0.0], [6.0, 1.0], [3.0, 0.0]]},  # two bedroom points, one kitchen
            {"points_m": [[0.0, 0.0]]},
            {"points_m": [[40.0, 0.0]]},
        ]
    }
    out = oracle.region_rooms(body)
    bed = out["rooms"].index("bedroom")
    assert out["room_ids"] == [0, 1, None] and out["evidence"] == [True, True, False]
    n = len(out["rooms"])
    assert out["distributions"][0][bed] == pytest.approx(
        (1 - ORACLE_SMOOTHING) * 2 / 3 + ORACLE_SMOOTHING / n
    )
    beyond = oracle.room_beyond({"frontiers": [{"points_m": [[3.0, 0.0]]}, {"points_m": []}]})
    assert beyond["room_ids"] == [1, None]
    cells = oracle.cell_rooms({"points_m": np.array([[5.0, 0.0], [3.0, 0.0], [40.0, 0.0]])})
    assert cells["room_ids"].tolist() == [0, 1, -1]
    with pytest.raises(ReasonerRequestError, match="regions"):
        oracle.region_rooms({"regions": "all"})


def test_the_stage_oracles_pair_the_truth_with_the_service():
    class Service:
        def affinity(self, body):
            return {"from": "service"}

    spec = RunSpec(OutputSettings(Path("unused")), policy="oracle-openings")
    client = make_reasoner_client(spec)
    assert isinstance(client, StageOracleClient)
    assert hasattr(client, "room_adjacency") and hasattr(client, "room_distribution")
    paired = StageOracleClient(Service())  # type: ignore[arg-type]
    paired.begin_episode(house(), episode())
    assert paired.affinity({}) == {"from": "service"}
    assert paired.region_rooms({"regions": [{"points_m": [[0.0, 0.0]]}]})["room_ids"] == [1]
