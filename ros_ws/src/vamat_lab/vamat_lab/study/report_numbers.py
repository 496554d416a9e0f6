"""Compute every number of the study's report from the finished folds, before a line of it is written.

``study_numbers`` gathers them into one ``StudyNumbers``: the aggregated results and paired
differences (``results``), the training times set against the paper's (Table 3), the networks
against the signal baseline (the discussion) and touch by surface finish. The report's sections
only format and plot what it holds.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vamat_bag.dataset import sample_digests
from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.priors import prior_info
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore
from vamat_lab.study.paper_numbers import PAPER_TABLE_3
from vamat_lab.study.results import (
    Difference,
    Result,
    collect_results,
    find,
    group_confusion,
    init_differences,
    paired_differences,
)
from vamat_lab.study.run import StudySplits
from vamat_lab.study.settings import BASELINE, StudySettings

FINISH_PROTOCOL, FINISH_MODALITY = "by_object", "touch"  # touch by surface finish: of unseen objects


@dataclass(frozen=True)
class TrainingTime:
    """One row of Table 3: a backbone's accuracy and times for one modality, strategy and protocol."""

    backbone: str
    modality: str
    strategy: str
    protocol: str
    result: Result
    paper_accuracy: float | None  # the paper's accuracy %, None where it has none
    train_s: float  # mean training time per fold
    test_s: float  # mean test time per fold
    train_samples: int  # mean training samples per fold
    all_samples: int  # the strategy's samples of the modality
    over_t4: float | None  # one fold's training time scaled to all samples, over the paper's (None: none)


@dataclass(frozen=True)
class NetworkGap:
    """The first backbone's and the signal baseline's one-sample accuracy, mean of the strategies."""

    protocol: str
    modality: str
    network: float
    baseline: float


@dataclass(frozen=True)
class FinishTable:
    """Touch of unseen objects per surface finish: what the tactile sensor felt of each finish."""

    finishes: list[str]  # sorted
    models: tuple[str, str]  # the signal baseline, then the first backbone
    objects: dict[str, int]  # finish -> objects with it
    counts: dict[tuple[str, str, str], tuple[int, int]]  # (finish, model, strategy) -> (correct, seen)
    confusions: dict[tuple[str, str], np.ndarray]  # (model, strategy) -> finishes x predicted labels


@dataclass(frozen=True)
class StudyNumbers:
    """Every number of the report: what its sections format and plot."""

    labels: tuple[str, ...]
    objects: int
    samples: dict[str, dict[str, int]]  # modality -> strategy -> samples
    sample_digests: dict[str, dict[str, dict[str, object]]]  # what was sensed (vamat_bag.dataset)
    results: list[Result]
    differences: list[Difference]  # attention minus random
    init_differences: list[Difference]  # prior minus scratch (none without a prior)
    times: list[TrainingTime]
    gaps: list[NetworkGap]
    finish: FinishTable | None  # None without the objects' finishes or the by-object protocol
    prior: dict | None  # the prior's info (``core.priors.prior_info``), None without a prior


def study_numbers(
    store: FoldStore,
    splits: StudySplits,
    settings: StudySettings,
    datasets: Mapping[str, ModalityDataset],
    labels: tuple[str, ...],
    finishes: Mapping[str, str] | None,
) -> StudyNumbers:
    """Aggregate the finished folds into every number of the report."""
    results = collect_results(store, settings, len(labels))
    samples = {
        m: {s: sum(1 for x in d.strategies if x == s) for s in settings.strategies}
        for m, d in datasets.items()
    }
    return StudyNumbers(
        labels=labels,
        objects=sum(len(fold) for fold in splits.by_object),
        samples=samples,
        sample_digests=sample_digests(
            (m, s, e, i, x) for m, d in datasets.items()
            for s, e, i, x in zip(d.strategies, d.episode_ids, d.indices, d.inputs, strict=True)),
        results=results,
        differences=paired_differences(results, settings),
        init_differences=init_differences(results, settings),
        times=training_times(results, settings, samples),
        gaps=network_gaps(results, settings),
        finish=finish_table(results, store, settings, finishes, len(labels)) if finishes else None,
        prior=prior_info(Path(settings.prior)) if settings.prior else None,
    )


def training_times(
    results: list[Result], settings: StudySettings, samples: Mapping[str, Mapping[str, int]]
) -> list[TrainingTime]:
    """Table 3's rows; the paper trains once on (most of) all samples: one fold's time is scaled to them."""
    rows = []
    for backbone in settings.backbones:
        for modality in MODALITIES:
            for index, strategy in enumerate(settings.strategies):
                paper = PAPER_TABLE_3.get(backbone, {}).get(modality) if index < 2 else None
                for protocol in settings.protocols:
                    r = find(results, protocol, strategy, modality, backbone)
                    total = samples[modality][strategy]
                    train_s = float(np.mean(r.train_time_s))
                    scaled_s = train_s * total / max(float(np.mean(r.train_samples)), 1.0)
                    rows.append(
                        TrainingTime(
                            backbone,
                            modality,
                            strategy,
                            protocol,
                            r,
                            paper[0][index] if paper else None,
                            train_s,
                            float(np.mean(r.test_time_s)),
                            int(np.mean(r.train_samples)),
                            total,
                            scaled_s / paper[1][index] if paper else None,
                        )
                    )
    return rows


def network_gaps(results: list[Result], settings: StudySettings) -> list[NetworkGap]:
    """How close the first backbone comes to the signal baseline, per protocol and modality."""

    def mean_accuracy(protocol: str, modality: str, model: str) -> float:
        runs = [find(results, protocol, s, modality, model) for s in settings.strategies]
        return float(np.mean([r.accuracy().mean for r in runs]))

    return [
        NetworkGap(
            protocol,
            modality,
            mean_accuracy(protocol, modality, settings.backbones[0]),
            mean_accuracy(protocol, modality, BASELINE),
        )
        for protocol in settings.protocols
        for modality in MODALITIES
    ]


def finish_table(
    results: list[Result],
    store: FoldStore,
    settings: StudySettings,
    finishes: Mapping[str, str],
    n_labels: int,
) -> FinishTable | None:
    """Touch accuracy and confusion per surface finish (a truth of the world no classifier sees)."""
    if FINISH_PROTOCOL not in settings.protocols:
        return None
    names = sorted(set(finishes.values()))
    models = (BASELINE, settings.backbones[0])
    members = {name: [o for o, finish in finishes.items() if finish == name] for name in names}
    counts = {}
    for model in models:
        for strategy in settings.strategies:
            per_object = find(results, FINISH_PROTOCOL, strategy, FINISH_MODALITY, model).per_object
            for name in names:
                counts[(name, model, strategy)] = (
                    sum(per_object.get(o, (0, 0))[0] for o in members[name]),
                    sum(per_object.get(o, (0, 0))[1] for o in members[name]),
                )
    confusions = {
        (model, strategy): group_confusion(
            store, settings, (FINISH_PROTOCOL, strategy, FINISH_MODALITY, model), finishes, names, n_labels
        )
        for model in models
        for strategy in settings.strategies
    }
    return FinishTable(names, models, {n: len(m) for n, m in members.items()}, counts, confusions)
