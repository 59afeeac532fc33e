"""Cell-grid helpers shared by the map, the frontiers and the planner.

A `Window` is rows [r0, r1) x columns [c0, c1) of a grid; `square_window` clips one around a
cell. `disc` is the one disc of cells used everywhere (obstacle inflation, the agent's
footprint, the local policy's look-ahead); `disc_in_window` is its part that lies inside a
grid, around a cell.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

Window = tuple[int, int, int, int]  # r0, r1, c0, c1
BoolGrid = npt.NDArray[np.bool_]
FloatGrid = npt.NDArray[np.float64]
Cells = npt.NDArray[np.int64]  # (N, 2) rows, columns
AnyArray = npt.NDArray[Any]

# A cell at exactly the radius counts as inside although r * r may round just below the
# integer squared distance (0.3 / 0.05 = 5.999999999999999). The semantic map's "explored"
# disc around the agent was written without it (tolerance 0): kept so, as recorded.
DISC_TOLERANCE = 1e-9


def disc(radius_cells: float, tolerance: float = DISC_TOLERANCE) -> BoolGrid:
    """(2R + 1) x (2R + 1) mask, R = ceil(radius): cells with dr^2 + dc^2 <= r^2 + tolerance."""
    rad = math.ceil(radius_cells)
    rr, cc = np.ogrid[-rad : rad + 1, -rad : rad + 1]
    mask: BoolGrid = rr * rr + cc * cc <= radius_cells * radius_cells + tolerance
    return mask


def square_window(cell: tuple[int, int], radius: int, shape: tuple[int, ...]) -> Window:
    """The cells within `radius` (Chebyshev) of `cell`, clipped to a grid of `shape`."""
    r, c = cell
    h, w = shape[0], shape[1]
    return max(r - radius, 0), min(r + radius + 1, h), max(c - radius, 0), min(c + radius + 1, w)


def disc_in_window(
    cell: tuple[int, int],
    radius_cells: float,
    shape: tuple[int, ...],
    tolerance: float = DISC_TOLERANCE,
) -> tuple[Window, BoolGrid]:
    """The disc around `cell` clipped to a grid of `shape`: its window and its mask there."""
    d = disc(radius_cells, tolerance)
    rad = d.shape[0] // 2
    r, c = cell
    r0, r1, c0, c1 = square_window(cell, rad, shape)
    return (r0, r1, c0, c1), d[r0 - (r - rad) : r1 - (r - rad), c0 - (c - rad) : c1 - (c - rad)]


def crop(array: AnyArray, window: Window) -> AnyArray:
    """The window of a 2-D array (or of the last two axes of a stack), as a view."""
    r0, r1, c0, c1 = window
    return array[..., r0:r1, c0:c1]
