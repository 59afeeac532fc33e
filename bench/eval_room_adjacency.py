"""The service's room adjacency against the door graphs of ProcTHOR houses.

    .venv/bin/python bench/eval_room_adjacency.py [--data ../shared/data] [--out DIR]

Each door of a house (`doors[]`, `room0` / `room1`, two different rooms; the one door per
house whose two sides are one room is the entrance and is left out) gives two cases, a -> b
and b -> a, with a, b the rooms' `roomType` mapped to the service's labels (Kitchen ->
kitchen, LivingRoom -> living room, Bedroom -> bedroom, Bathroom -> bathroom). ProcTHOR has
only these 4 types, so every distribution is restricted to them and renormalised
(`equations.restricted_distribution`) before it is scored: the NLL -ln P(b | a) of the true
neighbour type. Per door the NLL is the mean of its two cases.

Compared (all fitted on the TUNING houses only, procthor-dev train + procthor-large train):
- `service`: what /room-adjacency answers by default (in-process, default settings: the
  embedding backend, so the packaged SmolLM2 answers; rooms = the 7 defaults, no seen rooms);
- `marginal`: the frequency of each type as the room beyond a door over the tuning cases
  (P(b), ignoring a): the baseline the LM must beat;
- `door-statistics`: P(b | a) counted on the tuning cases, add-one smoothed (what a
  statistics option fitted on door graphs would give; a reference, not the default);
- `first default`: the first version of the service's scoring (the door phrasing "In a house,
  a door from the {a} leads to the {b}.", debiased, one direction, k = 1).
The service's phrasing, form and scale are the candidate with the lowest NLL on the tuning
doors among 6 phrasings x (raw, debiased) x (one direction, both pooled) x k in 0.05..3.00
(`choose`); the script warns, and reports the choice beside it, when the service's default
is not that candidate. The held-out doors take no part in the choice.

Reported per set (tuning sets, held-out procthor-dev val+test, held-out procthor-apache): mean
NLL per door of each method, and the paired difference (method - marginal) per door with a 95 %
percentile bootstrap interval over doors (and, beside it, over houses, since doors of one house
are not independent). Writes results.json and table.md to --out.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nav_agent.sim.procthor import SceneError, house_files, read_house_file
from room_reasoner.config import DEFAULT_ROOMS, Settings, default_cache_dir
from room_reasoner.domain import equations
from room_reasoner.domain.prompts import adjacency_prompt, adjacency_prompt_content_free
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.backends.packaged import PackagedBackend

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO / ".." / "shared" / "data"
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-room-adjacency"
TYPE_LABELS = {
    "Kitchen": "kitchen",
    "LivingRoom": "living room",
    "Bedroom": "bedroom",
    "Bathroom": "bathroom",
}
TYPES = tuple(TYPE_LABELS.values())
TUNING = {
    "procthor-dev train": ("houses/procthor-dev/train.jsonl.gz",),
    "procthor-large train": ("houses/procthor-large/train.jsonl.gz",),
}
HELD_OUT = {
    "procthor-dev val+test": (
        "houses/procthor-dev/val.jsonl.gz",
        "houses/procthor-dev/test.jsonl.gz",
    ),
    "procthor-apache": ("houses/procthor-apache",),
}
SCALES = tuple(round(0.05 * k, 2) for k in range(1, 61))  # the grid of the fitted k
BOOTSTRAP = 10_000
SEED = 20261222
TORCH_THREADS = 2


@dataclass(frozen=True)
class Door:
    house: str
    a: str
    b: str


def house_doors(name: str, house: dict[str, Any]) -> list[Door]:
    """The house's doors between two different rooms of known types (service labels)."""
    types = {r.get("id"): TYPE_LABELS.get(str(r.get("roomType"))) for r in house["rooms"]}
    out = []
    for door in house.get("doors", []):
        r0, r1 = door.get("room0"), door.get("room1")
        if r0 == r1 or types.get(r0) is None or types.get(r1) is None:
            continue
        out.append(Door(name, str(types[r0]), str(types[r1])))
    return out


def load_doors(data: Path, files: Sequence[str]) -> list[Door]:
    doors: list[Door] = []
    for rel in files:
        path = data / rel
        if not path.exists():
            raise SystemExit(f"error: {path}: not found (--data names the shared data folder)")
        for file in house_files(path):
            for name, house in read_house_file(file):
                if not isinstance(house.get("rooms"), list):
                    raise SystemExit(f"error: {file}: house {name} has no list `rooms`")
                doors.extend(house_doors(f"{rel}:{name}", house))
    return doors


def cases(doors: Sequence[Door]) -> list[tuple[str, str]]:
    """Both directions of every door: (a, b) then (b, a)."""
    return [pair for d in doors for pair in ((d.a, d.b), (d.b, d.a))]


Table = dict[str, list[float]]  # from type -> P(b) over TYPES


def marginal_table(doors: Sequence[Door]) -> Table:
    counts = Counter(b for _, b in cases(doors))
    total = sum(counts.values())
    row = [counts[t] / total for t in TYPES]
    return {a: row for a in TYPES}


def door_statistics_table(doors: Sequence[Door]) -> Table:
    counts = Counter(cases(doors))
    table = {}
    for a in TYPES:
        row = [counts[(a, b)] + 1.0 for b in TYPES]
        table[a] = [x / sum(row) for x in row]
    return table


def restricted(dist: Sequence[float], rooms: Sequence[str]) -> list[float]:
    """A distribution over `rooms` restricted to TYPES (in TYPES order), renormalised."""
    kept = equations.restricted_distribution(dist, [r in TYPES for r in rooms])
    return [kept[list(rooms).index(t)] for t in TYPES]


def service_table() -> tuple[Table, dict[str, Any]]:
    """The default service's answer for each type (7 rooms), restricted to TYPES."""
    with InProcessReasoner(Settings(torch_threads=TORCH_THREADS)) as reasoner:
        answer = reasoner.room_adjacency({"from_rooms": list(TYPES)})
        info = reasoner.info()
    table = {
        a: restricted(dist, answer["rooms"])
        for a, dist in zip(TYPES, answer["distributions"], strict=True)
    }
    served = {k: answer[k] for k in ("model", "backend", "scoring")}
    served["service_backend"] = info["backend"]
    served["distributions_7_rooms"] = dict(zip(TYPES, answer["distributions"], strict=True))
    return table, served


# The phrasings tried (the service's is prompts.ADJACENCY_TEMPLATE, chosen by this script).
CANDIDATE_TEMPLATES = {
    "door": "In a house, a door from the {a} leads to the {b}.",
    "door-to": "The {a} has a door to the {b}.",
    "next-to": "In a house, the {a} is next to the {b}.",
    "walk": "Walking out of the {a}, you enter the {b}.",
    "connected": "In a floor plan, the {a} is connected to the {b}.",
    "opens": "The {a} opens onto the {b}.",
}


@dataclass(frozen=True)
class Candidate:
    template: str  # a CANDIDATE_TEMPLATES key
    debiased: bool  # minus the content-free row (equations.adjacency_scores), else raw
    symmetric: bool  # both directions pooled (equations.symmetric_adjacency)
    scale: float  # k

    @property
    def name(self) -> str:
        kind = ("debiased" if self.debiased else "raw") + ("+sym" if self.symmetric else "")
        return f"{self.template} {kind} k={self.scale}"


Rows = tuple[list[list[float]], list[float]]  # s(a, b) for a, b in DEFAULT_ROOMS; s(room, b)


def lm_rows() -> dict[str, Rows]:
    """Per phrasing: s(a, b) for every pair of the 7 rooms and the content-free row, from
    the packaged SmolLM2 (the model the default service answers with)."""
    backend = PackagedBackend(default_cache_dir(), torch_threads=TORCH_THREADS)
    backend.need_totals = False
    backend.load()
    rooms, n = DEFAULT_ROOMS, len(DEFAULT_ROOMS)
    out = {}
    try:
        for name, template in CANDIDATE_TEMPLATES.items():
            prompts = [adjacency_prompt(a, b, template) for a in rooms for b in rooms]
            prompts += [adjacency_prompt_content_free(b, template) for b in rooms]
            scores = [s.cont_logprob for s in backend.score(prompts)]
            out[name] = ([scores[k * n : (k + 1) * n] for k in range(n)], scores[n * n :])
    finally:
        backend.close()
    return out


def lm_table(rows: Rows, c: Candidate) -> Table:
    """P(b | a) of a candidate over the 7 rooms (the service's steps), restricted to TYPES."""
    matrix, free = rows
    base = [
        equations.adjacency_scores(row, free, c.scale)
        if c.debiased
        else [c.scale * x for x in equations.log_softmax(row)]
        for row in matrix
    ]
    if c.symmetric:
        base = equations.symmetric_adjacency(base)
    table = {}
    for a in TYPES:
        dist = equations.adjacency_posterior(base[DEFAULT_ROOMS.index(a)])
        table[a] = restricted(dist, DEFAULT_ROOMS)
    return table


def door_nll(table: Table, doors: Sequence[Door]) -> np.ndarray:
    """Per door: the mean over its two directions of -ln P(b | a)."""
    out = np.empty(len(doors))
    for i, d in enumerate(doors):
        forward = -math.log(table[d.a][TYPES.index(d.b)])
        backward = -math.log(table[d.b][TYPES.index(d.a)])
        out[i] = 0.5 * (forward + backward)
    return out


def choose(rows: dict[str, Rows], doors: list[Door]) -> list[tuple[float, Candidate]]:
    """Every candidate (phrasing x raw / debiased x one-way / symmetric x k of SCALES) with
    its mean NLL per door on `doors` (the tuning doors), best first."""
    graded = [
        (float(door_nll(lm_table(rows[t], c), doors).mean()), c)
        for t in CANDIDATE_TEMPLATES
        for debiased in (True, False)
        for symmetric in (False, True)
        for k in SCALES
        for c in (Candidate(t, debiased, symmetric, k),)
    ]
    return sorted(graded, key=lambda gc: gc[0])


def bootstrap_interval(
    diff: np.ndarray, groups: Sequence[str], n: int, seed: int
) -> tuple[float, float]:
    """95 % percentile interval of the mean of `diff`, resampling whole groups (a group per
    door: the per-door bootstrap; a group per house: the clustered one)."""
    names = sorted(set(groups))
    index = {g: i for i, g in enumerate(names)}
    sums = np.zeros(len(names))
    counts = np.zeros(len(names))
    for value, g in zip(diff, groups, strict=True):
        sums[index[g]] += value
        counts[index[g]] += 1
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(names), size=(n, len(names)))
    means = sums[draws].sum(axis=1) / counts[draws].sum(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def evaluate(tables: dict[str, Table], doors: list[Door], n_boot: int, seed: int) -> dict[str, Any]:
    base = door_nll(tables["marginal"], doors)  # every method is paired with the marginal
    per_door = [f"{d.house}#{i}" for i, d in enumerate(doors)]
    houses = [d.house for d in doors]
    out: dict[str, Any] = {"doors": len(doors), "houses": len(set(houses)), "methods": {}}
    for name, table in tables.items():
        nll = door_nll(table, doors)
        entry: dict[str, Any] = {"nll": float(nll.mean())}
        if name != "marginal":
            diff = nll - base
            entry["diff_vs_marginal"] = float(diff.mean())
            entry["ci_doors"] = bootstrap_interval(diff, per_door, n_boot, seed)
            entry["ci_houses"] = bootstrap_interval(diff, houses, n_boot, seed)
        out["methods"][name] = entry
    return out


def markdown(results: dict[str, Any]) -> str:
    lines = []
    for set_name, res in results["sets"].items():
        lines.append(f"\n{set_name} ({res['houses']} houses, {res['doors']} doors)\n")
        lines.append(
            "| method | NLL / door | minus marginal | 95 % CI (doors) | 95 % CI (houses) |"
        )
        lines.append("|---|---|---|---|---|")
        for name, m in res["methods"].items():
            if name == "marginal":
                lines.append(f"| {name} | {m['nll']:.3f} | | | |")
                continue
            lo, hi = m["ci_doors"]
            hlo, hhi = m["ci_houses"]
            lines.append(
                f"| {name} | {m['nll']:.3f} | {m['diff_vs_marginal']:+.3f} | "
                f"[{lo:+.3f}, {hi:+.3f}] | [{hlo:+.3f}, {hhi:+.3f}] |"
            )
    return "\n".join(lines) + "\n"


SHOWN = 12  # candidates listed in results.json
# The first default (before the choice): the door phrasing, debiased, one-way, k = 1.
FIRST = Candidate("door", True, False, 1.0)


def tables_from(tuning: list[Door]) -> tuple[dict[str, Table], dict[str, Any]]:
    """Every method's table, fitted on the tuning doors, and what was fitted."""
    service, served = service_table()
    rows = lm_rows()
    graded = choose(rows, tuning)
    best = graded[0][1]
    chosen = lm_table(rows[best.template], best)
    same = all(np.allclose(chosen[a], service[a], atol=1e-4) for a in TYPES)
    if not same:
        print(f"WARNING: the service's default is not the tuning choice {best.name}")
    tables = {
        "marginal": marginal_table(tuning),
        "service (default)": service,
        f"first default ({FIRST.name})": lm_table(rows[FIRST.template], FIRST),
        "door-statistics": door_statistics_table(tuning),
        "uniform": {a: [1 / len(TYPES)] * len(TYPES) for a in TYPES},
    }
    if not same:
        tables[f"tuning choice ({best.name})"] = chosen
    fitted = {
        "chosen": {**best.__dict__, "name": best.name, "service_is_chosen": same},
        "best_tuning_candidates": [{"nll": g, "name": c.name} for g, c in graded[:SHOWN]],
        "candidates": len(graded),
        "marginal": dict(zip(TYPES, tables["marginal"][TYPES[0]], strict=True)),
        "door_statistics": tables["door-statistics"],
        "service_table": service,
        **served,
    }
    return tables, fitted


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--bootstrap", type=int, default=BOOTSTRAP)
    ap.add_argument("--seed", type=int, default=SEED)
    args = ap.parse_args(argv)
    try:
        sets = {
            name: load_doors(args.data, files) for name, files in {**TUNING, **HELD_OUT}.items()
        }
    except SceneError as exc:
        raise SystemExit(f"error: {exc}") from exc
    tuning = [d for name in TUNING for d in sets[name]]
    tables, fitted = tables_from(tuning)
    results: dict[str, Any] = {"fitted_on": list(TUNING), "types": list(TYPES), "sets": {}}
    results["sets"]["tuning (both sets, fitted here)"] = evaluate(
        tables, tuning, args.bootstrap, args.seed
    )
    for name in HELD_OUT:
        results["sets"][f"{name} (held out)"] = evaluate(
            tables, sets[name], args.bootstrap, args.seed
        )
    results["fitted"] = fitted
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    table = markdown(results)
    (args.out / "table.md").write_text(table)
    print(table)
    print(f"tuning choice: {fitted['chosen']['name']} of {fitted['candidates']} candidates")
    return 0


if __name__ == "__main__":
    sys.exit(main())
