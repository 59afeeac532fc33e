"""Stage oracles of `hro-rooms`: the same policy with one more of its estimates told the truth,
so that the SPL between two of them is what that estimate loses.

`hro-rooms` estimates the room beyond each frontier in four stages: it segments the map into
regions, classifies each region from its objects (/room-distribution), calls each frontier
same-room or new-room, and looks past a new-room frontier with the door prior
(/room-adjacency). The stage oracles replace, in order:

- `oracle-region-rooms`: each region's room belief is the true room type under the region
  (the share of its sample points in each room polygon, smoothed as the other oracles do)
  instead of P(room | region's objects). A region without objects is told its room too
  (evidence: a sample point lies in a room), so the truth also reaches what the regions'
  beliefs feed: the explored-type discount and the seen rooms sent with /room-adjacency. The
  segmentation, the calls and the door prior's scoring are the agent's.
- `oracle-openings`: also the true same-room / new-room call: a frontier continues its region
  when the room polygon holding most of its beyond points (`room_beyond.beyond_cells`) is the
  one holding most of the region's points, and opens into a new room otherwise; where either
  polygon is unknown (points outside every room) the agent's own call stays. A told call is
  certain (`FrontierRoom.p_new` 0 or 1) under either `beyond_call`; an untold one is weighed
  like the agent's (`calibrated`) or taken as true (`width`).
- `oracle-map-rooms`: also the true segmentation: the regions are the room polygons on the
  agent's free space (each free cell labelled by the polygon that holds it; cells outside
  every room belong to no region), so every stage but the door prior is true.

Beside the chain, `oracle-segmentation` is `hro-rooms` on the true segmentation only (the
regions classified from their objects, the agent's calls): what a perfect segmentation alone
would buy.

Between `oracle-map-rooms` and `oracle-beyond` (the true room past every frontier) remain the
door prior's guess of the room past a new-room frontier, the explored-type discount (which
`oracle-beyond` does not apply) and the frontiers whose truth is unknown (no beyond points, or
points outside every room: the agent's call stays); between `oracle-openings` and
`oracle-map-rooms`, what the agent's segmentation gets wrong.

The agent asks the truth the way `oracle-beyond` does, through its reasoner client, in
start-frame metres, never through the simulator: `region_rooms` with each region's sample
points (its cells every `REGION_SAMPLE_M` along both axes) and `room_beyond`
with each frontier's beyond points; both answers carry `room_ids` (the index of the majority
polygon, None where no point lies in a room). `cell_rooms` answers the polygon index of each
free cell (-1: none), in process only (an (N, 2) array of points). The evaluation harness
builds that client (`nav_agent.eval.oracle_stages`): the truth from the scene, everything else
from the service.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from nav_agent.frontiers import Frontier
from nav_agent.mapping.frontier_rooms import FrontierRoom, Opening
from nav_agent.mapping.room_graph import RoomGraph, segmentation_graph
from nav_agent.mapping.room_segmentation import RoomSegmentation, map_free_space
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.reasoner_client import ReasonerResponseError
from nav_agent.region_rooms import RoomBelief, check_distribution_response, region_objects

STAGE_ORACLES = (
    "oracle-region-rooms",
    "oracle-openings",
    "oracle-map-rooms",
    "oracle-segmentation",
)
TRUE_REGION_ORACLES = ("oracle-region-rooms", "oracle-openings", "oracle-map-rooms")
TRUE_CALL_ORACLES = ("oracle-openings", "oracle-map-rooms")  # the same-room call told
TRUE_SEGMENTATION_ORACLES = ("oracle-map-rooms", "oracle-segmentation")
REGION_SAMPLE_M = 0.25  # spacing of a region's sample points (every 5th cell at 5 cm cells)

Points = list[tuple[float, float]]
ToMetres = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class TrueRegions:
    """The truth under the regions of one room graph."""

    beliefs: dict[int, RoomBelief | None]
    room_ids: dict[int, int | None]  # region id -> index of its majority room polygon


def region_points_m(graph: RoomGraph, to_metres: ToMetres, cell_size_m: float) -> dict[int, Points]:
    """Per region id, its sample points in start-frame (forward, left) metres: the region's
    cells on a grid of `REGION_SAMPLE_M` spacing, or all of its cells when that grid misses a
    small region."""
    out: dict[int, Points] = {}
    labels = graph.labels
    step = max(1, round(REGION_SAMPLE_M / cell_size_m))
    grid = np.zeros(labels.shape, dtype=bool)
    grid[::step, ::step] = True
    for region in graph.regions:
        mask = labels == region.id
        rows, cols = np.nonzero(mask & grid)
        if rows.size == 0:
            rows, cols = np.nonzero(mask)
        fwd, left = to_metres(rows + graph.origin[0], cols + graph.origin[1])
        out[region.id] = [(float(a), float(b)) for a, b in zip(fwd, left, strict=True)]
    return out


def _room_ids(response: dict[str, Any], n: int) -> list[int | None]:
    ids = response.get("room_ids")
    if not isinstance(ids, list) or len(ids) != n:
        raise ReasonerResponseError(f"expected {n} room_ids, got {response!r:.200}")
    if not all(i is None or (isinstance(i, int) and i >= 0) for i in ids):
        raise ReasonerResponseError(f"room_ids must be polygon indices or null, got {ids!r:.200}")
    return list(ids)


def true_regions(client: Any, graph: RoomGraph, points: Mapping[int, Points]) -> TrueRegions:
    """The client's `region_rooms` answer for every region of the graph."""
    ask = getattr(client, "region_rooms", None)
    if ask is None:
        raise ReasonerResponseError("a stage oracle needs a client with region_rooms")
    regions = list(graph.regions)
    body = {"regions": [{"points_m": [list(p) for p in points.get(r.id, [])]} for r in regions]}
    response = ask(body)
    rooms, dists = check_distribution_response(len(regions), response)
    evidence = response.get("evidence") or [True] * len(regions)
    if not isinstance(evidence, list) or len(evidence) != len(regions):
        raise ReasonerResponseError(f"expected {len(regions)} evidence flags, got {evidence!r:.80}")
    ids = _room_ids(response, len(regions))
    beliefs: dict[int, RoomBelief | None] = {
        r.id: RoomBelief(tuple(rooms), tuple(d), bool(e), region_objects(r))
        for r, d, e in zip(regions, dists, evidence, strict=True)
    }
    return TrueRegions(beliefs, {r.id: i for r, i in zip(regions, ids, strict=True)})


def true_openings(
    client: Any,
    cands: Sequence[Frontier],
    calls: Sequence[FrontierRoom],
    truth: TrueRegions,
    here: int,
) -> list[FrontierRoom]:
    """The calls with the true same-room / new-room answer where the truth knows it (module
    docstring); a frontier bordering no region is judged against the region the agent is in
    (`here`), as the estimator looks past it from there."""
    ask = getattr(client, "room_beyond", None)
    if ask is None:
        raise ReasonerResponseError("oracle-openings needs a client with room_beyond")
    body = {"frontiers": [{"points_m": [list(p) for p in f.beyond_m or []]} for f in cands]}
    beyond = _room_ids(ask(body), len(cands))
    out = []
    for call, past in zip(calls, beyond, strict=True):
        region = call.region or here
        own = truth.room_ids.get(region) if region else None
        if own is None or past is None:
            out.append(call)
            continue
        opening: Opening = "same-room" if own == past else "new-room"
        told = 0.0 if opening == "same-room" else 1.0  # certain, under either beyond_call
        out.append(replace(call, region=region, opening=opening, p_new=told))
    return out


def true_segmentation(client: Any, semantic_map: SemanticMap) -> RoomSegmentation | None:
    """The room polygons on the map's free space (labels 1..count in the order the polygons
    first appear in the client's answer; 0 outside every room); None before any update."""
    found = map_free_space(semantic_map)
    ask = getattr(client, "cell_rooms", None)
    if ask is None:
        raise ReasonerResponseError("the true segmentation needs a client with cell_rooms")
    if found is None:
        return None
    window, free = found
    rows, cols = np.nonzero(free)
    fwd, left = semantic_map.to_metres(rows + window[0], cols + window[2])
    ids = np.asarray(ask({"points_m": np.stack([fwd, left], axis=1)})["room_ids"])
    if ids.shape != rows.shape:
        raise ReasonerResponseError(f"cell_rooms: {ids.shape} ids for {rows.size} cells")
    labels = np.zeros(free.shape, dtype=np.int32)
    present = [int(i) for i in dict.fromkeys(ids.tolist()) if i >= 0]
    for k, polygon in enumerate(present, start=1):
        hit = ids == polygon
        labels[rows[hit], cols[hit]] = k
    return RoomSegmentation(labels, len(present), window)


def true_room_graph(
    client: Any, semantic_map: SemanticMap, names: Sequence[str]
) -> RoomGraph | None:
    """The room graph of `true_segmentation` (objects, boundaries, doorways as for the agent's)."""
    seg = true_segmentation(client, semantic_map)
    if seg is None or seg.count == 0:
        return None
    return segmentation_graph(semantic_map, seg, names)
