"""Tables and plot of an open-vocabulary evaluation (docs/EVALUATION.md).

    python scripts/open_vocab_report.py --run hro_kb=DIR --run hro_lm=DIR --run nearest=DIR \\
        --baseline nearest --houses HOUSES --out docs/results/2026-12-17-open-vocabulary-navigation

Each DIR is an ``hro-eval --out`` folder of the same episode list. Writes ``results.json``,
``results.md`` and ``per_category_sr.png``: SR/SPL per category and run over the episodes every
run finished, the paired difference of each run against the baseline (95 % bootstrap
intervals), and where the categories' instances lie in the houses against M(target) from the
knowledge base and from the LM (the packaged SmolLM2 in this process, knowledge base off).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from nav_agent.eval.category_report import (
    all_pairs,
    category_rows,
    common_keys,
    paired_rows,
    target_room_check,
    write_sr_plot,
)
from nav_agent.eval.records import scene_label
from nav_agent.eval.results_file import read_records
from nav_agent.sim import load_houses


def lm_target_rooms(targets: list[str]) -> dict[str, list[str]]:
    """M(target) of the packaged LM with the knowledge base off, for each target."""
    from room_reasoner.config import Settings
    from room_reasoner.inprocess import InProcessReasoner

    with InProcessReasoner(Settings(backend="packaged", knowledge_base=False)) as reasoner:
        out = {}
        for t in targets:
            reply = reasoner.affinity({"target": t, "frontiers": [{"objects": []}]})
            assert reply["target_rooms_source"] == "language_model"
            out[t] = list(reply["target_rooms"])
    return out


def stored_lm_rooms(path: Path, targets: list[str]) -> dict[str, list[str]]:
    """The LM's M(target) of an earlier results.json (every target must be there)."""
    rows = {r["category"]: r for r in json.loads(path.read_text())["target_rooms"]}
    missing = [t for t in targets if t not in rows]
    if missing:
        raise SystemExit(f"error: {path}: no LM rooms for {missing}")
    return {t: list(rows[t]["language_model"]["rooms"]) for t in targets}


def kb_target_rooms(targets: list[str]) -> dict[str, list[str]]:
    from room_reasoner.domain.knowledge_base import load_default_kb

    kb = load_default_kb()
    return {t: list(kb.rooms_for(t) or ()) for t in targets}


def pct(x: float) -> str:
    return f"{100 * x:+.1f}" if x else "0.0"


def markdown(result: dict[str, Any], labels: list[str], baseline: str) -> str:
    lines = [
        "# Open-vocabulary targets: per-category results",
        "",
        f"Episodes every run finished: {result['episodes']}; runs: "
        + ", ".join(f"`{k}` = {v}" for k, v in result["runs"].items()),
        "",
        "| category | n | " + " | ".join(f"{lab} SR / SPL (%)" for lab in labels) + " |",
        "|---|---:|" + "---:|" * len(labels),
    ]
    for row in result["per_category"] + [result["overall"]]:
        cells = [f"{100 * row[lab]['sr']:.0f} / {100 * row[lab]['spl']:.0f}" for lab in labels]
        lines.append(f"| {row['category']} | {row['n']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Paired difference against `{baseline}` (percentage points, 95 % bootstrap interval):",
        "",
        "| run | category | n | SR diff [95 % CI] | SPL diff [95 % CI] |",
        "|---|---|---:|---:|---:|",
    ]
    rows = result["paired"]
    for sr, spl in zip(result["all_pairs"][0::2], result["all_pairs"][1::2], strict=True):
        if sr["policy_b"] != baseline and sr["policy_a"] != baseline:
            lines.append(
                f"| {sr['policy_a']} - {sr['policy_b']} | all | {sr['n']} | "
                f"{pct(sr['mean'])} [{pct(sr['lo'])}, {pct(sr['hi'])}] | "
                f"{pct(spl['mean'])} [{pct(spl['lo'])}, {pct(spl['hi'])}] |"
            )
    for sr, spl in zip(rows[0::2], rows[1::2], strict=True):
        lines.append(
            f"| {sr['policy_a']} | {sr['category']} | {sr['n']} | "
            f"{pct(sr['mean'])} [{pct(sr['lo'])}, {pct(sr['hi'])}] | "
            f"{pct(spl['mean'])} [{pct(spl['lo'])}, {pct(spl['hi'])}] |"
        )
    lines += [
        "",
        "Where the instances are (ProcTHOR room types of the houses above) against M(target); "
        "hit = share of the houses holding the category where an instance lies in a room of "
        "M(target):",
        "",
        "| category | houses | instances in (houses) | KB M(target) | KB hit | LM M(target) | "
        "LM hit |",
        "|---|---:|---|---|---:|---|---:|",
    ]
    for row in result["target_rooms"]:
        where = ", ".join(f"{r} {n}" for r, n in sorted(row["rooms"].items(), key=lambda x: -x[1]))
        kb, lm = row["knowledge_base"], row["language_model"]
        lines.append(
            f"| {row['category']} | {row['houses']} | {where} | {', '.join(kb['rooms'])} | "
            f"{_hit(kb['hit'])} | {', '.join(lm['rooms'])} | {_hit(lm['hit'])} |"
        )
    return "\n".join(lines) + "\n"


def _hit(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="append", required=True, metavar="LABEL=DIR")
    parser.add_argument("--baseline", required=True)
    parser.add_argument("--houses", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument(
        "--lm-rooms-from",
        type=Path,
        help="a results.json of this script: take the LM's M(target) from it (no LM load)",
    )
    args = parser.parse_args()
    dirs = dict(item.split("=", 1) for item in args.run)
    runs = {label: read_records(Path(d) / "episodes.jsonl") for label, d in dirs.items()}
    if args.baseline not in runs:
        parser.error(f"--baseline {args.baseline!r} is not one of the --run labels")
    keys = common_keys(runs)
    per_cat = category_rows(runs, keys)
    every = {k: [r for r in v if r.key in keys] for k, v in runs.items()}
    total: dict[str, Any] = {"category": "all", "n": len(keys)}
    for label, recs in every.items():
        total[label] = {
            "sr": sum(r.success for r in recs) / len(recs),
            "spl": sum(r.spl for r in recs) / len(recs),
        }
    targets = [row["category"] for row in per_cat]
    names = {k.scene for k in keys}
    used = [s for s in load_houses(args.houses) if scene_label(s.name, s.floor_id) in names]
    sources = {
        "knowledge_base": kb_target_rooms(targets),
        "language_model": (
            lm_target_rooms(targets)
            if args.lm_rooms_from is None
            else stored_lm_rooms(args.lm_rooms_from, targets)
        ),
    }
    result = {
        "episodes": len(keys),
        "runs": dirs,
        "baseline": args.baseline,
        "per_category": per_cat,
        "overall": total,
        "paired": paired_rows(runs, args.baseline, keys),
        "all_pairs": all_pairs(runs, keys),
        "houses": sorted(s.name for s in used),
        "target_rooms": target_room_check(used, sources),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(result, indent=2) + "\n")
    labels = list(runs)
    (args.out / "results.md").write_text(markdown(result, labels, args.baseline))
    write_sr_plot(per_cat, labels, args.out / "per_category_sr.png")
    print((args.out / "results.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
