"""Object/room label normalisation and the canonical object order used in prompts."""

from __future__ import annotations

import re
from dataclasses import dataclass

# Most objects put into one prompt; a longer list keeps its first 12 distinct labels (the
# client ranks them: the agent sends each frontier's objects most-mapped first).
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
    dropped: tuple[str, ...]  # distinct labels past MAX_PROMPT_OBJECTS, in the client's order

    @property
    def evidence(self) -> bool:
        return bool(self.kept)


def canonical_objects(labels: list[str], cap: int = MAX_PROMPT_OBJECTS) -> CanonicalObjects:
    """Normalise and de-duplicate labels, keep the client's ranking for the cap, then sort.

    The list is taken as ranked by the client (most important first): when more than `cap`
    distinct normalised labels remain, the first `cap` of them in list order are kept (a
    repeated label counts at its first position) and the rest are `dropped`, in list order.
    The kept labels are then sorted alphabetically, so the same kept set always gives the
    same prompt (and the same cache key) whatever order it came in.
    """
    distinct = list(dict.fromkeys(n for n in (normalize_label(x) for x in labels) if n))
    return CanonicalObjects(kept=tuple(sorted(distinct[:cap])), dropped=tuple(distinct[cap:]))


def join_objects(objects: tuple[str, ...] | list[str]) -> str:
    """concat(O) of the paper: comma-separated labels."""
    return ", ".join(objects)
