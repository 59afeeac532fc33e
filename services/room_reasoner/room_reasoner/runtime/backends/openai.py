"""Remote backend: an OpenAI-compatible `/v1/completions` server that returns prompt token
log-probabilities (vLLM: `echo: true` with `logprobs`, `max_tokens: 0`).

Engines that cannot score prompts are refused at start-up: the llama.cpp server and Ollama
generate text but do not return log-probabilities of the prompt's own tokens, and the OpenAI
API itself no longer accepts `echo` with `logprobs` for current models.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from typing import Any

import httpx

from room_reasoner.config import DEFAULT_OPENAI_RETRIES, DEFAULT_OPENAI_TIMEOUT_S
from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.errors import BackendConfigError, BackendUnavailable
from room_reasoner.runtime.backends.base import ScoringBackend

log = logging.getLogger(__name__)

# Prompts per /v1/completions call (vLLM accepts a list of prompts in one request).
MAX_PROMPTS_PER_CALL = 128
# Pause between retries, multiplied by the attempt number (seconds).
RETRY_BACKOFF_S = 0.2
# Probe sent at start-up to check that the engine returns prompt log-probabilities.
PROBE_PROMPT = Prompt("A room containing a bed is likely a", " bedroom.")
CANNOT_SCORE = (
    "the engine at {url} did not return prompt log-probabilities ({why}). HRO needs an "
    "OpenAI-compatible /v1/completions that honours echo=true with logprobs and max_tokens=0, "
    "such as vLLM; the llama.cpp server and Ollama cannot score prompts."
)


def parse_choice(choice: dict[str, Any], prompt: Prompt) -> PromptScore:
    """Turn one vLLM completion choice (echo + logprobs) into a PromptScore."""
    lp = choice.get("logprobs")
    if not isinstance(lp, dict):
        raise ValueError("choice has no logprobs object")
    token_lps = lp.get("token_logprobs")
    offsets = lp.get("text_offset")
    if not isinstance(token_lps, list) or not isinstance(offsets, list):
        raise ValueError("logprobs lacks token_logprobs/text_offset")
    if len(token_lps) != len(offsets):
        raise ValueError("token_logprobs and text_offset differ in length")
    text_len = len(prompt.text)
    cut = len(prompt.prefix)
    total = cont = 0.0
    n_total = n_cont = 0
    for k, (value, start) in enumerate(zip(token_lps, offsets, strict=True)):
        if start >= text_len and k > 0:  # generated tokens (none with max_tokens=0)
            break
        end = offsets[k + 1] if k + 1 < len(offsets) else text_len
        if value is None:  # the first token has no context
            continue
        total += float(value)
        n_total += 1
        if min(end, text_len) > cut:
            cont += float(value)
            n_cont += 1
    if n_total == 0:
        raise ValueError("no scored prompt tokens")
    return PromptScore(total, n_total, cont, n_cont)


class OpenAIBackend(ScoringBackend):
    name = "openai"

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        api_key: str | None = None,
        timeout_s: float = DEFAULT_OPENAI_TIMEOUT_S,
        retries: int = DEFAULT_OPENAI_RETRIES,
        retry_after_s: int = 2,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self._model = model
        self.retries = retries
        self.retry_after_s = retry_after_s
        headers = {"Authorization": f"Bearer {api_key}"} if api_key else {}
        self.client = httpx.Client(
            base_url=self.base_url, timeout=timeout_s, headers=headers, transport=transport
        )
        self.checked = False

    @property
    def model_id(self) -> str:
        return self._model

    def _post(self, prompts: Sequence[Prompt]) -> dict[str, Any]:
        body = {
            "model": self._model,
            "prompt": [p.text for p in prompts],
            "max_tokens": 0,
            "echo": True,
            "logprobs": 0,
            "temperature": 0.0,
        }
        last: Exception | None = None
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(RETRY_BACKOFF_S * attempt)
            try:
                resp = self.client.post("/v1/completions", json=body)
            except (httpx.TimeoutException, httpx.TransportError) as exc:
                last = exc
                continue
            if resp.status_code >= 500 or resp.status_code == 429:
                last = RuntimeError(f"HTTP {resp.status_code}: {resp.text[:200]}")
                continue
            if resp.status_code >= 400:
                raise BackendConfigError(
                    CANNOT_SCORE.format(
                        url=self.base_url, why=f"HTTP {resp.status_code}: {resp.text[:200]}"
                    )
                )
            try:
                data: dict[str, Any] = resp.json()
                return data
            except ValueError as exc:
                raise BackendConfigError(
                    CANNOT_SCORE.format(url=self.base_url, why="response is not JSON")
                ) from exc
        raise BackendUnavailable(
            f"scoring engine at {self.base_url} unavailable after {self.retries + 1} attempts: "
            f"{last}",
            retry_after_s=self.retry_after_s,
        )

    def _score_call(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        data = self._post(prompts)
        choices = data.get("choices") if isinstance(data, dict) else None
        if not isinstance(choices, list) or len(choices) != len(prompts):
            raise BackendConfigError(
                CANNOT_SCORE.format(url=self.base_url, why="wrong number of choices")
            )
        choices = sorted(choices, key=lambda c: c.get("index", 0))
        try:
            return [parse_choice(c, p) for c, p in zip(choices, prompts, strict=True)]
        except ValueError as exc:
            raise BackendConfigError(CANNOT_SCORE.format(url=self.base_url, why=exc)) from exc

    def load(self) -> None:
        """Probe the engine once; a wrong engine raises BackendConfigError (fatal), an
        unreachable one BackendUnavailable (retry later)."""
        self._score_call([PROBE_PROMPT])
        self.checked = True
        log.info("remote engine %s serves %s with prompt logprobs", self.base_url, self._model)

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        out: list[PromptScore] = []
        for i in range(0, len(prompts), MAX_PROMPTS_PER_CALL):
            out.extend(self._score_call(prompts[i : i + MAX_PROMPTS_PER_CALL]))
        return out

    def info(self) -> dict[str, Any]:
        return {"revision": None, "dtype": None, "device": "remote", "base_url": self.base_url}

    def close(self) -> None:
        self.client.close()
