"""Colours: one per category for the RGB sensor and the top-down map, plus structure colours."""

from __future__ import annotations

import colorsys
from functools import lru_cache

import numpy as np

from ..categories import load_categories

GOLDEN_RATIO_HUE_STEP = 0.618033988749895  # spreads successive category hues evenly
WALL_RGB = (0.78, 0.76, 0.72)
FLOOR_RGB = (0.55, 0.45, 0.35)
CEILING_RGB = (0.92, 0.92, 0.90)
SUPPORT_RGB = (0.45, 0.36, 0.30)  # unlabelled furniture under / in front of objects (Gibson)
BACKGROUND_RGB = (0.0, 0.0, 0.0)


@lru_cache(maxsize=1)
def category_colors() -> np.ndarray:
    """(num_categories + 1, 3) float32 RGB in [0, 1]; row = category id, row 0 = wall grey."""
    n = len(load_categories().names)
    colors = np.zeros((n, 3), dtype=np.float32)
    colors[0] = WALL_RGB
    for i in range(1, n):
        hue = (i * GOLDEN_RATIO_HUE_STEP) % 1.0
        sat = 0.75 if i % 2 else 0.55
        colors[i] = colorsys.hsv_to_rgb(hue, sat, 0.9)
    return colors


def category_colors_u8() -> np.ndarray:
    return (category_colors() * 255).round().astype(np.uint8)


def region_colors_u8(count: int) -> np.ndarray:
    """(count + 1, 3) uint8 RGB, one distinct colour per map region 1..count (row 0 unused):
    hues spread by the golden ratio from a different start than the categories'."""
    colors = np.zeros((count + 1, 3), dtype=np.float32)
    for i in range(1, count + 1):
        hue = (0.1 + i * GOLDEN_RATIO_HUE_STEP) % 1.0
        colors[i] = colorsys.hsv_to_rgb(hue, 0.6, 0.95)
    return (colors * 255).round().astype(np.uint8)
