"""Object/room label normalisation and the canonical object order used in prompts."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass

# Most objects put into one prompt; longer lists keep the most frequent ones (ties: alphabetical).
MAX_PROMPT_OBJECTS = 12

_SEPARATORS = re.compile(r"[_\s]+")
_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")


def normalize_label(label: str) -> str:
    """Lower case, underscores/whitespace to single spaces, CamelCase split, trimmed.

    `potted_plant` -> `potted plant`, `TV_Monitor` -> `tv monitor`, `ArmChair` -> `arm chair`.
    """
    text = label.strip()
    if not text.islower() and not text.isupper():
        text = _CAMEL.sub(" ", text)
    return _SEPARATORS.sub(" ", text).strip().lower()


@dataclass(frozen=True)
class CanonicalObjects:
    kept: tuple[str, ...]  # sorted alphabetically; what the prompt lists
    dropped: tuple[str, ...]  # distinct labels left out because of MAX_PROMPT_OBJECTS

    @property
    def evidence(self) -> bool:
        return bool(self.kept)


def canonical_objects(labels: list[str], cap: int = MAX_PROMPT_OBJECTS) -> CanonicalObjects:
    """Normalise, de-duplicate and order labels so the same set always gives the same prompt.

    When more than `cap` distinct labels remain, the `cap` most frequent are kept (frequency =
    how often the label occurs in the list, so repeated detections count as stronger evidence),
    ties broken alphabetically.
    """
    counts = Counter(n for n in (normalize_label(x) for x in labels) if n)
    ranked = sorted(counts, key=lambda name: (-counts[name], name))
    kept = tuple(sorted(ranked[:cap]))
    dropped = tuple(sorted(ranked[cap:]))
    return CanonicalObjects(kept=kept, dropped=dropped)


def join_objects(objects: tuple[str, ...] | list[str]) -> str:
    """concat(O) of the paper: comma-separated labels."""
    return ", ".join(objects)
