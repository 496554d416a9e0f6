"""Train a modality classifier or the fusion MLP on an object split, into a checkpoint payload.

The payload is everything a node or an evaluation needs (labels, backbone, preprocessing,
config, split, metrics, weights) as plain types, written by ``vamat_classify.checkpoint``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from vamat_classify.core import calibration, fusion
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import DatasetError, ModalityDataset, ObjectSplit
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor
from vamat_classify.core.recognisers import (
    CANDIDATES,
    RecogniserSpec,
    TrainedRecogniser,
    select,
    spec_dict,
    train_candidates,
)
from vamat_classify.core.signal_baseline import sample_features
from vamat_classify.core.training import EpochStats, PreparedDataset, TrainConfig, evaluate, fit
from vamat_common.vocabulary import MODALITIES

LOGGER = logging.getLogger(__name__)


@dataclass
class TrainedClassifier:
    payload: dict  # checkpoint fields (kind "classifier")
    history: list[EpochStats]


def train_network(parts: Mapping[str, ModalityDataset], config: TrainConfig, preprocess: PreprocessConfig, *,
                  init_weights: Path | None = None, device: str = "cpu",
                  on_epoch: Callable[[EpochStats], None] | None = None,
                  cache_dir: Path | None = None) -> tuple[MaterialNet, dict]:
    """Train a new network on ``parts["train"]``, stop on ``parts["val"]``, test on ``parts["test"]``.

    Returns the model (best validation weights) and its metrics (times, history, sample counts,
    test loss and accuracy when there are test samples). ``cache_dir`` keeps the prepared inputs
    (``tensor_cache``), so a second network on the same samples does not prepare them again.
    """
    if preprocess.modality != config.modality:
        raise DatasetError("training config and preprocessing name different modalities")
    LOGGER.debug("%s: %s samples", config.modality, {k: len(v) for k, v in parts.items()})
    torch.manual_seed(config.seed)  # the initial weights are part of the run
    n_labels = len(parts["train"].label_names)
    model = MaterialNet(config.backbone, n_labels, preprocess.in_channels, init_weights)
    augmenting = Preprocessor(preprocess, augment=config.augment, photometric=config.photometric)
    train = PreparedDataset(parts["train"], augmenting, cache_dir=cache_dir)
    plain = Preprocessor(preprocess)
    val = PreparedDataset(parts["val"], plain, cache_dir=cache_dir) if len(parts["val"]) else None
    result = fit(model, train, val, config, device=device, on_epoch=on_epoch)
    metrics: dict = {"train_time_s": result.train_time_s, "best_epoch": result.best_epoch,
                     "epochs_run": len(result.history), "history": [asdict(h) for h in result.history],
                     "samples": {k: len(v) for k, v in parts.items()}}
    if len(parts["test"]):
        started = time.perf_counter()
        test = PreparedDataset(parts["test"], plain, cache_dir=cache_dir)
        loss, accuracy = evaluate(model, torch.nn.CrossEntropyLoss(),
                                  DataLoader(test, batch_size=config.batch_size), device)
        metrics.update(test_loss=loss, test_accuracy=accuracy, test_time_s=time.perf_counter() - started)
    return model, metrics


def train_classifier(data: ModalityDataset, split: ObjectSplit, spec: RecogniserSpec, *,
                     kinds: Sequence[str] = CANDIDATES, strategy: str | None = None,
                     on_epoch: Callable[[str, EpochStats], None] | None = None) -> TrainedClassifier:
    """Train every candidate kind on the split's training objects; ship the one its validation objects choose.

    Each candidate is calibrated on the validation objects, which also choose: the test objects
    only test the chosen one. The payload holds every candidate's validation and test scores.
    """
    data = data.select(strategy=strategy)
    parts = {name: data.select(objects=objects) for name, objects in
             (("train", split.train_objects), ("val", split.val_objects), ("test", split.test_objects))}
    features = {name: hand_features(part) for name, part in parts.items()}
    trained = train_candidates(kinds, parts, features, spec, on_epoch)
    scored = {kind: (candidate, calibrate(candidate.classifier, parts["val"]))
              for kind, candidate in trained.items()}
    chosen = select({kind: c["val_accuracy"] for kind, (_, c) in scored.items()})
    candidate, calibration_fit = scored[chosen]
    report = {kind: {"val_accuracy": c["val_accuracy"],
                     "test_accuracy": test_accuracy(t.classifier, parts["test"]),
                     "train_time_s": t.metrics["train_time_s"]} for kind, (t, c) in scored.items()}
    model_id = f"{candidate.fields['config']['model_id']}-{strategy or 'all'}-f{split.fold}"
    payload = {
        "labels": list(data.label_names), "modality": data.modality, **candidate.fields,
        "config": {**candidate.fields["config"], "strategy": strategy or "all", "model_id": model_id,
                   "spec": spec_dict(spec)},
        "split": split.as_dict(),
        "metrics": {**candidate.metrics, "selected": chosen, "candidates": report,
                    "test_accuracy": report[chosen]["test_accuracy"], **learning_curves(chosen, trained)},
        "calibration": calibration_fit,
    }
    return TrainedClassifier(payload, [EpochStats(**h) for h in payload["metrics"]["history"]])


def learning_curves(chosen: str, trained: Mapping[str, TrainedRecogniser]) -> dict:
    """The history to plot: the chosen network's, else the one it builds on, else the first network's."""
    order = [chosen, *(["tuned"] if chosen == "hybrid" else []), *trained]
    for kind in order:
        if kind in trained and trained[kind].metrics.get("history"):
            return {"history": trained[kind].metrics["history"], "curves_of": kind}
    return {"history": [], "curves_of": ""}


def hand_features(data: ModalityDataset) -> np.ndarray:
    """The hand-made features of every sample of ``data`` (``signal_baseline``)."""
    if not len(data):
        return np.zeros((0, 1), np.float32)
    return np.stack([sample_features(data.modality, x, rate) for x, rate in
                     zip(data.inputs, data.sample_rates_hz, strict=True)])


def test_accuracy(classifier: MaterialClassifier, test: ModalityDataset) -> float | None:
    if not len(test):
        return None
    _, probabilities = embedding_set(classifier, test)
    return float((probabilities.argmax(1) == test.labels).mean())


def calibrate(classifier: MaterialClassifier, validation: ModalityDataset) -> dict:
    """Fit the temperature and the object exponent on the validation objects; keep their confusion.

    Plain types, stored in the checkpoint. The temperature calibrates one sample's probabilities;
    the exponent (``calibration.fit_object_exponent``) how far an object's repeated samples may
    be trusted together. Without validation samples T and the exponent stay 1 (``fitted`` False)
    and the confusion is all zeros, which the policy smooths into "a vote tells nothing".
    """
    _, probabilities = embedding_set(classifier, validation)
    labels = np.asarray(validation.labels, np.int64)
    logits = calibration.log_probabilities(probabilities)
    temperature, fitted = calibration.fit_temperature(logits, labels)
    calibrated = calibration.apply_temperature(logits, temperature)
    groups, truth = by_object(calibrated, labels, validation.object_ids)
    exponent, exponent_fitted = calibration.fit_object_exponent(groups, truth)
    votes = probabilities.argmax(1)
    return {
        "temperature": temperature, "fitted": fitted, "val_samples": len(labels),
        "val_accuracy": float((votes == labels).mean()) if len(labels) else float("nan"),
        "object_exponent": exponent, "object_exponent_fitted": exponent_fitted,
        "val_confusion": calibration.confusion_matrix(labels, votes, len(classifier.labels)).tolist(),
        "val_nll": [calibration.nll(probabilities, labels), calibration.nll(calibrated, labels)],
        "val_ece": [calibration.reliability(probabilities, labels).ece,
                    calibration.reliability(calibrated, labels).ece],
    }


def by_object(probabilities: np.ndarray, labels: np.ndarray,
              object_ids: Sequence[str]) -> tuple[list[np.ndarray], list[int]]:
    """Group samples' probabilities by object, in first-seen order, with each object's label."""
    rows: dict[str, list[int]] = {}
    for row, object_id in enumerate(object_ids):
        rows.setdefault(object_id, []).append(row)
    return [probabilities[r] for r in rows.values()], [int(labels[r[0]]) for r in rows.values()]


def embedding_set(classifier: MaterialClassifier,
                  data: ModalityDataset) -> tuple[fusion.EmbeddingSet, np.ndarray]:
    """Classify every sample; return its embeddings and (N, labels) probabilities."""
    predictions = classifier.classify_batch(data.inputs, data.sample_rates_hz)
    embeddings = np.stack([p.embedding for p in predictions]) if predictions else np.zeros((0, 0), np.float32)
    probabilities = (np.stack([p.probabilities for p in predictions]) if predictions
                     else np.zeros((0, len(classifier.labels)), np.float32))
    return fusion.EmbeddingSet(embeddings, data.labels, list(data.object_ids)), probabilities


def train_fusion_payload(classifiers: Mapping[str, MaterialClassifier],
                         datasets: Mapping[str, ModalityDataset], split: ObjectSplit,
                         config: fusion.FusionConfig, strategy: str | None = None) -> dict:
    """Train the fusion MLP on the training objects' embeddings; test it on the test objects."""
    modalities = [m for m in MODALITIES if m in classifiers]
    if len(modalities) < 2:
        raise DatasetError(f"fusion needs at least two modality classifiers, got {modalities}")
    rng = np.random.default_rng(config.seed)

    def sets(objects: Sequence[str]) -> list[fusion.EmbeddingSet]:
        return [embedding_set(classifiers[m], datasets[m].select(strategy=strategy, objects=objects))[0]
                for m in modalities]

    names = datasets[modalities[0]].label_names
    started = time.perf_counter()
    features, labels, _ = fusion.sample_sets(sets(split.train_objects), config.rounds, rng)
    model, history = fusion.train_fusion(features, labels, len(names), config)
    metrics: dict = {"train_time_s": time.perf_counter() - started, "history": history,
                     "train_sets": len(features)}
    test_features, test_labels, _ = fusion.sample_sets(sets(split.test_objects), 1, rng)
    if len(test_features):
        predicted = fusion.fused_probabilities(model, test_features).argmax(1)
        metrics["test_accuracy"] = float((predicted == test_labels).mean())
    return {
        "labels": list(names), "modalities": modalities,
        "likelihoods": {m: classifiers[m].calibration for m in modalities if classifiers[m].calibration},
        "embedding_dims": [classifiers[m].embedding_dim for m in modalities],
        "hidden_dim": config.hidden_dim,
        "config": {**config.as_dict(), "strategy": strategy or "all",
                   "classifiers": {m: classifiers[m].model_id for m in modalities}},
        "split": split.as_dict(), "metrics": metrics,
        "model_state": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
    }
