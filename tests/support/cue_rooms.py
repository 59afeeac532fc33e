"""The cue-object room classifier the room-graph tests fake /room-distribution with: over
ROOMS, 0.8 on the room of an entry's first cue object (0.1 on the others), uniform without one."""

from __future__ import annotations

from typing import Any

ROOMS = ["bedroom", "kitchen", "bathroom"]
CUE = {"bed": 0, "fridge": 1, "toilet": 2}


def cue_distributions(entries: list[dict[str, Any]]) -> list[list[float]]:
    """One distribution per /room-distribution entry (its `objects`)."""
    dists = []
    for entry in entries:
        cues = [CUE[o] for o in entry["objects"] if o in CUE]
        d = [0.1] * len(ROOMS) if cues else [1 / len(ROOMS)] * len(ROOMS)
        if cues:
            d[cues[0]] = 0.8
        dists.append(d)
    return dists
