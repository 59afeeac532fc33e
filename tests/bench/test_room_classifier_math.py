"""Building blocks and fitting of the room-classifier study (bench/room_classifiers.py)."""

from __future__ import annotations

import math

import numpy as np
from room_classifiers import (
    NLL_FLOOR,
    biased,
    contextual_calibration,
    ensemble_logits,
    evaluate,
    fit_scales,
    fit_scales_and_bias,
    log_softmax,
    naive_bayes_scores,
    tied_bias,
)

# Fitting tolerances: the fits below recover parameters from 4000 samples drawn from the model
# itself; the standard error of a fitted inverse temperature near 2 on this data is about 0.05
# (Fisher information ~ n x Var[score] ~ 4000 x 0.5), so 0.25 is five standard errors.
SAMPLES = 4000
SCALE_TOL = 0.25
BIAS_TOL = 0.25


def test_log_softmax_rows_sum_to_one_and_keep_order() -> None:
    x = np.array([[1.0, 2.0, 3.0], [1000.0, 0.0, -1000.0]])
    lp = log_softmax(x)
    assert np.allclose(np.exp(lp).sum(axis=1), 1.0)
    assert (lp.argmax(axis=1) == x.argmax(axis=1)).all()


def test_evaluate_by_hand() -> None:
    # room 0: right (P = 0.5); room 1: wrong, truth gets 0.25; room 2: two true labels 0.25+0.25
    p = np.array([[0.5, 0.25, 0.25], [0.5, 0.25, 0.25], [0.5, 0.25, 0.25]])
    truth = np.array([[1, 0, 0], [0, 1, 0], [0, 1, 1]], dtype=bool)
    m = evaluate(np.log(p), truth)
    assert m.n == 3
    assert math.isclose(m.top1, 1 / 3)
    assert math.isclose(m.p_true, (0.5 + 0.25 + 0.5) / 3)
    assert math.isclose(m.nll, -(math.log(0.5) + math.log(0.25) + math.log(0.5)) / 3)


def test_evaluate_floors_zero_probability() -> None:
    m = evaluate(np.array([[0.0, -1e9]]), np.array([[False, True]]))
    assert math.isclose(m.nll, -math.log(NLL_FLOOR))


def test_calibration_bias_and_ensemble() -> None:
    s = np.array([[1.0, 2.0], [3.0, 1.0]])
    assert np.allclose(contextual_calibration(s, np.array([1.0, 2.0])), [[0, 0], [2, -1]])
    assert np.allclose(biased(s, np.array([0.5, -0.5])), [[1.5, 1.5], [3.5, 0.5]])
    e = ensemble_logits([s, 2 * s], [1.0, 0.5])
    assert np.allclose(e, log_softmax(s) + 0.5 * log_softmax(2 * s))


def test_naive_bayes_sums_object_rows() -> None:
    per = {"bed": np.log([0.8, 0.2]), "sink": np.log([0.3, 0.7])}
    out = naive_bayes_scores([("bed",), ("bed", "sink")], per)
    assert np.allclose(out, [np.log([0.8, 0.2]), np.log([0.24, 0.14])])


def test_tied_bias_gives_absent_rooms_the_mean() -> None:
    b = tied_bias(np.array([1.0, 3.0]), np.array([True, False, True, False]))
    assert np.allclose(b, [1.0, 2.0, 3.0, 2.0])


def _sample(rng: np.random.Generator, logits: np.ndarray) -> np.ndarray:
    p = np.exp(log_softmax(logits))
    idx = (rng.random((len(p), 1)) < p.cumsum(axis=1)).argmax(axis=1)  # inverse-CDF draw
    return np.eye(p.shape[1], dtype=bool)[idx]


def test_fit_scales_recovers_a_temperature() -> None:
    rng = np.random.default_rng(0)
    scores = rng.normal(size=(SAMPLES, 4))
    truth = _sample(rng, 2.0 * log_softmax(scores))
    (a,) = fit_scales([scores], truth)
    assert abs(a - 2.0) < SCALE_TOL


def test_fit_scales_and_bias_recovers_scale_and_bias() -> None:
    rng = np.random.default_rng(1)
    scores = rng.normal(size=(SAMPLES, 3))
    true_bias = np.array([1.0, -1.0, 0.0])
    truth = _sample(rng, 1.5 * log_softmax(scores) + true_bias)
    (a,), bias = fit_scales_and_bias([scores], truth)
    assert abs(a - 1.5) < SCALE_TOL
    assert np.allclose(bias, true_bias - true_bias.mean(), atol=BIAS_TOL)


def test_fit_scales_and_bias_ties_rooms_absent_from_the_truth() -> None:
    # Rooms 3 and 4 never occur (as dining room, office, hallway in ProcTHOR): a free bias would
    # run to -inf; tied, they keep the mean of the present rooms' biases.
    rng = np.random.default_rng(2)
    scores = rng.normal(size=(SAMPLES, 5))
    logits = 1.5 * log_softmax(scores) + np.array([1.0, -1.0, 0.0, 0.0, 0.0])
    logits[:, 3:] = -np.inf
    _, bias = fit_scales_and_bias([scores], _sample(rng, logits))
    assert np.isfinite(bias).all()
    assert np.allclose(bias[3:], bias[:3].mean())
    assert bias[0] > bias[2] > bias[1]
