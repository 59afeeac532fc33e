"""Room classifiers built from per-room scores, their few fitted parameters, and the metrics.

Every classifier maps a subject (the objects of one room) to log P(room | objects) over the 7
rooms. The building blocks, each one named function:
- `log_softmax(values / T)`: a score vector to a distribution, temperature T;
- `contextual_calibration`: scores minus the content-free scores of the same prompt with the
  object list "things" (Zhao et al. 2021), dividing out the LM's prior over room names;
- `naive_bayes_scores`: sum over objects of log P(room | object), P(room | object) from
  per-object scores (the "A {object} is usually found in the {room}." prompt or embeddings);
- `ensemble_logits`: a weighted sum of members' log-probabilities;
- `biased`: a per-room bias added to the logits (prior correction fitted on tuning rooms).

Fitting (tuning rooms only): temperatures, weights and biases minimise the mean negative
log-likelihood of the true room (`fit_scales`, `fit_scales_and_bias`, torch L-BFGS). The
tuning rooms (ProcTHOR) only have 4 of the 7 room types, so a free bias would push the three
absent rooms (dining room, office, hallway) to minus infinity; their bias is tied to the
mean bias of the present rooms instead (`tied_bias`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

# Smallest P(true) counted in the NLL (a room given probability 0 costs -ln(1e-12) = 27.6).
NLL_FLOOR = 1e-12
# L-BFGS iterations when fitting scales and biases (converges in far fewer on these sizes).
FIT_MAX_ITER = 200
# Temperatures are fitted on a log scale within these bounds (clamped after fitting).
MIN_LOG_SCALE, MAX_LOG_SCALE = -8.0, 8.0


def log_softmax(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Row-wise log-softmax in float64."""
    v = np.asarray(values, dtype=np.float64)
    v = v - v.max(axis=axis, keepdims=True)
    return v - np.log(np.exp(v).sum(axis=axis, keepdims=True))


def contextual_calibration(scores: np.ndarray, content_free: np.ndarray) -> np.ndarray:
    """Scores minus the content-free prompt's scores (per room, broadcast over subjects)."""
    return scores - content_free[None, :]


def naive_bayes_scores(
    subjects: Sequence[tuple[str, ...]], per_object: dict[str, np.ndarray]
) -> np.ndarray:
    """sum over a subject's distinct objects of log P(room | object) (rows: subjects).

    `per_object[o]` is a log-probability vector over the rooms. With P(room | object)
    calibrated to a flat room prior this is the naive-Bayes log posterior up to a constant."""
    return np.stack([np.sum([per_object[o] for o in s], axis=0) for s in subjects])


def ensemble_logits(members: Sequence[np.ndarray], weights: Sequence[float]) -> np.ndarray:
    """sum_k weights[k] * log_softmax(members[k]) (weights absorb the temperature)."""
    return sum(w * log_softmax(m) for m, w in zip(members, weights, strict=True))


def biased(logits: np.ndarray, bias: np.ndarray) -> np.ndarray:
    return logits + bias[None, :]


def tied_bias(free: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Full bias vector: `free` for the present rooms, their mean for the absent ones."""
    bias = np.full(present.shape, float(np.mean(free)))
    bias[present] = free
    return bias


@dataclass(frozen=True)
class Metrics:
    top1: float  # share of rooms whose most probable room is a true one
    p_true: float  # mean probability given to the true room(s)
    nll: float  # mean -ln P(true), P(true) floored at NLL_FLOOR
    n: int


def evaluate(logp: np.ndarray, truth: np.ndarray) -> Metrics:
    """`logp` (n, rooms) log-probabilities (normalised here), `truth` (n, rooms) bool."""
    logp = log_softmax(logp)
    top = logp.argmax(axis=1)
    p = np.exp(logp)
    p_true = (p * truth).sum(axis=1)
    return Metrics(
        top1=float(truth[np.arange(len(top)), top].mean()),
        p_true=float(p_true.mean()),
        nll=float(-np.log(np.maximum(p_true, NLL_FLOOR)).mean()),
        n=len(top),
    )


def _nll_torch(logits: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    logp = torch.log_softmax(logits, dim=1)
    return -torch.logsumexp(logp.masked_fill(~truth, float("-inf")), dim=1).mean()


def _lbfgs(params: list[torch.Tensor], loss_fn) -> None:
    opt = torch.optim.LBFGS(params, max_iter=FIT_MAX_ITER, line_search_fn="strong_wolfe")

    def closure() -> torch.Tensor:
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        return loss

    opt.step(closure)


def fit_scales(members: Sequence[np.ndarray], truth: np.ndarray) -> list[float]:
    """Weights a_k >= 0 of sum_k a_k * log_softmax(member_k) minimising the tuning NLL. With
    one member this is the inverse temperature 1/T."""
    logps = [torch.tensor(log_softmax(m)) for m in members]
    t = torch.tensor(truth)
    log_a = torch.zeros(len(members), dtype=torch.float64, requires_grad=True)

    def loss() -> torch.Tensor:
        a = torch.exp(log_a.clamp(MIN_LOG_SCALE, MAX_LOG_SCALE))
        return _nll_torch(sum(a[k] * logps[k] for k in range(len(logps))), t)

    _lbfgs([log_a], loss)
    return [float(x) for x in torch.exp(log_a.detach().clamp(MIN_LOG_SCALE, MAX_LOG_SCALE))]


def fit_scales_and_bias(
    members: Sequence[np.ndarray], truth: np.ndarray
) -> tuple[list[float], np.ndarray]:
    """fit_scales plus a per-room bias; rooms absent from the tuning truth get the mean bias
    of the present ones (tied_bias). Returns (weights, full bias vector)."""
    present = truth.any(axis=0)
    logps = [torch.tensor(log_softmax(m)) for m in members]
    t = torch.tensor(truth)
    log_a = torch.zeros(len(members), dtype=torch.float64, requires_grad=True)
    free = torch.zeros(int(present.sum()), dtype=torch.float64, requires_grad=True)
    idx = torch.tensor(np.flatnonzero(present))
    absent = torch.tensor(np.flatnonzero(~present))

    def full_bias() -> torch.Tensor:
        b = torch.zeros(truth.shape[1], dtype=torch.float64)
        b = b.index_put((idx,), free)
        if len(absent):
            b = b.index_put((absent,), free.mean().expand(len(absent)))
        return b

    def loss() -> torch.Tensor:
        a = torch.exp(log_a.clamp(MIN_LOG_SCALE, MAX_LOG_SCALE))
        logits = sum(a[k] * logps[k] for k in range(len(logps))) + full_bias()[None, :]
        return _nll_torch(logits, t)

    _lbfgs([log_a, free], loss)
    weights = [float(x) for x in torch.exp(log_a.detach().clamp(MIN_LOG_SCALE, MAX_LOG_SCALE))]
    bias = full_bias().detach().numpy()
    return weights, bias - bias.mean()
