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
import os
import subprocess
import sys
from pathlib import Path

import golden_run as g
import pytest

HERE = Path(__file__).resolve().parent
REPLAY_TIMEOUT_S = 600  # one group takes ~30 s alone on a 2-core machine

GOLDEN = g.load_golden()
GROUPS = {group.name: group for group in g.GROUPS}

pytestmark = pytest.mark.slow


def _platform_note() -> str:
    now = g.platform_info()
    then = GOLDEN["recorded_on"]
    lines = [f"recorded on: {then}", f"replayed on: {now}"]
    if then.get("numpy") != now["numpy"]:
        lines.append(
            "numpy's version differs from the recording's (its kernels are pinned to "
            "x86-64-v2 in both, golden_run.PINNED_SIMD_ENV, but another version may round "
            "differently)"
        )
    if then.get("gl_renderer") != now["gl_renderer"] or then.get("gl_version") != now["gl_version"]:
        lines.append("the renderer differs from the recording's (see the first-frame checks)")
    return "\n".join(lines)


@pytest.mark.parametrize("name", list(GROUPS))
def test_golden_replay(name: str) -> None:
    group = GROUPS[name]
    entry = GOLDEN["groups"].get(name)
    assert entry is not None, f"group {name} is not recorded: run scripts/record_golden.py"
    recorded = (entry["policy"], entry["semantic"], entry["max_steps"])
    recorded += (entry.get("reasoner", "fake"), [tuple(p) for p in entry.get("picks", [])])
    recorded += (entry.get("policy_overrides", {}),)
    assert recorded == (
        group.policy,
        group.semantic,
        group.max_steps,
        group.reasoner,
        list(group.picks),
        dict(group.policy_overrides),
    ), f"group {name} changed since the recording: {recorded}"
    assert tuple(GOLDEN["resolution"]) == g.RESOLUTION and GOLDEN["check_every"] == g.CHECK_EVERY
    if group.needs_shared:
        path = g.shared_file(g.DEV_FILE if group.source == "dev" else g.GIBSON_FILE)
        if not path.exists():
            pytest.skip(f"shared data not present: {path} (set HRO_SHARED_DATA to .../shared/data)")
    # A child process with numpy's kernels pinned (golden_run.PINNED_SIMD_ENV): the same
    # kernels on every x86-64 CPU, as in the recording.
    env = {**os.environ, **g.PINNED_SIMD_ENV}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), env.get("PYTHONPATH")]))
    done = subprocess.run(
        [sys.executable, str(HERE / "golden_run.py"), name],
        env=env,
        capture_output=True,
        text=True,
        timeout=REPLAY_TIMEOUT_S,
    )
    if done.returncode != 0:
        found = (done.stdout + done.stderr).strip()
        pytest.fail("\n".join([found, _platform_note()]), pytrace=False)


def test_the_recording_pins_decisions_and_failure_paths() -> None:
    """hro and nearest act differently in every `decide` episode, hro-rooms (under either call,
    and the two calls apart) in `rooms-decide` ones; the timeout and
    no_frontiers paths are recorded; the LM's tolerance is below its smallest recorded gap."""
    groups = GOLDEN["groups"]
    for hro, nearest in zip(
        groups["decide/hro"]["episodes"], groups["decide/nearest"]["episodes"], strict=True
    ):
        assert hro["actions"] != nearest["actions"], hro["episode_id"]
        assert hro["record"]["reasoner_calls"] > 0
    nearest = [e["actions"] for e in groups["rooms-decide/nearest"]["episodes"]]
    calibrated = [e["actions"] for e in groups["rooms-decide/hro-rooms"]["episodes"]]
    width = [e["actions"] for e in groups["rooms-decide/hro-rooms-width"]["episodes"]]
    assert any(c != n for c, n in zip(calibrated, nearest, strict=True))  # the values decide
    assert all(w != n for w, n in zip(width, nearest, strict=True))
    assert any(c != w for c, w in zip(calibrated, width, strict=True))  # and the call mode
    ends = {
        (e["record"]["failure"], e["record"]["stop_reason"])
        for entry in groups.values()
        for e in entry["episodes"]
    }
    assert {("timeout", ""), ("wrong_stop", "no_frontiers"), ("success", "target")} <= ends
    lm = groups["lm/hro"]["episodes"]
    assert sum(len(e["lm_affinities"]) for e in lm) >= 10
    gap = g.smallest_affinity_gap(lm)
    assert gap > g.LM_AFFINITY_TOLERANCE, (g.LM_AFFINITY_TOLERANCE, gap)


def test_lm_affinities_are_compared_within_the_tolerance() -> None:
    recorded = GOLDEN["groups"]["lm/hro"]["episodes"][0]["lm_affinities"]
    assert g.lm_affinity_problems("e", recorded, copy.deepcopy(recorded)) == []
    nudged = copy.deepcopy(recorded)
    nudged[0][0] += g.LM_AFFINITY_TOLERANCE / 2
    assert g.lm_affinity_problems("e", recorded, nudged) == []
    swapped = copy.deepcopy(recorded)
    i, j = next(
        (i, j) for i, a in enumerate(swapped[0]) for j, b in enumerate(swapped[0]) if a != b
    )
    swapped[0][i], swapped[0][j] = swapped[0][j], swapped[0][i]
    assert "LM response 0" in g.lm_affinity_problems("e", recorded, swapped)[0]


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
