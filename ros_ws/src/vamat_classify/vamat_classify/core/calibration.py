"""Temperature scaling of a classifier's probabilities; how well its probabilities and votes match the labels.

A network trained to low cross-entropy is usually over-confident on objects it has not seen.
Temperature scaling (Guo et al., 2017) divides the logits by one scalar T fitted on validation
samples, which changes no prediction, only how sure each one is: what a rule that stops when it
is sure must trust. Logits and log-probabilities give the same T, since they differ by a constant
per sample, so the study can calibrate from the probabilities it stored.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax

#: Range of T searched (log-uniform); beyond it a fit says more about the validation set than the model.
TEMPERATURE_RANGE = (0.05, 20.0)
#: Range of the exponent an object's samples are combined with (``fit_object_exponent``).
EXPONENT_RANGE = (0.02, 2.0)
RELIABILITY_BINS = 10
PROBABILITY_FLOOR = 1e-12


@dataclass(frozen=True)
class Reliability:
    """Equal-width confidence bins: samples, mean confidence and accuracy per bin."""

    edges: np.ndarray  # (bins + 1,)
    counts: np.ndarray  # (bins,)
    confidence: np.ndarray  # (bins,), nan where empty
    accuracy: np.ndarray  # (bins,), nan where empty

    @property
    def ece(self) -> float:
        """Expected calibration error: the count-weighted mean |accuracy - confidence| over bins."""
        total = self.counts.sum()
        if not total:
            return float("nan")
        used = self.counts > 0
        gaps = np.abs(self.accuracy[used] - self.confidence[used])
        return float((self.counts[used] * gaps).sum() / total)


def log_probabilities(probabilities: np.ndarray) -> np.ndarray:
    """Return log p, floored so that a probability of 0 stays finite."""
    return np.log(np.clip(np.asarray(probabilities, np.float64), PROBABILITY_FLOOR, None))


def apply_temperature(logits: np.ndarray, temperature: float) -> np.ndarray:
    """Return softmax(logits / T) per row (logits may be log-probabilities)."""
    return np.exp(log_softmax(np.asarray(logits, np.float64) / temperature, axis=-1))


def nll(probabilities: np.ndarray, labels: np.ndarray) -> float:
    """Mean negative log-likelihood of the true labels (nan without samples)."""
    if not len(labels):
        return float("nan")
    return float(-log_probabilities(probabilities)[np.arange(len(labels)), labels].mean())


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> tuple[float, bool]:
    """Return (T, fitted): the T in ``TEMPERATURE_RANGE`` that minimises the NLL of ``labels``.

    Without samples there is nothing to fit: T = 1 and ``fitted`` is False. The NLL is convex in
    1/T, so a bounded scalar search over log T finds its minimum.
    """
    labels = np.asarray(labels, np.int64)
    if not len(labels):
        return 1.0, False
    logits = np.asarray(logits, np.float64)
    result = minimize_scalar(
        lambda log_t: nll(apply_temperature(logits, np.exp(log_t)), labels),
        bounds=tuple(np.log(TEMPERATURE_RANGE)),
        method="bounded",
        options={"xatol": 1e-6},
    )
    return float(np.exp(result.x)), True


def object_posteriors(groups: Sequence[np.ndarray], exponent: float = 1.0) -> np.ndarray:
    """Return each object's posterior: the tempered product softmax(a * sum_i log p_i) of its samples.

    ``a`` = 1 is the product of independent samples; an object's samples share the object, so
    their errors are not independent and a < 1 trusts n samples as fewer.
    """
    if not groups:
        return np.zeros((0, 0))
    return np.stack([apply_temperature(exponent * log_probabilities(g).sum(0), 1.0) for g in groups])


def fit_object_exponent(groups: Sequence[np.ndarray], labels: Sequence[int]) -> tuple[float, bool]:
    """Return (a, fitted): the exponent of ``object_posteriors`` with the lowest NLL of ``labels``.

    ``groups`` holds each validation object's calibrated sample probabilities. An object with one
    sample says nothing about how far repeated samples may be trusted and is left out; with no
    object of two or more samples a stays 1 and ``fitted`` is False.
    """
    kept = [(g, y) for g, y in zip(groups, labels, strict=True) if len(g) >= 2]
    if not kept:
        return 1.0, False
    objects, truth = [g for g, _ in kept], np.array([y for _, y in kept], np.int64)
    result = minimize_scalar(
        lambda log_a: nll(object_posteriors(objects, float(np.exp(log_a))), truth),
        bounds=tuple(np.log(EXPONENT_RANGE)),
        method="bounded",
        options={"xatol": 1e-6},
    )
    return float(np.exp(result.x)), True


def reliability(probabilities: np.ndarray, labels: np.ndarray, bins: int = RELIABILITY_BINS) -> Reliability:
    """Bin samples by their top probability; each bin's mean confidence against its accuracy."""
    probabilities = np.asarray(probabilities, np.float64)
    confidence = probabilities.max(1) if len(labels) else np.zeros(0)
    correct = probabilities.argmax(1) == np.asarray(labels) if len(labels) else np.zeros(0, bool)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(confidence, edges[1:-1], right=True), 0, bins - 1)
    counts = np.bincount(which, minlength=bins)
    with np.errstate(invalid="ignore"):
        mean_confidence = np.bincount(which, confidence, bins) / counts
        accuracy = np.bincount(which, correct.astype(np.float64), bins) / counts
    return Reliability(edges, counts, mean_confidence, accuracy)


def confusion_matrix(y_true: Sequence[int], y_pred: Sequence[int], n_classes: int) -> np.ndarray:
    """Count (true, predicted) pairs: rows the true material, columns the vote."""
    matrix = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(matrix, (np.asarray(y_true, np.int64), np.asarray(y_pred, np.int64)), 1)
    return matrix
