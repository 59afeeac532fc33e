"""The golden run of the navigation agent: every action of a fixed set of episodes.

Shared by `scripts/record_golden.py` (writes `golden/golden_episodes.json`) and
`test_golden_replay.py` (replays it). The recording pins the agent's behaviour so that a
restructuring can be checked action by action. Regenerating it is a deliberate act, done only
in a commit whose purpose is to change behaviour (and that says so).

Episodes are grouped; each group runs with ONE agent object over its episodes in order, as a
harness worker does, so that state left over from a previous episode would show. Groups:

- `shipped/nearest`, `shipped/hro`: one episode per shipped house (the generator's seed-0
  episode of the goal in `SHIPPED_GOALS`), policy `nearest`, and policy `hro` with
  `FakeRoomReasoner`;
- `dev/nearest`, `dev/hro`: a few houses of ``../shared/data/houses/procthor-dev``
  (``$HRO_SHARED_DATA/houses/procthor-dev`` when set);
- `noisy/hro`: one shipped-house episode with the harness's ``--semantic noisy`` rates;
- `gibson/nearest`: one episode in a Gibson scene of ``../shared/data/gibson/train_info.pbz2``;
- `decide/nearest`, `decide/hro`, `decide-noisy/hro`: the shipped-house episodes in
  `DECIDE_PICKS`, where `hro` and `nearest` take different actions (so the room reasoner's
  affinities decide), with ground-truth and with the harness's noisy semantics;
- `timeout/hro` (a `decide` episode cut at `TIMEOUT_MAX_STEPS`) and `blind/hro` (every
  detection dropped: the agent explores every frontier and stops with `no_frontiers`, a
  wrong stop), so the failure paths are pinned;
- `lm/hro`: the `decide` episodes with the real packaged SmolLM2 in-process (settings pinned
  in `LM_SETTINGS`, not the service defaults), its affinities recorded and compared within
  `LM_AFFINITY_TOLERANCE`;
- `decide/hro-rooms`: the `decide` episodes with policy `hro-rooms` and `FakeRoomReasoner`
  (its /room-distribution and /room-adjacency too); the fake's values spread less than the
  default threshold, so this pins the fallback and the request path;
- `rooms-decide/nearest`, `rooms-decide/hro-rooms`, `rooms-decide/hro-rooms-width`: the
  shipped-house episodes in `ROOMS_DECIDE_PICKS` with the spread fallback off
  (`ROOMS_DECIDE_OVERRIDES`), where `hro-rooms` acts differently from `nearest` under the
  calibrated call, the width call or both, so the room graph's values decide.

Each episode stores its actions as a string of action ids, the agent's summary and the
simulator's metrics, the reasoner requests' digest, and checksums that tell a renderer (or
CPU) difference from an agent regression: the first depth/semantic frame, the agent's map
after its first step and the observation every `CHECK_EVERY` steps.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig
from nav_agent.eval.episode_loop import run_episode
from nav_agent.eval.harness import NOISY_SEMANTIC_RATES
from nav_agent.sim import (
    Episode,
    ObjectNavEnv,
    Scene,
    SimConfig,
    generate_episodes,
    load_gibson_maps,
    load_houses,
    select_per_scene,
)
from nav_agent.sim.episodes import episode_from_json, generate_scene_episodes
from nav_agent.sim.procthor import example_houses_path

# numpy chooses its kernels at import by CPU level (x86-64-v3 = AVX2, v4 = AVX-512), and some
# float32 functions (sin, cos, exp, log) and argsort's tie order differ between them; measured
# on the golden episodes, a recording made on an AVX-512 Xeon failed to replay on an AVX2 EPYC.
# Recording and replay therefore run in a child process with the kernels above the baseline
# (x86-64-v2) switched off, so every x86-64 CPU runs the same ones.
PINNED_SIMD_ENV = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"}


def simd_pinned() -> bool:
    """True in a process started with `PINNED_SIMD_ENV` (numpy reads it at import)."""
    return all(os.environ.get(k) == v for k, v in PINNED_SIMD_ENV.items())


# ../shared/data beside the checkout; HRO_SHARED_DATA points elsewhere (e.g. from a worktree)
SHARED_DATA = Path(
    os.environ.get("HRO_SHARED_DATA")
    or Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
)
GOLDEN_FILE = Path(__file__).resolve().parent / "golden" / "golden_episodes.json"
FORMAT_VERSION = 1

RESOLUTION = (160, 120)  # the harness's default sensor size
CHECK_EVERY = 10  # observation checksum every N steps (locates where a renderer diverges)
DIGEST_BYTES = 8  # blake2b digest size of the checksums (16 hex digits)
# The goal of each shipped house's episode, chosen (by coverage of agent.py per CPU second)
# so that the episodes between them decide, collide, recover, reject a target and stop near
# one after a rejection, while the two groups stay around 30 s of CPU.
SHIPPED_GOALS = {
    "house_100": "bed",
    "procthor_houses_20_house_14": "bed",
    "procthor_houses_20_house_18": "tv",
    "procthor_klbr_house_11": "sofa",
    "procthor_klbr_house_8": "bed",
}
DEV_FILE = "houses/procthor-dev/val.jsonl.gz"
# 3 of 20 dev houses, the seed-0 episode of each: val_0 ends by running out of frontiers.
DEV_HOUSES = ("val_0", "val_5", "val_9")
NOISY_HOUSE = "procthor_klbr_house_11"  # the noisy episode: this house's shipped episode
GIBSON_FILE = "gibson/train_info.pbz2"
GIBSON_SCENE = "Allensville"
GOLDEN_SEED = 0  # episode generator seed
# Cap on steps per episode in the dev / Gibson groups (the benchmark's 500 in the shipped
# groups): a long timeout episode would cost the test more than it adds.
SHARED_MAX_STEPS = 200

# The fake reasoner's rooms and which objects point at each (a pure function of the request).
FAKE_ROOMS = ("bathroom", "bedroom", "kitchen", "living room")
FAKE_ROOM_OBJECTS = {
    "bathroom": {"toilet", "sink", "bathtub", "shower", "towel", "toilet paper", "soap bottle"},
    "bedroom": {"bed", "dresser", "pillow", "laundry hamper", "teddy bear", "desk", "laptop"},
    "kitchen": {"oven", "refrigerator", "counter", "microwave", "toaster", "kettle", "pot",
                "pan", "plate", "bowl", "dining table", "garbage can", "coffee machine"},
    "living room": {"sofa", "tv", "tv stand", "coffee table", "potted plant", "painting",
                    "remote control", "ottoman", "chair", "side table", "lamp"},
}  # fmt: skip
FAKE_TARGET_ROOMS = {
    "bed": ["bedroom"],
    "toilet": ["bathroom"],
    "sofa": ["living room"],
    "tv": ["living room", "bedroom"],
    "potted plant": ["living room"],
    "chair": ["kitchen", "living room"],
}


class FakeRoomReasoner:
    """A deterministic stand-in for the room reasoner (no LM): each room's probability is
    1 + the number of the frontier's objects listed for it, normalised; the affinity is the
    probability mass on the target's rooms. It records every request body."""

    def __init__(self) -> None:
        self.bodies: list[dict[str, Any]] = []

    @staticmethod
    def distribution(objects: list[str]) -> list[float]:
        weights = [1 + sum(o in FAKE_ROOM_OBJECTS[r] for o in objects) for r in FAKE_ROOMS]
        total = sum(weights)
        return [w / total for w in weights]

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        self.bodies.append(json.loads(json.dumps(body)))
        targets = FAKE_TARGET_ROOMS[body["target"]]
        dists, affs = [], []
        for frontier in body["frontiers"]:
            dist = self.distribution(frontier["objects"])
            dists.append(dist)
            affs.append(sum(p for r, p in zip(FAKE_ROOMS, dist, strict=True) if r in targets))
        return {
            "target": body["target"],
            "labels": list(FAKE_ROOMS),
            "distributions": dists,
            "affinities": affs,
            "target_rooms": targets,
        }

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /room-distribution (hro-rooms' regions): the distribution of `affinity`."""
        self.bodies.append(json.loads(json.dumps(body)))
        dists = [self.distribution(f["objects"]) for f in body["frontiers"]]
        return {"rooms": list(FAKE_ROOMS), "distributions": dists}

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /room-adjacency: another type is three times as likely as the same one."""
        self.bodies.append(json.loads(json.dumps(body)))
        rooms = list(body.get("rooms") or FAKE_ROOMS)
        n = len(rooms)
        dists = [[(1 if b == a else 3) / (3 * n - 2) for b in rooms] for a in body["from_rooms"]]
        return {"rooms": rooms, "distributions": dists, "model": "fake", "scoring": "fake"}


# Shipped-house episodes (scene, goal of its seed-0 episode) in which `hro` with the fake
# reasoner acts differently from `nearest`; found by running both over every shipped episode
# (each of these also changes under ratio instead of prior, affinity_weight 0, constant or
# inverted affinities, and under each of the noisy rates changed; the mutation record in
# docs/results/2026-12-22-claims-check lists which test fails for which).
DECIDE_PICKS = (("procthor_houses_20_house_18", "sofa"), ("procthor_houses_20_house_14", "tv"))
# ... and those in which hro-rooms with the fake and no spread fallback acts differently from
# nearest (house_18/chair under both calls, the other two under the width call only), found the
# same way over every shipped episode.
ROOMS_DECIDE_PICKS = (
    ("procthor_houses_20_house_18", "chair"),
    ("procthor_klbr_house_11", "potted plant"),
    ("procthor_klbr_house_8", "bed"),
)
ROOMS_DECIDE_OVERRIDES = (("beyond_spread_threshold", 0.0),)
TIMEOUT_MAX_STEPS = 60  # house_14/tv takes 141 steps: cut at 60 it times out
BLIND_PICKS = (("house_100", "bed"),)
# Noise of the `blind` semantics: every detection dropped.
BLIND_RATES = {"drop_rate": 1.0, "confuse_rate": 0.0, "invent_rate": 0.0}
# The real LM's service settings, pinned (a change of the service defaults must not change
# this recording): the packaged SmolLM2, object_nb scoring, no on-disk score table.
LM_SETTINGS = {"backend": "packaged", "scoring": "object_nb", "score_tables": False}
# The LM's affinities are fp32 sums (~1e-6 apart between CPUs); they are compared within this,
# which is below the smallest difference between two frontiers' affinities in one recorded
# response (test_golden_replay checks that), so a swap of two frontiers' values fails.
LM_AFFINITY_TOLERANCE = 1e-4


class LMRoomReasoner:
    """The real reasoner in-process (packaged SmolLM2, `LM_SETTINGS`); records every request
    body and the affinities of every response."""

    def __init__(self) -> None:
        from room_reasoner.config import Settings
        from room_reasoner.inprocess import InProcessReasoner

        self.reasoner = InProcessReasoner(Settings(**LM_SETTINGS, torch_threads=1))
        self.bodies: list[dict[str, Any]] = []
        self.affinities: list[list[float]] = []

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        self.bodies.append(json.loads(json.dumps(body)))
        response = self.reasoner.affinity(body)
        self.affinities.append([round(float(a), 7) for a in response["affinities"]])
        return response


@dataclass(frozen=True)
class Group:
    name: str
    source: str  # "shipped", "dev" or "gibson"
    policy: str
    semantic: str  # "gt", "noisy" or "blind"
    max_steps: int
    picks: tuple[tuple[str, str], ...] = ()  # (scene, goal) of shipped episodes; () = default
    reasoner: str = "fake"  # "fake" (FakeRoomReasoner) or "lm" (the packaged LM, in-process)
    policy_overrides: tuple[tuple[str, Any], ...] = ()  # PolicyConfig fields set for the group

    @property
    def needs_shared(self) -> bool:
        return self.source != "shipped"


GROUPS = (
    Group("shipped/nearest", "shipped", "nearest", "gt", 500),
    Group("shipped/hro", "shipped", "hro", "gt", 500),
    Group("dev/nearest", "dev", "nearest", "gt", SHARED_MAX_STEPS),
    Group("dev/hro", "dev", "hro", "gt", SHARED_MAX_STEPS),
    Group("noisy/hro", "shipped", "hro", "noisy", 500),
    Group("gibson/nearest", "gibson", "nearest", "gt", SHARED_MAX_STEPS),
    Group("decide/nearest", "shipped", "nearest", "gt", 500, DECIDE_PICKS),
    Group("decide/hro", "shipped", "hro", "gt", 500, DECIDE_PICKS),
    Group("decide-noisy/hro", "shipped", "hro", "noisy", 500, DECIDE_PICKS),
    Group("timeout/hro", "shipped", "hro", "gt", TIMEOUT_MAX_STEPS, DECIDE_PICKS[1:]),
    Group("blind/hro", "shipped", "hro", "blind", 500, BLIND_PICKS),
    Group("lm/hro", "shipped", "hro", "gt", 500, DECIDE_PICKS, reasoner="lm"),
    Group("decide/hro-rooms", "shipped", "hro-rooms", "gt", 500, DECIDE_PICKS),
    Group("rooms-decide/nearest", "shipped", "nearest", "gt", 500, ROOMS_DECIDE_PICKS),
    Group(
        "rooms-decide/hro-rooms",
        "shipped",
        "hro-rooms",
        "gt",
        500,
        ROOMS_DECIDE_PICKS,
        policy_overrides=(*ROOMS_DECIDE_OVERRIDES, ("beyond_call", "calibrated")),
    ),
    Group(
        "rooms-decide/hro-rooms-width",
        "shipped",
        "hro-rooms",
        "gt",
        500,
        ROOMS_DECIDE_PICKS,
        policy_overrides=(*ROOMS_DECIDE_OVERRIDES, ("beyond_call", "width")),
    ),
)


def shared_file(relative: str) -> Path:
    return SHARED_DATA / relative


def load_scenes(source: str) -> list[Scene]:
    if source == "shipped":
        return load_houses(example_houses_path())
    if source == "dev":
        return [s for s in load_houses(shared_file(DEV_FILE)) if s.name in DEV_HOUSES]
    if source == "gibson":
        return [s for s in load_gibson_maps(shared_file(GIBSON_FILE)) if s.name == GIBSON_SCENE]
    raise ValueError(f"unknown source {source!r}")


def select_episodes(group: Group, scenes: list[Scene]) -> list[Episode]:
    """The recorded episode list (used by the recording only; the replay reads the file)."""
    if group.picks:
        found = {(e.scene, e.goal_name): e for e in generate_episodes(scenes, 1, GOLDEN_SEED)}
        eps = [found[pick] for pick in group.picks]
    elif group.source == "shipped":
        eps = [
            e
            for e in generate_episodes(scenes, 1, GOLDEN_SEED)
            if SHIPPED_GOALS.get(e.scene) == e.goal_name
        ]
        if group.semantic == "noisy":
            eps = [e for e in eps if e.scene == NOISY_HOUSE]
    elif group.source == "dev":
        eps = select_per_scene(generate_episodes(scenes, 1, GOLDEN_SEED), 1, GOLDEN_SEED)
    else:
        eps = generate_scene_episodes(scenes[0], per_goal=1, seed=GOLDEN_SEED)[:1]
    # the stored (JSON) form is what the replay runs: go through it here as well
    return [episode_from_json(e.to_json(), "golden", i) for i, e in enumerate(eps)]


def agent_config(group: Group) -> AgentConfig:
    raw = AgentConfig().to_dict()
    if group.semantic == "noisy":
        raw["noise"].update(NOISY_SEMANTIC_RATES)
    elif group.semantic == "blind":
        raw["noise"].update(BLIND_RATES)
    raw["policy"]["name"] = group.policy
    raw["policy"].update(dict(group.policy_overrides))
    return AgentConfig.from_dict(raw)


def digest(*arrays: np.ndarray) -> str:
    h = hashlib.blake2b(digest_size=DIGEST_BYTES)
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


class RecordingEnv:
    """The simulator env, recording the agent's actions and observation checksums."""

    def __init__(self, env: ObjectNavEnv, agent: HROAgent) -> None:
        self.env = env
        self.agent = agent
        self.actions: list[int] = []
        self.checks: list[str] = []
        self.first_frame = ""
        self.first_map = ""

    @property
    def sensor_spec(self) -> Any:
        return self.env.sensor_spec

    def _check(self, obs: dict[str, np.ndarray]) -> None:
        if len(self.actions) % CHECK_EVERY == 0:
            self.checks.append(digest(obs["depth"], obs["semantic"]))

    def reset(self) -> dict[str, np.ndarray]:
        obs = self.env.reset()
        self.first_frame = digest(obs["depth"], obs["semantic"])
        self._check(obs)
        return obs

    def step(self, action: int) -> tuple[dict[str, np.ndarray], bool, dict[str, Any]]:
        if not self.actions:
            m = self.agent.semantic_map
            self.first_map = digest(m.grid, m.blocked, m.hit_frames)
        self.actions.append(int(action))
        obs, done, info = self.env.step(action)
        if not done:
            self._check(obs)
        return obs, done, info


def _rounded(value: Any) -> Any:
    return round(value, 6) if isinstance(value, float) else value


def run_group(
    group: Group, scenes: dict[tuple[str, int], Scene], episodes: list[Episode]
) -> Iterator[dict[str, Any]]:
    """Run the group's episodes with one agent (as a harness worker does); yield traces."""
    reasoner: FakeRoomReasoner | LMRoomReasoner | None = None
    if group.policy in ("hro", "hro-rooms"):
        reasoner = LMRoomReasoner() if group.reasoner == "lm" else FakeRoomReasoner()
    agent: HROAgent | None = None
    config = SimConfig(width=RESOLUTION[0], height=RESOLUTION[1], max_steps=group.max_steps)
    for episode in episodes:
        env = ObjectNavEnv(scenes[episode.key], episode, config)
        if agent is None:
            agent = HROAgent(agent_config(group), reasoner, env.sensor_spec)
        first_request = len(reasoner.bodies) if reasoner is not None else 0
        rec = RecordingEnv(env, agent)
        record = run_episode(rec, agent, episode, policy=group.policy)
        bodies = reasoner.bodies[first_request:] if reasoner is not None else []
        lm_affinities = (
            reasoner.affinities[first_request:] if isinstance(reasoner, LMRoomReasoner) else None
        )
        result = {k: _rounded(v) for k, v in record.to_json().items() if k != "wall_s"}
        summary = {k: _rounded(v) for k, v in agent.summary().items()}
        trace = {
            "episode_id": episode.episode_id,
            "scene": episode.scene,
            "floor_id": episode.floor_id,
            "episode": episode.to_json(),
            "actions": "".join(str(a) for a in rec.actions),
            "record": result,
            "summary": summary,
            "requests": {
                "count": len(bodies),
                "digest": hashlib.blake2b(
                    json.dumps(bodies, sort_keys=True).encode(), digest_size=DIGEST_BYTES
                ).hexdigest(),
            },
            "first_frame": rec.first_frame,
            "first_map": rec.first_map,
            "checks": rec.checks,
        }
        if lm_affinities is not None:
            trace["lm_affinities"] = lm_affinities
        yield trace


def platform_info() -> dict[str, Any]:
    """What a recording (or a replay) ran on: numpy's SIMD dispatch level and the renderer.

    numpy picks its kernels by CPU level (x86-64-v2 / v3 = AVX2 / v4 = AVX-512); recording and
    replay pin them to v2 (`PINNED_SIMD_ENV`), so `numpy_simd` lists the CPU's levels that
    were switched off as well as on."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    from nav_agent.sim.render import gl_context

    info = gl_context().info
    return {
        "machine": platform.machine(),
        "numpy": np.__version__,
        "numpy_simd": [t for t in __cpu_dispatch__ if __cpu_features__.get(t)],
        "numpy_kernels_pinned": simd_pinned(),
        "gl_renderer": str(info.get("GL_RENDERER")),
        "gl_version": str(info.get("GL_VERSION")),
    }


def load_golden() -> dict[str, Any]:
    data = json.loads(GOLDEN_FILE.read_text())
    if data.get("format") != FORMAT_VERSION:
        raise ValueError(f"{GOLDEN_FILE}: format {data.get('format')!r}, expected {FORMAT_VERSION}")
    return data


def golden_episodes(entry: dict[str, Any]) -> list[Episode]:
    return [
        episode_from_json(e["episode"], GOLDEN_FILE, i) for i, e in enumerate(entry["episodes"])
    ]


def first_difference(a: str, b: str) -> int:
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            return i
    return min(len(a), len(b))


def explain(expected: dict[str, Any], got: dict[str, Any]) -> list[str]:
    """Differences of one replayed episode from the recording, most telling first: a
    renderer difference (first frame), an agent arithmetic difference on identical input
    (first map), then where the actions part."""
    name = f"{expected['scene']} / {expected['episode_id']}"
    problems: list[str] = []
    if got["first_frame"] != expected["first_frame"]:
        problems.append(
            f"{name}: the FIRST RENDERED FRAME differs from the recording (renderer or CPU "
            "difference, not an agent regression: compare platform info)"
        )
    elif got["first_map"] != expected["first_map"]:
        problems.append(
            f"{name}: identical first frame but the agent's map after step 1 differs "
            "(mapping arithmetic changed, or numpy computes differently on this CPU)"
        )
    if got["actions"] != expected["actions"]:
        k = first_difference(got["actions"], expected["actions"])
        pairs = list(zip(got["checks"], expected["checks"], strict=False))
        same_obs = sum(x == y for x, y in pairs)
        bad = next((i for i, (x, y) in enumerate(pairs) if x != y), None)
        where = (
            "observations matched at every checkpoint before it"
            if bad is None or bad * CHECK_EVERY > k
            else f"observation at step {bad * CHECK_EVERY} already differed"
        )
        problems.append(
            f"{name}: actions differ from step {k} ({where}; {same_obs} checkpoints equal): "
            f"recorded ...{expected['actions'][max(k - 10, 0) : k + 10]}... "
            f"got ...{got['actions'][max(k - 10, 0) : k + 10]}... "
            f"({len(expected['actions'])} vs {len(got['actions'])} steps)"
        )
    if "lm_affinities" in expected:
        problems += lm_affinity_problems(name, expected["lm_affinities"], got.get("lm_affinities"))
    for field in ("record", "summary", "requests"):
        if got[field] != expected[field]:
            diff = {
                key: (expected[field].get(key), got[field].get(key))
                for key in sorted(set(expected[field]) | set(got[field]))
                if expected[field].get(key) != got[field].get(key)
            }
            problems.append(f"{name}: {field} differs (recorded, got): {diff}")
    return problems


def lm_affinity_problems(
    name: str, recorded: list[list[float]], got: list[list[float]] | None
) -> list[str]:
    """The LM's affinities, response by response, within LM_AFFINITY_TOLERANCE."""
    if got is None or [len(a) for a in got] != [len(a) for a in recorded]:
        return [f"{name}: the LM's responses differ in number or size from the recording"]
    for i, (want, have) in enumerate(zip(recorded, got, strict=True)):
        worst = max((abs(a - b) for a, b in zip(want, have, strict=True)), default=0.0)
        if worst > LM_AFFINITY_TOLERANCE:
            return [
                f"{name}: LM response {i}: affinities {have} vs recorded {want} "
                f"(differ by {worst:.2e} > {LM_AFFINITY_TOLERANCE})"
            ]
    return []


def smallest_affinity_gap(episodes: list[dict[str, Any]]) -> float:
    """The smallest difference between two frontiers' affinities in one recorded response
    (equal values, from frontiers with the same objects, are no difference)."""
    gaps = [
        abs(a - b)
        for e in episodes
        for response in e.get("lm_affinities", [])
        for i, a in enumerate(response)
        for b in response[i + 1 :]
        if a != b
    ]
    return min(gaps, default=float("inf"))


def replay_group(name: str) -> list[str]:
    """Replay one recorded group; the problems found (empty: every action matched)."""
    group = {grp.name: grp for grp in GROUPS}[name]
    entry = load_golden()["groups"][name]
    scenes = {s.key: s for s in load_scenes(group.source)}
    traces = list(run_group(group, scenes, golden_episodes(entry)))
    return [p for e, t in zip(entry["episodes"], traces, strict=True) for p in explain(e, t)]


if __name__ == "__main__":  # python golden_run.py GROUP: the replay's child process
    import sys

    if not simd_pinned():
        sys.exit(f"run with {PINNED_SIMD_ENV} (numpy's kernels pinned to x86-64-v2)")
    found = replay_group(sys.argv[1])
    print("\n".join(found))
    sys.exit(1 if found else 0)
