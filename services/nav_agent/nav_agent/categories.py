"""The category table shared by the simulator's semantic sensor and the agent's semantic map.

The table is data (`data/categories.json`): index in ``names`` is the category id, id 0 means
"no object". See docs/ARCHITECTURE.md, contract 1.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np

NONE_ID = 0


def normalise_label(label: str) -> str:
    """Lower-case, split CamelCase and underscores, collapse whitespace."""
    text = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", label.strip())
    text = text.replace("_", " ").replace("-", " ").lower()
    return " ".join(text.split())


@dataclass(frozen=True)
class CategoryTable:
    names: list[str]
    goal_names: list[str]
    gibson_channels: list[str]
    procthor_types: dict[str, str]
    aliases: dict[str, str]
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._index.update({name: i for i, name in enumerate(self.names)})

    @property
    def num_categories(self) -> int:
        """Number of object categories, excluding id 0 ("none")."""
        return len(self.names) - 1

    def canonical(self, label: str) -> str:
        """Map a label, alias or ProcTHOR object type to its category name."""
        if label in self.procthor_types:
            return self.procthor_types[label]
        norm = normalise_label(label)
        if norm in self._index:
            return norm
        if norm in self.aliases:
            return self.aliases[norm]
        raise KeyError(f"unknown object category {label!r}; known: {', '.join(self.names[1:])}")

    def id_of(self, label: str) -> int:
        return self._index[self.canonical(label)]

    def name_of(self, category_id: int) -> str:
        return self.names[category_id]

    def goal_index(self, label: str) -> int:
        name = self.canonical(label)
        if name not in self.goal_names:
            raise KeyError(f"{label!r} is not a goal category; goals: {', '.join(self.goal_names)}")
        return self.goal_names.index(name)

    def goal_id(self, goal_index: int) -> int:
        """Category id of goal index 0..5."""
        return self._index[self.goal_names[goal_index]]

    @property
    def target_names(self) -> list[str]:
        """Every category a navigation episode may target, by *target index*: the six goals
        in Habitat order (indices 0..5, Habitat's ``objectgoal``), then every other category
        of the table in table order (6 and up; the embedded simulator's ``objectgoal`` for an
        open-vocabulary episode; see nav_agent.contracts)."""
        return self.goal_names + [n for n in self.names[1:] if n not in self.goal_names]

    def target_index(self, label: str) -> int:
        """Target index of a label, alias or ProcTHOR type (KeyError naming it if unknown)."""
        return self.target_names.index(self.canonical(label))

    def resolve_target(self, target: int | str) -> int:
        """Category id of a target index (0..5: Habitat objectgoal; 6 and up: the other
        categories, `target_names`) or of a name / alias."""
        if isinstance(target, int | np.integer):
            idx = int(target)
            names = self.target_names
            if not 0 <= idx < len(names):
                raise ValueError(f"objectgoal {idx} outside 0..{len(names) - 1}")
            return self._index[names[idx]]
        return self.id_of(str(target))

    def procthor_id(self, object_type: str) -> int:
        """Category id for a ProcTHOR objectType; 0 for types kept only as geometry."""
        name = self.procthor_types.get(object_type)
        return self._index[name] if name is not None else NONE_ID


@lru_cache(maxsize=1)
def load_categories() -> CategoryTable:
    raw = json.loads(resources.files("nav_agent").joinpath("data/categories.json").read_text())
    return CategoryTable(
        names=list(raw["names"]),
        goal_names=list(raw["goal"]),
        gibson_channels=list(raw["gibson_channels"]),
        procthor_types=dict(raw["procthor_types"]),
        aliases=dict(raw["aliases"]),
    )
