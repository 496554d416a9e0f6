"""Replay the three strategies offline on every by-object test object, from its fold's calibrated networks.

Attention and random take their samples in the fixed order v0, t0, a0, v1, ...; adaptive chooses
from the attention samples (4 views and 4 points, the attention plan) by ``core.adaptive``, with
the fold's validation confusion as each modality's likelihood. All three decide by the same
calibrated product, so only the choice of samples differs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vamat_classify.core import adaptive
from vamat_classify.core.adaptive import AdaptiveConfig, LikelihoodModel
from vamat_common.vocabulary import MODALITIES, STRATEGIES, Strategy
from vamat_lab.study.fold_models import PROTOCOL, FoldModel
from vamat_lab.study.settings import StudySettings

#: Thresholds swept to find the fewest probes that reach attention's accuracy at its fixed budget.
THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999, 1.0)
#: The plan adaptive chooses among (the attention plan's samples).
POOL_STRATEGY = Strategy.ADAPTIVE.traits.planned_as


@dataclass
class Outcome:
    """One strategy on one test object: the decision after each number of probes, and their cost."""

    correct: list[bool]  # index b: decided right after b probes (b = 1..max_probes)
    cost_s: list[float]


@dataclass
class Stopped:
    """Adaptive with a threshold on one object: right or wrong, probes, cost, reason, final confidence."""

    correct: bool
    probes: int
    cost_s: float
    reason: str
    posterior: np.ndarray
    label: int


def outcome(
    label: int,
    samples: Sequence[np.ndarray],
    modalities: Sequence[str],
    config: AdaptiveConfig,
    n_labels: int,
) -> Outcome:
    """Decide after 1..max_probes of ``samples`` (the last decision holds once they run out)."""
    correct, cost = [], []
    for budget in range(1, config.max_probes + 1):
        taken = min(budget, len(samples))
        correct.append(int(np.argmax(adaptive.posterior(samples[:taken], n_labels))) == label)
        cost.append(float(sum(config.costs_s[m] for m in modalities[:taken])))
    return Outcome(correct, cost)


def probed_outcome(
    label: int,
    pools: Mapping[str, Sequence[np.ndarray]],
    probes: Sequence[adaptive.Probe],
    config: AdaptiveConfig,
    n_labels: int,
) -> Outcome:
    """The outcome of taking ``pools``' samples in the order of ``probes``."""
    samples = [pools[p.modality][p.rank] for p in probes]
    return outcome(label, samples, [p.modality for p in probes], config, n_labels)


def fixed_outcome(
    label: int, pools: Mapping[str, Sequence[np.ndarray]], config: AdaptiveConfig, n_labels: int
) -> Outcome:
    """A fixed plan's samples in the order v0, t0, a0, v1, ..., truncated at each budget."""
    order = adaptive.fixed_order({m: len(pools.get(m, ())) for m in MODALITIES})[: config.max_probes]
    return probed_outcome(label, pools, order, config, n_labels)


def adaptive_outcome(
    label: int,
    pools: Mapping[str, Sequence[np.ndarray]],
    likelihoods: Mapping[str, LikelihoodModel],
    config: AdaptiveConfig,
    n_labels: int,
) -> Outcome:
    """Adaptive without a threshold: its order of probes, truncated at each budget."""
    never_sure = dataclasses.replace(config, threshold=1.0)
    episode = adaptive.run_episode(never_sure, pools, likelihoods, n_labels)
    return probed_outcome(label, pools, episode.probes, config, n_labels)


def test_objects(models: Mapping[tuple, FoldModel], strategy: str, fold: int) -> dict[str, tuple[int, dict]]:
    """object -> (label, calibrated pools per modality) of one fold's test objects."""
    out: dict[str, tuple[int, dict]] = {}
    for modality in MODALITIES:
        for object_id, (label, samples) in models[(PROTOCOL, strategy, fold, modality)].test.items():
            out.setdefault(object_id, (label, {}))[1][modality] = samples
    return out


def stopped(label: int, episode: adaptive.Episode) -> Stopped:
    """What an adaptive episode with a threshold did on an object of ``label``."""
    return Stopped(
        int(np.argmax(episode.posterior)) == label,
        len(episode.probes),
        episode.cost_s,
        episode.stop_reason,
        episode.posterior,
        label,
    )


def simulate(
    models: Mapping[tuple, FoldModel], settings: StudySettings, config: AdaptiveConfig, n_labels: int
) -> tuple[dict[str, list[list[Outcome]]], dict[float, list[list[Stopped]]]]:
    """Per fold: every strategy's outcomes on its test objects; adaptive's stops at each threshold."""
    curves: dict[str, list[list[Outcome]]] = {s: [] for s in STRATEGIES}
    stops: dict[float, list[list[Stopped]]] = {t: [] for t in sorted({*THRESHOLDS, config.threshold})}
    for fold in range(settings.folds):
        for strategy in (s for s in STRATEGIES if not s.traits.adaptive):
            objects = test_objects(models, strategy, fold)
            curves[strategy].append(
                [
                    fixed_outcome(label, pools, config, n_labels)
                    for _, (label, pools) in sorted(objects.items())
                ]
            )
        likelihoods = {m: models[(PROTOCOL, POOL_STRATEGY, fold, m)].likelihood for m in MODALITIES}
        objects = sorted(test_objects(models, POOL_STRATEGY, fold).items())
        curves[Strategy.ADAPTIVE].append(
            [adaptive_outcome(label, pools, likelihoods, config, n_labels) for _, (label, pools) in objects]
        )
        for threshold in stops:
            sure = dataclasses.replace(config, threshold=threshold)
            stops[threshold].append(
                [
                    stopped(label, adaptive.run_episode(sure, pools, likelihoods, n_labels))
                    for _, (label, pools) in objects
                ]
            )
    return curves, stops
