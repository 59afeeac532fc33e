"""Tables of finished runs gathered from several folders: what the dated records' analyse.py
scripts print (SR / SPL per policy and set, paired differences in points, the episodes that kept
nearest's path, wall-time ratios).

A record's runs are a `RunsBySet`: {set: {policy: {episode key: record}}}, read by `load_runs`
from wherever each run lives (the record's own runs/ or an earlier record's). Differences are
`nav_agent.eval.paired.paired_difference` (mean A - B over the episodes both ran, 95 %
percentile bootstrap) in percentage points. One `hro-compare` run of several policies is
`nav_agent.eval.compare`'s job; this module is for runs made at different times on the same
episode lists.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from nav_agent.eval.compare import PAIRED_METRICS, metric_by_episode
from nav_agent.eval.paired import paired_difference
from nav_agent.eval.records import EpisodeKey, EpisodeRecord
from nav_agent.eval.results_file import read_records

PolicyRuns = dict[str, dict[EpisodeKey, EpisodeRecord]]
RunsBySet = dict[str, PolicyRuns]


def load_runs(
    sets: Sequence[str], policies: Sequence[str], path_of: Callable[[str, str], Path]
) -> RunsBySet:
    """Each (set, policy) run whose ``path_of(set, policy)`` episodes file exists."""
    runs: RunsBySet = {}
    for s in sets:
        runs[s] = {}
        for p in policies:
            path = path_of(s, p)
            if path.exists():
                runs[s][p] = {r.key: r for r in read_records(path)}
    return runs


def sr_spl(records: Collection[EpisodeRecord]) -> dict[str, float]:
    """SR and SPL in % and the episode count of one run (non-empty)."""
    n = len(records)
    return {
        "sr": 100 * sum(r.success for r in records) / n,
        "spl": 100 * sum(float(r.spl) for r in records) / n,
        "episodes": n,
    }


def sr_spl_table(
    runs: RunsBySet, policies: Sequence[str], *, rows: str = "policy"
) -> tuple[list[str], dict[str, dict[str, dict[str, float]]]]:
    """Markdown lines of "SR / SPL (episodes)" per policy and set, one row per policy (or per
    set with ``rows="set"``), "-" where a policy has no run on a set; and {set: {policy:
    sr_spl}} of the runs there are."""
    sets = list(runs)
    table: dict[str, dict[str, dict[str, float]]] = {}
    for s in sets:
        for p in policies:
            if runs[s].get(p):
                table.setdefault(s, {})[p] = sr_spl(list(runs[s][p].values()))

    def cell(s: str, p: str) -> str:
        c = table.get(s, {}).get(p)
        return f"{c['sr']:.1f} / {c['spl']:.1f} ({c['episodes']})" if c else "-"

    heads, cols = (policies, sets) if rows == "policy" else (sets, policies)
    lines = [f"| {rows} | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for h in heads:
        cells = [cell(c, h) if rows == "policy" else cell(h, c) for c in cols]
        lines.append(f"| {h} | " + " | ".join(cells) + " |")
    return lines, table


def paired_points(
    a: Mapping[EpisodeKey, EpisodeRecord], b: Mapping[EpisodeKey, EpisodeRecord], metric: str
) -> dict[str, Any]:
    """mean(A - B) of `metric` ("sr" or "spl") over the shared episodes, with its 95 %
    interval ("low", "high"), in points, and the episode count "n"."""
    d = paired_difference(
        metric,
        metric_by_episode(list(a.values()), metric),
        metric_by_episode(list(b.values()), metric),
    )
    return {"mean": 100 * d.mean, "low": 100 * d.lo, "high": 100 * d.hi, "n": d.n}


def interval_text(d: Mapping[str, Any]) -> str:
    """ "+1.9 [-0.7, +4.5]" of a `paired_points` result."""
    return f"{d['mean']:+.1f} [{d['low']:+.1f}, {d['high']:+.1f}]"


def paired_table(
    runs: RunsBySet, pairs: Sequence[tuple[str, str]]
) -> tuple[list[str], dict[str, dict[str, dict[str, Any]]]]:
    """Markdown lines of SR and SPL differences per pair (A, B) and set where both ran, and
    {"A - B / set": {"sr": ..., "spl": ...}} of `paired_points`."""
    lines = ["| pair | set | SR | SPL |", "|---|---|---|---|"]
    paired: dict[str, dict[str, dict[str, Any]]] = {}
    for a, b in pairs:
        for s, per in runs.items():
            if a in per and b in per:
                row = {m: paired_points(per[a], per[b], m) for m in PAIRED_METRICS}
                paired[f"{a} - {b} / {s}"] = row
                lines.append(f"| {a} - {b} | {s} | {interval_text(row['sr'])} | "
                             f"{interval_text(row['spl'])} |")  # fmt: skip
    return lines, paired


def same_path_as(
    runs: RunsBySet, policies: Sequence[str], base: str = "nearest"
) -> tuple[list[str], dict[str, list[int]]]:
    """Per set and policy, the episodes that ended with `base`'s step count and path length
    (as far as these two tell, its path): lines "- policy / set: k of n" and {"policy / set":
    [k, n]}."""
    lines: list[str] = []
    same: dict[str, list[int]] = {}
    for s, per in runs.items():
        for p in policies:
            if p in per and base in per:
                ref = per[base]
                k = sum(
                    1
                    for e, r in per[p].items()
                    if e in ref and (r.steps, r.path_length) == (ref[e].steps, ref[e].path_length)
                )
                same[f"{p} / {s}"] = [k, len(per[p])]
                lines.append(f"- {p} / {s}: {k} of {len(per[p])}")
    return lines, same


def timing_ratios(paths: Mapping[str, Path], base: str) -> dict[str, dict[str, float]]:
    """Wall time and steps of runs made one after the other, and their ratios to `base`'s
    per episode and per step ({} when `base` did not run; runs not there are left out)."""
    runs = {}
    for name, path in paths.items():
        if path.exists():
            recs = read_records(path)
            runs[name] = (sum(r.wall_s for r in recs), sum(r.steps for r in recs))
    if base not in runs:
        return {}
    t0, s0 = runs[base]
    return {
        k: {"wall_s": t, "steps": s, "per_episode": t / t0, "per_step": (t / s) / (t0 / s0)}
        for k, (t, s) in runs.items()
    }


def timing_lines(wall: Mapping[str, Mapping[str, float]], base: str) -> list[str]:
    """One line per timed run of `timing_ratios`."""
    return [
        f"- {name}: {w['wall_s']:.1f} s, {w['steps']} steps; {w['per_episode']:.2f}x {base} per "
        f"episode, {w['per_step']:.2f}x per step"
        for name, w in wall.items()
    ]


def plot_paired_spl(
    paired: Mapping[str, Mapping[str, Mapping[str, Any]]],
    pairs: Collection[str],
    highlight: str,
    path: Path,
    *,
    xlabel: str,
    title: str | None = None,
    figsize: tuple[float, float] = (7.5, 3.4),
    fontsize: int = 7,
) -> None:
    """SPL difference and 95 % interval of each `paired_table` entry whose pair ("A - B") is
    in `pairs`, one row each; pairs whose A is the policy `highlight` in blue, the others grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in paired if k.split(" / ")[0] in pairs]
    fig, ax = plt.subplots(figsize=figsize)
    for i, k in enumerate(keys):
        r = paired[k]["spl"]
        colour = "tab:blue" if k.startswith(f"{highlight} - ") else "tab:grey"
        err = [[r["mean"] - r["low"]], [r["high"] - r["mean"]]]
        ax.errorbar(r["mean"], i, xerr=err, fmt="o", color=colour)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(range(len(keys)), keys, fontsize=fontsize)
    ax.set_xlabel(xlabel)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
