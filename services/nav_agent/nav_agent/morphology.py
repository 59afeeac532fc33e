"""Binary morphology and 8-connected components of the agent's grids, through OpenCV.

Each function gives exactly the result of the scipy.ndimage call named in its docstring (cell
for cell, labels in the same order; tests/nav_agent/test_morphology.py), and runs many times
faster on the agent's grid sizes (measured side by side by bench/bench_agent.py --morphology;
docs/PERFORMANCE.md). The structuring elements must be odd-sized; OpenCV's anchor is then the
centre, as scipy's origin 0. Out-of-grid cells count as False for dilation and erosion alike
(scipy's border_value=0; OpenCV's own default border would never erode at the edge).
`IMPLEMENTATION = "scipy"` runs the scipy calls themselves (the reference: tests and
bench/bench_agent.py compare the two on the same episodes).
"""

from __future__ import annotations

from typing import Literal, cast

import cv2
import numpy as np
from scipy import ndimage

# "opencv" (used) or "scipy" (the reference implementation, same results).
IMPLEMENTATION: Literal["opencv", "scipy"] = "opencv"
_EIGHT = np.ones((3, 3), dtype=bool)
# Cells outside the grid are False (scipy border_value=0) for dilation and erosion alike.
_BORDER = cv2.BORDER_CONSTANT


def _kernel(structure: np.ndarray) -> np.ndarray:
    h, w = structure.shape
    if h % 2 == 0 or w % 2 == 0:
        raise ValueError(f"structuring element must be odd-sized, got {h} x {w}")
    # scipy dilates with the reflected element; reflecting here keeps asymmetric ones equal.
    return np.ascontiguousarray(structure[::-1, ::-1], dtype=np.uint8)


def _u8(mask: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(mask, dtype=bool).view(np.uint8)


def binary_dilation(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    """= scipy.ndimage.binary_dilation(mask, structure=structure) (one iteration)."""
    if IMPLEMENTATION == "scipy":
        return cast(np.ndarray, ndimage.binary_dilation(mask, structure=structure))
    if mask.size == 0:
        return np.zeros(mask.shape, dtype=bool)
    out = cv2.dilate(_u8(mask), _kernel(structure), borderType=_BORDER, borderValue=0)
    return cast(np.ndarray, out.astype(bool))


def binary_closing(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    """= scipy.ndimage.binary_closing(mask, structure=structure): dilation, then erosion with
    the same element, both with out-of-grid cells False."""
    if IMPLEMENTATION == "scipy":
        return cast(np.ndarray, ndimage.binary_closing(mask, structure=structure))
    if mask.size == 0:
        return np.zeros(mask.shape, dtype=bool)
    kernel = _kernel(structure)
    dilated = cv2.dilate(_u8(mask), kernel, borderType=_BORDER, borderValue=0)
    # erosion uses the element itself (scipy's binary_erosion does not reflect it)
    out = cv2.erode(
        dilated, np.ascontiguousarray(kernel[::-1, ::-1]), borderType=_BORDER, borderValue=0
    )
    return cast(np.ndarray, out.astype(bool))


def label8(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """= scipy.ndimage.label(mask, structure=np.ones((3, 3))): 8-connected components numbered
    1..n in the raster order of each component's first cell (OpenCV numbers them in its own
    scan order, so they are renumbered: a component's first cell lies in its top row, at the
    first column of that row it holds), 0 elsewhere; int32 labels and n."""
    if IMPLEMENTATION == "scipy":
        labels, n = ndimage.label(mask, structure=_EIGHT)
        return labels, int(n)
    if mask.size == 0:
        return np.zeros(mask.shape, dtype=np.int32), 0
    n, labels, stats, _ = cv2.connectedComponentsWithStats(
        _u8(mask), connectivity=8, ltype=cv2.CV_32S
    )
    count = int(n) - 1
    if count <= 1:
        return labels, count
    tops = stats[1:, cv2.CC_STAT_TOP]
    ids = np.arange(1, count + 1, dtype=np.int32)
    first_col = np.argmax(labels[tops] == ids[:, None], axis=1)
    order = np.lexsort((first_col, tops))  # old labels (minus 1) by first cell
    new = np.zeros(count + 1, dtype=np.int32)
    new[order + 1] = np.arange(1, count + 1, dtype=np.int32)
    return new[labels], count
