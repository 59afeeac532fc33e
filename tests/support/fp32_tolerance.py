"""Tolerances for comparing fp32 language-model log-probabilities computed two ways (batched
and one at a time, packed and padded, head on all positions or gathered, or on another CPU),
derived from the rounding arithmetic instead of from one machine's observed difference.

A token log-probability is ``logit - logsumexp(logits)``, both in fp32:
- ``logsumexp`` sums ``vocab`` exponentials; the absolute error of the log is the relative
  error of that sum. A length-n fp32 sum taken in another order (other BLAS/ATen kernels,
  other blocking, other vector width) differs by about ``sqrt(n) * eps`` relative (rounding
  errors add like a random walk: the probabilistic bound of Higham & Mary, 2019), so the
  log-probability moves by ~``sqrt(vocab) * eps``, the same for every token: in a mean over
  the tokens it does not average out, in a sum of k tokens it adds up k times.
- the logit (and every hidden state before it) comes from dot products over ``hidden``
  features and attention sums over the ``seq_len`` positions: relative error
  ~``sqrt(hidden + seq_len) * eps``, i.e. ``sqrt(hidden + seq_len) * eps * |value|``.
`SAFETY` covers the spread of the random-walk estimate (a few standard deviations).

Measured (AMD EPYC, torch 2.13 CPU, the packaged SmolLM2-135M: hidden 576, vocab 49152, 11-14
token prompts, values -5.7..-8.6): the batched sentence mean and the HF loss differ by
1.2e-5..1.5e-5 with the AVX2 kernels, ATEN_CPU_CAPABILITY=default and
MKL_ENABLE_INSTRUCTIONS=SSE4_2 alike (the old absolute 1e-5 passed on an Intel Xeon only),
0.3 x the estimate before `SAFETY`; the tolerance is ~1.9e-4. A real bug (a padding token
attended to, a token left out of the mean, a shifted label) moves these values by > 1e-2.
"""

from __future__ import annotations

import math

FP32_EPS = 2.0**-23  # float32 machine epsilon (np.finfo(np.float32).eps)
SAFETY = 4.0


def logprob_tolerance(
    value: float, *, hidden: int, vocab: int, seq_len: int, tokens: int = 1
) -> float:
    """Absolute tolerance for an fp32 log-probability `value` that is a mean (tokens=1) or a
    sum of `tokens` token log-probabilities of a model with `hidden` features and a
    `vocab`-sized softmax, over prompts of up to `seq_len` tokens."""
    softmax_term = tokens * math.sqrt(vocab)
    dot_term = math.sqrt(hidden + seq_len) * abs(value)
    return SAFETY * FP32_EPS * (softmax_term + dot_term)


def model_tolerance(model: object, value: float, *, seq_len: int, tokens: int = 1) -> float:
    """`logprob_tolerance` with hidden size and vocabulary read from a transformers model."""
    config = model.config  # type: ignore[attr-defined]
    hidden = getattr(config, "hidden_size", None) or config.n_embd
    return logprob_tolerance(
        value, hidden=hidden, vocab=config.vocab_size, seq_len=seq_len, tokens=tokens
    )
