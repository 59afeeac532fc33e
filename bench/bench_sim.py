"""Simulator benchmark: frames per second at 160x120 and 640x480, and episode reset time
(cold: scene geometry + navigable grid + FMM field + GPU upload; cached: a second episode in
the same scene), printed side by side as ratios.

    .venv/bin/python bench/bench_sim.py [--frames N] [--houses PATH]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from nav_agent.sim import ObjectNavEnv, SimConfig, generate_episodes, load_gibson, load_houses
from nav_agent.sim.procthor import example_houses_path

FRAMES = 200  # steps timed per resolution
GIBSON_MAPS = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "gibson"
GIBSON_SCENES = 5  # Gibson scenes timed for the reset benchmark
RESOLUTIONS = ((160, 120), (640, 480))
ACTION_CYCLE = (1, 2, 1, 3, 1, 1, 2, 2)  # forward and turns, as an agent would


def fps(scene, episode, width: int, height: int, frames: int) -> float:
    env = ObjectNavEnv(scene, episode, SimConfig(width=width, height=height))
    env.reset()
    env.step(2)  # warm the renderer
    start = time.perf_counter()
    done = False
    for k in range(frames):
        if done:
            env.reset()
        _, done, _ = env.step(ACTION_CYCLE[k % len(ACTION_CYCLE)])
    return frames / (time.perf_counter() - start)


def reset_times(scenes) -> tuple[float, float]:
    cold, warm = [], []
    for scene in scenes:
        episodes = generate_episodes([scene], per_goal=1, seed=0)
        scene.drop_caches()  # the generator filled the caches: start cold again
        cfg = SimConfig(width=160, height=120)
        t0 = time.perf_counter()
        ObjectNavEnv(scene, episodes[0], cfg).reset()
        cold.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ObjectNavEnv(scene, episodes[0], cfg).reset()
        warm.append(time.perf_counter() - t0)
    return statistics.median(cold), statistics.median(warm)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=FRAMES)
    parser.add_argument("--houses", default=str(example_houses_path()))
    args = parser.parse_args()
    scene = load_houses(args.houses)[0]
    episode = generate_episodes([scene], per_goal=1, seed=0)[0]
    rates = {res: fps(scene, episode, *res, args.frames) for res in RESOLUTIONS}
    for (w, h), rate in rates.items():
        print(f"step+render {w}x{h}: {rate:7.1f} frames/s")
    small, large = rates[RESOLUTIONS[0]], rates[RESOLUTIONS[1]]
    print(f"ratio 160x120 / 640x480: {small / large:.2f}x")
    cold, warm = reset_times(load_houses(args.houses))
    print(f"ProcTHOR reset cold (median over houses): {cold * 1000:7.1f} ms")
    print(f"ProcTHOR reset cached (same scene):       {warm * 1000:7.1f} ms")
    print(f"ratio cold / cached: {cold / warm:.1f}x")
    maps = GIBSON_MAPS / "train_info.pbz2"
    if maps.exists():
        cold, warm = reset_times(load_gibson(maps)[0][:GIBSON_SCENES])
        print(f"Gibson reset cold (median, {GIBSON_SCENES} scenes):  {cold * 1000:7.1f} ms")
        print(f"Gibson reset cached (same scene):       {warm * 1000:7.1f} ms")
        print(f"ratio cold / cached: {cold / warm:.1f}x")


if __name__ == "__main__":
    main()
