"""Room adjacency (/room-adjacency): P(b | a, S), the type of the room on the other side of a
door or opening of a room of type a, given the types S the house has already shown.

An `AdjacencyScorer` gives score(b | a) in log space for each from-room a over the room list
(the runtime's LM scorer: `equations.adjacency_scores` of the adjacency prompt,
`prompts.adjacency_prompt`). `RoomAdjacency` asks it for every room of the list as a from
room at once (|rooms|^2 prompts, once per room list), pools both directions of each pair
(`equations.symmetric_adjacency`), adds the seen-room rule (`equations.seen_room_scores`),
takes the softmax (`equations.adjacency_posterior`) and caches the pooled scores per
(scorer, from room, room list) and the distributions per (scorer, from room, room list, seen
set), so a warm request is a table lookup.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import Protocol

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain import equations
from room_reasoner.domain.classifier import ServedBy
from room_reasoner.domain.labels import normalize_label
from room_reasoner.domain.schemas import RoomAdjacencyRequest, RoomAdjacencyResponse

# Called with (cache name, hit) on every cache lookup (as domain.reasoner.LookupCounter).
CountLookup = Callable[[str, bool], None]


class AdjacencyMemo(Protocol):
    """A key-value cache of float tuples (runtime.cache.LRUCache is one)."""

    def get(self, key: Hashable) -> tuple[float, ...] | None: ...

    def put(self, key: Hashable, value: tuple[float, ...]) -> None: ...


class AdjacencyScorer(Protocol):
    """score(b | a) of room types. Thread-safe and deterministic (results are cached)."""

    @property
    def served_by(self) -> ServedBy: ...

    def adjacency_scores(
        self, from_rooms: Sequence[str], rooms: Sequence[str]
    ) -> list[list[float]]:
        """One row per from room, one log-space score per room of `rooms`, in order."""
        ...

    def close(self) -> None: ...


def _no_count(cache: str, hit: bool) -> None:
    """A CountLookup that counts nothing."""


class RoomAdjacency:
    """The /room-adjacency answers over an AdjacencyScorer, with its two caches."""

    def __init__(
        self,
        scorer: AdjacencyScorer,
        *,
        memo: AdjacencyMemo,
        count_lookup: CountLookup = _no_count,
    ) -> None:
        self.scorer = scorer
        self._memo = memo
        self._count = count_lookup

    def _key(self, *parts: object) -> tuple[object, ...]:
        served = self.scorer.served_by
        return (served.backend, served.model, served.scoring, *parts)

    def scores(self, from_rooms: Sequence[str], rooms: tuple[str, ...]) -> list[list[float]]:
        """The pooled score_sym(a, b) per from room (normalised labels, of `rooms`): cached,
        else the whole room list's matrix in one scorer call."""
        found: dict[str, tuple[float, ...]] = {}
        for a in dict.fromkeys(from_rooms):
            cached = self._memo.get(self._key("scores", a, rooms))
            if cached is not None:
                found[a] = cached
        if len(found) < len(set(from_rooms)):
            matrix = self.scorer.adjacency_scores(list(rooms), rooms)
            for a, row in zip(rooms, equations.symmetric_adjacency(matrix), strict=True):
                found[a] = tuple(row)
                self._memo.put(self._key("scores", a, rooms), found[a])
        return [list(found[a]) for a in from_rooms]

    def distributions(
        self, from_rooms: Sequence[str], rooms: tuple[str, ...], seen: tuple[str, ...]
    ) -> list[list[float]]:
        """P(b | a, S) per from room: cached per (a, rooms, S), else from the scores."""
        out: dict[str, tuple[float, ...]] = {}
        for a in dict.fromkeys(from_rooms):
            cached = self._memo.get(self._key("distribution", a, rooms, seen))
            self._count("adjacency", cached is not None)
            if cached is not None:
                out[a] = cached
        todo = [a for a in dict.fromkeys(from_rooms) if a not in out]
        if todo:
            mask = [r in seen for r in rooms]
            for a, row in zip(todo, self.scores(todo, rooms), strict=True):
                scores = equations.seen_room_scores(row, mask)
                out[a] = tuple(equations.adjacency_posterior(scores))
                self._memo.put(self._key("distribution", a, rooms, seen), out[a])
        return [list(out[a]) for a in from_rooms]

    def answer(self, req: RoomAdjacencyRequest) -> RoomAdjacencyResponse:
        """The response to a validated request (its rooms are the list's: the schema checks)."""
        rooms = tuple(normalize_label(r) for r in req.rooms) if req.rooms else DEFAULT_ROOMS
        from_rooms = [normalize_label(a) for a in req.from_rooms]
        named = {normalize_label(r) for r in req.seen_rooms or []}
        seen = tuple(r for r in rooms if r in named)
        served = self.scorer.served_by
        return RoomAdjacencyResponse(
            rooms=list(rooms),
            from_rooms=from_rooms,
            seen_rooms=list(seen),
            distributions=self.distributions(from_rooms, rooms, seen),
            model=served.model,
            backend=served.backend,
            scoring=served.scoring,
        )

    def close(self) -> None:
        self.scorer.close()
