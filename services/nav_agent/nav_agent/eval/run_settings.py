"""The settings that decide an evaluation's results, stored in ``run.json`` and compared on
resume: re-running into an existing ``--out`` with other settings is refused, naming every
setting that differs, so records of two configurations never mix in one summary.

Compared (each a key of `result_settings`): the policy; the episode source (houses or Gibson
files, episodes per house, seed, minimum geodesic, stored episode list, steps per episode);
the sensor (semantic labels, resolution); the agent's config overrides; for the room-beyond
policies the same-room / new-room call in effect (`policy.beyond_call`, given or default, so a
run started before a default changed is not resumed under the new one), in the same way the
view of the regions (`policy.region_views`, for the policies that classify the agent's
regions) and of hro's windows (`policy.window_view`); and for LM policies
the reasoner: a service's URL given with ``--reasoner-url``, else the in-process settings
(backend, model, scoring: the flags over the ``HRO_*`` environment), which a harness-started
local service uses too, and a digest of the packaged label-weight fits (a fit shipped again is
a new setting; `room_reasoner.domain.calibration.shipped_fits_digest`). Not compared, as they
do not change any episode's record: the worker count and Ray, videos, the progress bar, the
API key and ``--max-episodes`` (it takes a prefix of the same episode list, so a run can be
extended or cut short).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from nav_agent.beyond_policy import ROOM_POLICIES
from nav_agent.config import PolicyConfig
from nav_agent.eval.run_spec import RunSpec
from nav_agent.policies import ORACLE_POLICIES

RUN_SETTINGS = "run.json"
# The key of run.json holding `result_settings` (the rest is `RunSpec.settings_json()`).
RESULT_SETTINGS_KEY = "result_settings"
# policy settings that decide a policy's records, given or default: {field: policies using it}
VIEW_SETTINGS = {
    "region_views": ("hro-rooms", "oracle-segmentation"),  # the agent's regions classified
    "window_view": ("hro",),
}
REASONER_SETTINGS = ("backend", "model", "scoring", "knowledge_base")


class RunSettingsMismatch(ValueError):
    """The output folder holds a run made with other settings; the message names them."""


def _path(value: Path | tuple[Path, ...] | None) -> str | list[str] | None:
    if isinstance(value, tuple):  # several --houses folders
        return [str(Path(v).resolve()) for v in value]
    return None if value is None else str(Path(value).resolve())


def _reasoner_settings(spec: RunSpec) -> dict[str, Any]:
    """backend/model/scoring as the in-process reasoner (or a local service) would use them."""
    given = {k: spec.reasoner.settings.get(k) for k in REASONER_SETTINGS}
    try:
        from room_reasoner.config import Settings
    except ImportError:  # no in-process reasoner here: the flags are all there is
        return given
    from room_reasoner.domain.calibration import shipped_fits_digest

    resolved = Settings.from_env().with_overrides(**given)
    # the backend that serves (Settings.backend is None when left to the mode's default)
    out = {k: getattr(resolved, "backend_name" if k == "backend" else k) for k in REASONER_SETTINGS}
    out["fits"] = shipped_fits_digest()  # the packaged fitted numbers the service would serve
    return out


def result_settings(spec: RunSpec) -> dict[str, Any]:
    """The settings that decide the run's records, as flat JSON data."""
    src, sensor = spec.source, spec.sensor
    out: dict[str, Any] = {
        "policy": spec.policy,
        "houses": _path(src.houses),
        "gibson_maps": _path(src.gibson_maps),
        "gibson_episodes": _path(src.gibson_episodes),
        "episodes_file": _path(src.episodes_file),
        "episodes_per_house": src.episodes_per_house,
        "seed": src.seed,
        "min_geodesic_m": src.min_geodesic_m,
        "max_steps": src.max_steps,
        "targets": None if src.targets is None else list(src.targets),
        "episodes_per_target": src.episodes_per_target if src.targets is not None else None,
        "semantic": sensor.semantic,
        "resolution": f"{sensor.width}x{sensor.height}",
        "agent_overrides": dict(sorted(spec.agent_overrides.items())),
    }
    if spec.policy in ROOM_POLICIES and spec.policy != "oracle-beyond":  # oracle: no call
        given = spec.agent_overrides.get("policy.beyond_call", PolicyConfig().beyond_call)
        out["policy_beyond_call"] = given
    for name, policies in VIEW_SETTINGS.items():
        if spec.policy in policies:
            default = getattr(PolicyConfig(), name)
            out[f"policy_{name}"] = spec.agent_overrides.get(f"policy.{name}", default)
    if spec.uses_reasoner and spec.policy not in ORACLE_POLICIES:  # no reasoner asked
        if spec.reasoner.url is not None and not spec.reasoner.local_service:
            out["reasoner_url"] = spec.reasoner.url
        else:
            out.update({f"reasoner_{k}": v for k, v in _reasoner_settings(spec).items()})
    return out


def differences(stored: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """One line per setting whose stored and new values differ (a key only one side has
    counts: e.g. a service URL against in-process settings)."""
    lines = []
    for key in sorted(set(stored) | set(now)):
        if stored.get(key) != now.get(key):
            lines.append(f"{key}: stored {stored.get(key)!r}, now {now.get(key)!r}")
    return lines


def check_and_store(spec: RunSpec) -> None:
    """Refuse a run into a folder that holds another configuration's run; then write
    run.json. A folder without run.json is a fresh run."""
    path = spec.out_dir / RUN_SETTINGS
    now = result_settings(spec)
    if path.exists():
        try:
            stored = json.loads(path.read_text())[RESULT_SETTINGS_KEY]
        except (ValueError, KeyError, TypeError) as exc:
            raise RunSettingsMismatch(
                f"{path}: no readable {RESULT_SETTINGS_KEY!r} ({exc}); it was written by "
                "another version or damaged: give a new --out"
            ) from exc
        diff = differences(stored, now)
        if diff:
            raise RunSettingsMismatch(
                f"{spec.out_dir} holds a run with other settings; resume only with the same "
                "settings, or give a new --out. Differing: " + "; ".join(diff)
            )
    payload = {**spec.settings_json(), RESULT_SETTINGS_KEY: now}
    path.write_text(json.dumps(payload, indent=2) + "\n")
