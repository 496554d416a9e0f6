"""The study's selected recogniser is chosen by the candidates' validation results alone."""

from pathlib import Path

import numpy as np

from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.fold_tasks import select_task
from vamat_lab.study.settings import StudySettings


def candidate(val_right: int, test_right: int, n: int = 10) -> tuple[dict, dict]:
    """Arrays of a candidate right on ``val_right`` of n validation and ``test_right`` of n test samples."""
    labels = np.zeros(n, np.int64)

    def probabilities(right: int) -> np.ndarray:
        p = np.full((n, 6), 0.02)
        p[:right, 0] = 0.9
        p[right:, 1] = 0.9
        return p

    arrays = {"val_probabilities": probabilities(val_right), "val_labels": labels,
              "test_probabilities": probabilities(test_right), "test_labels": labels}
    return arrays, {"test_accuracy": test_right / n, "train_time_s": 1.0}


def test_the_selected_kind_is_the_best_on_validation_never_on_test(tmp_path: Path) -> None:
    store, settings = FoldStore(tmp_path), StudySettings()
    key = TaskKey("by_object", "attention", 0, "vision", "selected")
    scores = {"resnet18": (4, 10), "tuned": (9, 1), "features": (6, 9), "hybrid": (8, 8)}  # (val, test)
    for model, (val, test) in scores.items():
        store.save(TaskKey("by_object", "attention", 0, "vision", model), *candidate(val, test))
    arrays, info = select_task(key, store, settings)
    assert info["selected_kind"] == "tuned"  # the best validation; the worst test
    assert np.array_equal(arrays["test_probabilities"], candidate(9, 1)[0]["test_probabilities"])
    assert info["val_accuracy_by_kind"] == {"resnet18": 0.4, "tuned": 0.9, "features": 0.6, "hybrid": 0.8}
