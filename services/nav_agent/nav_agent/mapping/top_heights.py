"""Per-cell top heights of the semantic map: the highest obstacle point and the highest point of
the counted category (the agent's target) seen in each cell.

Stored as uint8 in `MapConfig.top_height_step_m` steps (2 cm: up to 5.1 m), rounded up, fused
over frames by a cell-wise max; 0 where no point was seen. The stop rule uses them to tell a
low stand under a tv from a wall (`planning.stop_rule`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from nav_agent.grid import Window, crop

TopLayer = Literal["obstacle", "target"]


def height_steps(up_m: np.ndarray, step_m: float) -> np.ndarray:
    """Point heights as uint8 steps of `step_m`, rounded up (0 at or below the floor, 255 at
    the top of the range)."""
    steps = np.ceil(np.asarray(up_m, dtype=np.float64) / step_m)
    return np.clip(steps, 0, 255).astype(np.uint8)


def cell_max(cells: np.ndarray, steps: np.ndarray, n: int) -> np.ndarray:
    """(n,) uint8: the largest of `steps` that falls in each flat cell index (0 for none)."""
    out = np.zeros(n, dtype=np.uint8)
    np.maximum.at(out, cells, steps)
    return out


class TopHeights:
    """The two top-height layers of an M x M map."""

    def __init__(self, cells: int, step_m: float) -> None:
        self.step_m = step_m
        self.obstacle = np.zeros((cells, cells), dtype=np.uint8)
        self.target = np.zeros((cells, cells), dtype=np.uint8)

    def reset(self) -> None:
        self.obstacle[:] = 0
        self.target[:] = 0

    def fuse(self, layer: TopLayer, window: Window, tops: np.ndarray) -> None:
        """Cell-wise max of the window's new (h, w) uint8 tops into the layer."""
        r0, r1, c0, c1 = window
        dst = self._layer(layer)[r0:r1, c0:c1]
        np.maximum(dst, tops, out=dst)

    def metres(self, window: Window, layer: TopLayer = "obstacle") -> np.ndarray:
        """The window's top heights in metres (0 where none)."""
        return crop(self._layer(layer), window).astype(np.float32) * np.float32(self.step_m)

    def _layer(self, layer: TopLayer) -> np.ndarray:
        layers = {"obstacle": self.obstacle, "target": self.target}
        if layer not in layers:
            raise ValueError(f"top heights of {layer!r}: expected one of {sorted(layers)}")
        return layers[layer]
