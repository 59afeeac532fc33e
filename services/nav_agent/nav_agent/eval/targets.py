"""Which targets a generated (ProcTHOR) run searches for: ``--targets NAME,...|all``.

Without ``--targets`` a run keeps the six-goal benchmark (chair, sofa, potted plant, bed,
toilet, tv; ``--episodes-per-house`` episodes a house, spread over its goals). With it, every
named category present in a house gets ``--episodes-per-target`` episodes there, so each
category found gets its own row in the per-category table and plot. A target must be a
category of the table the simulator labels and the agent's semantic map stores
(``nav_agent/data/categories.json``): the map cannot label anything else, so no episode can
target it (the reasoner service still answers /affinity for any target).
"""

from __future__ import annotations

from collections.abc import Sequence

from nav_agent.categories import load_categories

ALL_TARGETS = "all"
DEFAULT_EPISODES_PER_TARGET = 1  # with --targets: episodes per house and target present


class TargetError(ValueError):
    """A --targets entry is not a category the map can label; the message names it."""


def parse_targets(text: str | None) -> tuple[str, ...] | None:
    """Canonical category names of a ``--targets`` value (``all``: every table category);
    None keeps the six-goal benchmark. Unknown names raise TargetError naming each one."""
    if text is None:
        return None
    table = load_categories()
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise TargetError(f"--targets: no category in {text!r}")
    if items == [ALL_TARGETS]:
        return tuple(table.target_names)
    names: list[str] = []
    unknown: list[str] = []
    for item in items:
        try:
            name = table.canonical(item)
        except KeyError:
            unknown.append(item)
            continue
        if name not in names:
            names.append(name)
    if unknown:
        raise TargetError(
            f"--targets: {', '.join(repr(u) for u in unknown)} not in the category table "
            "(nav_agent/data/categories.json): the semantic map cannot label "
            f"{'it' if len(unknown) == 1 else 'them'}, so no episode can target "
            f"{'it' if len(unknown) == 1 else 'them'} (the reasoner's /affinity still answers "
            f"for any target). Known categories: {', '.join(table.target_names)}; or 'all'"
        )
    return tuple(names)


def target_indices(names: Sequence[str]) -> list[int]:
    """Target indices (`CategoryTable.target_names`) of canonical category names."""
    table = load_categories()
    return [table.target_index(n) for n in names]
