"""Majority voting over 1, 3 and 5 samples, as the paper's Tables 4-6 evaluate it.

For every test sample, draw random combinations of n samples of the same group (object) that
always include the sample itself, take the majority label of their predictions and compare it
with the truth. n = 1 is the plain per-sample accuracy. Ties go to the tied label with the
highest summed probability over the combination, then to the lowest label index, so a vote is
a function of its inputs only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def majority_vote(predictions: Sequence[int] | np.ndarray, probabilities: np.ndarray | None = None) -> int:
    """Return the most frequent label; break ties by summed probability, then lowest index."""
    predictions = np.asarray(predictions, dtype=np.int64)
    if predictions.size == 0:
        raise ValueError("cannot vote over no predictions")
    counts = np.bincount(predictions)
    tied = np.flatnonzero(counts == counts.max())
    if tied.size > 1 and probabilities is not None:
        mass = np.asarray(probabilities, dtype=np.float64).sum(axis=0)[tied]
        tied = tied[mass == mass.max()]
    return int(tied[0])


def combinations_with(sample: int, group: Sequence[int], n: int, n_combinations: int,
                      rng: np.random.Generator) -> list[np.ndarray]:
    """Draw ``n_combinations`` sets of ``n`` members of ``group`` that all include ``sample``.

    A group of at most ``n`` members gives its whole membership, once (every draw would match).
    """
    others = np.array([g for g in group if g != sample], dtype=np.int64)
    if n <= 1:
        return [np.array([sample])]
    if others.size <= n - 1:
        return [np.concatenate([[sample], others])]
    return [np.concatenate([[sample], rng.choice(others, size=n - 1, replace=False)])
            for _ in range(n_combinations)]


@dataclass(frozen=True)
class VotingResult:
    n: int
    accuracy: float
    y_true: np.ndarray  # one entry per evaluated combination
    y_pred: np.ndarray


def voting_accuracy(probabilities: np.ndarray, labels: Sequence[int], groups: Sequence[str], n: int,
                    rng: np.random.Generator, n_combinations: int = 1) -> VotingResult:
    """Evaluate majority voting over ``n`` samples of the same group for every sample."""
    probabilities = np.asarray(probabilities)
    labels = np.asarray(labels, dtype=np.int64)
    predictions = probabilities.argmax(axis=1)
    members: dict[str, list[int]] = {}
    for i, group in enumerate(groups):
        members.setdefault(group, []).append(i)
    y_true, y_pred = [], []
    for i, group in enumerate(groups):
        for combo in combinations_with(i, members[group], n, n_combinations, rng):
            y_true.append(labels[i])
            y_pred.append(majority_vote(predictions[combo], probabilities[combo]))
    y_true_a, y_pred_a = np.array(y_true, dtype=np.int64), np.array(y_pred, dtype=np.int64)
    accuracy = float((y_true_a == y_pred_a).mean()) if y_true else float("nan")
    return VotingResult(n, accuracy, y_true_a, y_pred_a)
