"""Benchmark: the navigation agent's own time per step, by component.

Runs whole episodes of the `nearest` policy (no language model, so only the agent's own
work is timed) on a shipped ProcTHOR house with the embedded simulator, at 160 x 120 and
640 x 480 depth, and with a 24 m and a 48 m map side by side (the map must not slow the
step). The simulator's rendering is not counted: the agent times itself
(`HROAgent.timings`: mapping, frontiers, planning). Without the simulator it falls back to a
synthetic scene (a ray-cast box room, `--synthetic` forces it).

    .venv/bin/python bench/bench_agent.py [--steps 150] [--synthetic]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import replace

import numpy as np

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig, MapConfig
from nav_agent.contracts import SensorSpec

RESOLUTIONS = ((160, 120), (640, 480))
MAP_SIZES_M = (24.0, 48.0)
HOUSE = "procthor_houses_20_house_18"  # 6 rooms: the agent explores before it sees the goal
GOAL = "sofa"
COMPONENTS = ("mapping", "frontiers", "planning")


def sim_env(width: int, height: int):
    from importlib import resources

    from nav_agent.sim.config import SimConfig
    from nav_agent.sim.env import ObjectNavEnv
    from nav_agent.sim.episodes import generate_scene_episodes
    from nav_agent.sim.procthor import load_houses

    houses = resources.files("nav_agent").joinpath("data/houses")
    scene = next(s for s in load_houses(str(houses)) if s.name == HOUSE)
    ep = next(e for e in generate_scene_episodes(scene, 1, seed=0) if e.goal_name == GOAL)
    return ObjectNavEnv(scene, ep, SimConfig(width=width, height=height))


class SyntheticEnv:
    """A 6 m x 6 m box room seen by a level pinhole camera; the agent's moves are applied
    exactly (no collisions): enough to exercise mapping, frontiers and planning."""

    def __init__(self, width: int, height: int) -> None:
        self.sensor_spec = SensorSpec(width, height)  # the contract's defaults: HFOV 79, 0.88 m
        f = (width / 2) / math.tan(math.radians(79.0) / 2)
        self.xz = (np.arange(width) + 0.5 - width / 2) / f
        self.yz = (np.arange(height) + 0.5 - height / 2) / f

    def reset(self):
        self.x, self.y, self.h = 1.0, 1.0, 0.3
        return self._obs()

    def step(self, action: int):
        if action == 1:
            self.x = min(max(self.x + 0.25 * math.cos(self.h), 0.3), 5.7)
            self.y = min(max(self.y + 0.25 * math.sin(self.h), 0.3), 5.7)
        elif action in (2, 3):
            self.h += math.radians(30) * (1 if action == 2 else -1)
        return self._obs(), action == 0, {}

    def _obs(self):
        ang = self.h - np.arctan(self.xz)
        c, s = np.cos(ang), np.sin(ang)
        with np.errstate(divide="ignore"):
            tx = np.where(c > 0, (6 - self.x) / c, np.where(c < 0, -self.x / c, np.inf))
            ty = np.where(s > 0, (6 - self.y) / s, np.where(s < 0, -self.y / s, np.inf))
        horiz = np.minimum(tx, ty) / np.sqrt(1 + self.xz**2)  # z-depth of the wall
        z_floor = np.where(self.yz > 0, 0.88 / np.maximum(self.yz, 1e-9), np.inf)
        z = np.minimum(horiz[None, :], z_floor[:, None])
        z = np.where(z <= 5.0, np.minimum(z, 5.0), 5.0).astype(np.float32)
        sem = np.zeros(z.shape, np.int32)
        sem[: z.shape[0] // 3, : z.shape[1] // 8] = 7
        gx, gy = self.x - 1.0, self.y - 1.0
        return {
            "depth": z[..., None],
            "semantic": sem,
            "gps": np.array([gx, -gy], np.float32),
            "compass": np.array(
                [math.atan2(math.sin(self.h - 0.3), math.cos(self.h - 0.3))], np.float32
            ),
            "objectgoal": np.array([1]),
        }


def run(env, cfg: AgentConfig, steps: int) -> dict[str, float]:
    agent = HROAgent(cfg, None, env.sensor_spec)
    obs = env.reset()
    agent.reset(int(obs["objectgoal"][0]))
    totals = dict.fromkeys(COMPONENTS, 0.0)
    per_step: list[float] = []
    n = decisions = 0
    for _ in range(steps):
        t0 = time.perf_counter()
        action = agent.act(obs)
        per_step.append(time.perf_counter() - t0)
        for k in COMPONENTS:
            totals[k] += agent.timings[k]
        n += 1
        if action == 0:
            break
        obs, done, _ = env.step(action)
        if done:
            break
    decisions = max(agent.decisions, 1)
    out = {k: 1000 * v / n for k, v in totals.items()}
    out["frontiers_per_decision"] = 1000 * totals["frontiers"] / decisions
    out["step_mean"] = 1000 * statistics.fmean(per_step)
    out["step_p95"] = 1000 * float(np.percentile(per_step, 95))
    out["steps"] = n
    out["decisions"] = agent.decisions
    return out


def morphology_comparison(steps: int, rounds: int = 2) -> dict[str, dict[str, float]]:
    """Agent time per step by component with nav_agent.morphology on scipy (before) and on
    OpenCV (after), interleaved `rounds` times on the same episode (same decisions: the two
    give identical grids), 160 x 120, 48 m map; means over the rounds."""
    from nav_agent import morphology

    cfg = AgentConfig().with_policy("nearest")
    out: dict[str, list[dict[str, float]]] = {"scipy": [], "opencv": []}
    try:
        for _ in range(rounds):
            for impl in out:
                morphology.IMPLEMENTATION = impl  # type: ignore[assignment]
                out[impl].append(run(sim_env(*RESOLUTIONS[0]), cfg, steps))
    finally:
        morphology.IMPLEMENTATION = "opencv"
    return {
        impl: {k: statistics.fmean(r[k] for r in runs) for k in (*COMPONENTS, "step_mean")}
        | {"steps": runs[0]["steps"]}
        for impl, runs in out.items()
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150, help="steps per run (default 150)")
    ap.add_argument("--synthetic", action="store_true", help="synthetic scene, no simulator")
    args = ap.parse_args()
    make = SyntheticEnv
    source = "synthetic box room"
    if not args.synthetic:
        try:
            sim_env(16, 12)
            make = sim_env
            source = f"embedded simulator, {HOUSE} / {GOAL}"
        except ImportError as exc:
            print(f"simulator unavailable ({exc}); using the synthetic scene")
    print(f"agent time per step, policy 'nearest' (no LM), {source}, up to {args.steps} steps")
    header = (
        f"{'depth':>9} {'map':>5} {'steps':>5} {'dec':>4} {'mapping':>8} {'frontier':>8}"
        f" {'(per dec)':>9} {'planning':>8} {'step':>7} {'p95':>7}   (ms)"
    )
    print(header)
    results = {}
    for w, h in RESOLUTIONS:
        for size in MAP_SIZES_M:
            cfg = AgentConfig(map=replace(MapConfig(), map_size_m=size)).with_policy("nearest")
            r = run(make(w, h), cfg, args.steps)
            results[(w, h, size)] = r
            print(
                f"{w:>4}x{h:<4} {int(size):>4}m {r['steps']:>5} {r['decisions']:>4}"
                f" {r['mapping']:>8.2f} {r['frontiers']:>8.2f} {r['frontiers_per_decision']:>9.2f}"
                f" {r['planning']:>8.2f} {r['step_mean']:>7.2f} {r['step_p95']:>7.2f}"
            )
    big, small = MAP_SIZES_M[1], MAP_SIZES_M[0]
    for w, h in RESOLUTIONS:
        ratio = results[(w, h, big)]["step_mean"] / results[(w, h, small)]["step_mean"]
        print(f"ratio step time {int(big)} m map / {int(small)} m map at {w}x{h}: {ratio:.2f}")
    hi = results[(*RESOLUTIONS[1], big)]
    lo = results[(*RESOLUTIONS[0], big)]
    print(
        f"ratio mapping time 640x480 / 160x120 ({int(big)} m map): "
        f"{hi['mapping'] / lo['mapping']:.2f} (16x the pixels)"
    )


if __name__ == "__main__":
    main()
