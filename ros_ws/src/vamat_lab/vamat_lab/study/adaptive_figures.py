"""Compute the adaptive-probing section's numbers from the offline replay (``probing``).

Accuracy after each number of probes per strategy (the budget curve), adaptive with its stop rule
at each threshold, and the fewest mean probes at which adaptive reaches what attention reaches
with its fixed budget: what adaptive saves is measured against that.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vamat_classify.core import calibration
from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_classify.core.statistics import t_interval
from vamat_common.vocabulary import StopReason, Strategy
from vamat_lab.study.fold_models import FoldModel
from vamat_lab.study.probing import Outcome, Stopped, simulate
from vamat_lab.study.settings import StudySettings

#: Why an adaptive episode stops (a fixed plan's ``plan`` never ends one).
STOP_REASONS = (StopReason.CONFIDENT, StopReason.BUDGET, StopReason.EXHAUSTED)


@dataclass(frozen=True)
class AdaptiveFigures:
    """The section's numbers: its curve, its thresholds, and attention's fixed budget they are set against."""

    curve: list[dict]  # per strategy and probes: mean cost and accuracy interval (``budget_curve.csv``)
    thresholds: list[dict]  # per stop threshold: accuracy, mean probes and cost, stops per reason
    attention_accuracy: float  # attention's at its fixed budget: what adaptive has to reach
    attention_cost_s: float  # attention's mean cost per object at its fixed budget
    matched: dict | None  # ``fewest_probes``: the cheapest stop that reaches attention_accuracy
    default: dict  # the thresholds row of the configured threshold
    ece_at_stop: float  # of adaptive's posterior where the configured threshold stops it

    def as_dict(self, config: AdaptiveConfig) -> dict:
        """``metrics.json``'s adaptive section."""
        return {
            "curve": self.curve,
            "thresholds": self.thresholds,
            "attention_fixed_accuracy": self.attention_accuracy,
            "attention_fixed_cost_s": self.attention_cost_s,
            "matched": self.matched,
            "posterior_ece_at_stop": self.ece_at_stop,
            "config": {**dataclasses.asdict(config)},
        }


def adaptive_figures(
    models: Mapping[tuple, FoldModel], settings: StudySettings, config: AdaptiveConfig, n_labels: int
) -> AdaptiveFigures:
    """Replay every by-object test object and reduce it to the section's numbers."""
    curves, stops = simulate(models, settings, config, n_labels)
    curve = curve_rows(curves, config)
    thresholds = stop_rows(stops)
    attention = next(
        r for r in curve if r["strategy"] == Strategy.ATTENTION and r["probes"] == config.max_probes
    )
    at_stop = [r for fold in stops[config.threshold] for r in fold]
    return AdaptiveFigures(
        curve=curve,
        thresholds=thresholds,
        attention_accuracy=attention["mean"],
        attention_cost_s=attention["mean_cost_s"],
        matched=fewest_probes(curve, thresholds, attention["mean"]),
        default=next(r for r in thresholds if r["threshold"] == config.threshold),
        ece_at_stop=calibration.reliability(
            np.stack([r.posterior for r in at_stop]), np.array([r.label for r in at_stop])
        ).ece,
    )


def curve_rows(curves: Mapping[str, list[list[Outcome]]], config: AdaptiveConfig) -> list[dict]:
    """Accuracy (interval over folds) and mean cost per object after 1..max_probes, per strategy."""
    rows = []
    for strategy, folds in curves.items():
        for budget in range(1, config.max_probes + 1):
            accuracy = t_interval(
                [np.mean([o.correct[budget - 1] for o in fold]) for fold in folds if fold], limits=(0.0, 1.0)
            )
            cost = float(np.mean([o.cost_s[budget - 1] for fold in folds for o in fold]))
            rows.append({"strategy": strategy, "probes": budget, "mean_cost_s": cost, **accuracy.as_dict()})
    return rows


def stop_rows(stops: Mapping[float, list[list[Stopped]]]) -> list[dict]:
    """Per threshold: adaptive's accuracy (interval over folds), mean probes and cost, stops per reason."""
    rows = []
    for threshold, folds in stops.items():
        runs = [r for fold in folds for r in fold]
        accuracy = t_interval(
            [np.mean([r.correct for r in fold]) for fold in folds if fold], limits=(0.0, 1.0)
        )
        rows.append(
            {
                "threshold": threshold,
                **accuracy.as_dict(),
                "mean_probes": float(np.mean([r.probes for r in runs])),
                "mean_cost_s": float(np.mean([r.cost_s for r in runs])),
                **{f"stopped_{reason}": sum(r.reason == reason for r in runs) for reason in STOP_REASONS},
            }
        )
    return rows


def fewest_probes(curve: Sequence[dict], thresholds: Sequence[dict], target: float) -> dict | None:
    """The adaptive stop, by a threshold or a probe budget, with the fewest mean probes at ``target``.

    None when no stop reaches it; else a row with ``rule``, ``mean``, ``mean_probes``, ``mean_cost_s``.
    """
    fields = ("mean", "mean_probes", "mean_cost_s")
    options = [{"rule": f"threshold {r['threshold']:g}", **{k: r[k] for k in fields}} for r in thresholds]
    options += [{"rule": f"a budget of {r['probes']} probes", "mean": r["mean"],
                 "mean_probes": float(r["probes"]), "mean_cost_s": r["mean_cost_s"]}
                for r in curve if r["strategy"] == Strategy.ADAPTIVE]
    reached = [o for o in options if o["mean"] >= target - 1e-12]
    return min(reached, key=lambda o: (o["mean_probes"], o["mean_cost_s"])) if reached else None
