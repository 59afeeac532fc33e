"""Noisy-detector wrapper: turns the ground-truth semantic image into a detector's output.

A "detection" is a connected segment (8-connected) of one category in the semantic image with
at least `min_detection_pixels` pixels. Per frame, with a seeded generator:

- each detection is dropped (set to 0) with probability `drop_rate`;
- each kept detection is confused (relabelled to another category drawn uniformly from the
  table, never 0 and never its own) with probability `confuse_rate`;
- a Poisson(`invent_rate`) number of phantom detections is invented: an axis-aligned box of a
  uniformly drawn category, side `phantom_min_frac`..`phantom_max_frac` of the image, pasted
  on pixels that have no label (and a depth reading, when depth is given), so phantoms land
  on real surfaces and are mapped like detections.

Segments below `min_detection_pixels` are left untouched (too small for a detector to report
or to matter). Call `reset(seed)` at each episode start for reproducible noise.
"""

from __future__ import annotations

import numpy as np

from nav_agent.config import DetectorNoiseConfig
from nav_agent.morphology import label8


class NoisyDetector:
    def __init__(self, config: DetectorNoiseConfig, num_categories: int) -> None:
        if num_categories < 2 and config.confuse_rate > 0:
            raise ValueError("confusion needs at least two categories")
        self.config = config
        self.num_categories = num_categories
        self.rng = np.random.default_rng(config.seed)
        self.stats = {"dropped": 0, "confused": 0, "invented": 0, "detections": 0}

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(self.config.seed if seed is None else seed)
        self.stats = dict.fromkeys(self.stats, 0)

    def __call__(self, semantic: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
        cfg = self.config
        sem = np.asarray(semantic)
        if sem.ndim == 3:
            sem = sem[..., 0]
        if not cfg.enabled:
            return sem
        out = sem.copy()
        rng = self.rng
        for cid in np.unique(sem):
            if cid <= 0:
                continue
            labels, count = label8(sem == cid)
            if count == 0:
                continue
            sizes = np.bincount(labels.ravel(), minlength=count + 1)
            seg_ids = np.flatnonzero(sizes >= cfg.min_detection_pixels)
            seg_ids = seg_ids[seg_ids > 0]
            if seg_ids.size == 0:
                continue
            self.stats["detections"] += int(seg_ids.size)
            u_drop = rng.random(seg_ids.size)
            u_conf = rng.random(seg_ids.size)
            new_ids = rng.integers(1, self.num_categories, size=seg_ids.size)
            new_ids = np.where(new_ids >= cid, new_ids + 1, new_ids)  # never its own id
            lut = np.arange(count + 1, dtype=np.int64)  # segment -> new label (-1 keep)
            lut[:] = -1
            dropped = u_drop < cfg.drop_rate
            confused = ~dropped & (u_conf < cfg.confuse_rate)
            lut[seg_ids[dropped]] = 0
            lut[seg_ids[confused]] = new_ids[confused]
            self.stats["dropped"] += int(dropped.sum())
            self.stats["confused"] += int(confused.sum())
            changed = lut[labels]
            sel = changed >= 0
            out[sel] = changed[sel]
        n_new = int(rng.poisson(cfg.invent_rate)) if cfg.invent_rate > 0 else 0
        h, w = out.shape
        for _ in range(n_new):  # a handful of boxes per frame
            fh = rng.uniform(cfg.phantom_min_frac, cfg.phantom_max_frac)
            fw = rng.uniform(cfg.phantom_min_frac, cfg.phantom_max_frac)
            bh, bw = max(1, int(fh * h)), max(1, int(fw * w))
            r0 = int(rng.integers(0, h - bh + 1))
            c0 = int(rng.integers(0, w - bw + 1))
            cid = int(rng.integers(1, self.num_categories + 1))
            box = out[r0 : r0 + bh, c0 : c0 + bw]
            free = box == 0
            if depth is not None:
                d = np.asarray(depth)
                d = d[..., 0] if d.ndim == 3 else d
                free &= d[r0 : r0 + bh, c0 : c0 + bw] > 0
            box[free] = cid
            self.stats["invented"] += 1
        return out
