"""Top-down pictures of a scene (PNG) with the agent's path and optional overlays, and a
per-episode GIF of first-person frames beside the top-down map."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from .palette import category_colors_u8, region_colors_u8
from .scene import Scene

TOPDOWN_PIXELS_PER_CELL = 2  # 5 cm cells -> 2.5 cm per pixel
NAVIGABLE_RGB = (235, 235, 235)
FLOOR_RGB = (190, 190, 190)
OUTSIDE_RGB = (60, 60, 60)
GOAL_REGION_RGB = (120, 200, 120)
PATH_RGB = (220, 30, 30)
FRONTIER_RGB = (30, 90, 230)
CHOSEN_GOAL_RGB = (250, 160, 0)
REGION_ALPHA = 0.55  # weight of a region's colour over the map beneath it
GIF_FRAME_SECONDS = 0.1
# FourCC of the MP4 episode videos (MPEG-4 part 2: in every opencv-python-headless wheel).
MP4_CODEC = "mp4v"


def render_topdown(
    scene: Scene,
    path: Sequence[tuple[float, float]] | None = None,
    goal: int | None = None,
    frontiers: Iterable[tuple[float, float]] | None = None,
    chosen_goal: tuple[float, float] | None = None,
    agent: tuple[float, float, float] | None = None,
    scale: int = TOPDOWN_PIXELS_PER_CELL,
    regions: np.ndarray | None = None,
) -> np.ndarray:
    """RGB uint8 image: image x = world x, image y = world z (rows = z).

    path: world (x, z) points; goal: goal index whose success region is tinted; frontiers:
    world (x, z) points drawn as blue dots; chosen_goal: world (x, z) of the selected target;
    agent: (x, z, heading) drawn as a triangle-less dot with a heading tick; regions: an int
    grid of the scene's cells (0 = none), each region 1..n tinted in its own colour (the
    agent's room segmentation taken to the scene's grid).
    """
    geo = scene.geometry
    img = np.transpose(_cell_colours(scene, goal, regions), (1, 0, 2))  # rows = z, columns = x
    pil = Image.fromarray(np.ascontiguousarray(img)).resize(
        (img.shape[1] * scale, img.shape[0] * scale), Image.Resampling.NEAREST
    )
    draw = ImageDraw.Draw(pil)
    frame = geo.frame

    def px(x: float, z: float) -> tuple[float, float]:
        return ((x - frame.x0) / frame.res * scale, (z - frame.z0) / frame.res * scale)

    if frontiers is not None:
        for x, z in frontiers:
            u, v = px(x, z)
            draw.ellipse([u - 2, v - 2, u + 2, v + 2], fill=FRONTIER_RGB)
    if path is not None and len(path) > 0:
        pts = [px(x, z) for x, z in path]
        if len(pts) > 1:
            draw.line(pts, fill=PATH_RGB, width=max(1, scale))
        u, v = pts[0]
        draw.rectangle([u - 3, v - 3, u + 3, v + 3], outline=PATH_RGB)
    if chosen_goal is not None:
        u, v = px(*chosen_goal)
        draw.ellipse([u - 5, v - 5, u + 5, v + 5], outline=CHOSEN_GOAL_RGB, width=2)
    if agent is not None:
        x, z, heading = agent
        u, v = px(x, z)
        tip = px(x - 0.4 * np.sin(heading), z - 0.4 * np.cos(heading))
        draw.ellipse([u - 4, v - 4, u + 4, v + 4], fill=PATH_RGB)
        draw.line([(u, v), tip], fill=PATH_RGB, width=2)
    return np.asarray(pil)


def _cell_colours(scene: Scene, goal: int | None, regions: np.ndarray | None) -> np.ndarray:
    """One RGB colour per scene cell (rows = x): floor, navigable, the goal region, objects
    and the tinted regions."""
    geo = scene.geometry
    img = np.empty((*geo.navigable.shape, 3), dtype=np.uint8)
    img[:] = OUTSIDE_RGB
    img[geo.floor] = FLOOR_RGB
    img[geo.navigable] = NAVIGABLE_RGB
    if goal is not None:
        region = scene.distance_field(goal).goal_region
        img[region & geo.navigable] = GOAL_REGION_RGB
    labels = geo.labels
    has = labels > 0
    img[has] = category_colors_u8()[labels[has]]
    if regions is not None:
        tint_regions(img, regions)
    return img


def tint_regions(img: np.ndarray, regions: np.ndarray) -> None:
    """Blend each region's colour into the (rows = x, columns = z) map image in place."""
    if regions.shape != img.shape[:2]:
        raise ValueError(f"regions grid {regions.shape} is not the scene grid {img.shape[:2]}")
    inside = regions > 0
    if not inside.any():
        return
    colours = region_colors_u8(int(regions.max())).astype(np.float32)
    mixed = REGION_ALPHA * colours[regions[inside]] + (1 - REGION_ALPHA) * img[inside]
    img[inside] = np.round(mixed).astype(np.uint8)


def save_topdown(out: str | Path, scene: Scene, **overlays) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(render_topdown(scene, **overlays)).save(out)
    return out


class EpisodeRecorder:
    """Collects first-person frames beside the top-down map; ``save_gif`` and ``save_mp4``
    write the episode."""

    def __init__(self, scene: Scene, goal: int | None = None, map_height: int = 240) -> None:
        self.scene = scene
        self.goal = goal
        self.map_height = map_height
        self.frames: list[np.ndarray] = []

    def add(
        self,
        rgb: np.ndarray,
        path: Sequence[tuple[float, float]],
        pose: tuple,
        frontiers: Iterable[tuple[float, float]] | None = None,
        chosen_goal: tuple[float, float] | None = None,
        regions: np.ndarray | None = None,
    ) -> None:
        """One frame: ``rgb`` beside the map with the path, frontiers, the chosen goal and
        the agent's map regions (a scene-grid label array, see ``render_topdown``)."""
        top = render_topdown(
            self.scene,
            path=path,
            goal=self.goal,
            frontiers=frontiers,
            chosen_goal=chosen_goal,
            agent=pose,
            scale=1,
            regions=regions,
        )
        h = rgb.shape[0]
        width = max(1, round(top.shape[1] * h / top.shape[0]))
        top = np.asarray(Image.fromarray(top).resize((width, h), Image.Resampling.NEAREST))
        self.frames.append(np.concatenate([rgb, top], axis=1))

    def save_gif(self, out: str | Path) -> Path:
        import imageio.v2 as imageio

        if not self.frames:
            raise ValueError("no frames recorded")
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(out, list(self.frames), duration=GIF_FRAME_SECONDS, loop=0)
        return out

    def save_mp4(self, out: str | Path) -> Path:
        """The frames as an MP4 (cv2.VideoWriter, codec mp4v, 1 / GIF_FRAME_SECONDS frames a
        second); frames are padded with black to even sides, which the codec needs."""
        import cv2

        if not self.frames:
            raise ValueError("no frames recorded")
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        h, w = self.frames[0].shape[:2]
        size = (w + w % 2, h + h % 2)
        writer = cv2.VideoWriter(
            str(out), cv2.VideoWriter.fourcc(*MP4_CODEC), 1 / GIF_FRAME_SECONDS, size
        )
        if not writer.isOpened():
            raise OSError(f"cannot write MP4 {out} (OpenCV has no {MP4_CODEC} encoder?)")
        try:
            for frame in self.frames:
                even = np.zeros((size[1], size[0], 3), dtype=np.uint8)
                even[: frame.shape[0], : frame.shape[1]] = frame[..., :3]
                writer.write(cv2.cvtColor(even, cv2.COLOR_RGB2BGR))
        finally:
            writer.release()
        return out
