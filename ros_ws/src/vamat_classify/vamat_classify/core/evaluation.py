"""Classification metrics and the paper's result tables as Markdown.

Confusion matrices count rows as the true material and columns as the predicted one. Tables
follow the paper: Table 2 (accuracy per strategy and modality), Table 3 (per backbone, with
training and test times), Tables 4-5 (majority voting over 1, 3, 5 samples per strategy) and
Table 6 (voting with the fused network).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vamat_classify.core.calibration import confusion_matrix
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.experiment import embedding_set
from vamat_classify.core.fusion import fused_probabilities, fusion_from_payload, sample_sets
from vamat_classify.core.recognisers import recogniser_name
from vamat_classify.core.voting import voting_accuracy


def per_class_metrics(matrix: np.ndarray, labels: Sequence[str]) -> dict[str, dict[str, float]]:
    """Return precision, recall and support per label (nan where undefined)."""
    out = {}
    for i, label in enumerate(labels):
        predicted, actual = matrix[:, i].sum(), matrix[i, :].sum()
        out[label] = {"precision": float(matrix[i, i] / predicted) if predicted else float("nan"),
                      "recall": float(matrix[i, i] / actual) if actual else float("nan"),
                      "support": int(actual)}
    return out


def percent(value: float | None) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{100.0 * value:.2f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def per_class_table(metrics: dict[str, dict[str, float]]) -> str:
    return markdown_table(["material", "precision %", "recall %", "support"],
                          [[label, percent(m["precision"]), percent(m["recall"]), str(m["support"])]
                           for label, m in metrics.items()])


@dataclass
class Evaluation:
    """How one model did on one strategy's unseen objects."""

    name: str  # modality, or "fusion"
    backbone: str
    strategy: str
    labels: tuple[str, ...]
    samples: int
    objects: int
    voting: dict[int, float]  # n -> accuracy of majority voting over n samples
    confusion: np.ndarray  # of single-sample predictions
    per_class: dict[str, dict[str, float]]
    train_time_s: float
    test_time_s: float  # classifying every evaluated sample
    trained_on: str = "all"  # the strategy of the training samples

    def as_dict(self) -> dict:
        return {"name": self.name, "backbone": self.backbone, "strategy": self.strategy,
                "samples": self.samples, "objects": self.objects,
                "voting": {str(n): a for n, a in self.voting.items()}, "confusion": self.confusion.tolist(),
                "labels": list(self.labels), "per_class": self.per_class,
                "train_time_s": self.train_time_s, "test_time_s": self.test_time_s,
                "trained_on": self.trained_on}


def unseen(data: ModalityDataset, payload: dict, strategy: str) -> ModalityDataset:
    """Samples of ``strategy`` from objects the model neither trained nor validated on."""
    seen = [*payload["split"]["train_objects"], *payload["split"]["val_objects"]]
    return data.select(strategy=strategy, exclude_objects=seen)


def score(name: str, backbone: str, strategy: str, labels: Sequence[str], probabilities: np.ndarray,
          y_true: np.ndarray, groups: Sequence[str], votes: Sequence[int], rng: np.random.Generator,
          n_combinations: int, train_time_s: float, test_time_s: float, trained_on: str) -> Evaluation:
    """Compute voting accuracies, the confusion matrix and per-class metrics of predictions."""
    voting = {n: voting_accuracy(probabilities, y_true, groups, n, rng, n_combinations).accuracy
              for n in votes}
    matrix = confusion_matrix(y_true, probabilities.argmax(1), len(labels))
    return Evaluation(name, backbone, strategy, tuple(labels), len(y_true), len(set(groups)), voting, matrix,
                      per_class_metrics(matrix, labels), train_time_s, test_time_s, trained_on)


def evaluate_classifier(classifier: MaterialClassifier, payload: dict, data: ModalityDataset, strategy: str,
                        rng: np.random.Generator, votes: Sequence[int] = (1, 3, 5),
                        n_combinations: int = 10) -> Evaluation | None:
    """Evaluate a classifier on the unseen objects of one strategy; None when there are none."""
    test = unseen(data, payload, strategy)
    if not len(test):
        return None
    started = time.perf_counter()
    _, probabilities = embedding_set(classifier, test)
    test_time_s = time.perf_counter() - started
    return score(payload["modality"], recogniser_name(payload), strategy, classifier.labels, probabilities,
                 test.labels, test.object_ids, votes, rng, n_combinations,
                 float(payload["metrics"].get("train_time_s", float("nan"))), test_time_s,
                 payload["config"].get("strategy", "all"))


def evaluate_fused(payload: dict, classifiers: dict[str, MaterialClassifier],
                   datasets: dict[str, ModalityDataset], strategy: str, rng: np.random.Generator,
                   votes: Sequence[int] = (1, 3, 5), n_combinations: int = 10) -> Evaluation | None:
    """Evaluate the fusion MLP on sample sets of unseen objects (one round of each object's samples)."""
    model = fusion_from_payload(payload)
    started = time.perf_counter()
    sets = [embedding_set(classifiers[m], unseen(datasets[m], payload, strategy))[0]
            for m in payload["modalities"]]
    features, y_true, groups = sample_sets(sets, 1, rng)
    if not len(features):
        return None
    probabilities = fused_probabilities(model, features)
    backbones = sorted({classifiers[m].kind for m in payload["modalities"]})  # the recogniser kinds
    return score("fusion", "+".join(backbones), strategy, payload["labels"], probabilities, y_true, groups,
                 votes, rng, n_combinations, float(payload["metrics"].get("train_time_s", float("nan"))),
                 time.perf_counter() - started, payload["config"].get("strategy", "all"))
