"""The golden replay: the agent must take exactly the recorded action in every step of every
recorded episode (golden/golden_episodes.json, written by scripts/record_golden.py).

A failure names the episode, the first differing step and, from the stored checksums,
whether the renderer already gave a different first frame (a machine difference: Mesa
llvmpipe or the CPU, not an agent regression), whether the agent's map differed on an
identical first frame, or whether only the decisions changed. The groups that need
../shared/data (dev houses, Gibson) skip when it is absent; HRO_SHARED_DATA points elsewhere.

Regenerate the recording only in a commit meant to change behaviour (see the script).
"""

from __future__ import annotations

import copy

import golden_run as g
import pytest

GOLDEN = g.load_golden()
GROUPS = {group.name: group for group in g.GROUPS}

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def scene_cache() -> dict[str, dict]:
    return {}


def _platform_note() -> str:
    now = g.platform_info()
    then = GOLDEN["recorded_on"]
    lines = [f"recorded on: {then}", f"replayed on: {now}"]
    if then.get("numpy_simd") != now["numpy_simd"] or then.get("numpy") != now["numpy"]:
        lines.append(
            "numpy (version or SIMD level) differs from the recording's: below x86-64-v3 "
            "(no AVX2) some float32 functions (sin, cos, exp, log) round differently and "
            "actions can change (see the README's golden run); that is this machine, not an "
            "agent regression"
        )
    if then.get("gl_renderer") != now["gl_renderer"] or then.get("gl_version") != now["gl_version"]:
        lines.append("the renderer differs from the recording's (see the first-frame checks)")
    return "\n".join(lines)


@pytest.mark.parametrize("name", list(GROUPS))
def test_golden_replay(name: str, scene_cache: dict[str, dict]) -> None:
    group = GROUPS[name]
    entry = GOLDEN["groups"].get(name)
    assert entry is not None, f"group {name} is not recorded: run scripts/record_golden.py"
    recorded = (entry["policy"], entry["semantic"], entry["max_steps"])
    assert recorded == (group.policy, group.semantic, group.max_steps), (
        f"group {name} changed since the recording: {recorded}"
    )
    assert tuple(GOLDEN["resolution"]) == g.RESOLUTION and GOLDEN["check_every"] == g.CHECK_EVERY
    if group.needs_shared:
        path = g.shared_file(g.DEV_FILE if group.source == "dev" else g.GIBSON_FILE)
        if not path.exists():
            pytest.skip(f"shared data not present: {path} (set HRO_SHARED_DATA to .../shared/data)")
    if group.source not in scene_cache:
        scene_cache[group.source] = {s.key: s for s in g.load_scenes(group.source)}
    episodes = g.golden_episodes(entry)
    traces = list(g.run_group(group, scene_cache[group.source], episodes))
    problems = [p for e, t in zip(entry["episodes"], traces, strict=True) for p in g.explain(e, t)]
    if problems:
        pytest.fail("\n".join([*problems, _platform_note()]), pytrace=False)


def test_explain_tells_renderer_map_and_decision_differences_apart() -> None:
    recorded = GOLDEN["groups"]["shipped/nearest"]["episodes"][0]
    assert g.explain(recorded, recorded) == []
    decision = copy.deepcopy(recorded)
    k = 15
    flipped = "3" if decision["actions"][k] != "3" else "2"
    decision["actions"] = decision["actions"][:k] + flipped + decision["actions"][k + 1 :]
    (message,) = g.explain(recorded, decision)
    assert f"actions differ from step {k}" in message
    assert "observations matched at every checkpoint before it" in message
    renderer = copy.deepcopy(decision)
    renderer["first_frame"] = "0" * 16
    renderer["checks"][0] = "0" * 16
    messages = g.explain(recorded, renderer)
    assert "FIRST RENDERED FRAME differs" in messages[0]
    assert "observation at step 0 already differed" in messages[1]
    mapping = copy.deepcopy(recorded)
    mapping["first_map"] = "0" * 16
    mapping["record"]["steps"] += 1
    messages = g.explain(recorded, mapping)
    assert "agent's map after step 1 differs" in messages[0]
    assert "record differs" in messages[1] and "'steps'" in messages[1]
