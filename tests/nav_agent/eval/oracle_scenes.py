"""The two-room test house of the oracle tests: a kitchen around the start, a bedroom 4-10 m
ahead (heading 0 looks along -z: forward f -> z = -f, left l -> x = -l)."""

from __future__ import annotations

import numpy as np

from nav_agent.sim import Episode, Scene


def square(x0: float, z0: float, x1: float, z1: float) -> np.ndarray:
    return np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]], dtype=float)


def house() -> Scene:
    rooms = [("Bedroom", square(-5, -10, 5, -4)), ("Kitchen", square(-5, -4, 5, 4))]
    return Scene("h", "procthor", "test", build=lambda: None, rooms=rooms)  # type: ignore[arg-type,return-value]


def episode() -> Episode:
    return Episode("e", "h", goal=3, start_position=(0.0, 0.0, 0.0), start_heading=0.0)
