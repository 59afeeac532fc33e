"""Top-down PNG, episode GIF and the EGL error message."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest
from PIL import Image

from nav_agent.sim import (
    EpisodeRecorder,
    ObjectNavEnv,
    RendererUnavailableError,
    SimConfig,
    generate_episodes,
    save_topdown,
)
from nav_agent.sim import render as render_module
from nav_agent.sim.procthor import load_example_houses
from nav_agent.sim.topdown import FRONTIER_RGB, PATH_RGB


def test_topdown_png_with_path_and_overlays(tmp_path):
    scene = load_example_houses()[1]
    ep = generate_episodes([scene], per_goal=1, seed=0)[0]
    env = ObjectNavEnv(scene, ep, SimConfig(width=160, height=120))
    obs = env.reset()
    rec = EpisodeRecorder(scene, ep.goal)
    for action in [1, 1, 2, 1, 1, 3, 1]:
        obs, _, info = env.step(action)
        rec.add(obs["rgb"], env.trajectory, info["pose"])
    x, z = env.trajectory[0]
    out = save_topdown(
        tmp_path / "top.png",
        scene,
        path=env.trajectory,
        goal=ep.goal,
        frontiers=[(x + 1.0, z)],
        chosen_goal=(x + 1.0, z),
    )
    img = np.asarray(Image.open(out).convert("RGB"))
    assert (img == PATH_RGB).all(axis=2).sum() > 10
    assert (img == FRONTIER_RGB).all(axis=2).any()
    gif = rec.save_gif(tmp_path / "ep.gif")
    frames = imageio.mimread(gif)
    # Pillow merges identical consecutive frames (refused steps)
    assert 2 <= len(frames) <= 7 and frames[0].shape[0] == 120 and frames[0].shape[1] > 160
    _assert_mp4_matches(rec, tmp_path / "ep.mp4")


def _assert_mp4_matches(rec, path) -> None:
    import cv2

    rec.save_mp4(path)
    cap = cv2.VideoCapture(str(path))
    read = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        read.append(frame[..., ::-1])  # BGR -> RGB
    cap.release()
    assert len(read) == len(rec.frames)  # every step, identical ones too
    h, w = rec.frames[-1].shape[:2]
    assert read[-1].shape == (h + h % 2, w + w % 2, 3)
    # lossy codec: the mean colour survives
    assert abs(read[-1][:h, :w].mean() - rec.frames[-1].mean()) < 8


def test_missing_egl_names_the_packages(monkeypatch):
    import moderngl

    def fail(**_kwargs):
        raise RuntimeError("eglGetDisplay failed")

    monkeypatch.setattr(render_module, "_context", None)
    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    with pytest.raises(RendererUnavailableError, match=r"libegl1.*libgl1-mesa-dri"):
        render_module.gl_context()
