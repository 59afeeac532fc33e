"""The OpenCV morphology of nav_agent.morphology equals scipy.ndimage cell for cell."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from nav_agent import morphology
from nav_agent.grid import disc
from nav_agent.morphology import binary_closing, binary_dilation, label8

EIGHT = np.ones((3, 3), dtype=bool)
ASYMMETRIC = np.array([[0, 1, 0], [0, 1, 1], [1, 0, 0]], dtype=bool)
STRUCTURES = [disc(0.5), disc(1.0), disc(2.5), disc(4.0), disc(7.2), EIGHT, ASYMMETRIC]
SHAPES = [(1, 1), (1, 9), (9, 1), (7, 13), (64, 64), (101, 57)]


def masks():
    rng = np.random.default_rng(7)
    for shape in SHAPES:
        for density in (0.0, 0.03, 0.3, 0.7, 1.0):
            yield rng.random(shape) < density


@pytest.mark.parametrize("k", range(len(STRUCTURES)))
def test_dilation_and_closing_equal_scipy(k) -> None:
    structure = STRUCTURES[k]
    for mask in masks():
        want = ndimage.binary_dilation(mask, structure=structure)
        np.testing.assert_array_equal(binary_dilation(mask, structure), want)
        want = ndimage.binary_closing(mask, structure=structure)
        np.testing.assert_array_equal(binary_closing(mask, structure), want)


def test_label8_equals_scipy_numbering() -> None:
    for mask in masks():
        want, n = ndimage.label(mask, structure=EIGHT)
        got, m = label8(mask)
        assert m == n
        np.testing.assert_array_equal(got, want)


def test_even_structures_and_empty_grids() -> None:
    with pytest.raises(ValueError, match="odd-sized"):
        binary_dilation(np.zeros((4, 4), bool), np.ones((2, 2), bool))
    empty = np.zeros((0, 5), dtype=bool)
    assert binary_dilation(empty, EIGHT).shape == (0, 5)
    assert label8(empty)[1] == 0


def test_scipy_reference_switch(monkeypatch) -> None:
    mask = np.random.default_rng(3).random((40, 40)) < 0.2
    fast = (binary_dilation(mask, disc(2.0)), binary_closing(mask, EIGHT), label8(mask)[0])
    monkeypatch.setattr(morphology, "IMPLEMENTATION", "scipy")
    ref = (binary_dilation(mask, disc(2.0)), binary_closing(mask, EIGHT), label8(mask)[0])
    for a, b in zip(fast, ref, strict=True):
        np.testing.assert_array_equal(a, b)
