"""What one fold task computes: a network, the signal baseline, or the fusion of a fold's three modalities.

Each returns the arrays and the info that ``FoldStore`` keeps (test probabilities and labels,
embeddings for the fusion, times, learning curves, which objects and samples it saw); which task
runs when, and skipping the finished ones, is ``run``'s.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from vamat_classify.core import fusion, signal_baseline
from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.experiment import embedding_set
from vamat_classify.core.protocols import FoldParts, sample_key
from vamat_classify.core.recognisers import (
    RecogniserSpec,
    TrainedRecogniser,
    select,
    train_feature_kind,
    train_network_kind,
)
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.settings import BASELINE, StudySettings, stable_digest


def task_seed(settings: StudySettings, key: TaskKey) -> int:
    """Seed of one task: the study's seed and the task's identity, nothing that ran before it."""
    return int(stable_digest(settings.seed, key.name)[:8], 16)


def provenance(data: ModalityDataset, rows: np.ndarray) -> dict:
    return {"objects": [data.object_ids[i] for i in rows], "keys": [sample_key(data, i) for i in rows]}


def recogniser_spec(
    settings: StudySettings, key: TaskKey, backbone: str, prepared: Path | None = None
) -> RecogniserSpec:
    prior = Path(settings.prior) if settings.prior else None
    return RecogniserSpec(
        backbone,
        settings.input_size,
        settings.epochs,
        settings.tuned_epochs,
        settings.batch_size,
        task_seed(settings, key),
        prior,
        settings.device,
        prepared,
    )


def kind_tasks(
    key: TaskKey,
    data: ModalityDataset,
    features: np.ndarray,
    parts: FoldParts,
    settings: StudySettings,
    prepared: Path | None = None,
) -> dict[str, tuple[dict, dict]]:
    """Train the kind ``key.model`` names on the fold; return its results by model name.

    A backbone's name trains the paper's recipe on it; ``tuned`` also fits ``hybrid`` on its
    embedding (and ``hybrid`` trains ``tuned`` first), so both come back together. ``prepared``
    caches the networks' prepared inputs.
    """
    subsets = {name: data.subset(getattr(parts, name)) for name in ("train", "val", "test")}
    hand = {name: features[getattr(parts, name)] for name in ("train", "val", "test")}
    if key.model in settings.backbones:
        spec = recogniser_spec(settings, key, key.model, prepared)
        return {key.model: results(train_network_kind("paper", subsets, spec), subsets, data, parts)}
    if key.model == "features":
        trained = train_feature_kind("features", subsets, hand, recogniser_spec(settings, key, ""))
        return {key.model: results(trained, subsets, data, parts)}
    network = "tuned" if key.model == "hybrid" else key.model
    spec = recogniser_spec(settings, replace(key, model=network), settings.backbones[0], prepared)
    trained = train_network_kind(network, subsets, spec)
    out = {network: results(trained, subsets, data, parts)}
    if network == "tuned":
        out["hybrid"] = results(
            train_feature_kind("hybrid", subsets, hand, spec, trained), subsets, data, parts
        )
    return out


def results(
    trained: TrainedRecogniser, subsets: dict[str, ModalityDataset], data: ModalityDataset, parts: FoldParts
) -> tuple[dict, dict]:
    """What the store keeps of a trained candidate: every part's probabilities and embeddings, its info."""
    arrays: dict[str, np.ndarray] = {}
    for part in ("train", "val", "test"):
        started = time.perf_counter()
        embeddings, probabilities = embedding_set(trained.classifier, subsets[part])
        arrays |= {
            f"{part}_probabilities": probabilities,
            f"{part}_labels": subsets[part].labels,
            f"{part}_embeddings": embeddings.embeddings,
        }
        if part == "test":
            test_time_s = time.perf_counter() - started
    info = {
        **trained.metrics,
        "test_time_s": test_time_s,
        "test_accuracy": float((arrays["test_probabilities"].argmax(1) == arrays["test_labels"]).mean())
        if len(arrays["test_labels"])
        else None,
        "kind": trained.kind,
        "family": trained.fields.get("feature_family", ""),
        "labels": list(data.label_names),
        **{part: provenance(data, getattr(parts, part)) for part in ("train", "val", "test")},
        "init": trained.fields.get("config", {}).get("initialisation", "scratch"),
    }
    return arrays, info


def validation_accuracy(arrays: dict) -> float:
    labels = arrays.get("val_labels", np.zeros(0))
    return float((arrays["val_probabilities"].argmax(1) == labels).mean()) if len(labels) else float("nan")


def select_task(key: TaskKey, store: FoldStore, settings: StudySettings) -> tuple[dict, dict]:
    """The fold's selected recogniser: the candidate with the best accuracy on its validation objects.

    Only the candidates' validation results are compared; the winner's test results are copied.
    """
    loaded = {
        model: store.load(replace(key, model=model)) for model in (settings.backbones[0], *settings.kinds)
    }
    scores = {model: validation_accuracy(arrays) for model, (arrays, _) in loaded.items()}
    chosen = select(scores)
    arrays, info = loaded[chosen]
    return dict(arrays), {**info, "selected_kind": chosen, "val_accuracy_by_kind": scores}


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
    probabilities = predict(test_features) if len(test_features) else np.zeros((0, n_labels), np.float32)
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
