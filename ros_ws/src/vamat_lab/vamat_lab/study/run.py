"""Run a study's folds: every protocol, strategy, fold, backbone and modality, resumable.

For each fold of each protocol (``core.protocols``) and each sampling strategy the study
trains one network per modality and backbone (the paper's recipes), the feature-fusion MLP over
the three backbones' embeddings, and the signal baseline (``core.signal_baseline``) per
modality and fused. What a fold task produces (test probabilities, embeddings, times,
learning curves) is written to a ``FoldStore`` as soon as the task ends; a study run again
with the same settings skips every finished task, so an interrupted study continues where it
stopped and, since every task is seeded on its own, ends with the same numbers.

This module orders the tasks and skips the finished ones; what a task computes is
``fold_tasks``'s, and the settings that decide it ``settings``'s.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.protocols import fold_parts, object_folds, sample_folds
from vamat_classify.core.recognisers import SELECTED
from vamat_classify.dataset_cache import load_bags
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.fold_tasks import baseline_features, baseline_task, fuse, kind_tasks, select_task
from vamat_lab.study.settings import BASELINE, FUSION, StudySettings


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
    """Yield the study's tasks in run order: per fold every model of each modality, the fusions, the baseline.

    ``selected`` follows the candidates it chooses among; a fusion follows its three modalities.
    """
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            for fold in range(settings.folds):
                for modality in MODALITIES:
                    for model in settings.models:
                        yield TaskKey(protocol, strategy, fold, modality, model)
                for model in settings.fused_models:
                    yield TaskKey(protocol, strategy, fold, FUSION, model)
                for modality in (*MODALITIES, FUSION):
                    yield TaskKey(protocol, strategy, fold, modality, BASELINE)


def run_study_folds(
    datasets: Mapping[str, ModalityDataset],
    splits: StudySplits,
    settings: StudySettings,
    store: FoldStore,
    cache: Path,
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
    features = {m: baseline_features(d, cache / "features") for m, d in datasets.items()} if todo else {}
    if todo:
        stage_s["baseline features"] = stage_s.get("baseline features", 0.0) + time.perf_counter() - started
    with tqdm(total=len(todo), desc="study folds", unit="task") as bar:
        for key in todo:
            if store.has(key):  # ``tuned`` also stores ``hybrid``
                bar.update(1)
                continue
            bar.set_postfix_str(key.name)
            started = time.perf_counter()
            run_task(key, datasets, features, splits, settings, store, cache / "prepared")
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
    prepared: Path | None = None,
) -> None:
    """Run one task and store what it produced (a kind's task may produce two models' results).

    ``prepared`` caches the networks' prepared inputs (``tensor_cache``).
    """
    if key.modality == FUSION:
        produced = {key.model: fuse(key, store, settings)}
    elif key.model == SELECTED:
        produced = {key.model: select_task(key, store, settings)}
    else:
        data = datasets[key.modality].select(strategy=key.strategy)
        rows = np.array(datasets[key.modality].strategies) == key.strategy  # select() keeps the order
        parts = fold_parts(
            data, key.protocol, splits.folds(key.protocol, key.strategy, key.modality), key.fold
        )
        hand = features[key.modality][rows]
        if key.model == BASELINE:
            produced = {key.model: baseline_task(data, hand, parts, settings.seed)}
        else:
            produced = kind_tasks(key, data, hand, parts, settings, prepared)
    for model, (arrays, info) in produced.items():
        store.save(replace(key, model=model), arrays, info)
        if info.get("test_accuracy") is not None:
            chosen = f", {info['selected_kind']}" if "selected_kind" in info else ""
            tqdm.write(
                f"{key.protocol}/{key.strategy}/fold{key.fold}/{key.modality}-{model}: test accuracy "
                f"{info['test_accuracy']:.3f} ({info['train_time_s']:.1f} s{chosen})"
            )
