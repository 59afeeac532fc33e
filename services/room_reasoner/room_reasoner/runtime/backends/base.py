"""The interface every scoring backend implements."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

from room_reasoner.domain.prompts import Prompt, PromptScore


class FirstTokenError(ValueError):
    """Labels that prefix-only scoring cannot read by their first continuation token (a
    tokenisation that does not split at the prefix, or two labels with one first token)."""


class ScoringBackend(ABC):
    """Turns prompts into next-token log-likelihood sums (see domain.prompts.PromptScore).

    `load()` does the heavy work (weights, connections) and may be called from a background
    thread; `score()` is only called after `load()` returned, from one thread at a time.
    """

    name: str = "base"  # "hf", "packaged" or "openai"
    # Whether scores need whole-sentence sums (PromptScore.total_*). The LM classifier sets it from
    # the scoring mode (only sentence_mean needs them); a backend may then skip the prefix
    # tokens and leave total_logprob NaN.
    need_totals: bool = True
    # Whether the backend can score a prompt by its first continuation token alone from one
    # pass over the prefix (scoring mode object_nb_prefix; the local torch backends), and
    # whether it does so now (set by the object_nb classifier). A backend that does must also
    # give `first_token_ids`.
    supports_first_token: bool = False
    first_token_only: bool = False

    def first_token_ids(self, prompts: Sequence[Prompt]) -> list[int]:
        """Token id of each prompt's first continuation token (backends that support it;
        FirstTokenError for a prompt whose tokens do not split at its prefix)."""
        raise NotImplementedError(f"backend {self.name} has no first-token scoring")

    @property
    @abstractmethod
    def model_id(self) -> str: ...

    @abstractmethod
    def load(self) -> None: ...

    @abstractmethod
    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]: ...

    def info(self) -> dict[str, Any]:
        """Extra facts for /info: revision, dtype, device, source."""
        return {}

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (connections)."""
