"""Run a study's folds: every protocol, strategy, fold, backbone and modality, resumable.

For each fold of each protocol (``core.protocols``) and each sampling strategy the study
trains one network per modality and backbone (the paper's recipes), the feature-fusion MLP over
the three backbones' embeddings, and the signal baseline (``core.signal_baseline``) per
modality and fused. What a fold task produces (test probabilities, embeddings, times,
learning curves) is written to a ``FoldStore`` as soon as the task ends; a study run again
with the same settings skips every finished task, so an interrupted study continues where it
stopped and, since every task is seeded on its own, ends with the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vamat_classify.core import fusion, signal_baseline
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import MODALITIES, DatasetError, ModalityDataset
from vamat_classify.core.experiment import embedding_set, train_network
from vamat_classify.core.models import BACKBONES
from vamat_classify.core.preprocess import INPUT_SIZES, PreprocessConfig
from vamat_classify.core.priors import PRIOR_INFO, initialisation_name, weights_file
from vamat_classify.core.protocols import (
    PROTOCOLS,
    FoldParts,
    fold_parts,
    object_folds,
    sample_folds,
    sample_key,
)
from vamat_classify.core.training import recipe
from vamat_classify.dataset_cache import load_bags

LOGGER = logging.getLogger(__name__)
BASELINE = "baseline"  # the model name of the signal baseline in results
PRIOR_SUFFIX = "+prior"  # a backbone's model name when it starts from the study's prior
FUSION = "fusion"  # the modality name of fused results


@dataclass(frozen=True)
class StudySettings:
    """What decides a study's numbers once its samples are fixed; stored beside its results."""

    folds: int = 5  # k of both protocols' k-fold
    epochs: int = 6  # maximum training epochs per network (touch stops early)
    batch_size: int = 16
    input_size: str = "cpu"  # one of preprocess.INPUT_SIZES: "cpu" 112 px, "224" the paper's, "64" smoke runs
    backbones: tuple[str, ...] = ("resnet18",)  # first: the one of Tables 2, 4-6
    fusion_epochs: int = 60
    seed: int = 0  # seeds the folds, every network, the fusion and the voting draws
    protocols: tuple[str, ...] = PROTOCOLS
    strategies: tuple[str, ...] = ("attention", "random")
    prior: str = ""  # a prior folder (scripts/pretrain.py): each backbone also runs from it, beside scratch
    device: str = "cpu"

    def validate(self) -> StudySettings:
        if self.folds < 2:
            raise DatasetError(f"a study needs at least 2 folds, got {self.folds}")
        if self.epochs < 1 or self.fusion_epochs < 1 or self.batch_size < 1:
            raise DatasetError("epochs, fusion epochs and batch size must be positive")
        if self.input_size not in INPUT_SIZES:
            raise DatasetError(f"unknown input size {self.input_size!r}; known: {list(INPUT_SIZES)}")
        for name, values, known in (
            ("backbone", self.backbones, BACKBONES),
            ("protocol", self.protocols, PROTOCOLS),
        ):
            unknown = [v for v in values if v not in known]
            if unknown or not values:
                raise DatasetError(f"unknown or no {name}s {unknown}; known: {list(known)}")
        if self.prior and not (Path(self.prior) / PRIOR_INFO).is_file():
            raise DatasetError(f"{self.prior} is not a prior folder (no {PRIOR_INFO})")
        return self

    @property
    def models(self) -> tuple[str, ...]:
        """The networks of every fold: each backbone from scratch, then from the prior if there is one."""
        return (*self.backbones, *(prior_model(b) for b in self.backbones if self.prior))

    def as_dict(self) -> dict:
        return {
            key: list(value) if isinstance(value, tuple) else value
            for key, value in asdict(self).items()
            if key != "device"
        }


@dataclass(frozen=True)
class TaskKey:
    """One unit of resumable work: a model of one modality on one fold."""

    protocol: str
    strategy: str
    fold: int
    modality: str  # vision, touch, audio or fusion
    model: str  # a backbone name or BASELINE

    @property
    def name(self) -> str:
        return f"{self.protocol}/{self.strategy}/fold{self.fold}/{self.modality}-{self.model}"


class FoldStore:
    """Task results on disk: ``<key>.npz`` (arrays), then ``<key>.json`` (info), which marks completion."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def _paths(self, key: TaskKey) -> tuple[Path, Path]:
        base = self.root / key.name
        return base.with_suffix(".npz"), base.with_suffix(".json")

    def has(self, key: TaskKey) -> bool:
        return self._paths(key)[1].is_file()

    def save(self, key: TaskKey, arrays: Mapping[str, np.ndarray], info: dict) -> None:
        arrays_path, info_path = self._paths(key)
        arrays_path.parent.mkdir(parents=True, exist_ok=True)
        for path, write in (
            (arrays_path, lambda s: np.savez(s, **arrays)),
            (info_path, lambda s: s.write(json.dumps(info).encode())),
        ):
            partial = path.with_name(path.name + ".partial")
            with partial.open("wb") as stream:
                write(stream)
            os.replace(partial, path)

    def load(self, key: TaskKey) -> tuple[dict[str, np.ndarray], dict]:
        arrays_path, info_path = self._paths(key)
        with np.load(arrays_path, allow_pickle=False) as arrays:
            loaded = {name: arrays[name] for name in arrays.files}
        return loaded, json.loads(info_path.read_text())


@dataclass
class StudySplits:
    """The folds of every protocol: objects (by object) and sample keys per strategy and modality."""

    by_object: list[list[str]]
    by_sample: dict[str, dict[str, list[list[str]]]] = field(default_factory=dict)

    def folds(self, protocol: str, strategy: str, modality: str) -> list[list[str]]:
        return self.by_object if protocol == "by_object" else self.by_sample[strategy][modality]

    def as_dict(self) -> dict:
        return {"by_object": self.by_object, "by_sample": self.by_sample}


def make_splits(datasets: Mapping[str, ModalityDataset], settings: StudySettings) -> StudySplits:
    """Assign objects and samples to folds, seeded; by object, every modality shares the folds."""
    materials: dict[str, str] = {}
    for data in datasets.values():
        materials.update(zip(data.object_ids, data.materials, strict=True))
    splits = StudySplits(object_folds(materials, settings.folds, settings.seed))
    if "by_sample" in settings.protocols:
        splits.by_sample = {
            s: {
                m: sample_folds(d.select(strategy=s), settings.folds, settings.seed)
                for m, d in datasets.items()
            }
            for s in settings.strategies
        }
    return splits


def tag_repetition(datasets: Mapping[str, ModalityDataset], repetition: int) -> None:
    """Make the episode ids of a bag's repeated episodes unique (``<id>@<repetition>``), in place."""
    if repetition:
        for data in datasets.values():
            data.episode_ids = [f"{episode}@{repetition}" for episode in data.episode_ids]


def tasks(settings: StudySettings) -> Iterator[TaskKey]:
    """Yield the study's tasks in run order: per fold the networks, the fusion, then the baseline."""
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            for fold in range(settings.folds):
                for model in settings.models:
                    for modality in (*MODALITIES, FUSION):
                        yield TaskKey(protocol, strategy, fold, modality, model)
                for modality in (*MODALITIES, FUSION):
                    yield TaskKey(protocol, strategy, fold, modality, BASELINE)


def run_study_folds(
    datasets: Mapping[str, ModalityDataset],
    splits: StudySplits,
    settings: StudySettings,
    store: FoldStore,
    feature_cache: Path,
) -> dict[str, float]:
    """Run every task that ``store`` does not hold yet; return the wall time per stage (s).

    The times are kept beside the results (``stages.json``): a resumed study adds the time of
    the tasks it runs to that of the tasks that ran before the interruption.
    """
    settings.validate()
    timing = store.root / "stages.json"
    stage_s: dict[str, float] = json.loads(timing.read_text()) if timing.is_file() else {}
    todo = [key for key in tasks(settings) if not store.has(key)]
    started = time.perf_counter()
    features = {m: baseline_features(d, feature_cache) for m, d in datasets.items()} if todo else {}
    if todo:
        stage_s["baseline features"] = stage_s.get("baseline features", 0.0) + time.perf_counter() - started
    with tqdm(total=len(todo), desc="study folds", unit="task") as bar:
        for key in todo:
            bar.set_postfix_str(key.name)
            started = time.perf_counter()
            run_task(key, datasets, features, splits, settings, store)
            stage = key.model if key.modality != FUSION else f"{FUSION} {key.model}"
            stage_s[stage] = stage_s.get(stage, 0.0) + time.perf_counter() - started
            store.root.mkdir(parents=True, exist_ok=True)
            timing.write_text(json.dumps(stage_s))
            bar.update(1)
    return stage_s


def load_study_datasets(bags: Sequence[Path], cache_dir: Path) -> dict[str, ModalityDataset]:
    """Read the samples of a study's bags (one per repetition), episode ids made unique per repetition."""
    datasets = {m: ModalityDataset(m) for m in MODALITIES}
    for repetition, bag in enumerate(bags):
        loaded = load_bags([bag], cache_dir)
        tag_repetition(loaded, repetition)
        for modality, data in loaded.items():
            datasets[modality].extend(data)
    return datasets


def run_task(
    key: TaskKey,
    datasets: Mapping[str, ModalityDataset],
    features: Mapping[str, np.ndarray],
    splits: StudySplits,
    settings: StudySettings,
    store: FoldStore,
) -> None:
    """Run one task and store what it produced."""
    if key.modality == FUSION:
        arrays, info = fuse(key, store, settings)
    else:
        data = datasets[key.modality].select(strategy=key.strategy)
        rows = np.array(datasets[key.modality].strategies) == key.strategy  # select() keeps the order
        parts = fold_parts(
            data, key.protocol, splits.folds(key.protocol, key.strategy, key.modality), key.fold
        )
        if key.model == BASELINE:
            arrays, info = baseline_task(data, features[key.modality][rows], parts, settings.seed)
        else:
            arrays, info = network_task(key, data, parts, settings)
    store.save(key, arrays, info)
    if info.get("test_accuracy") is not None:
        tqdm.write(f"{key.name}: test accuracy {info['test_accuracy']:.3f} ({info['train_time_s']:.1f} s)")


def prior_model(backbone: str) -> str:
    """Return the model name of ``backbone`` started from the study's prior."""
    return f"{backbone}{PRIOR_SUFFIX}"


def stable_digest(*parts: object) -> str:
    """Return a sha256 hex digest of values (the same on any machine and in any process)."""
    return hashlib.sha256("/".join(str(part) for part in parts).encode()).hexdigest()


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
    _, val_probabilities = embedding_set(classifier, subsets["val"])  # for calibration (study_adaptive)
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
