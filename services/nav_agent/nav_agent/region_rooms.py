"""P(room | region): each region of the room graph classified from all of its objects through
the reasoner's POST /room-distribution (the whole region, not a frontier's window).

`RegionRoomClassifier.classify(graph)` sends, in one request per view (split at the service's
`MAX_REQUEST_ENTRIES` entries), the regions whose object list it has not seen for that region
yet; a region whose objects and view are unchanged since its last answer is not asked again.
Regions are tracked across segmentations by their centroid cell: a region of a new graph is
the cached region whose last centroid lies inside it (the map grows, regions keep their
place), so a region renumbered by a later segmentation keeps its cache entry. A region with
no objects is not asked: its distribution is uniform with no evidence, as the service would
answer.

With `open_share` set (PolicyConfig.region_views "partial-while-open"), a region whose
frontier share exceeds it is asked as a partial view (`"view": "partial"`: the service scores
it with its partial-view fit, which does not read few objects as a small room) and a closed
one as a whole room; a region is asked again when its view changes. A belief records the view
the service says scored it (`view` of the answer; a service without a partial-view fit answers
"whole"). A service that refuses the field (4xx: one older than the `view` field) is asked as
a whole room from then on (`partial_refused`). Without `open_share` every region is asked as a
whole room (the request carries no `view`).

A reasoner failure (`ReasonerError`) leaves the affected regions without a belief (None) and
uncached, so the next call asks again; `failures` counts them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from nav_agent.contracts import RoomDistributionClient
from nav_agent.mapping.room_graph import Region, RoomGraph
from nav_agent.reasoner_client import ReasonerError, ReasonerRequestError, ReasonerResponseError

MAX_REQUEST_ENTRIES = 64  # the service's limit on `frontiers` per request
MAX_OBJECTS_PER_REGION = 16  # most-mapped categories sent (the service uses its first 12)
View = Literal["whole", "partial"]  # the request field `view` of /room-distribution


@dataclass(frozen=True)
class RoomBelief:
    """P(room | region's objects) over `rooms`; evidence False: no objects (uniform)."""

    rooms: tuple[str, ...]
    probs: tuple[float, ...]
    evidence: bool
    objects: tuple[str, ...]  # the objects it was asked with
    view: View = "whole"  # the view the service says scored it

    def prob(self, room: str) -> float:
        return self.probs[self.rooms.index(room)]


@dataclass
class _Entry:
    centroid: tuple[int, int]
    objects: tuple[str, ...]
    view: View  # the view it was asked as
    belief: RoomBelief


def region_objects(region: Region, limit: int = MAX_OBJECTS_PER_REGION) -> tuple[str, ...]:
    """The objects sent for a region: its categories, most cells first."""
    return region.objects[:limit]


def check_distribution_response(
    n: int, response: dict[str, Any]
) -> tuple[list[str], list[list[float]]]:
    """The rooms and the n distributions of a /room-distribution answer, checked."""
    rooms, dists = response.get("rooms"), response.get("distributions")
    if not isinstance(rooms, list) or not isinstance(dists, list) or len(dists) != n:
        raise ReasonerResponseError(f"expected rooms and {n} distributions, got {response!r:.200}")
    for d in dists:
        if not isinstance(d, list) or len(d) != len(rooms):
            raise ReasonerResponseError("each distribution must have one value per room")
        if not all(isinstance(p, int | float) and p >= 0 for p in d):
            raise ReasonerResponseError(f"probabilities must be numbers >= 0, got {d!r}")
    return [str(r) for r in rooms], [[float(p) for p in d] for d in dists]


class RegionRoomClassifier:
    """P(room | region) for the regions of successive room graphs, cached per region."""

    def __init__(
        self,
        client: RoomDistributionClient,
        rooms: Sequence[str] | None = None,
        open_share: float | None = None,
    ) -> None:
        self.client = client
        self.rooms = list(rooms) if rooms is not None else None  # None: the service's rooms
        self.open_share = open_share  # None: every region asked as a whole room
        self.partial_refused = False  # the service refused `view`: whole rooms from then on
        self._entries: list[_Entry] = []
        self._labels: tuple[str, ...] | None = None
        self.calls = 0  # requests sent
        self.asked = 0  # region entries sent
        self.failures = 0

    def reset(self) -> None:
        """Forget the cache (a new episode)."""
        self._entries.clear()

    def _entry_for(self, graph: RoomGraph, region: Region) -> _Entry | None:
        for entry in self._entries:
            if graph.region_at(entry.centroid) == region.id:
                return entry
        return None

    def classify(self, graph: RoomGraph) -> dict[int, RoomBelief | None]:
        """Belief per region id (None where the reasoner failed)."""
        out: dict[int, RoomBelief | None] = {}
        ask: list[Region] = []
        for region in graph.regions:
            objects = region_objects(region)
            entry = self._entry_for(graph, region)
            if entry is not None and entry.objects == objects and entry.view == self.view(region):
                entry.centroid = region.centroid
                out[region.id] = entry.belief
            elif not objects and self._labels is not None:
                out[region.id] = self._store(entry, region, self._uniform(), self.view(region))
            else:
                ask.append(region)
        for view in ("whole", "partial"):  # one request per view (a request has one view)
            same = [r for r in ask if self.view(r) == view]
            for start in range(0, len(same), MAX_REQUEST_ENTRIES):
                out.update(self._ask(graph, same[start : start + MAX_REQUEST_ENTRIES], view))
        return out

    def view(self, region: Region) -> View:
        """The view a region is asked as (module docstring)."""
        if self.partial_refused:
            return "whole"
        if self.open_share is not None and region.frontier_share > self.open_share:
            return "partial"
        return "whole"

    def _uniform(self) -> RoomBelief:
        assert self._labels is not None
        n = len(self._labels)
        return RoomBelief(self._labels, tuple(1.0 / n for _ in range(n)), False, ())

    def _store(
        self, entry: _Entry | None, region: Region, belief: RoomBelief, asked: View
    ) -> RoomBelief:
        """Cache `belief` for `region` as asked with view `asked` (replacing `entry`)."""
        if entry is not None:
            self._entries.remove(entry)
        self._entries.append(_Entry(region.centroid, belief.objects, asked, belief))
        return belief

    def _ask(
        self, graph: RoomGraph, regions: list[Region], view: View
    ) -> dict[int, RoomBelief | None]:
        body: dict[str, Any] = {
            "frontiers": [{"objects": list(region_objects(r))} for r in regions]
        }
        if self.rooms is not None:
            body["rooms"] = self.rooms
        if view != "whole":
            body["view"] = view
        self.calls += 1
        self.asked += len(regions)
        try:
            response = self.client.room_distribution(body)
            rooms, dists = check_distribution_response(len(regions), response)
        except ReasonerRequestError as exc:
            if view == "partial" and 400 <= exc.status < 500:
                answered = self._ask(graph, regions, "whole")
                # answered without `view`: a service older than the field
                self.partial_refused = any(b is not None for b in answered.values())
                return answered
            self.failures += 1
            return {r.id: None for r in regions}
        except ReasonerError:
            self.failures += 1
            return {r.id: None for r in regions}
        self._labels = tuple(rooms)
        served: View = "partial" if response.get("view") == "partial" else "whole"
        out: dict[int, RoomBelief | None] = {}
        for region, dist in zip(regions, dists, strict=True):
            objects = region_objects(region)
            belief = RoomBelief(self._labels, tuple(dist), bool(objects), objects, served)
            out[region.id] = self._store(self._entry_for(graph, region), region, belief, view)
        return out
