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
from vamat_classify.core.priors import initialisation_name, weights_file
from vamat_classify.core.training import EpochStats, PreparedDataset, TrainConfig, evaluate, fit
from vamat_common.vocabulary import MODALITIES

LOGGER = logging.getLogger(__name__)


@dataclass
class TrainedClassifier:
    payload: dict  # checkpoint fields (kind "classifier")
    history: list[EpochStats]


def train_network(parts: Mapping[str, ModalityDataset], config: TrainConfig, preprocess: PreprocessConfig, *,
                  init_weights: Path | None = None, device: str = "cpu",
                  on_epoch: Callable[[EpochStats], None] | None = None) -> tuple[MaterialNet, dict]:
    """Train a new network on ``parts["train"]``, stop on ``parts["val"]``, test on ``parts["test"]``.

    Returns the model (best validation weights) and its metrics (times, history, sample counts,
    test loss and accuracy when there are test samples).
    """
    if preprocess.modality != config.modality:
        raise DatasetError("training config and preprocessing name different modalities")
    LOGGER.debug("%s: %s samples", config.modality, {k: len(v) for k, v in parts.items()})
    torch.manual_seed(config.seed)  # the initial weights are part of the run
    n_labels = len(parts["train"].label_names)
    model = MaterialNet(config.backbone, n_labels, preprocess.in_channels, init_weights)
    train = PreparedDataset(parts["train"], Preprocessor(preprocess, augment=config.augment))
    val = PreparedDataset(parts["val"], Preprocessor(preprocess)) if len(parts["val"]) else None
    result = fit(model, train, val, config, device=device, on_epoch=on_epoch)
    metrics: dict = {"train_time_s": result.train_time_s, "best_epoch": result.best_epoch,
                     "epochs_run": len(result.history), "history": [asdict(h) for h in result.history],
                     "samples": {k: len(v) for k, v in parts.items()}}
    if len(parts["test"]):
        started = time.perf_counter()
        test = PreparedDataset(parts["test"], Preprocessor(preprocess))
        loss, accuracy = evaluate(model, torch.nn.CrossEntropyLoss(),
                                  DataLoader(test, batch_size=config.batch_size), device)
        metrics.update(test_loss=loss, test_accuracy=accuracy, test_time_s=time.perf_counter() - started)
    return model, metrics


def train_classifier(data: ModalityDataset, split: ObjectSplit, config: TrainConfig,
                     preprocess: PreprocessConfig, *, init_weights: Path | None = None,
                     strategy: str | None = None, device: str = "cpu",
                     on_epoch: Callable[[EpochStats], None] | None = None) -> TrainedClassifier:
    """Train on the split's training objects, stop on its validation objects, test on its test objects."""
    if data.modality != config.modality:
        raise DatasetError("data and training config name different modalities")
    data = data.select(strategy=strategy)
    parts = {name: data.select(objects=objects) for name, objects in
             (("train", split.train_objects), ("val", split.val_objects), ("test", split.test_objects))}
    weights = weights_file(init_weights, config.modality, config.backbone)
    model, metrics = train_network(parts, config, preprocess, init_weights=weights,
                                   device=device, on_epoch=on_epoch)
    model_id = f"{config.backbone}-{config.modality}-{strategy or 'all'}-s{config.seed}-f{split.fold}"
    uncalibrated = MaterialClassifier(model, preprocess, data.label_names, model_id, device)
    payload = {
        "labels": list(data.label_names), "modality": config.modality, "backbone": config.backbone,
        "embedding_dim": model.embedding_dim, "preprocessing": preprocess.as_dict(),
        "config": {**config.as_dict(), "strategy": strategy or "all", "model_id": model_id,
                   "init_weights": str(weights) if weights else "",
                   "initialisation": initialisation_name(weights)},
        "split": split.as_dict(), "metrics": metrics,
        "calibration": calibrate(uncalibrated, parts["val"]),
        "model_state": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
    }
    return TrainedClassifier(payload, [EpochStats(**h) for h in metrics["history"]])


def calibrate(classifier: MaterialClassifier, validation: ModalityDataset) -> dict:
    """Fit the temperature on the validation objects; keep their confusion for the adaptive policy.

    Plain types, stored in the checkpoint. Without validation samples T stays 1 (``fitted`` False)
    and the confusion is all zeros, which the policy smooths into "a vote tells nothing".
    """
    _, probabilities = embedding_set(classifier, validation)
    labels = np.asarray(validation.labels, np.int64)
    logits = calibration.log_probabilities(probabilities)
    temperature, fitted = calibration.fit_temperature(logits, labels)
    calibrated = calibration.apply_temperature(logits, temperature)
    votes = probabilities.argmax(1)
    return {
        "temperature": temperature, "fitted": fitted, "val_samples": len(labels),
        "val_confusion": calibration.confusion_matrix(labels, votes, len(classifier.labels)).tolist(),
        "val_nll": [calibration.nll(probabilities, labels), calibration.nll(calibrated, labels)],
        "val_ece": [calibration.reliability(probabilities, labels).ece,
                    calibration.reliability(calibrated, labels).ece],
    }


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
        "embedding_dims": [classifiers[m].model.embedding_dim for m in modalities],
        "hidden_dim": config.hidden_dim,
        "config": {**config.as_dict(), "strategy": strategy or "all",
                   "classifiers": {m: classifiers[m].model_id for m in modalities}},
        "split": split.as_dict(), "metrics": metrics,
        "model_state": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
    }
