"""Policies hro-rooms, oracle-beyond and the stage oracles: the value of the room beyond each
frontier through eq. 8, the spread fallback to the nearest ordering, the truth replacing one
stage at a time, degraded decisions (fake clients)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from nav_agent.beyond_policy import BeyondScorer, RoomContext, target_rooms_body
from nav_agent.config import AgentConfig, ConfigError, FrontierConfig, PolicyConfig, validate
from nav_agent.frontiers import Frontier
from nav_agent.mapping.frontier_rooms import P_NEW_IF_NARROW, P_NEW_IF_WIDE
from nav_agent.mapping.room_graph import Region, RoomGraph
from nav_agent.policies import FrontierSelector
from nav_agent.reasoner_client import ReasonerUnavailable
from nav_agent.room_beyond import mixed_beyond
from nav_agent.scoring import mix_scores, prior_affinity_term
from nav_agent.stage_oracles import region_points_m

ROOMS = ["bedroom", "kitchen", "bathroom"]
ADJ = [[0.1, 0.2, 0.7], [0.6, 0.2, 0.2], [0.5, 0.3, 0.2]]


class FakeReasoner:
    """affinity (M(bed) = bedroom), /room-distribution (0.8 on the cue's room), adjacency."""

    def __init__(self, fail: str = "") -> None:
        self.fail = fail
        self.affinity_bodies: list[dict[str, Any]] = []

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        self.affinity_bodies.append(body)
        if self.fail == "affinity":
            raise ReasonerUnavailable("down")
        n = len(body["frontiers"])
        return {
            "target": body["target"],
            "target_rooms": ["bedroom"],
            "affinities": [0.3] * n,
            "distributions": [[1 / 3] * 3] * n,
            "rooms": ROOMS,
        }

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        cue = {"bed": 0, "fridge": 1}
        dists = []
        for entry in body["frontiers"]:
            d = [1 / 3] * 3
            for o in entry["objects"]:
                if o in cue:
                    d = [0.1] * 3
                    d[cue[o]] = 0.8
            dists.append(d)
        return {"rooms": ROOMS, "distributions": dists}

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        if self.fail == "adjacency":
            raise ReasonerUnavailable("down")
        return {"rooms": ROOMS, "distributions": ADJ, "model": "fake", "scoring": "fake"}


def graph() -> RoomGraph:
    """Region 1: the kitchen the agent stands in (open); region 2: a bedroom (open)."""
    labels = np.zeros((10, 20), dtype=np.int32)
    labels[:, :10], labels[:, 10:] = 1, 2
    regions = (
        Region(1, 4.0, (5, 5), ("fridge",), (10,), 100, 50),
        Region(2, 4.0, (5, 15), ("bed",), (10,), 100, 50),
    )
    return RoomGraph(regions, (), labels, (0, 0))


def frontiers() -> list[Frontier]:
    # (area, distance, region, opening): f0 is the best by mixed criteria (the kitchen's open
    # side), f1 continues the bedroom, f2 is a door out of the kitchen
    spec = [(40, 1.0, 1, "same-room"), (30, 3.0, 2, "same-room"), (20, 2.0, 1, "new-room")]
    out = []
    for i, (a, d, reg, opening) in enumerate(spec):
        f = Frontier(cells=np.array([[i, 0]]), point=(i, 0), area=a, distance_m=d)
        f.region, f.opening = reg, opening
        f.beyond_m = [(float(i), 0.0)]
        out.append(f)
    return out


def select(client: Any, threshold: float = 0.05, weight: float = 0.6, name: str = "hro-rooms"):
    policy = PolicyConfig(
        name=name,  # type: ignore[arg-type]
        affinity_weight=weight,
        decision_rule="prior",
        beyond_spread_threshold=threshold,
        beyond_call="width",  # the call taken as true: the values below are the formulas'
    )
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), client)
    return sel, sel.choose(frontiers(), "bed", RoomContext(graph(), (5, 5)))


def test_hro_rooms_sends_the_agent_toward_the_room_of_the_target():
    client = FakeReasoner()
    sel, d = select(client)
    assert d.reasoner_called and not d.degraded
    assert [f.point[0] for f in d.candidates] == [0, 2, 1]  # by mixed criteria
    by_point = {f.point[0]: f.affinity for f in d.candidates}
    # kitchen's open side: P(bedroom) 0.1; the bedroom: 0.8; the kitchen's door: ADJ mix
    door = float(np.dot([0.1, 0.8, 0.1], np.array(ADJ))[0])
    assert door == pytest.approx(0.54)
    assert by_point == pytest.approx({0: 0.1, 1: 0.8, 2: door})
    values = [f.affinity for f in d.candidates]
    assert d.target_rooms == ["bedroom"]
    term = prior_affinity_term(values, [True] * 3, float(np.mean(values)))
    expected = mix_scores(term, [f.mc_score for f in d.candidates], 0.6)
    assert [f.score for f in d.candidates] == pytest.approx(expected)
    assert d.chosen == int(np.argmax(expected)) and d.candidates[d.chosen].point[0] == 1
    assert client.affinity_bodies == [target_rooms_body("bed")]
    sel.choose(frontiers(), "bed", RoomContext(graph(), (5, 5)))
    assert len(client.affinity_bodies) == 1  # M(target) asked once per target


def test_values_that_barely_differ_keep_the_nearest_ordering():
    sel, d = select(FakeReasoner(), threshold=0.8)  # the spread here is 0.7
    assert d.reasoner_called and not d.degraded
    assert d.kept_nearest and sel.kept_nearest == 1  # counted per episode
    sel.reset()
    assert sel.kept_nearest == 0
    assert d.chosen == 0  # the best mixed-criteria frontier
    assert [f.score for f in d.candidates] == [f.mc_score for f in d.candidates]
    sel2, d2 = select(FakeReasoner(), threshold=0.69)
    assert d2.candidates[d2.chosen].point[0] == 1
    assert not d2.kept_nearest and sel2.kept_nearest == 0


def test_reasoner_failures_and_a_missing_client_degrade_to_mixed_criteria():
    for fail in ("affinity", "adjacency"):
        sel, d = select(FakeReasoner(fail=fail))
        assert d.degraded and d.chosen == 0 and "down" in (d.error or "")
        assert sel.failures == 1
    _, d = select(None)
    assert d.degraded and d.chosen == 0 and not d.reasoner_called


def test_no_room_graph_yet_keeps_the_mixed_criteria_ranking():
    policy = PolicyConfig(name="hro-rooms")
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), FakeReasoner())
    d = sel.choose(frontiers(), "bed", RoomContext(None, (0, 0)))
    assert d.chosen == 0 and not d.degraded


class FakeOracle(FakeReasoner):
    """room_beyond: the frontier at point row 1 looks into a bedroom, the others a kitchen."""

    def room_beyond(self, body: dict[str, Any]) -> dict[str, Any]:
        dists = []
        for entry in body["frontiers"]:
            bedroom = entry["points_m"] == [[1.0, 0.0]]
            dists.append([0.98, 0.01, 0.01] if bedroom else [0.01, 0.98, 0.01])
        return {"rooms": ROOMS, "distributions": dists, "evidence": [True] * len(dists)}


def test_oracle_beyond_scores_the_true_room_past_each_frontier():
    _, d = select(FakeOracle(), name="oracle-beyond")
    assert [f.affinity for f in d.candidates] == pytest.approx([0.01, 0.01, 0.98])
    assert d.candidates[d.chosen].point[0] == 1 and not d.degraded
    _, d = select(FakeReasoner(), name="oracle-beyond")  # a client without room_beyond
    assert d.degraded and "room_beyond" in (d.error or "")


def test_the_spread_threshold_and_discount_are_validated():
    with pytest.raises(ConfigError, match=r"policy\.beyond_spread_threshold"):
        AgentConfig.from_dict({"policy": {"beyond_spread_threshold": 1.5}})
    with pytest.raises(ConfigError, match=r"policy\.beyond_explored_discount"):
        AgentConfig.from_dict({"policy": {"beyond_explored_discount": -0.1}})
    with pytest.raises(ConfigError, match="expected a number"):
        AgentConfig.from_dict({"policy": {"beyond_spread_threshold": "high"}})
    with pytest.raises(ConfigError, match=r"policy\.beyond_call.*calibrated"):
        AgentConfig.from_dict({"policy": {"beyond_call": "soft"}})
    with pytest.raises(ConfigError, match=r"policy\.beyond_call: must be one of"):
        validate(AgentConfig(policy=PolicyConfig(beyond_call="soft")))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"policy\.region_views.*partial-while-open"):
        AgentConfig.from_dict({"policy": {"region_views": "half"}})


def test_region_views_decide_how_the_scorer_asks_about_regions():
    def open_share(**kw: Any) -> Any:
        scorer = BeyondScorer(PolicyConfig(name="hro-rooms", **kw), FakeReasoner())
        assert scorer.estimator is not None
        return scorer.estimator.classifier.open_share

    assert open_share(region_views="whole") is None  # every region asked as a whole room
    assert open_share(region_views="partial-while-open", beyond_explored_share=0.2) == 0.2
    assert open_share() == PolicyConfig().beyond_explored_share  # the default


def test_the_calibrated_call_weighs_each_frontier_by_how_often_its_call_is_right():
    policy = PolicyConfig(name="hro-rooms", affinity_weight=0.6, beyond_call="calibrated")
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), FakeReasoner())
    d = sel.choose(frontiers(), "bed", RoomContext(graph(), (5, 5)))
    assert not d.degraded
    look = float(np.dot([0.1, 0.8, 0.1], np.array(ADJ))[0])  # from the kitchen: 0.54
    by_point = {f.point[0]: f.affinity for f in d.candidates}
    assert by_point == pytest.approx(
        {
            0: (1 - P_NEW_IF_WIDE) * 0.1 + P_NEW_IF_WIDE * look,
            1: (1 - P_NEW_IF_WIDE) * 0.8 + P_NEW_IF_WIDE * float(np.dot([0.8, 0.1, 0.1], ADJ)[0]),
            2: (1 - P_NEW_IF_NARROW) * 0.1 + P_NEW_IF_NARROW * look,
        }
    )
    # a stage oracle told the true call keeps it as true
    told = PolicyConfig(name="oracle-openings", affinity_weight=0.6, beyond_call="calibrated")
    sel = FrontierSelector(told, FrontierConfig(num_candidates=4), FakeTruth())
    truth = {
        f.point[0]: f.affinity for f in sel.choose(frontiers(), "bed", truth_context()).candidates
    }
    assert truth == {
        f.point[0]: f.affinity for f in stage(FakeTruth(), "oracle-openings").candidates
    }
    # an oracle whose calls are the agent's weighs them like hro-rooms
    regions = PolicyConfig(name="oracle-region-rooms", affinity_weight=0.6)
    sel = FrontierSelector(regions, FrontierConfig(num_candidates=4), FakeTruth())
    got = {
        f.point[0]: f.affinity for f in sel.choose(frontiers(), "bed", truth_context()).candidates
    }
    bedroom = [0.98, 0.01, 0.01]  # region 1's told room
    assert got[0] == pytest.approx(float(mixed_beyond(bedroom, np.array(ADJ), P_NEW_IF_WIDE)[0]))
    assert PolicyConfig().beyond_call == "calibrated"  # the tuning set's choice


def test_a_frontier_without_evidence_gets_the_expected_value_under_rule_prior():
    labels = np.zeros((10, 30), dtype=np.int32)
    labels[:, :10], labels[:, 10:20], labels[:, 20:] = 1, 2, 3
    g = RoomGraph((*graph().regions, Region(3, 4.0, (5, 25), (), (), 100, 50)), (), labels, (0, 0))
    fronts = frontiers()
    fronts[2].region, fronts[2].opening = 3, "same-room"  # a region without objects
    policy = PolicyConfig(
        name="hro-rooms", affinity_weight=0.6, decision_rule="prior", beyond_call="width"
    )
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), FakeReasoner())
    d = sel.choose(fronts, "bed", RoomContext(g, (5, 5)))
    by_point = {f.point[0]: f for f in d.candidates}
    assert by_point[2].affinity == pytest.approx(1 / 3)  # uniform over the three rooms
    values = [f.affinity for f in d.candidates]
    evidence = [f.point[0] != 2 for f in d.candidates]
    prior = float(np.mean([0.1, 0.8]))  # the frontiers with evidence
    term = prior_affinity_term(values, evidence, prior)
    expected = mix_scores(term, [f.mc_score for f in d.candidates], 0.6)
    assert [f.score for f in d.candidates] == pytest.approx(expected)
    assert by_point[2].score == pytest.approx(0.6 * prior / 0.8 + 0.4 * by_point[2].mc_score)


def test_a_fully_explored_type_loses_half_its_value():
    closed = RoomGraph(
        (graph().regions[0], Region(2, 4.0, (5, 15), ("bed",), (10,), 100, 0)),
        (),
        graph().labels,
        (0, 0),
    )
    policy = PolicyConfig(name="hro-rooms", beyond_explored_discount=0.5, beyond_call="width")
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), FakeReasoner())
    d = sel.choose(frontiers(), "bed", RoomContext(closed, (5, 5)))
    by_point = {f.point[0]: f.affinity for f in d.candidates}
    assert by_point[1] == pytest.approx(0.4)  # P(bedroom) 0.8, bedroom explored: value 0.5


class FakeTruth(FakeReasoner):
    """The stage oracles' truth: region 1 (with the fridge) is really a bedroom, region 2 a
    kitchen (polygons 0 and 1); past f0 lies polygon 1, past f1 polygon 1, past f2 polygon 0."""

    def region_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        bedroom, kitchen = [0.98, 0.01, 0.01], [0.01, 0.98, 0.01]
        regions = body["regions"]
        first = [entry["points_m"] == [[0.0, 0.0]] for entry in regions]
        return {
            "rooms": ROOMS,
            "distributions": [bedroom if f else kitchen for f in first],
            "evidence": [True] * len(regions),
            "room_ids": [0 if f else 1 for f in first],
        }

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        raise AssertionError("a stage oracle must not classify regions from their objects")

    def room_beyond(self, body: dict[str, Any]) -> dict[str, Any]:
        ids = {0.0: 1, 1.0: 1, 2.0: 0}  # by the beyond point's forward coordinate
        return {
            "rooms": ROOMS,
            "distributions": [[1 / 3] * 3 for _ in body["frontiers"]],
            "room_ids": [ids[entry["points_m"][0][0]] for entry in body["frontiers"]],
        }


def truth_context() -> RoomContext:
    return RoomContext(graph(), (5, 5), {1: [(0.0, 0.0)], 2: [(0.0, 1.0)]})


def stage(client: Any, name: str, fronts: list[Frontier] | None = None) -> Any:
    policy = PolicyConfig(
        name=name,  # type: ignore[arg-type]
        affinity_weight=0.6,
        decision_rule="prior",
        beyond_call="width",
    )
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), client)
    return sel.choose(fronts or frontiers(), "bed", truth_context())


def test_oracle_region_rooms_replaces_the_region_classes_only():
    d = stage(FakeTruth(), "oracle-region-rooms")
    assert not d.degraded
    by_point = {f.point[0]: f.affinity for f in d.candidates}
    door = float(np.dot([0.98, 0.01, 0.01], np.array(ADJ))[0])  # agent's new-room call kept
    assert by_point == pytest.approx({0: 0.98, 1: 0.01, 2: door})
    assert d.candidates[d.chosen].point[0] == 0


def test_oracle_openings_also_replaces_the_same_room_call():
    d = stage(FakeTruth(), "oracle-openings")
    assert not d.degraded
    by_point = {f.point[0]: f.affinity for f in d.candidates}
    door = float(np.dot([0.98, 0.01, 0.01], np.array(ADJ))[0])
    # f0: its region's polygon 0, polygon 1 past it -> new room; f1 stays in polygon 1; f2's
    # doorway (the agent's new-room call) leads back into polygon 0 -> same room
    assert by_point == pytest.approx({0: door, 1: 0.01, 2: 0.98})
    fronts = frontiers()
    fronts[2].region = 0  # borders no region: judged against the agent's region 1
    d = stage(FakeTruth(), "oracle-openings", fronts)
    assert {f.point[0]: f.affinity for f in d.candidates}[2] == pytest.approx(0.98)


def test_oracle_segmentation_classifies_the_regions_from_their_objects():
    d = stage(FakeReasoner(), "oracle-segmentation")  # the graph is the context's (the truth's)
    _, rooms = select(FakeReasoner(), weight=0.6)
    assert not d.degraded
    assert [f.affinity for f in d.candidates] == [f.affinity for f in rooms.candidates]


def test_a_stage_oracle_without_the_truth_degrades_and_unknown_polygons_keep_the_call():
    d = stage(FakeReasoner(), "oracle-region-rooms")
    assert d.degraded and "region_rooms" in (d.error or "")

    class Unknown(FakeTruth):
        def room_beyond(self, body: dict[str, Any]) -> dict[str, Any]:
            out = super().room_beyond(body)
            return {**out, "room_ids": [None] * len(body["frontiers"])}

    d = stage(Unknown(), "oracle-openings")
    regions_only = stage(FakeTruth(), "oracle-region-rooms")
    assert [f.affinity for f in d.candidates] == [f.affinity for f in regions_only.candidates]

    class Malformed(FakeTruth):
        def region_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
            return {**super().region_rooms(body), "room_ids": [-1, 1]}

    d = stage(Malformed(), "oracle-region-rooms")
    assert d.degraded and "room_ids" in (d.error or "")


def test_region_sample_points_cover_every_region():
    labels = np.zeros((10, 20), dtype=np.int32)
    labels[:, :10], labels[:, 10:19], labels[3, 19] = 1, 2, 3  # region 3: one off-grid cell
    regions = tuple(Region(k, 1.0, (0, 0), (), (), 1, 0) for k in (1, 2, 3))
    g = RoomGraph(regions, (), labels, (100, 200))
    points = region_points_m(g, lambda r, c: (r * 1.0, c * 1.0), 0.05)
    assert points[1] == [(100.0, 200.0), (100.0, 205.0), (105.0, 200.0), (105.0, 205.0)]
    assert points[2] == [(100.0, 210.0), (100.0, 215.0), (105.0, 210.0), (105.0, 215.0)]
    assert points[3] == [(103.0, 219.0)]  # off the sample grid: all of its cells


def test_the_truths_evidence_and_an_unknown_region_polygon_are_kept():
    class Partial(FakeTruth):
        """Region 2 lies in no polygon: no evidence, no polygon id."""

        def region_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
            out = super().region_rooms(body)
            return {**out, "evidence": [True, False], "room_ids": [0, None]}

    door = float(np.dot([0.98, 0.01, 0.01], np.array(ADJ))[0])
    kitchen = [0.01, 0.98, 0.01]  # region 2's told belief
    untold = {  # f1: region 2's polygon unknown -> the agent's same-room call stays
        "width": 0.01,  # taken as true: region 2's belief
        "calibrated": float(mixed_beyond(kitchen, np.array(ADJ), P_NEW_IF_WIDE)[0]),
    }
    for call, f1 in untold.items():
        policy = PolicyConfig(name="oracle-openings", beyond_call=call)  # type: ignore[arg-type]
        scored = BeyondScorer(policy, Partial()).score(frontiers(), "bed", truth_context())
        assert scored is not None
        assert scored.evidence == [True, False, True]  # f1 borders region 2
        # f0, f2: told, so certain under either call (as with the full truth)
        assert scored.values == pytest.approx([door, f1, 0.98]), call
