"""Majority voting over 1, 3 and 5 samples against hand-computed cases."""

import numpy as np
import pytest

from vamat_classify.core.voting import combinations_with, majority_vote, voting_accuracy


def one_hot(predictions: list[int], n: int = 6) -> np.ndarray:
    return np.eye(n)[predictions] * 0.9 + 0.1 / n


@pytest.mark.parametrize(("predictions", "expected"), [
    ([2], 2), ([1, 1, 3], 1), ([4, 0, 4, 0, 4], 4), ([5, 3, 3, 5, 3], 3),
])
def test_majority_vote(predictions: list[int], expected: int) -> None:
    assert majority_vote(predictions) == expected


def test_ties_go_to_the_higher_summed_probability_then_lowest_label() -> None:
    probabilities = np.array([[0.1, 0.0, 0.9], [0.0, 0.0, 1.0], [0.6, 0.0, 0.4], [0.55, 0.0, 0.45]])
    assert majority_vote([2, 2, 0, 0], probabilities) == 2  # label 2 has 2.75 vs 1.25
    assert majority_vote([2, 0]) == 0  # no probabilities: lowest label


@pytest.mark.parametrize("n", [1, 3, 5])
def test_combinations_always_include_the_sample(n: int) -> None:
    rng = np.random.default_rng(0)
    group = list(range(10, 20))
    for sample in group:
        for combo in combinations_with(sample, group, n, 4, rng):
            assert combo[0] == sample and len(combo) == n and len(set(combo)) == n
            assert set(combo) <= set(group)


def test_hand_computed_voting() -> None:
    # object A (truth 0): predictions 0, 0, 1; object B (truth 2): predictions 2, 3, 3.
    predictions = [0, 0, 1, 2, 3, 3]
    labels = [0, 0, 0, 2, 2, 2]
    groups = ["A", "A", "A", "B", "B", "B"]
    probabilities = one_hot(predictions)
    rng = np.random.default_rng(0)
    assert voting_accuracy(probabilities, labels, groups, 1, rng).accuracy == pytest.approx(3 / 6)
    # n = 3 covers each whole object: A votes 0 (right), B votes 3 (wrong).
    result = voting_accuracy(probabilities, labels, groups, 3, rng, n_combinations=5)
    assert result.accuracy == pytest.approx(0.5)
    assert list(result.y_pred) == [0, 0, 0, 3, 3, 3]
    # n = 5 with only 3 samples per object uses every sample once.
    assert voting_accuracy(probabilities, labels, groups, 5, rng).accuracy == pytest.approx(0.5)


def test_voting_with_pairs_is_hand_computable() -> None:
    # One object, truth 0, predictions [0, 1, 1, 1] -> with n = 3 and 3 others, sample 0 always
    # meets two of the 1s: the vote is 1 for every combination; the 1s always win too.
    probabilities = one_hot([0, 1, 1, 1])
    result = voting_accuracy(probabilities, [0, 0, 0, 0], ["o"] * 4, 3, np.random.default_rng(1), 3)
    assert result.accuracy == 0.0 and len(result.y_pred) == 12


def test_voting_is_repeatable_under_a_seed() -> None:
    rng = np.random.default_rng(5)
    probabilities = rng.dirichlet(np.ones(6), size=40)
    labels = rng.integers(0, 6, 40)
    groups = [f"o{i % 8}" for i in range(40)]
    first = voting_accuracy(probabilities, labels, groups, 3, np.random.default_rng(9), 4)
    second = voting_accuracy(probabilities, labels, groups, 3, np.random.default_rng(9), 4)
    assert np.array_equal(first.y_pred, second.y_pred)
