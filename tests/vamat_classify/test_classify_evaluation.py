"""Confusion matrices, per-class precision and recall, and Markdown tables against hand counts."""

import numpy as np
import pytest

from vamat_classify.core.evaluation import confusion_matrix, markdown_table, per_class_metrics, percent, score


def test_confusion_and_per_class_metrics() -> None:
    matrix = confusion_matrix([0, 0, 1, 1, 2], [0, 1, 1, 1, 0], 3)
    assert matrix.tolist() == [[1, 1, 0], [0, 2, 0], [1, 0, 0]]
    metrics = per_class_metrics(matrix, ["a", "b", "c"])
    assert metrics["a"] == {"precision": 0.5, "recall": 0.5, "support": 2}
    assert metrics["b"]["precision"] == pytest.approx(2 / 3) and metrics["b"]["recall"] == 1.0
    assert np.isnan(metrics["c"]["precision"]) and metrics["c"]["recall"] == 0.0


def test_score_reports_voting_and_errors() -> None:
    probabilities = np.eye(3)[[0, 0, 1, 2, 2, 2]]
    truth = np.array([0, 0, 0, 2, 2, 2])
    result = score("touch", "resnet18", "attention", ["a", "b", "c"], probabilities, truth,
                   ["x"] * 3 + ["y"] * 3, (1, 3), np.random.default_rng(0), 2, 1.0, 0.5, "attention")
    assert result.voting == {1: pytest.approx(5 / 6), 3: 1.0}
    assert int(result.confusion.sum() - np.trace(result.confusion)) == 1 and result.objects == 2
    assert result.as_dict()["voting"] == {"1": pytest.approx(5 / 6), "3": 1.0}


def test_markdown_table() -> None:
    assert markdown_table(["n", "acc"], [["1", percent(0.5)], ["3", percent(float("nan"))]]).splitlines() == [
        "| n | acc |", "|---|---|", "| 1 | 50.00 |", "| 3 | - |"]
