"""HRO's embedded ObjectNav simulator (Habitat-compatible, docs/ARCHITECTURE.md contract 2).

Scenes come from ProcTHOR house JSON or Gibson SemExp top-down maps; a moderngl/EGL rasterizer
renders rgb, depth and per-pixel category in one pass.

    from nav_agent.sim import (ObjectNavEnv, SimConfig, load_houses, load_gibson,
                               generate_episodes, save_episodes, load_episodes, scene_index)

    scenes = load_houses("path/house.json")       # a .json, JSON list, .jsonl.gz or folder
    episodes = generate_episodes(scenes, per_goal=2, seed=0)
    save_episodes("episodes.json.gz", episodes); episodes = load_episodes("episodes.json.gz")
    scenes, episodes = load_gibson("val_info.pbz2", "objectnav/gibson/v1.1/val")
    by_key = scene_index(scenes)
    env = ObjectNavEnv(by_key[episodes[0].key], episodes[0], SimConfig(width=640, height=480))
    obs = env.reset(); obs, done, info = env.step(1)   # info["metrics"] once done

Bad input raises ``SceneError`` (names the file and the problem); a missing EGL stack raises
``RendererUnavailableError`` naming the system packages to install.
"""

from ..contracts import ACTION_NAMES, SensorSpec
from .config import SimConfig
from .env import ObjectNavEnv
from .episodes import (
    Episode,
    GenerationReport,
    generate_episodes,
    load_episodes,
    load_gibson,
    save_episodes,
    scene_index,
    select_per_scene,
    write_gibson_episodes,
)
from .errors import RendererUnavailableError, SceneError
from .gibson import load_gibson_maps
from .procthor import load_houses, scene_from_house
from .scene import LoadReport, Scene
from .topdown import EpisodeRecorder, render_topdown, save_topdown

__all__ = [
    "ACTION_NAMES",
    "Episode",
    "EpisodeRecorder",
    "GenerationReport",
    "LoadReport",
    "ObjectNavEnv",
    "RendererUnavailableError",
    "Scene",
    "SceneError",
    "SensorSpec",
    "SimConfig",
    "generate_episodes",
    "load_episodes",
    "load_gibson",
    "load_gibson_maps",
    "load_houses",
    "render_topdown",
    "save_episodes",
    "save_topdown",
    "scene_from_house",
    "scene_index",
    "select_per_scene",
    "write_gibson_episodes",
]
