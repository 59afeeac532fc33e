"""The object-room knowledge base M(target) (data/knowledge_base.json)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from room_reasoner.domain.labels import normalize_label

KB_RESOURCE = "knowledge_base.json"


def _singular_forms(name: str) -> list[str]:
    """Simple English singular candidates of the last word: beds -> bed, boxes -> box."""
    head, _, last = name.rpartition(" ")
    prefix = f"{head} " if head else ""
    forms = []
    if last.endswith("ies") and len(last) > 4:
        forms.append(prefix + last[:-3] + "y")
    if last.endswith("es") and len(last) > 3:
        forms.append(prefix + last[:-2])
    if last.endswith("s") and not last.endswith("ss") and len(last) > 2:
        forms.append(prefix + last[:-1])
    return forms


@dataclass(frozen=True)
class KnowledgeBase:
    rooms: tuple[str, ...]
    targets: dict[str, tuple[str, ...]]
    aliases: dict[str, str]

    def resolve(self, label: str) -> str | None:
        """The KB target name for a label (normalised, alias, singular, no-space), or None."""
        name = normalize_label(label)
        for candidate in [name, *_singular_forms(name)]:
            if candidate in self.targets:
                return candidate
            if candidate in self.aliases:
                return self.aliases[candidate]
            squashed = candidate.replace(" ", "")
            for key in self.targets:
                if key.replace(" ", "") == squashed:
                    return key
        return None

    def rooms_for(self, label: str) -> tuple[str, ...] | None:
        key = self.resolve(label)
        return self.targets[key] if key is not None else None

    @classmethod
    def from_file(cls, path: Path) -> KnowledgeBase:
        return cls.from_dict(json.loads(path.read_text()), str(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "knowledge base") -> KnowledgeBase:
        try:
            rooms = tuple(data["rooms"])
            targets = {normalize_label(k): tuple(v) for k, v in data["targets"].items()}
            aliases = {normalize_label(k): normalize_label(v) for k, v in data["aliases"].items()}
        except (KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"{source}: needs 'rooms', 'targets', 'aliases' ({exc})") from exc
        for name, rs in targets.items():
            unknown = set(rs) - set(rooms)
            if not rs or unknown:
                raise ValueError(f"{source}: target {name!r} has bad rooms {sorted(unknown)}")
        for alias, target in aliases.items():
            if target not in targets:
                raise ValueError(f"{source}: alias {alias!r} points to unknown {target!r}")
        return cls(rooms=rooms, targets=targets, aliases=aliases)


@lru_cache(maxsize=1)
def load_default_kb() -> KnowledgeBase:
    text = resources.files("room_reasoner").joinpath("data", KB_RESOURCE).read_text()
    return KnowledgeBase.from_dict(json.loads(text), f"room_reasoner/data/{KB_RESOURCE}")


def empty_kb(rooms: tuple[str, ...]) -> KnowledgeBase:
    """A knowledge base with no target: every M(target) is derived with the LM (the
    `knowledge_base` setting off)."""
    return KnowledgeBase(rooms=rooms, targets={}, aliases={})
