"""Same room or new room: does a frontier continue the region it borders (the unexplored
part of the same room) or open into another room (through a doorway or narrow passage)?

- The region a frontier borders: the most frequent region among the regions owning its
  cells (each frontier cell takes the nearest region cell within `reach_m`, as objects do in
  the room graph); 0 when none is that close.
- Its opening width: twice the largest distance, over the frontier's cells, to the nearest
  mapped obstacle or collision mark, in the space that may be free (free or unexplored). At
  a doorway the jambs are close on both sides (about half the door's width); along the open
  side of a partly seen room the nearest obstacle is far.
- The call: "new-room" when the opening is narrower than `passage_width_m` (a doorway or a
  narrow passage), else "same-room". A frontier that borders no region is "new-room".
- How far to trust it (`new_room_probability`): on the tuning houses' frontiers 64 % of the
  narrow calls and 43 % of the wide ones opened into a new room; the call is weak evidence.

All cells are map cells; `walls` is the agent map's obstacle mask (with collision marks) over
the room graph's window.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from nav_agent.grid import Cells
from nav_agent.mapping.room_graph import RoomGraph, object_owner
from nav_agent.mapping.room_segmentation import distance_to_blocked

Opening = Literal["same-room", "new-room"]
PASSAGE_WIDTH_M = 1.5  # openings narrower than this are doorways / passages (chosen on the
# tuning episodes, docs/results/2026-12-22-room-segmentation/frontier_rooms)
REACH_M = 0.3  # a frontier cell borders the nearest region cell this close
# How often the call is right: the share of truly new rooms among the frontiers of `nearest`
# episodes' snapshots (every 25 steps) on the tuning houses (procthor-dev train 20 episodes +
# procthor-large 58; 1,891 frontiers with a truth), by call, with the regions of the agent's
# segmentation (`segment_explored_rooms`, its defaults) (bench/eval_frontier_rooms.py
# --tuning-episodes 58, docs/results/2026-12-22-partial-map-rooms; 0.71 / 0.58 with the 5 cm
# segmentation without margin before).
P_NEW_IF_NARROW = 0.64
P_NEW_IF_WIDE = 0.43


@dataclass(frozen=True)
class FrontierRoom:
    region: int  # the region the frontier borders (0: none)
    opening: Opening
    width_m: float  # the opening's width (module docstring)
    p_new: float | None = None  # P(new room) when known (a stage oracle's told call: 0 or 1)


def new_room_probability(call: FrontierRoom) -> float:
    """P(the frontier opens into a new room | its call): the call's own `p_new` when set, else
    the tuning share of new rooms among frontiers with that call; 1 for a frontier that borders
    no region."""
    if call.p_new is not None:
        return call.p_new
    if call.region == 0:
        return 1.0
    return P_NEW_IF_NARROW if call.opening == "new-room" else P_NEW_IF_WIDE


def frontier_region(owner: np.ndarray, cells: Cells, origin: tuple[int, int]) -> int:
    """The most frequent owning region of the frontier's cells inside the window (0: none)."""
    r = cells[:, 0] - origin[0]
    c = cells[:, 1] - origin[1]
    ok = (r >= 0) & (r < owner.shape[0]) & (c >= 0) & (c < owner.shape[1])
    regions = owner[r[ok], c[ok]]
    regions = regions[regions > 0]
    if regions.size == 0:
        return 0
    return int(np.bincount(regions).argmax())


def opening_width_m(
    clearance_cells: np.ndarray, cells: Cells, origin: tuple[int, int], cell_size_m: float
) -> float:
    """Twice the largest clearance over the frontier's cells inside the window, in metres."""
    r = cells[:, 0] - origin[0]
    c = cells[:, 1] - origin[1]
    ok = (r >= 0) & (r < clearance_cells.shape[0]) & (c >= 0) & (c < clearance_cells.shape[1])
    if not ok.any():
        return 0.0
    return 2.0 * float(clearance_cells[r[ok], c[ok]].max()) * cell_size_m


def frontier_rooms(
    graph: RoomGraph,
    walls: np.ndarray,
    frontier_cells: Sequence[Cells],
    cell_size_m: float,
    passage_width_m: float = PASSAGE_WIDTH_M,
    reach_m: float = REACH_M,
) -> list[FrontierRoom]:
    """The same-room / new-room call of each frontier (module docstring)."""
    if walls.shape != graph.labels.shape:
        raise ValueError(
            f"walls {walls.shape} do not match the room graph's window {graph.labels.shape}"
        )
    if passage_width_m <= 0 or reach_m < 0:
        raise ValueError("passage_width_m must be > 0 and reach_m >= 0")
    owner = object_owner(graph.labels, reach_m / cell_size_m)
    # outside the window is unknown, hence possibly free: pad with free cells before measuring
    pad = int(np.ceil(passage_width_m / cell_size_m))
    maybe_free = np.pad(~walls.astype(bool), pad, constant_values=True)
    clearance = distance_to_blocked(maybe_free)[pad:-pad, pad:-pad]
    out = []
    for cells in frontier_cells:
        region = frontier_region(owner, cells, graph.origin)
        width = opening_width_m(clearance, cells, graph.origin, cell_size_m)
        narrow = region == 0 or width < passage_width_m
        out.append(FrontierRoom(region, "new-room" if narrow else "same-room", width))
    return out
