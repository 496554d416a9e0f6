"""Aggregate a study's fold results: accuracies with intervals, voting, confusions, paired differences.

Every accuracy is a mean over folds with a 95 % Student-t interval over the folds, and the
pooled accuracy of single samples also has a percentile bootstrap interval over the test
objects. Attention against random is paired: per fold (by object, both strategies test the
same objects in the same fold) and per object (its accuracy under each strategy), each with
an interval and a sign-flip permutation test. ``summary_rows`` flattens it all into the rows of
``summary.csv``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from vamat_classify.core.calibration import confusion_matrix
from vamat_classify.core.statistics import (
    Interval,
    PermutationTest,
    bootstrap_accuracy,
    bootstrap_mean,
    paired_permutation_test,
    t_interval,
)
from vamat_classify.core.voting import voting_accuracy
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.settings import StudySettings, prior_model, stable_digest

VOTES = (1, 3, 5)
VOTING_COMBINATIONS = 10  # random combinations of n samples drawn per test sample (n > 1)
BOOTSTRAP_RESAMPLES = 2000
SUMMARY_COLUMNS = (
    "protocol",
    "strategy",
    "modality",
    "model",
    "init",
    "voted",
    "mean",
    "ci_low",
    "ci_high",
    "folds",
    "bootstrap_low",
    "bootstrap_high",
    "p_value",
)


def seeded(settings: StudySettings, *parts: object) -> np.random.Generator:
    return np.random.default_rng(int(stable_digest(settings.seed, *parts)[:8], 16))


@dataclass
class Result:
    """One model of one modality under one protocol and strategy, over all folds."""

    protocol: str
    strategy: str
    modality: str  # vision, touch, audio or fusion
    model: str  # backbone or "baseline"
    init: str
    fold_accuracy: dict[int, list[float]]  # voted n -> accuracy per fold
    per_object: dict[str, tuple[int, int]]  # object -> (correct, predicted) of single samples
    confusion: np.ndarray  # single samples, summed over folds
    train_time_s: list[float]
    test_time_s: list[float]
    train_samples: list[int]
    test_samples: int
    histories: list[list[dict]] = field(default_factory=list)
    intervals: dict[int, Interval] = field(default_factory=dict)
    bootstrap: Interval | None = None

    def accuracy(self, voted: int = 1) -> Interval:
        return self.intervals[voted]


@dataclass(frozen=True)
class Difference:
    """A paired difference of single-sample accuracy for one protocol, modality and model.

    Attention minus random (``strategy`` "attention-random"), or, for one strategy, a network
    started from a prior minus the same network from scratch (``init`` "prior-scratch").
    """

    protocol: str
    modality: str
    model: str
    init: str
    over_folds: Interval
    over_objects: Interval  # bootstrap over objects of the per-object differences
    folds_test: PermutationTest
    objects_test: PermutationTest
    strategy: str = "attention-random"


def study_labels(store: FoldStore, settings: StudySettings) -> tuple[str, ...]:
    """Return the study's label set as its classifiers learnt it from the bags (each fold keeps it)."""
    key = TaskKey(settings.protocols[0], settings.strategies[0], 0, MODALITIES[0], "baseline")
    return tuple(store.load(key)[1]["labels"])


def collect_results(store: FoldStore, settings: StudySettings, n_classes: int) -> list[Result]:
    """Read every fold result of the study and aggregate it per protocol, strategy, modality and model."""
    results = []
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            for model in (*settings.models, "baseline"):
                for modality in settings.modalities_of(model):
                    results.append(aggregate(store, settings, protocol, strategy, modality, model, n_classes))
    return results


def aggregate(
    store: FoldStore,
    settings: StudySettings,
    protocol: str,
    strategy: str,
    modality: str,
    model: str,
    n_classes: int,
) -> Result:
    folds: dict[int, list[float]] = {n: [] for n in VOTES}
    per_object: dict[str, list[int]] = {}
    confusion = np.zeros((n_classes, n_classes), np.int64)
    result = Result(protocol, strategy, modality, model, "", folds, {}, confusion, [], [], [], 0)
    for fold in range(settings.folds):
        key = TaskKey(protocol, strategy, fold, modality, model)
        arrays, info = store.load(key)
        probabilities, labels = arrays["test_probabilities"], arrays["test_labels"]
        objects = info["test"]["objects"]
        for n in VOTES:
            vote = voting_accuracy(
                probabilities, labels, objects, n, seeded(settings, "vote", key.name, n), VOTING_COMBINATIONS
            )
            folds[n].append(vote.accuracy)
        predicted = probabilities.argmax(1) if len(probabilities) else np.zeros(0, np.int64)
        for object_id, hit in zip(objects, predicted == labels, strict=True):
            counts = per_object.setdefault(object_id, [0, 0])
            counts[0] += int(hit)
            counts[1] += 1
        confusion += confusion_matrix(labels, predicted, n_classes)
        result.init = info["init"]
        result.train_time_s.append(info["train_time_s"])
        result.test_time_s.append(info["test_time_s"])
        result.train_samples.append(len(info["train"]["objects"]) if "train" in info else info["train_sets"])
        result.test_samples += len(labels)
        if info.get("history"):
            result.histories.append(info["history"])
    result.per_object = {o: (c[0], c[1]) for o, c in sorted(per_object.items())}
    result.intervals = {n: t_interval(values, limits=(0.0, 1.0)) for n, values in folds.items()}
    result.bootstrap = bootstrap_accuracy(
        result.per_object,
        seeded(settings, "bootstrap", protocol, strategy, modality, model),
        BOOTSTRAP_RESAMPLES,
    )
    return result


def group_confusion(
    store: FoldStore,
    settings: StudySettings,
    key: tuple[str, str, str, str],
    groups: Mapping[str, str],
    group_names: Sequence[str],
    n_classes: int,
) -> np.ndarray:
    """Return a groups x classes matrix: how one model's test samples of each object group were predicted.

    ``key`` is (protocol, strategy, modality, model); ``groups`` maps an object to its group (a
    property of the world no classifier sees, such as its surface finish), summed over folds.
    """
    protocol, strategy, modality, model = key
    counts = np.zeros((len(group_names), n_classes), np.int64)
    for fold in range(settings.folds):
        arrays, info = store.load(TaskKey(protocol, strategy, fold, modality, model))
        probabilities = arrays["test_probabilities"]
        if not len(probabilities):
            continue
        for object_id, predicted in zip(info["test"]["objects"], probabilities.argmax(1), strict=True):
            counts[group_names.index(groups[object_id]), predicted] += 1
    return counts


def find(results: Sequence[Result], protocol: str, strategy: str, modality: str, model: str) -> Result | None:
    return next(
        (
            r
            for r in results
            if (r.protocol, r.strategy, r.modality, r.model) == (protocol, strategy, modality, model)
        ),
        None,
    )


def paired_differences(results: Sequence[Result], settings: StudySettings) -> list[Difference]:
    """Return attention minus random for every protocol, modality and model both strategies have."""
    out = []
    for protocol in settings.protocols:
        for model in (*settings.models, "baseline"):
            for modality in settings.modalities_of(model):
                attention = find(results, protocol, "attention", modality, model)
                random = find(results, protocol, "random", modality, model)
                if attention is None or random is None:
                    continue
                rng = seeded(settings, "difference", protocol, modality, model)
                out.append(
                    Difference(protocol, modality, model, attention.init, *paired(attention, random, rng))
                )
    return out


def init_differences(results: Sequence[Result], settings: StudySettings) -> list[Difference]:
    """Return prior minus scratch for every protocol, strategy, modality and backbone with a prior run."""
    out = []
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            for backbone in ("tuned",):  # the prior fine-tuned against the same recipe from scratch
                for modality in MODALITIES:
                    prior = find(results, protocol, strategy, modality, prior_model(backbone))
                    scratch = find(results, protocol, strategy, modality, backbone)
                    if prior is None or scratch is None:
                        continue
                    rng = seeded(settings, "prior", protocol, strategy, modality, backbone)
                    out.append(
                        Difference(
                            protocol,
                            modality,
                            backbone,
                            "prior-scratch",
                            *paired(prior, scratch, rng),
                            strategy,
                        )
                    )
    return out


def paired(
    first: Result, second: Result, rng: np.random.Generator
) -> tuple[Interval, Interval, PermutationTest, PermutationTest]:
    """Return first minus second over folds and over objects, with their sign-flip tests."""
    by_fold = np.subtract(first.fold_accuracy[1], second.fold_accuracy[1])
    common = sorted(set(first.per_object) & set(second.per_object))
    by_object = [
        first.per_object[o][0] / first.per_object[o][1] - second.per_object[o][0] / second.per_object[o][1]
        for o in common
    ]
    return (
        t_interval(by_fold, limits=(-1.0, 1.0)),
        bootstrap_mean(by_object, rng, BOOTSTRAP_RESAMPLES),
        paired_permutation_test(by_fold, rng),
        paired_permutation_test(by_object, rng),
    )


def summary_rows(results: Sequence[Result], differences: Sequence[Difference]) -> list[dict]:
    """Return one row per result and voting size, and one per paired difference (``summary.csv``)."""
    rows = []
    for r in results:
        for n in VOTES:
            interval = r.intervals[n]
            boot = r.bootstrap if n == 1 and r.bootstrap else None
            rows.append(
                {
                    "protocol": r.protocol,
                    "strategy": r.strategy,
                    "modality": r.modality,
                    "model": r.model,
                    "init": r.init,
                    "voted": n,
                    "mean": interval.mean,
                    "ci_low": interval.low,
                    "ci_high": interval.high,
                    "folds": interval.count,
                    "bootstrap_low": boot.low if boot else "",
                    "bootstrap_high": boot.high if boot else "",
                    "p_value": "",
                }
            )
    for d in differences:
        rows.append(
            {
                "protocol": d.protocol,
                "strategy": d.strategy,
                "modality": d.modality,
                "model": d.model,
                "init": d.init,
                "voted": 1,
                "mean": d.over_folds.mean,
                "ci_low": d.over_folds.low,
                "ci_high": d.over_folds.high,
                "folds": d.over_folds.count,
                "bootstrap_low": d.over_objects.low,
                "bootstrap_high": d.over_objects.high,
                "p_value": d.folds_test.p_value,
            }
        )
    return rows


def plain(value: object) -> object:
    """Return ``value`` as JSON-ready data: dataclasses as dicts, arrays as lists, keys as strings."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return value
