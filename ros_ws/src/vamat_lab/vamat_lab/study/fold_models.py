"""A fold's selected recogniser of one modality after calibration, as the report's later sections use it.

Each fold's recogniser gets the temperature that fits its validation objects (fold f + 1), the
exponent with which its validation objects' samples combine best (``calibration.fit_object_exponent``),
and the fold's validation confusion as its likelihood for the adaptive choice; its test samples
are kept per object, calibrated, tempered by the exponent and in plan order, for the offline
replay of the three strategies. Tempering each sample by ``a`` is the same as raising the product
of an object's samples to ``a``: softmax(a log softmax(log p / T)) = softmax(log p / (T / a)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vamat_classify.core import calibration
from vamat_classify.core.adaptive import LikelihoodModel
from vamat_classify.core.experiment import by_object
from vamat_classify.core.recognisers import SELECTED
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.settings import StudySettings

#: Calibration is plotted and adaptive probing replayed by object only: by sample an object's other
#: samples train the networks, and a stop rule on seen objects says little.
PROTOCOL = "by_object"


def calibrated(probabilities: np.ndarray, temperature: float) -> np.ndarray:
    """Return a network's probabilities after temperature scaling (softmax of log p / T)."""
    return calibration.apply_temperature(calibration.log_probabilities(probabilities), temperature)


@dataclass(frozen=True)
class FoldModel:
    """One fold's network of one modality after calibration."""

    temperature: float
    fitted: bool
    exponent: float  # how far an object's samples are trusted together (1: as independent)
    likelihood: LikelihoodModel
    test: dict[str, tuple[int, list[np.ndarray]]]  # object -> (label, tempered probabilities by index)
    untempered: dict[str, list[np.ndarray]]  # object -> calibrated probabilities by index, exponent 1
    raw_test: tuple[np.ndarray, np.ndarray]  # (probabilities, labels) as the network gave them

    def calibrated_test(self) -> np.ndarray:
        """The test probabilities after the fold's temperature, in ``raw_test``'s order."""
        return calibrated(self.raw_test[0], self.temperature)


def fold_model(store: FoldStore, key: TaskKey, n_labels: int) -> FoldModel:
    """Fit the temperature and the likelihood of one task on its validation fold."""
    arrays, info = store.load(key)
    val_probabilities = arrays.get("val_probabilities", np.zeros((0, n_labels)))
    val_labels = arrays.get("val_labels", np.zeros(0, np.int64))
    logits = calibration.log_probabilities(val_probabilities)
    temperature, fitted = calibration.fit_temperature(logits, val_labels)
    groups, truth = by_object(calibrated(val_probabilities, temperature), val_labels, info["val"]["objects"])
    exponent, _ = calibration.fit_object_exponent(groups, truth)
    votes = val_probabilities.argmax(1) if len(val_labels) else np.zeros(0, np.int64)
    likelihood = LikelihoodModel.from_counts(calibration.confusion_matrix(val_labels, votes, n_labels))
    probabilities, labels = arrays["test_probabilities"], arrays["test_labels"]
    plain = per_object(info, labels, calibrated(probabilities, temperature))
    tempered = per_object(info, labels, calibrated(probabilities, temperature / exponent))
    untempered = {o: samples for o, (_, samples) in plain.items()}
    return FoldModel(temperature, fitted, exponent, likelihood, tempered, untempered, (probabilities, labels))


def per_object(info: dict, labels: np.ndarray, probabilities: np.ndarray) -> dict[str, tuple[int, list]]:
    """object -> (label, its test samples' probabilities in plan order)."""
    samples: dict[str, list[tuple[int, int, np.ndarray]]] = {}
    for object_id, sample_key, label, q in zip(
        info["test"]["objects"], info["test"]["keys"], labels, probabilities, strict=True
    ):
        samples.setdefault(object_id, []).append((int(sample_key.rsplit("#", 1)[1]), int(label), q))
    return {
        o: (rows[0][1], [q for _, _, q in sorted(rows, key=lambda r: r[0])]) for o, rows in samples.items()
    }


def load_models(store: FoldStore, settings: StudySettings, n_labels: int) -> dict[tuple, FoldModel]:
    """(protocol, strategy, fold, modality) -> FoldModel of the selected recogniser (the cell's)."""
    return {
        (p, s, f, m): fold_model(store, TaskKey(p, s, f, m, SELECTED), n_labels)
        for p in settings.protocols
        for s in settings.strategies
        for f in range(settings.folds)
        for m in MODALITIES
    }
