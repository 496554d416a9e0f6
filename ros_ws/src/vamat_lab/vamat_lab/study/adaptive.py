"""The study's calibration and adaptive-probing sections, computed from the stored fold results.

Calibration (``calibration_section``): each fold's network gets the temperature that fits its
validation objects (fold f + 1), and its test samples are scored before and after (NLL, ECE,
reliability diagram). The tables of the rest of the report stay on the uncalibrated probabilities
the networks gave.

Adaptive probing, by object only: every test object of every fold is replayed offline from the
calibrated test probabilities of its own fold models (``probing``), reduced to the section's
numbers (``adaptive_figures``) and rendered here: ``budget_curve.csv``, its plot, and the prose.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_classify.core.evaluation import markdown_table
from vamat_classify.core.plots import plot_budget_curves
from vamat_classify.core.statistics import Interval
from vamat_common.vocabulary import STRATEGIES
from vamat_lab.study.adaptive_figures import STOP_REASONS, AdaptiveFigures, adaptive_figures
from vamat_lab.study.calibration_section import calibration_section
from vamat_lab.study.fold_models import PROTOCOL, load_models
from vamat_lab.study.fold_store import FoldStore
from vamat_lab.study.report_format import interval_text, write_csv
from vamat_lab.study.settings import StudySettings

BUDGET_CURVE = "budget_curve"  # the curve's CSV and PNG, beside the report


def write_adaptive_sections(
    store: FoldStore, settings: StudySettings, n_labels: int, output: Path, config: AdaptiveConfig
) -> tuple[list[str], dict]:
    """Both sections' Markdown and their metrics (``metrics.json``'s calibration and adaptive)."""
    models = load_models(store, settings, n_labels)
    calibration_lines, calibration_metrics = calibration_section(models, settings, output)
    if PROTOCOL not in settings.protocols:
        adaptive_lines = ["## Adaptive probing", "Not run: it needs the by-object protocol."]
        adaptive_metrics = {}
    else:
        figures = adaptive_figures(models, settings, config, n_labels)
        write_budget_curve(figures, settings, output)
        adaptive_lines = adaptive_section(figures, settings, config)
        adaptive_metrics = figures.as_dict(config)
    return [*calibration_lines, *adaptive_lines], {
        "calibration": calibration_metrics,
        "adaptive": adaptive_metrics,
    }


def write_budget_curve(figures: AdaptiveFigures, settings: StudySettings, output: Path) -> None:
    """Write the budget curve as ``budget_curve.csv`` and plot it as ``budget_curve.png``."""
    rows = figures.curve
    write_csv(output / f"{BUDGET_CURVE}.csv", list(rows[0]), rows)
    plot_budget_curves(
        [
            (
                s,
                *(
                    np.array([r[k] for r in rows if r["strategy"] == s], np.float64)
                    for k in ("probes", "mean_cost_s", "mean", "ci_low", "ci_high")
                ),
            )
            for s in STRATEGIES
        ],
        f"by object: accuracy of the calibrated product after n probes, 95 % interval over "
        f"{settings.folds} folds",
        output / f"{BUDGET_CURVE}.png",
    )


def adaptive_section(figures: AdaptiveFigures, settings: StudySettings, config: AdaptiveConfig) -> list[str]:
    """Accuracy against probes and cost for the three strategies, and what adaptive's stop rule saves."""
    by = {(r["strategy"], r["probes"]): r for r in figures.curve}
    table = [
        [str(b), *(f"{percent(by[(s, b)])} ({by[(s, b)]['mean_cost_s']:.1f} s)" for s in STRATEGIES)]
        for b in range(1, config.max_probes + 1)
    ]
    return [
        "## Adaptive probing: accuracy against probes and cost",
        "By object. Each test object of each fold, replayed offline from the calibrated test probabilities "
        "of its fold's networks; after n probes every strategy decides by the normalised product of the "
        "calibrated probabilities of its samples (uniform prior). **attention** and **random** take their "
        "samples in the fixed order v0, t0, a0, v1, ...; **adaptive** chooses among the attention plan's "
        "samples the modality with the largest expected information gain per second (mutual information of "
        "material and vote, from the fold's validation confusion), within a modality in plan order. Costs "
        f"per probe: {', '.join(f'{m} {c:g} s' for m, c in config.costs_s.items())}. Accuracy % after n "
        f"probes, mean over {settings.folds} folds [95 % interval over folds], and the mean cost per object.",
        markdown_table(["probes", *STRATEGIES], table),
        f"![accuracy against probes and cost]({BUDGET_CURVE}.png)",
        f"With its stop rule (stop when the top probability reaches the threshold, at most "
        f"{config.max_probes} probes), adaptive per threshold: accuracy, mean probes and cost per object, "
        "and why it stopped (objects over all folds).",
        markdown_table(
            ["threshold", "accuracy %", "probes", "cost s", *STOP_REASONS],
            [
                [
                    f"{r['threshold']:g}",
                    percent(r),
                    f"{r['mean_probes']:.2f}",
                    f"{r['mean_cost_s']:.1f}",
                    *(str(r[f"stopped_{reason}"]) for reason in STOP_REASONS),
                ]
                for r in figures.thresholds
            ],
        ),
        saving_sentence(figures, config),
    ]


def saving_sentence(figures: AdaptiveFigures, config: AdaptiveConfig) -> str:
    """Say what attention's fixed budget reaches and what adaptive needs for as much."""
    target, attention_cost, best = figures.attention_accuracy, figures.attention_cost_s, figures.matched
    out = (f"Attention with its fixed budget ({config.max_probes} probes, {attention_cost:.1f} s per object) "
           f"reaches {100 * target:.1f} % by the same product. ")
    if best and best["mean_probes"] >= config.max_probes:
        out += (f"Adaptive reaches it only when it takes all {config.max_probes} probes ({best['rule']}): "
                "at that accuracy it saves nothing.")
    elif best:
        probes, cost, most = best["mean_probes"], best["mean_cost_s"], config.max_probes
        out += (f"Adaptive reaches at least that with the fewest probes with {best['rule']}: "
                f"{100 * best['mean']:.1f} % with {probes:.2f} probes and {cost:.1f} s per object, a saving "
                f"of {most - probes:.2f} probes ({100 * (1 - probes / most):.0f} %) "
                f"and {attention_cost - cost:.1f} s ({100 * (1 - cost / attention_cost):.0f} %).")
    else:
        out += "Adaptive reaches it at no threshold (mean over folds): at that accuracy it saves nothing."
    default = figures.default
    fewer = 100 * (1 - default["mean_probes"] / config.max_probes)
    faster = 100 * (1 - default["mean_cost_s"] / attention_cost)
    return out + (
        f" At the default threshold {config.threshold:g} it reaches {percent(default)} % with "
        f"{default['mean_probes']:.2f} probes and {default['mean_cost_s']:.1f} s ({fewer:.0f} % fewer probes "
        f"and {faster:.0f} % less time than attention's budget, {100 * (default['mean'] - target):+.1f} "
        f"points against it); the ECE of its posterior at the stop is {figures.ece_at_stop:.3f} (the product "
        "treats an object's samples as independent, so it is over-confident where they are not).")


def percent(row: Mapping[str, float]) -> str:
    """Write a row's accuracy interval (``Interval.as_dict`` fields) in % with one decimal."""
    return interval_text(Interval(row["mean"], row["ci_low"], row["ci_high"], row["count"]), 1, 100.0)
