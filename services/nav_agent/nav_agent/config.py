"""Typed configuration of the navigation agent: every weight, window and threshold it uses.

All defaults are named here and documented in docs/AGENT.md.
`AgentConfig.from_dict` builds a configuration from plain JSON-like data and rejects unknown
fields or wrong types with a `ConfigError` naming the field.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, get_args, get_origin

PolicyName = Literal[
    "hro",
    "object",
    "rt",
    "nearest",
    "random",
    "oracle-room",
    "oracle-objects",
    "hro-rooms",
    "oracle-beyond",
    "oracle-region-rooms",
    "oracle-openings",
    "oracle-map-rooms",
    "oracle-segmentation",
]
POLICY_NAMES: tuple[str, ...] = get_args(PolicyName)
# Decision rules of nav_agent.scoring (the formulas are there).
DecisionRule = Literal["paper", "prior", "ratio"]
DECISION_RULES: tuple[str, ...] = get_args(DecisionRule)
# How hro-rooms uses its same-room / new-room call (nav_agent.room_beyond): "width" takes the
# call as true (the region's belief or the door look-ahead); "calibrated" mixes the two by the
# share of truly new rooms among the tuning frontiers with that call (frontier_rooms).
BeyondCall = Literal["width", "calibrated"]
BEYOND_CALLS: tuple[str, ...] = get_args(BeyondCall)
# How hro-rooms asks /room-distribution about a region (nav_agent.region_rooms): "whole", as
# a whole room's objects; "partial-while-open", as a partial view (the service's partial-view
# fit) while the region's frontier share exceeds beyond_explored_share, as a whole room after.
RegionViews = Literal["whole", "partial-while-open"]
REGION_VIEWS: tuple[str, ...] = get_args(RegionViews)
# How hro sends each frontier's window to /affinity: "whole" (no `view`, the whole-room fit)
# or "partial" (`"view": "partial"`, the service's partial-view fit). The other window
# policies (rt, object, the oracles) send no `view`.
WindowView = Literal["whole", "partial"]
WINDOW_VIEWS: tuple[str, ...] = get_args(WindowView)


class ConfigError(ValueError):
    """A configuration value is missing, unknown or of the wrong type; the message names it."""


@dataclass(frozen=True)
class MapConfig:
    """Semantic map geometry and the depth-projection thresholds."""

    cell_size_m: float = 0.05  # 5 cm cells (paper / SemExp)
    map_size_m: float = 48.0  # fits the largest house (48 m x 48 m -> 960 x 960 cells)
    obstacle_min_height_m: float = 0.25  # points above the floor by this much are obstacles
    obstacle_above_camera_m: float = 0.5  # ... up to camera height + this
    obstacle_min_points: int = 1  # points per cell (one frame) to mark an obstacle
    category_min_points: int = 2  # labelled points per cell (one frame) to mark a category
    ray_bin_deg: float = 0.5  # angular bin of the free-space rays
    agent_clear_radius_m: float = 0.3  # disc around the agent marked explored (it stands there)
    window_margin_m: float = 0.3  # local update window = max depth + this, around the agent
    pixel_stride: int = 1  # use every n-th depth pixel in both directions (1 = all)
    far_margin_m: float = 0.05  # depth >= max depth - this is a clipped far hit: free space
    # along the ray up to it, but no obstacle / explored / category point at it
    # Heights of the top layers (the highest obstacle point and the highest point of the
    # counted category seen in each cell), stored as uint8 in steps of this: 2 cm steps reach
    # 5.1 m, above the obstacle band's top (camera height + obstacle_above_camera_m).
    top_height_step_m: float = 0.02

    @property
    def map_cells(self) -> int:
        return round(self.map_size_m / self.cell_size_m)


@dataclass(frozen=True)
class FrontierConfig:
    """Frontier extraction, mixed-criteria score and the object window of each frontier."""

    obstacle_dilation_m: float = 0.15  # obstacles dilated by this before frontier extraction
    min_cluster_cells: int = 10  # clusters smaller than this (0.5 m of boundary) are dropped
    area_weight: float = 0.4  # alpha of the mixed-criteria score (area, normalised by the max)
    distance_weight: float = 0.6  # beta: nearness = 1 - d / max d (nearer scores higher)
    # n best frontiers by mixed criteria sent to the reasoner: 8, chosen with a = 0.2 on the
    # tuning set (procthor-large + procthor-dev train, 60 episodes; docs/EVALUATION.md); the
    # paper's n is 4 (--set frontiers.num_candidates=4).
    num_candidates: int = 8
    window_w_m: float = 3.0  # object window around a frontier: width (map columns) ...
    window_h_m: float = 3.0  # ... and height (map rows), centred on the frontier point
    max_objects_per_frontier: int = 16  # most-mapped categories sent (service keeps 12)
    blacklist_radius_m: float = 0.5  # frontiers near a reached/failed goal are ignored


@dataclass(frozen=True)
class RoomSegmentationConfig:
    """Rooms on the agent's map (mapping/room_segmentation.py): the free space is eroded step by
    step; a component whose area falls into [room_min, room_max] is a room's seed, and the
    seeds are grown back over the free space by a watershed on the distance transform, so
    doorways and narrow passages separate rooms. Lengths in metres, areas in square metres.
    The defaults were chosen on the tuning houses (procthor-dev train + procthor-large,
    docs/results/2026-12-22-room-segmentation/)."""

    free_opening_m: float = 0.15  # free space opened by a disc of this radius (slivers dropped)
    erosion_step_m: float = 0.05  # erosion radius grows by this each level
    max_erosion_m: float = 1.0  # deepest erosion; unseeded components left there become seeds
    room_min_area_m2: float = 1.0  # eroded components smaller than this are no room seed
    room_max_area_m2: float = 5.0  # ... larger than this are eroded further
    min_region_area_m2: float = 0.5  # free components without a seed become regions from this
    # On the agent's partly explored map, unexplored cells this close to its free space count as
    # possibly free while eroding, so the edge of what was seen does not cut a room (0: off),
    # and the map is segmented on cells `downsample` times larger (2: 10 cm, about 2.5x less
    # work than the map's 5 cm). Chosen on `nearest` episodes of the tuning houses (30
    # procthor-dev train + 30 procthor-large; snapshots at 25 / 50 / 100 % of the steps) by the
    # mean F1 of room precision and recall over the two sets, among the settings that keep
    # hro-rooms within 1.3x the wall time of nearest: 0.620 / 0.640 at (0 m, 2), 0.642 / 0.679
    # at (1.5 m, 2), the best; recall against the 5 cm, 0 m segmentation before 0.60 -> 0.79
    # and 0.67 -> 0.80. At 5 cm, 1.5 m gave 0.669 / 0.712 but 1.46x nearest's wall time
    # (docs/results/2026-12-22-partial-map-rooms).
    unknown_margin_m: float = 1.5
    downsample: int = 2


@dataclass(frozen=True)
class PlannerConfig:
    """FMM planning, the deterministic local policy, collision recovery and the stop rule."""

    downsample: int = 2  # planning grid = map cells x this (2 -> 10 cm), for FMM speed
    inflation_m: float = 0.2  # obstacle inflation for planning (agent radius ~0.18 m)
    min_inflation_m: float = 0.1  # used when no frontier is reachable with inflation_m
    crop_margin_m: float = 2.0  # planning crop = explored bounding box + this
    lookahead_m: float = 0.5  # subgoal = lowest-distance cell within this radius
    turn_threshold_deg: float = 15.0  # turn when |heading error| exceeds this, else forward
    frontier_reached_m: float = 0.5  # a frontier goal counts as reached within this
    stop_distance_m: float = 0.7  # stop within this of a mapped target cell (success: 1.0 m)
    target_min_cells: int = 2  # mapped target cells needed before going to the target
    target_min_frames: int = 2  # ... each labelled in at least this many frames
    target_give_up_steps: int = 25  # steps at the approach goal without a stop -> reject it
    # The stop rule's line of sight is blocked only by unlabelled obstacle cells (walls):
    # cells labelled with an object category (the table or tv stand the target stands on)
    # and collision marks do not hide a target the agent has walked up to.
    stop_sight_through_objects: bool = True
    # ... and only by obstacle cells tall enough to hide the target: a cell whose highest
    # mapped point is below min(camera height, the target's highest mapped point) lies under
    # every sight line from the camera to the target's top (a tv over its stand, a plant
    # beyond a low shelf) and does not block it. False: every obstacle cell blocks (the
    # earlier rule).
    stop_sight_over_low_obstacles: bool = True
    # A target on furniture (plant on a table, tv on a stand): when the cells within the
    # inflation of it cannot be reached even with min_inflation_m, the approach goal becomes
    # the cells within this distance of the target (still inside stop_distance_m).
    target_reach_m: float = 0.6
    # Before a target the agent approached is rejected (stall, no progress, unreachable,
    # collisions), it stops if a mapped target cell is within this distance in sight: it got
    # as close as the map lets it, and mapped cells lie on the object (success: 1.0 m).
    relaxed_stop_distance_m: float = 0.9
    collision_displacement_m: float = 0.05  # forward moved less than this -> collision
    blocked_start_m: float = 0.2  # after a collision, cells from this far ahead of the centre
    blocked_depth_m: float = 0.15  # ... over this depth ...
    blocked_width_m: float = 0.2  # ... and this width are marked blocked
    recovery_after_collisions: int = 2  # consecutive collisions before a recovery manoeuvre
    stuck_after_collisions: int = 8  # consecutive collisions that mean recovery failed
    max_collisions_per_goal: int = 6  # collisions while pursuing one goal: give it up
    no_progress_steps: int = 40  # steps without getting closer to the goal -> drop the goal
    progress_epsilon_m: float = 0.1  # what "closer" means for no_progress_steps


@dataclass(frozen=True)
class PolicyConfig:
    """Which frontier-selection policy runs and how often it decides."""

    name: PolicyName = "hro"
    # a in eq. 8, a * affinity term + (1 - a) * mixed criteria: 0.2, the best of 0.2 / 0.4 /
    # 0.6 / 0.8 on the tuning set (docs/EVALUATION.md); the paper's a is 0.6.
    affinity_weight: float = 0.2
    # How the affinity becomes eq. 8's affinity term (nav_agent.scoring): "paper" (S_aff / max,
    # the paper's rule), "prior" (no objects -> the expected affinity of the episode's frontiers
    # with objects) or "ratio" (S_aff relative to it). "prior" was chosen on the tuning set
    # (procthor-large + procthor-dev train; docs/EVALUATION.md, "Held-out results").
    decision_rule: DecisionRule = "prior"
    decision_interval_steps: int = 10  # k: decide again every k steps (or on reaching the goal)
    initial_spin_turns: int = 12  # turn_left x 12 = a full look around before the first decision
    seed: int = 0  # seed of the random policy
    # Policies hro-rooms, oracle-beyond and the stage oracles (nav_agent.room_beyond,
    # nav_agent.beyond_policy, nav_agent.stage_oracles):
    # when the candidates' values (the expected M(target) of the room beyond each frontier)
    # spread (max - min) less than this, the decision keeps the nearest (mixed-criteria)
    # ordering instead of amplifying noise. 0.1: the better of 0.05 / 0.1 by mean SPL on the
    # tuning set (69.0 / 69.9 %, 60 episodes, nearest 74.8; docs/results/2026-12-22-rooms-policy).
    beyond_spread_threshold: float = 0.1
    # A room type already found and fully explored without the target keeps this share of its
    # value (a region with objects whose boundary touches unexplored space on at most
    # beyond_explored_share of its cells counts as fully explored). Set by hand, not tuned.
    beyond_explored_discount: float = 0.5
    beyond_explored_share: float = 0.05
    # The same-room / new-room call (BeyondCall above): "calibrated" beat "width" on the tuning
    # set (SPL 71.2 vs 69.9 %, 60 episodes; docs/results/2026-12-22-calibrated-call).
    beyond_call: BeyondCall = "calibrated"
    # How regions are asked about (RegionViews above). "partial-while-open": lower NLL of the
    # true room on the agent's regions of both tuning sets (1.415 / 1.228 against 1.704 /
    # 1.383 with today's partial-view fit, bench/eval_region_rooms.py,
    # docs/results/2026-12-25-partial-fit-every-type; 1.361 / 1.178 with the first one).
    region_views: RegionViews = "partial-while-open"
    # How hro's windows are asked about (WindowView above); a window is the part of a room seen
    # near a frontier. "partial": hro's tuning SPL 66.6 against 66.3 % with whole windows (60
    # episodes, the rule fixed before the runs, today's partial-view fit; 68.3 with the first
    # one; docs/results/2026-12-25-partial-fit-every-type).
    window_view: WindowView = "partial"


@dataclass(frozen=True)
class DetectorNoiseConfig:
    """Noisy-detector wrapper on the semantic observation (all rates 0 = ground truth)."""

    drop_rate: float = 0.0  # probability that a detection (connected segment) is removed
    confuse_rate: float = 0.0  # probability that a kept detection gets another category
    invent_rate: float = 0.0  # expected phantom detections per frame (Poisson mean)
    phantom_min_frac: float = 0.03  # phantom box side, fraction of the image size: min ...
    phantom_max_frac: float = 0.15  # ... and max
    min_detection_pixels: int = 20  # segments smaller than this are not detections (kept as is)
    seed: int = 0

    @property
    def enabled(self) -> bool:
        return self.drop_rate > 0 or self.confuse_rate > 0 or self.invent_rate > 0


@dataclass(frozen=True)
class ReasonerClientConfig:
    """HTTP client of the room reasoner."""

    base_url: str = "http://127.0.0.1:8000"
    connect_timeout_s: float = 2.0
    read_timeout_s: float = 60.0  # LM scoring of 4 frontiers on a CPU can take seconds
    max_attempts: int = 3  # tries per call (connection errors, timeouts, 429, 503)
    backoff_initial_s: float = 0.25  # first retry delay, doubled each retry ...
    backoff_max_s: float = 4.0  # ... up to this
    retry_after_cap_s: float = 10.0  # longest Retry-After honoured within a call
    cooldown_s: float = 5.0  # after a failed call, calls are skipped (degraded) this long
    max_connections: int = 4
    # Key of a service started with HRO_API_KEY / --api-key (sent as X-API-Key); kept out of repr.
    api_key: str | None = field(default=None, repr=False)


@dataclass(frozen=True)
class AgentConfig:
    map: MapConfig = field(default_factory=MapConfig)
    frontiers: FrontierConfig = field(default_factory=FrontierConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    noise: DetectorNoiseConfig = field(default_factory=DetectorNoiseConfig)
    rooms: RoomSegmentationConfig = field(default_factory=RoomSegmentationConfig)

    def __post_init__(self) -> None:
        validate(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AgentConfig:
        config: AgentConfig = _build(cls, data, "config")
        return config

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def with_policy(self, name: str) -> AgentConfig:
        """This configuration with another policy (validated like any other field)."""
        policy = dataclasses.replace(self.policy, name=typing.cast(PolicyName, name))
        return dataclasses.replace(self, policy=policy)


def _check_type(value: Any, tp: Any, where: str) -> Any:
    origin = get_origin(tp)
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{where}: {value!r} is not one of {list(get_args(tp))}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _build(tp, value, where)
    if origin in (types.UnionType, typing.Union):
        raise ConfigError(f"{where}: union types are not configurable")
    return value


def _build(cls: Any, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected an object, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown}; known: {sorted(known)}")
    kwargs = {k: _check_type(v, hints[k], f"{where}.{k}") for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def _need(cond: bool, name: str, msg: str) -> None:
    if not cond:
        raise ConfigError(f"config.{name}: {msg}")


def _need_choice(value: str, choices: tuple[str, ...], name: str) -> None:
    _need(value in choices, name, f"must be one of {list(choices)}")


def validate(cfg: AgentConfig) -> None:
    """Range checks of every section; raises ConfigError naming the offending field."""
    validate_rooms(cfg.rooms)
    validate_map(cfg.map)
    validate_frontiers(cfg.frontiers)
    validate_planner(cfg.planner)
    validate_policy(cfg.policy)
    validate_noise(cfg.noise)


def validate_map(m: MapConfig) -> None:
    """Range checks of the semantic map."""
    _need(m.cell_size_m > 0, "map.cell_size_m", "must be > 0")
    _need(m.map_size_m >= 4 * m.cell_size_m, "map.map_size_m", "too small")
    _need(m.pixel_stride >= 1, "map.pixel_stride", "must be >= 1")
    _need(m.obstacle_min_points >= 1, "map.obstacle_min_points", "must be >= 1")
    _need(m.category_min_points >= 1, "map.category_min_points", "must be >= 1")
    _need(m.ray_bin_deg > 0, "map.ray_bin_deg", "must be > 0")
    _need(m.top_height_step_m > 0, "map.top_height_step_m", "must be > 0")


def validate_frontiers(f: FrontierConfig) -> None:
    """Range checks of frontier extraction and the mixed criteria."""
    _need(f.min_cluster_cells >= 1, "frontiers.min_cluster_cells", "must be >= 1")
    _need(f.num_candidates >= 1, "frontiers.num_candidates", "must be >= 1")
    _need(f.area_weight >= 0 and f.distance_weight >= 0, "frontiers.area_weight", "weights >= 0")
    _need(f.window_w_m > 0 and f.window_h_m > 0, "frontiers.window_w_m", "window must be > 0")


def validate_planner(p: PlannerConfig) -> None:
    """Range checks of the planner and the stop rule."""
    _need(p.downsample >= 1, "planner.downsample", "must be >= 1")
    _need(0 < p.turn_threshold_deg < 180, "planner.turn_threshold_deg", "must be in (0, 180)")
    _need(p.stop_distance_m > 0, "planner.stop_distance_m", "must be > 0")
    _need(p.target_reach_m > 0, "planner.target_reach_m", "must be > 0")
    _need(
        p.relaxed_stop_distance_m >= p.stop_distance_m,
        "planner.relaxed_stop_distance_m",
        "must be >= stop_distance_m",
    )
    _need(p.target_min_cells >= 1, "planner.target_min_cells", "must be >= 1")
    _need(1 <= p.target_min_frames <= 255, "planner.target_min_frames", "must be in 1..255")


def validate_policy(pol: PolicyConfig) -> None:
    """Range and name checks of the frontier policy."""
    _need(0.0 <= pol.affinity_weight <= 1.0, "policy.affinity_weight", "must be in [0, 1]")
    _need(pol.decision_interval_steps >= 1, "policy.decision_interval_steps", "must be >= 1")
    _need(pol.initial_spin_turns >= 0, "policy.initial_spin_turns", "must be >= 0")
    _need_choice(pol.name, POLICY_NAMES, "policy.name")
    for name in ("beyond_spread_threshold", "beyond_explored_discount", "beyond_explored_share"):
        _need(0.0 <= getattr(pol, name) <= 1.0, f"policy.{name}", "must be in [0, 1]")
    _need_choice(pol.beyond_call, BEYOND_CALLS, "policy.beyond_call")
    _need_choice(pol.region_views, REGION_VIEWS, "policy.region_views")
    _need_choice(pol.window_view, WINDOW_VIEWS, "policy.window_view")
    _need_choice(pol.decision_rule, DECISION_RULES, "policy.decision_rule")


def validate_noise(n: DetectorNoiseConfig) -> None:
    """Range checks of the detection noise model."""
    for rate in ("drop_rate", "confuse_rate"):
        _need(0.0 <= getattr(n, rate) <= 1.0, f"noise.{rate}", "must be in [0, 1]")
    _need(n.invent_rate >= 0.0, "noise.invent_rate", "must be >= 0")
    _need(
        0 < n.phantom_min_frac <= n.phantom_max_frac <= 1, "noise.phantom_min_frac", "0<min<=max<=1"
    )


def validate_rooms(rooms: RoomSegmentationConfig) -> None:
    """Range checks of the room segmentation; raises ConfigError naming the field."""
    positive = ("erosion_step_m", "max_erosion_m", "room_min_area_m2", "room_max_area_m2")
    for name in positive:
        if not getattr(rooms, name) > 0:
            raise ConfigError(f"config.rooms.{name}: must be > 0")
    for name in ("free_opening_m", "min_region_area_m2", "unknown_margin_m"):
        if not getattr(rooms, name) >= 0:
            raise ConfigError(f"config.rooms.{name}: must be >= 0")
    if not (isinstance(rooms.downsample, int) and 1 <= rooms.downsample <= 8):
        raise ConfigError("config.rooms.downsample: must be an integer in [1, 8]")
    if rooms.room_max_area_m2 < rooms.room_min_area_m2:
        raise ConfigError("config.rooms.room_max_area_m2: must be >= room_min_area_m2")
    if rooms.max_erosion_m < rooms.erosion_step_m:
        raise ConfigError("config.rooms.max_erosion_m: must be >= erosion_step_m")
