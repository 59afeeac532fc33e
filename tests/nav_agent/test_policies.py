"""Frontier selection per policy, with a fake reasoner client."""

from __future__ import annotations

import numpy as np
import pytest

from nav_agent.config import FrontierConfig, PolicyConfig
from nav_agent.frontiers import Frontier
from nav_agent.policies import FrontierSelector
from nav_agent.reasoner_client import ReasonerRequestError, ReasonerUnavailable


def frontiers() -> list[Frontier]:
    # (area, distance, objects): f0 best by mixed criteria, f2 sits next to a bed
    spec = [
        (40, 1.0, ["sofa"]),
        (30, 2.0, ["sink"]),
        (20, 3.0, ["bed", "pillow"]),
        (10, 4.0, []),
        (5, 9.0, ["toilet"]),
    ]
    out = []
    for i, (a, d, objs) in enumerate(spec):
        f = Frontier(cells=np.array([[i, 0]]), point=(i, 0), area=a, distance_m=d)
        f.objects = objs
        out.append(f)
    return out


class FakeReasoner:
    def __init__(self, fail: bool = False) -> None:
        self.bodies: list[dict] = []
        self.fail = fail

    def affinity(self, body):
        self.bodies.append(body)
        if self.fail:
            raise ReasonerUnavailable("down")
        aff = [0.9 if "bed" in f["objects"] else 0.1 for f in body["frontiers"]]
        dists = [[0.8, 0.2] if "bed" in f["objects"] else [0.3, 0.7] for f in body["frontiers"]]
        return {
            "target": body["target"],
            "target_rooms": ["bedroom"],
            "affinities": aff,
            "distributions": dists,
            "rooms": ["bedroom", "kitchen"],
        }


def select(name: str, client=None, weight: float = 0.6, rule: str = "paper"):
    """The paper's rule and n = 4 unless `rule` says otherwise (eq. 8 as published is checked
    here; the defaults are n = 8 and a = 0.2, chosen on the tuning set)."""
    policy = PolicyConfig(name=name, affinity_weight=weight, decision_rule=rule)  # type: ignore[arg-type]
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), client)
    return sel, sel.choose(frontiers(), "bed")


def test_nearest_takes_the_best_mixed_criteria_without_the_lm():
    client = FakeReasoner()
    _, d = select("nearest", client)
    assert d.frontier.point == (0, 0) and not d.reasoner_called and client.bodies == []
    assert len(d.candidates) == 4  # n = 4 best by mixed criteria
    assert (4, 0) not in [f.point for f in d.candidates]


def test_hro_one_call_for_all_candidates_and_the_final_score():
    client = FakeReasoner()
    sel, d = select("hro", client)
    assert len(client.bodies) == 1 and sel.calls == 1
    body = client.bodies[0]
    assert body["method"] == "room" and body["target"] == "bed"
    assert [f["objects"] for f in body["frontiers"]] == [["sofa"], ["sink"], ["bed", "pillow"], []]
    assert d.frontier.point == (2, 0)  # the bed frontier wins with a = 0.6
    for f in d.candidates:
        expected = 0.6 * (f.affinity / 0.9) + 0.4 * f.mc_score
        assert f.score == pytest.approx(expected)
    _, d0 = select("hro", FakeReasoner(), weight=0.0)  # a = 0: pure mixed criteria
    assert d0.frontier.point == (0, 0)


def test_object_policy_uses_the_object_method():
    client = FakeReasoner()
    select("object", client)
    assert client.bodies[0]["method"] == "object"


def test_rt_scores_room_match_only():
    client = FakeReasoner()
    _, d = select("rt", client)
    assert client.bodies[0]["method"] == "room"
    assert [f.affinity for f in d.candidates] == [0.0, 0.0, 1.0, 0.0]
    assert d.frontier.point == (2, 0)


def test_rt_reads_the_labels_field_of_the_response():
    class LabelsReasoner(FakeReasoner):
        def affinity(self, body):
            out = super().affinity(body)
            out["labels"] = out.pop("rooms")
            return out

    _, d = select("rt", LabelsReasoner())
    assert not d.degraded and d.frontier.point == (2, 0)


def test_random_is_seeded_and_draws_among_all_reachable():
    picks = {select("random")[1].frontier.point for _ in range(3)}
    assert len(picks) == 1  # same seed, same draw
    sel = FrontierSelector(PolicyConfig(name="random", seed=0), FrontierConfig(), None)
    seen = {sel.choose(frontiers(), "bed").frontier.point for _ in range(60)}
    assert (4, 0) in seen  # not limited to the n best


def test_degraded_on_failure_and_no_call_without_objects():
    sel, d = select("hro", FakeReasoner(fail=True))
    assert d.degraded and "down" in d.error and sel.failures == 1
    assert d.frontier.point == (0, 0)  # falls back to mixed criteria
    empty = frontiers()
    for f in empty:
        f.objects = []
    client = FakeReasoner()
    sel = FrontierSelector(PolicyConfig(name="hro"), FrontierConfig(), client)
    d = sel.choose(empty, "bed")
    assert client.bodies == [] and not d.degraded and d.frontier.point == (0, 0)
    unreachable = frontiers()
    for f in unreachable:
        f.distance_m = float("inf")
    assert sel.choose(unreachable, "bed").chosen is None


# -- decision rules and the oracle ------------------------------------------------------------
class EvidenceReasoner:
    """Weak evidence for the target room on f1 (sink), none on f3 (no objects)."""

    def __init__(self) -> None:
        self.bodies: list[dict] = []

    def affinity(self, body):
        self.bodies.append(body)
        aff = [
            0.05 if f["objects"] == ["sofa"] else 0.3 if f["objects"] else 1 / 7
            for f in body["frontiers"]
        ]
        return {
            "target": body["target"],
            "target_rooms": ["bedroom"],
            "affinities": aff,
            "distributions": [[a, 1 - a] for a in aff],
            "labels": ["bedroom", "kitchen"],
            "evidence": [bool(f["objects"]) for f in body["frontiers"]],
        }


def empty_far_frontiers() -> list[Frontier]:
    # f0 best by S_MC with evidence against; f1 weak evidence; f2 no objects
    spec = [(40, 1.0, ["sofa"]), (30, 2.0, ["sink"]), (38, 1.2, [])]
    out = []
    for i, (a, d, objs) in enumerate(spec):
        f = Frontier(cells=np.array([[i, 0]]), point=(i, 0), area=a, distance_m=d)
        f.objects = objs
        f.position_m = (float(i), 0.0)
        out.append(f)
    return out


def choose_with(rule: str, name: str = "hro", seen: tuple[float, ...] = ()):
    client = EvidenceReasoner()
    sel = FrontierSelector(
        PolicyConfig(name=name, affinity_weight=0.6, decision_rule=rule), FrontierConfig(), client
    )
    sel.seen_affinities = list(seen)  # affinities of earlier decisions of the episode
    return client, sel.choose(empty_far_frontiers(), "bed")


def test_paper_rule_prefers_weak_evidence_over_a_frontier_without_objects():
    _, d = choose_with("paper", seen=(0.6, 0.6))
    assert d.frontier.point == (1, 0)  # 0.3 > 1/7: the weak evidence wins


def test_prior_and_ratio_rules_score_no_evidence_by_the_expected_affinity():
    # E[S_aff] = mean(0.6, 0.6, 0.05, 0.3) = 0.3875 > 0.3: the empty frontier wins
    for rule in ("prior", "ratio"):
        _, d = choose_with(rule, seen=(0.6, 0.6))
        assert d.frontier.point == (2, 0), rule
    # first decision of an episode: E[S_aff] = mean(0.05, 0.3) = 0.175 < 0.3
    _, d = choose_with("prior")
    assert d.frontier.point == (1, 0)
    _, d = choose_with("ratio")  # lambda = 0.3 / 0.175: 0.63 against 0.5, S_MC decides
    sink = next(f for f in d.candidates if f.objects == ["sink"])
    lam = 0.3 / 0.175
    assert sink.score == pytest.approx(0.6 * lam / (1 + lam) + 0.4 * sink.mc_score)
    assert d.frontier.point == (2, 0)


def test_the_expected_affinity_is_per_episode():
    client = EvidenceReasoner()
    sel = FrontierSelector(PolicyConfig(decision_rule="prior"), FrontierConfig(), client)
    sel.choose(empty_far_frontiers(), "bed")
    assert sel.seen_affinities == pytest.approx([0.05, 0.3])  # frontiers with objects only
    sel.reset()
    assert sel.seen_affinities == []


def test_object_baseline_keeps_the_paper_rule():
    _, d = choose_with("prior", name="object", seen=(0.6, 0.6))
    assert d.frontier.point == (1, 0)


def test_oracle_room_is_asked_without_objects_and_gets_each_window():
    client = EvidenceReasoner()
    sel = FrontierSelector(PolicyConfig(name="oracle-room"), FrontierConfig(), client)
    fs = empty_far_frontiers()
    for f in fs:
        f.objects = []
    d = sel.choose(fs, "bed")
    assert d.reasoner_called and len(client.bodies) == 1
    body = client.bodies[0]
    assert body["method"] == "room"
    assert [f["window"]["centre_m"] for f in body["frontiers"]] == [
        [0.0, 0.0],
        [2.0, 0.0],
        [1.0, 0.0],
    ]
    assert body["frontiers"][0]["window"]["size_m"] == [3.0, 3.0]


def test_oracle_objects_is_asked_only_with_objects_and_gets_each_window():
    client = EvidenceReasoner()
    sel = FrontierSelector(PolicyConfig(name="oracle-objects"), FrontierConfig(), client)
    fs = empty_far_frontiers()
    for f in fs:
        f.objects = []
    assert not sel.choose(fs, "bed").reasoner_called  # like hro: no objects, no call
    fs[1].objects = ["bed"]
    d = sel.choose(fs, "bed")
    assert d.reasoner_called and len(client.bodies) == 1
    assert [f["window"]["size_m"] for f in client.bodies[0]["frontiers"]] == [[3.0, 3.0]] * 3


# -- state, and the response fields a decision keeps (written to kill mutants that lived) ----
class ZeroReasoner(EvidenceReasoner):
    """Every frontier's affinity 0 (nothing points at the target); optional extra evidence."""

    def __init__(self, evidence_extra: int = 0) -> None:
        super().__init__()
        self.extra = evidence_extra

    def affinity(self, body):
        out = super().affinity(body)
        out["affinities"] = [0.0] * len(body["frontiers"])
        if self.extra >= 0:
            out["evidence"] = out["evidence"] + [True] * self.extra
        else:
            out["evidence"] = out["evidence"][: self.extra]
        return out


def test_reset_restores_the_seed_and_the_counters() -> None:
    sel = FrontierSelector(PolicyConfig(name="random", seed=3), FrontierConfig(), None)
    first = [sel.choose(frontiers(), "bed").chosen for _ in range(12)]
    sel.calls, sel.failures, sel.seen_affinities = 5, 2, [0.5]
    sel.reset()
    assert (sel.calls, sel.failures, sel.seen_affinities) == (0, 0, [])
    assert [sel.choose(frontiers(), "bed").chosen for _ in range(12)] == first
    sel.reset(seed=11)
    other = FrontierSelector(PolicyConfig(name="random", seed=11), FrontierConfig(), None)
    assert [sel.choose(frontiers(), "bed").chosen for _ in range(12)] == [
        other.choose(frontiers(), "bed").chosen for _ in range(12)
    ]


def test_a_decision_keeps_the_target_rooms_of_the_response() -> None:
    _, d = select("hro", FakeReasoner())
    assert d.target_rooms == ["bedroom"]


@pytest.mark.parametrize("rule", ["prior", "ratio"])
def test_rules_fall_back_to_paper_when_nothing_seen_has_any_affinity(rule: str) -> None:
    """E[S_aff] = 0: the ratio is undefined, so every rule scores as `paper` does."""
    got = FrontierSelector(
        PolicyConfig(decision_rule=rule), FrontierConfig(), ZeroReasoner()
    ).choose(empty_far_frontiers(), "bed")
    paper = FrontierSelector(
        PolicyConfig(decision_rule="paper"), FrontierConfig(), ZeroReasoner()
    ).choose(empty_far_frontiers(), "bed")
    assert not got.degraded and [f.score for f in got.candidates] == pytest.approx(
        [f.score for f in paper.candidates]
    )


@pytest.mark.parametrize("extra", [2, -2])
def test_evidence_of_the_wrong_length_is_replaced_by_the_frontiers_objects(extra: int) -> None:
    sel = FrontierSelector(
        PolicyConfig(decision_rule="prior"), FrontierConfig(), ZeroReasoner(extra)
    )
    d = sel.choose(empty_far_frontiers(), "bed")
    assert not d.degraded and sel.seen_affinities == [0.0, 0.0]  # the two with objects


def test_only_the_oracle_room_policy_asks_without_objects() -> None:
    empty = frontiers()
    for f in empty:
        f.objects = []
        f.position_m = (0.0, 0.0)
    for name in ("rt", "object", "hro", "oracle-objects"):
        client = FakeReasoner()
        FrontierSelector(PolicyConfig(name=name), FrontierConfig(), client).choose(empty, "bed")
        assert client.bodies == [], name


def test_without_a_client_an_lm_decision_is_degraded_to_mixed_criteria() -> None:
    d = FrontierSelector(PolicyConfig(name="hro"), FrontierConfig(), None).choose(
        frontiers(), "bed"
    )
    assert d.degraded is True and d.error == "no reasoner client configured"
    assert d.frontier.point == (0, 0)


class NoEvidenceReasoner(EvidenceReasoner):
    """The service found no usable object on the sink frontier (evidence False there)."""

    def affinity(self, body):
        out = super().affinity(body)
        out["evidence"] = [f["objects"] == ["sofa"] for f in body["frontiers"]]
        return out


def test_the_responses_evidence_decides_which_affinities_are_seen() -> None:
    sel = FrontierSelector(
        PolicyConfig(decision_rule="prior"), FrontierConfig(), NoEvidenceReasoner()
    )
    sel.choose(empty_far_frontiers(), "bed")
    assert sel.seen_affinities == pytest.approx([0.05])  # the sofa frontier only


class ViewRefusingReasoner(FakeReasoner):
    """A service older than the request field `view`: 422 on any body that carries it (or
    `status` on every body)."""

    def __init__(self, status: int = 422) -> None:
        super().__init__()
        self.status = status

    def affinity(self, body):
        if "view" in body or self.status != 422:
            self.bodies.append(dict(body))
            raise ReasonerRequestError(self.status, "body.view: extra fields not permitted")
        return super().affinity(body)


@pytest.mark.parametrize(
    ("name", "view", "sent"),
    [
        ("hro", "partial", "partial"),
        ("hro", "whole", None),
        ("rt", "partial", None),  # a baseline, measured with whole windows
        ("object", "partial", None),  # the object method has no partial-view fit
        ("oracle-objects", "partial", None),  # answered from the scene
        ("oracle-room", "partial", None),
    ],
)
def test_window_view_decides_how_the_windows_are_sent(name: str, view: str, sent: str | None):
    client = FakeReasoner()
    policy = PolicyConfig(name=name, window_view=view)  # type: ignore[arg-type]
    fs = frontiers()
    for i, f in enumerate(fs):
        f.position_m = (float(i), 0.0)  # the oracles send each window
    FrontierSelector(policy, FrontierConfig(num_candidates=4), client).choose(fs, "bed")
    assert len(client.bodies) == 1 and client.bodies[0].get("view") == sent


def test_a_service_that_refuses_view_is_asked_about_whole_windows_from_then_on():
    client = ViewRefusingReasoner()
    policy = PolicyConfig(name="hro", window_view="partial")
    sel = FrontierSelector(policy, FrontierConfig(num_candidates=4), client)
    d = sel.choose(frontiers(), "bed")
    assert not d.degraded and sel.window_view_refused
    assert [f.affinity for f in d.candidates] == [0.1, 0.1, 0.9, 0.1]  # the answer is used
    assert [b.get("view") for b in client.bodies] == ["partial", None]
    sel.choose(frontiers(), "bed")
    assert [b.get("view") for b in client.bodies] == ["partial", None, None]
    assert sel.calls == 3  # the retry is a call of its own
    for down, asked in (
        (FakeReasoner(fail=True), 1),
        (ViewRefusingReasoner(status=500), 1),  # a server error: no retry
        (ViewRefusingReasoner(status=401), 2),  # refuses whole windows too: not about `view`
    ):
        fails = FrontierSelector(policy, FrontierConfig(num_candidates=4), down)
        assert fails.choose(frontiers(), "bed").degraded and not fails.window_view_refused
        assert len(down.bodies) == asked
