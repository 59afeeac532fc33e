"""The noisy-detector wrapper drops, confuses and invents detections at seeded rates."""

from __future__ import annotations

import numpy as np

from nav_agent.config import DetectorNoiseConfig
from nav_agent.perception import NoisyDetector


def scene() -> np.ndarray:
    sem = np.zeros((60, 80), np.int32)
    for i in range(10):  # ten 5 x 5 detections of categories 1..5
        r, c = 2 + (i // 5) * 20, 2 + (i % 5) * 15
        sem[r : r + 5, c : c + 5] = 1 + i % 5
    sem[50, 50] = 3  # a 1-pixel segment: below min_detection_pixels, left alone
    return sem


def test_zero_rates_are_identity():
    det = NoisyDetector(DetectorNoiseConfig(), num_categories=10)
    assert np.array_equal(det(scene()), scene())


def test_drop_all_and_confuse_all():
    sem = scene()
    drop = NoisyDetector(DetectorNoiseConfig(drop_rate=1.0), 10)(sem)
    assert (drop > 0).sum() == 1 and drop[50, 50] == 3
    conf = NoisyDetector(DetectorNoiseConfig(confuse_rate=1.0), 10)(sem)
    moved = sem > 0
    moved[50, 50] = False
    assert np.all(conf[moved] != sem[moved]) and np.all(conf[moved] > 0)
    assert np.all(conf[moved] <= 10)


def test_rates_are_respected_on_average_and_seeded():
    cfg = DetectorNoiseConfig(drop_rate=0.3, seed=7)
    det = NoisyDetector(cfg, 10)
    for _ in range(100):
        det(scene())
    frac = det.stats["dropped"] / det.stats["detections"]
    assert 0.22 < frac < 0.38
    a = NoisyDetector(cfg, 10)(scene())
    b = NoisyDetector(cfg, 10)(scene())
    assert np.array_equal(a, b)
    det.reset()
    assert np.array_equal(det(scene()), a)


def test_invented_detections_land_on_unlabelled_pixels_with_depth():
    sem = scene()
    depth = np.ones((60, 80, 1), np.float32)
    depth[:, :40] = 0.0  # no reading on the left half
    det = NoisyDetector(DetectorNoiseConfig(invent_rate=5.0, seed=1), 10)
    out = det(sem, depth)
    assert det.stats["invented"] > 0
    new = out != sem
    assert new.any() and np.all(sem[new] == 0) and np.all(depth[..., 0][new] > 0)
