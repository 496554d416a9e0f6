"""What one fold task computes: a network, the signal baseline, or the fusion of a fold's three modalities.

Each returns the arrays and the info that ``FoldStore`` keeps (test probabilities and labels,
embeddings for the fusion, times, learning curves, which objects and samples it saw); which task
runs when, and skipping the finished ones, is ``run``'s.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np

from vamat_classify.core import fusion, signal_baseline
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.experiment import embedding_set, train_network
from vamat_classify.core.preprocess import PreprocessConfig
from vamat_classify.core.priors import initialisation_name, weights_file
from vamat_classify.core.protocols import FoldParts, sample_key
from vamat_classify.core.training import recipe
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.settings import BASELINE, PRIOR_SUFFIX, StudySettings, stable_digest


def task_seed(settings: StudySettings, key: TaskKey) -> int:
    """Seed of one task: the study's seed and the task's identity, nothing that ran before it."""
    return int(stable_digest(settings.seed, key.name)[:8], 16)


def provenance(data: ModalityDataset, rows: np.ndarray) -> dict:
    return {"objects": [data.object_ids[i] for i in rows], "keys": [sample_key(data, i) for i in rows]}


def network_task(
    key: TaskKey, data: ModalityDataset, parts: FoldParts, settings: StudySettings
) -> tuple[dict, dict]:
    """Train one backbone on the fold; keep validation and test probabilities, train and test embeddings."""
    backbone = key.model.removesuffix(PRIOR_SUFFIX)
    weights = weights_file(Path(settings.prior), key.modality, backbone) if backbone != key.model else None
    config = recipe(
        key.modality,
        backbone=backbone,
        epochs=settings.epochs,
        batch_size=settings.batch_size,
        seed=task_seed(settings, key),
    )
    preprocess = PreprocessConfig.for_size(key.modality, settings.input_size)
    subsets = {
        "train": data.subset(parts.train),
        "val": data.subset(parts.val),
        "test": data.subset(parts.test),
    }
    model, metrics = train_network(subsets, config, preprocess, init_weights=weights, device=settings.device)
    classifier = MaterialClassifier(model, preprocess, data.label_names, key.name, settings.device)
    train_set, _ = embedding_set(classifier, subsets["train"])
    _, val_probabilities = embedding_set(classifier, subsets["val"])  # to calibrate (calibration_section)
    started = time.perf_counter()
    test_set, probabilities = embedding_set(classifier, subsets["test"])
    metrics["test_time_s"] = time.perf_counter() - started
    arrays = {
        "test_probabilities": probabilities,
        "test_labels": subsets["test"].labels,
        "test_embeddings": test_set.embeddings,
        "train_embeddings": train_set.embeddings,
        "train_labels": subsets["train"].labels,
        "val_probabilities": val_probabilities,
        "val_labels": subsets["val"].labels,
    }
    info = {
        **metrics,
        "labels": list(data.label_names),
        "test": provenance(data, parts.test),
        "train": provenance(data, parts.train),
        "val": provenance(data, parts.val),
        "init": initialisation_name(weights),
    }
    return arrays, info


def baseline_task(
    data: ModalityDataset, features: np.ndarray, parts: FoldParts, seed: int
) -> tuple[dict, dict]:
    """Fit the linear baseline on the fold's training samples; keep its test probabilities."""
    started = time.perf_counter()
    model = signal_baseline.linear_classifier(seed).fit(features[parts.train], data.labels[parts.train])
    train_time_s = time.perf_counter() - started
    started = time.perf_counter()
    probabilities = signal_baseline.class_probabilities(model, features[parts.test], len(data.label_names))
    labels = data.labels
    arrays = {
        "test_probabilities": probabilities,
        "test_labels": labels[parts.test],
        "test_embeddings": features[parts.test],
        "train_embeddings": features[parts.train],
        "train_labels": labels[parts.train],
    }
    info = {
        "train_time_s": train_time_s,
        "test_time_s": time.perf_counter() - started,
        "test_accuracy": float((probabilities.argmax(1) == labels[parts.test]).mean()),
        "labels": list(data.label_names),
        "test": provenance(data, parts.test),
        "train": provenance(data, parts.train),
        "val": provenance(data, parts.val),
        "init": "none",
    }
    return arrays, info


def fuse(key: TaskKey, store: FoldStore, settings: StudySettings) -> tuple[dict, dict]:
    """Fuse the fold's three modality results of the same model: the MLP (networks) or a linear model."""
    loaded = [store.load(TaskKey(key.protocol, key.strategy, key.fold, m, key.model)) for m in MODALITIES]
    rng = np.random.default_rng(task_seed(settings, key))

    def sets(part: str) -> list[fusion.EmbeddingSet]:
        return [
            fusion.EmbeddingSet(arrays[f"{part}_embeddings"], arrays[f"{part}_labels"], info[part]["objects"])
            for arrays, info in loaded
        ]

    n_labels = len(loaded[0][1]["labels"])
    started = time.perf_counter()
    features, labels, _ = fusion.sample_sets(sets("train"), fusion.FusionConfig().rounds, rng)
    if key.model == BASELINE:
        model = signal_baseline.linear_classifier(settings.seed).fit(features, labels)
        history: list[dict] = []

        def predict(x: np.ndarray) -> np.ndarray:
            return signal_baseline.class_probabilities(model, x, n_labels)
    else:
        config = fusion.FusionConfig(epochs=settings.fusion_epochs, seed=task_seed(settings, key))
        mlp, history = fusion.train_fusion(features, labels, n_labels, config)

        def predict(x: np.ndarray) -> np.ndarray:
            return fusion.fused_probabilities(mlp, x)

    train_time_s = time.perf_counter() - started
    test_features, test_labels, groups = fusion.sample_sets(sets("test"), 1, rng)
    started = time.perf_counter()
    probabilities = (
        predict(test_features) if len(test_features) else np.zeros((0, n_labels), np.float32)
    )
    info = {
        "train_time_s": train_time_s,
        "test_time_s": time.perf_counter() - started,
        "history": history,
        "labels": loaded[0][1]["labels"],
        "test": {"objects": groups},
        "train_sets": len(features),
        "test_accuracy": float((probabilities.argmax(1) == test_labels).mean()) if len(test_labels) else None,
        "init": loaded[0][1]["init"],
    }
    return {"test_probabilities": probabilities, "test_labels": test_labels}, info


def baseline_features(data: ModalityDataset, cache: Path) -> np.ndarray:
    """Return the baseline features of every sample, cached by the samples' keys and contents."""
    digest = hashlib.sha256()
    for i, raw in enumerate(data.inputs):
        digest.update(sample_key(data, i).encode())
        digest.update(np.ascontiguousarray(raw).tobytes())
    path = Path(cache) / f"{data.modality}-{digest.hexdigest()[:16]}.npy"
    if path.is_file():
        return np.load(path, allow_pickle=False)
    values = (
        np.stack(
            [
                signal_baseline.sample_features(data.modality, x, rate)
                for x, rate in zip(data.inputs, data.sample_rates_hz, strict=True)
            ]
        )
        if len(data)
        else np.zeros((0, 1), np.float32)
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, values)
    return values
