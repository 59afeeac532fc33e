"""Regions classified through /room-distribution, cached per region (fake reasoners)."""

from __future__ import annotations

import json
from typing import Any

import httpx
import numpy as np
import pytest
from cue_rooms import ROOMS, cue_distributions
from fake_clock import Clock, mock_client

from nav_agent.mapping.room_graph import Region, RoomGraph
from nav_agent.reasoner_client import (
    InProcessReasonerClient,
    ReasonerRequestError,
    ReasonerResponseError,
    ReasonerUnavailable,
)
from nav_agent.region_rooms import (
    MAX_REQUEST_ENTRIES,
    RegionRoomClassifier,
    check_distribution_response,
)


class FakeReasoner:
    """/room-distribution: 0.8 on the room of the first cue object, uniform without one."""

    def __init__(self, fail: bool = False) -> None:
        self.bodies: list[dict[str, Any]] = []
        self.fail = fail

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        if self.fail:
            raise ReasonerUnavailable("down")
        self.bodies.append(body)
        return {
            "rooms": body.get("rooms", ROOMS),
            "distributions": cue_distributions(body["frontiers"]),
        }


def region(rid: int, centroid: tuple[int, int], objects: tuple[str, ...]) -> Region:
    return Region(rid, 4.0, centroid, objects, tuple(10 for _ in objects), 100, 10)


def graph(labels: np.ndarray, *regions: Region) -> RoomGraph:
    return RoomGraph(tuple(regions), (), labels, (0, 0))


def halves(left: int = 1, right: int = 2) -> np.ndarray:
    labels = np.zeros((10, 20), dtype=np.int32)
    labels[:, :10] = left
    labels[:, 10:] = right
    return labels


def test_regions_are_asked_once_until_their_objects_change():
    fake = FakeReasoner()
    clf = RegionRoomClassifier(fake)
    g1 = graph(halves(), region(1, (5, 5), ("bed", "lamp")), region(2, (5, 15), ("fridge",)))
    out = clf.classify(g1)
    assert out[1] is not None and out[1].prob("bedroom") == pytest.approx(0.8)
    assert out[2] is not None and out[2].prob("kitchen") == pytest.approx(0.8)
    assert fake.bodies == [{"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": ["fridge"]}]}]
    # the next segmentation renumbers the regions (2 on the left now): nothing is asked
    g2 = graph(halves(2, 1), region(2, (5, 4), ("bed", "lamp")), region(1, (5, 16), ("fridge",)))
    again = clf.classify(g2)
    assert len(fake.bodies) == 1
    assert again[2] == out[1] and again[1] == out[2]
    # the right region gains an object: only it is asked again
    g3 = graph(
        halves(2, 1), region(2, (5, 4), ("bed", "lamp")), region(1, (5, 16), ("toilet", "fridge"))
    )
    third = clf.classify(g3)
    assert fake.bodies[1] == {"frontiers": [{"objects": ["toilet", "fridge"]}]}
    assert third[1] is not None and third[1].prob("bathroom") == pytest.approx(0.8)
    assert (clf.calls, clf.asked) == (2, 3)
    clf.reset()
    clf.classify(g3)
    assert clf.calls == 3


def closed(r: Region) -> Region:
    """The region with no boundary cell touching unexplored space (frontier share 0)."""
    return Region(r.id, r.area_m2, r.centroid, r.objects, r.object_cells, r.boundary_cells, 0)


def test_open_regions_are_asked_as_partial_views_and_again_once_closed():
    fake = ViewReasoner()
    clf = RegionRoomClassifier(fake, open_share=0.05)
    left, right = region(1, (5, 5), ("bed",)), region(2, (5, 15), ("fridge",))  # share 0.1
    out = clf.classify(graph(halves(), left, closed(right)))
    assert fake.bodies == [
        {"frontiers": [{"objects": ["fridge"]}]},  # closed: a whole room, no view sent
        {"frontiers": [{"objects": ["bed"]}], "view": "partial"},
    ]
    assert out[1] is not None and out[1].view == "partial"
    assert out[2] is not None and out[2].view == "whole"
    clf.classify(graph(halves(), left, closed(right)))
    assert len(fake.bodies) == 2  # unchanged: from the cache
    clf.classify(graph(halves(), closed(left), closed(right)))
    assert fake.bodies[2] == {"frontiers": [{"objects": ["bed"]}]}  # closed now: asked again
    everything_whole = RegionRoomClassifier(FakeReasoner())
    assert everything_whole.view(left) == "whole" and clf.view(left) == "partial"


class ViewReasoner(FakeReasoner):
    """Answers with the `view` it served: `partial_fit` False serves every request as whole;
    `strict` refuses the field with a 422, as a service older than it."""

    def __init__(self, partial_fit: bool = True, strict: bool = False) -> None:
        super().__init__()
        self.partial_fit, self.strict = partial_fit, strict

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        if self.strict and "view" in body:
            self.bodies.append(body)
            raise ReasonerRequestError(422, "extra field not permitted: view")
        out = super().room_distribution(body)
        partial = body.get("view") == "partial" and self.partial_fit
        return out | {"view": "partial" if partial else "whole"}


def test_beliefs_record_the_view_the_service_served():
    left = region(1, (5, 5), ("bed",))  # open
    for partial_fit, want in ((True, "partial"), (False, "whole")):
        out = RegionRoomClassifier(ViewReasoner(partial_fit), open_share=0.05).classify(
            graph(halves(), left)
        )
        assert out[1] is not None and out[1].view == want


def test_a_service_that_refuses_the_view_is_asked_about_whole_rooms_from_then_on():
    fake = ViewReasoner(strict=True)
    clf = RegionRoomClassifier(fake, open_share=0.05)
    out = clf.classify(graph(halves(), region(1, (5, 5), ("bed",))))
    assert out[1] is not None and out[1].prob("bedroom") == pytest.approx(0.8)
    assert [("view" in b) for b in fake.bodies] == [True, False]  # refused, then asked whole
    assert clf.partial_refused and clf.failures == 0
    clf.classify(graph(halves(), region(1, (5, 5), ("bed",))))  # cached as asked: whole
    assert len(fake.bodies) == 2
    clf.classify(graph(halves(), region(1, (5, 5), ("bed", "lamp"))))
    assert "view" not in fake.bodies[-1] and len(fake.bodies) == 3


class RefusingReasoner(FakeReasoner):
    """A service that answers every request 401 (a missing API key, not a missing field)."""

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        self.bodies.append(body)
        raise ReasonerRequestError(401, "missing X-API-Key")


def test_a_4xx_that_also_refuses_whole_rooms_is_not_taken_for_a_missing_view():
    fake = RefusingReasoner()
    clf = RegionRoomClassifier(fake, open_share=0.05)
    out = clf.classify(graph(halves(), region(1, (5, 5), ("bed",))))
    assert out[1] is None and clf.failures == 1 and not clf.partial_refused
    assert [("view" in b) for b in fake.bodies] == [True, False]


def test_regions_without_objects_are_uniform_and_not_asked_once_rooms_are_known():
    fake = FakeReasoner()
    clf = RegionRoomClassifier(fake, rooms=ROOMS)
    first = clf.classify(graph(halves(), region(1, (5, 5), ()), region(2, (5, 15), ("bed",))))
    # before any answer the rooms are unknown: the empty region goes with the request
    assert first[1] is not None and not first[1].evidence
    assert fake.bodies[0]["rooms"] == ROOMS
    clf.reset()
    out = clf.classify(graph(halves(), region(1, (5, 5), ()), region(2, (5, 15), ("fridge",))))
    assert fake.bodies[1]["frontiers"] == [{"objects": ["fridge"]}]
    assert out[1] is not None and out[1].probs == pytest.approx((1 / 3,) * 3)


def test_failures_leave_regions_uncached_and_requests_are_split():
    down = FakeReasoner(fail=True)
    clf = RegionRoomClassifier(down)
    out = clf.classify(graph(halves(), region(1, (5, 5), ("bed",))))
    assert out == {1: None} and clf.failures == 1
    down.fail = False
    assert clf.classify(graph(halves(), region(1, (5, 5), ("bed",))))[1] is not None
    many = np.arange(1, 71, dtype=np.int32).reshape(7, 10)
    regions = [region(i + 1, (i // 10, i % 10), ("bed",)) for i in range(70)]
    fresh = FakeReasoner()
    RegionRoomClassifier(fresh).classify(graph(many, *regions))
    assert [len(b["frontiers"]) for b in fresh.bodies] == [MAX_REQUEST_ENTRIES, 6]


def test_responses_are_checked():
    with pytest.raises(ReasonerResponseError, match="2 distributions"):
        check_distribution_response(2, {"rooms": ROOMS, "distributions": [[1, 0, 0]]})
    with pytest.raises(ReasonerResponseError, match="one value per room"):
        check_distribution_response(1, {"rooms": ROOMS, "distributions": [[1, 0]]})
    with pytest.raises(ReasonerResponseError, match=">= 0"):
        check_distribution_response(1, {"rooms": ROOMS, "distributions": [[1, -1, 0]]})


def test_both_clients_post_room_distribution():
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append((request.url.path, json.loads(request.content)))
        return httpx.Response(200, json={"rooms": ROOMS, "distributions": [[0.8, 0.1, 0.1]]})

    http = mock_client(handler, Clock())
    clf = RegionRoomClassifier(http)
    assert clf.classify(graph(halves(), region(1, (5, 5), ("bed",))))[1] is not None
    assert seen == [("/v1/room-distribution", {"frontiers": [{"objects": ["bed"]}]})]
    inproc = RegionRoomClassifier(InProcessReasonerClient(reasoner=FakeReasoner()))
    belief = inproc.classify(graph(halves(), region(1, (5, 5), ("toilet",))))[1]
    assert belief is not None and belief.prob("bathroom") == pytest.approx(0.8)
