"""The study's calibration and adaptive-probing sections, computed from the stored fold results.

Calibration: each fold's network gets the temperature that fits its validation objects (fold
f + 1), and its test samples are scored before and after (NLL, ECE, reliability diagram). The
tables of the rest of the report stay on the uncalibrated probabilities the networks gave.

Adaptive probing, by object only (by sample an object's other samples train the networks, and
a stop rule on seen objects says little): for every test object of every fold, the three
strategies are replayed offline from the calibrated test probabilities of their own fold models.
Attention and random take their samples in the fixed order v0, t0, a0, v1, ...; adaptive chooses
from the attention samples (4 views and 4 points, the attention plan) by ``core.adaptive``, with
the fold's validation confusion as each modality's likelihood. All three decide by the same
calibrated product, so only the choice of samples differs.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vamat_classify.core import adaptive, calibration
from vamat_classify.core.adaptive import AdaptiveConfig, LikelihoodModel
from vamat_classify.core.evaluation import markdown_table
from vamat_classify.core.plots import plot_budget_curves, plot_reliability
from vamat_classify.core.statistics import Interval, t_interval
from vamat_lab.study.run import MODALITIES, FoldStore, StudySettings, TaskKey

PROTOCOL = "by_object"
STRATEGIES = ("attention", "random", "adaptive")
POOL_STRATEGY = "attention"  # adaptive chooses among the attention plan's samples
#: Thresholds swept to find the fewest probes that reach attention's accuracy at its fixed budget.
THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999, 1.0)


@dataclass(frozen=True)
class FoldModel:
    """One fold's network of one modality after calibration."""

    temperature: float
    fitted: bool
    likelihood: LikelihoodModel
    test: dict[str, tuple[int, list[np.ndarray]]]  # object -> (label, calibrated probabilities by index)
    raw_test: tuple[np.ndarray, np.ndarray]  # (probabilities, labels) as the network gave them


def fold_model(store: FoldStore, key: TaskKey, n_labels: int) -> FoldModel:
    arrays, info = store.load(key)
    val_probabilities = arrays.get("val_probabilities", np.zeros((0, n_labels)))
    val_labels = arrays.get("val_labels", np.zeros(0, np.int64))
    logits = calibration.log_probabilities(val_probabilities)
    temperature, fitted = calibration.fit_temperature(logits, val_labels)
    votes = val_probabilities.argmax(1) if len(val_labels) else np.zeros(0, np.int64)
    likelihood = LikelihoodModel.from_counts(calibration.confusion_matrix(val_labels, votes, n_labels))
    probabilities, labels = arrays["test_probabilities"], arrays["test_labels"]
    calibrated = calibration.apply_temperature(calibration.log_probabilities(probabilities), temperature)
    samples: dict[str, list[tuple[int, int, np.ndarray]]] = {}
    for object_id, sample_key, label, q in zip(
        info["test"]["objects"], info["test"]["keys"], labels, calibrated, strict=True
    ):
        samples.setdefault(object_id, []).append((int(sample_key.rsplit("#", 1)[1]), int(label), q))
    test = {
        o: (rows[0][1], [q for _, _, q in sorted(rows, key=lambda r: r[0])]) for o, rows in samples.items()
    }
    return FoldModel(temperature, fitted, likelihood, test, (probabilities, labels))


def load_models(store: FoldStore, settings: StudySettings, n_labels: int) -> dict[tuple, FoldModel]:
    """(protocol, strategy, fold, modality) -> FoldModel of the report's backbone, from scratch."""
    return {
        (p, s, f, m): fold_model(store, TaskKey(p, s, f, m, settings.backbones[0]), n_labels)
        for p in settings.protocols
        for s in settings.strategies
        for f in range(settings.folds)
        for m in MODALITIES
    }


# -- calibration --------------------------------------------------------------------------------


def calibration_section(
    models: Mapping[tuple, FoldModel], settings: StudySettings, output: Path
) -> tuple[list[str], dict]:
    """The temperatures, test NLL and ECE before and after, and the reliability diagram."""
    rows, metrics = [], []
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            for modality in MODALITIES:
                folds = [models[(protocol, strategy, f, modality)] for f in range(settings.folds)]
                scores = {name: [] for name in ("T", "nll before", "nll after", "ece before", "ece after")}
                for model in folds:
                    probabilities, labels = model.raw_test
                    after = calibration.apply_temperature(
                        calibration.log_probabilities(probabilities), model.temperature
                    )
                    scores["T"].append(model.temperature)
                    scores["nll before"].append(calibration.nll(probabilities, labels))
                    scores["nll after"].append(calibration.nll(after, labels))
                    scores["ece before"].append(calibration.reliability(probabilities, labels).ece)
                    scores["ece after"].append(calibration.reliability(after, labels).ece)
                intervals = {
                    name: t_interval(values, limits=(0.0, np.inf)) for name, values in scores.items()
                }
                metrics.append(
                    {
                        "protocol": protocol,
                        "strategy": strategy,
                        "modality": modality,
                        "fitted": all(m.fitted for m in folds),
                        **{name: i.as_dict() for name, i in intervals.items()},
                    }
                )
                rows.append(
                    [
                        protocol.replace("_", " "),
                        strategy,
                        modality,
                        *(number(intervals[name], 2) for name in scores),
                    ]
                )
    if not any(m.fitted for m in models.values()):
        return [
            "## Calibration",
            f"Not calibrated: no validation fold ({settings.folds} folds; a study needs 3 or more for a fold "
            "to validate while another tests). Every temperature is 1, every likelihood uniform.",
        ], {"fitted": False, "rows": metrics}
    name = "reliability_by_object.png"
    plot_reliability(
        reliability_panels(models, settings),
        "by object: test samples of every fold, before and after temperature scaling",
        output / name,
    )
    return [
        "## Calibration: temperature scaling on validation objects",
        "Each fold's network gets the temperature T that minimises the NLL of its validation fold (the "
        "fold after the test fold: objects it was not trained on); T > 1 softens an over-confident network. "
        "Test NLL and expected calibration error (10 equal-width bins of the top probability) before and "
        "after, mean over folds [95 % interval over folds]. T changes no prediction; the other tables use "
        "the probabilities before scaling. The adaptive stop rule trusts the calibrated ones.",
        markdown_table(
            ["protocol", "strategy", "modality", "T", "NLL before", "NLL after", "ECE before", "ECE after"],
            rows,
        ),
        f"![reliability]({name})",
    ], {"fitted": True, "rows": metrics}


def reliability_panels(models: Mapping[tuple, FoldModel], settings: StudySettings) -> list:
    panels = []
    for modality in MODALITIES:
        before, after, labels = [], [], []
        for (protocol, _, _, m), model in models.items():
            if protocol == PROTOCOL and m == modality:
                probabilities, y = model.raw_test
                before.append(probabilities)
                after.append(
                    calibration.apply_temperature(
                        calibration.log_probabilities(probabilities), model.temperature
                    )
                )
                labels.append(y)
        y = np.concatenate(labels)
        lines = []
        for name, p in (("before", np.concatenate(before)), ("after", np.concatenate(after))):
            bins = calibration.reliability(p, y)
            lines.append((f"{name} (ECE {bins.ece:.3f})", bins.confidence, bins.accuracy))
        panels.append((modality, lines))
    return panels


# -- adaptive probing ---------------------------------------------------------------------------


@dataclass
class Outcome:
    """One strategy on one test object: the decision after each number of probes, and their cost."""

    correct: list[bool]  # index b: decided right after b probes (b = 1..max_probes)
    cost_s: list[float]


def fixed_outcome(
    label: int, pools: Mapping[str, Sequence[np.ndarray]], config: AdaptiveConfig, n_labels: int
) -> Outcome:
    order = adaptive.fixed_order({m: len(pools.get(m, ())) for m in MODALITIES})[: config.max_probes]
    return outcome(
        label, [pools[p.modality][p.rank] for p in order], [p.modality for p in order], config, n_labels
    )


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
    return outcome(
        label,
        [pools[p.modality][p.rank] for p in episode.probes],
        [p.modality for p in episode.probes],
        config,
        n_labels,
    )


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


@dataclass
class Stopped:
    """Adaptive with a threshold on one object: right or wrong, probes, cost, reason, final confidence."""

    correct: bool
    probes: int
    cost_s: float
    reason: str
    posterior: np.ndarray
    label: int


def test_objects(models: Mapping[tuple, FoldModel], strategy: str, fold: int) -> dict[str, tuple[int, dict]]:
    """object -> (label, calibrated pools per modality) of one fold's test objects."""
    out: dict[str, tuple[int, dict]] = {}
    for modality in MODALITIES:
        for object_id, (label, samples) in models[(PROTOCOL, strategy, fold, modality)].test.items():
            out.setdefault(object_id, (label, {}))[1][modality] = samples
    return out


def simulate(
    models: Mapping[tuple, FoldModel], settings: StudySettings, config: AdaptiveConfig, n_labels: int
) -> tuple[dict[str, list[list[Outcome]]], dict[float, list[list[Stopped]]]]:
    """Per fold: every strategy's outcomes on its test objects; adaptive's stops at each threshold."""
    curves: dict[str, list[list[Outcome]]] = {s: [] for s in STRATEGIES}
    stops: dict[float, list[list[Stopped]]] = {t: [] for t in sorted({*THRESHOLDS, config.threshold})}
    for fold in range(settings.folds):
        for strategy in ("attention", "random"):
            objects = test_objects(models, strategy, fold)
            curves[strategy].append(
                [
                    fixed_outcome(label, pools, config, n_labels)
                    for _, (label, pools) in sorted(objects.items())
                ]
            )
        likelihoods = {m: models[(PROTOCOL, POOL_STRATEGY, fold, m)].likelihood for m in MODALITIES}
        objects = sorted(test_objects(models, POOL_STRATEGY, fold).items())
        curves["adaptive"].append(
            [adaptive_outcome(label, pools, likelihoods, config, n_labels) for _, (label, pools) in objects]
        )
        for threshold in stops:
            sure = dataclasses.replace(config, threshold=threshold)
            runs = []
            for _, (label, pools) in objects:
                episode = adaptive.run_episode(sure, pools, likelihoods, n_labels)
                runs.append(
                    Stopped(
                        int(np.argmax(episode.posterior)) == label,
                        len(episode.probes),
                        episode.cost_s,
                        episode.stop_reason,
                        episode.posterior,
                        label,
                    )
                )
            stops[threshold].append(runs)
    return curves, stops


def curve_rows(curves: Mapping[str, list[list[Outcome]]], config: AdaptiveConfig) -> list[dict]:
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
                **{
                    f"stopped_{reason}": sum(r.reason == reason for r in runs)
                    for reason in adaptive.STOP_REASONS
                },
            }
        )
    return rows


def adaptive_section(
    models: Mapping[tuple, FoldModel],
    settings: StudySettings,
    config: AdaptiveConfig,
    n_labels: int,
    output: Path,
) -> tuple[list[str], dict]:
    """Accuracy against probes and cost for the three strategies, and what adaptive's stop rule saves."""
    if PROTOCOL not in settings.protocols:
        return ["## Adaptive probing", "Not run: it needs the by-object protocol."], {}
    curves, stops = simulate(models, settings, config, n_labels)
    rows = curve_rows(curves, config)
    with (output / "budget_curve.csv").open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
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
        output / "budget_curve.png",
    )
    by = {(r["strategy"], r["probes"]): r for r in rows}
    table = [
        [str(b), *(f"{pct(by[(s, b)])} ({by[(s, b)]['mean_cost_s']:.1f} s)" for s in STRATEGIES)]
        for b in range(1, config.max_probes + 1)
    ]
    thresholds = stop_rows(stops)
    target = by[("attention", config.max_probes)]["mean"]
    best = fewest_probes(rows, thresholds, target)
    default = next(r for r in thresholds if r["threshold"] == config.threshold)
    attention_cost = by[("attention", config.max_probes)]["mean_cost_s"]
    at_stop = calibration.reliability(
        np.stack([r.posterior for fold in stops[config.threshold] for r in fold]),
        np.array([r.label for fold in stops[config.threshold] for r in fold]),
    )
    lines = [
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
        "![accuracy against probes and cost](budget_curve.png)",
        f"With its stop rule (stop when the top probability reaches the threshold, at most "
        f"{config.max_probes} probes), adaptive per threshold: accuracy, mean probes and cost per object, "
        "and why it stopped (objects over all folds).",
        markdown_table(
            ["threshold", "accuracy %", "probes", "cost s", *adaptive.STOP_REASONS],
            [
                [
                    f"{r['threshold']:g}",
                    pct(r),
                    f"{r['mean_probes']:.2f}",
                    f"{r['mean_cost_s']:.1f}",
                    *(str(r[f"stopped_{reason}"]) for reason in adaptive.STOP_REASONS),
                ]
                for r in thresholds
            ],
        ),
        saving_sentence(config, target, attention_cost, best, default, at_stop.ece),
    ]
    metrics = {
        "curve": rows,
        "thresholds": thresholds,
        "attention_fixed_accuracy": target,
        "attention_fixed_cost_s": attention_cost,
        "matched": best,
        "posterior_ece_at_stop": at_stop.ece,
        "config": {**dataclasses.asdict(config)},
    }
    return lines, metrics


def fewest_probes(curve: Sequence[dict], thresholds: Sequence[dict], target: float) -> dict | None:
    """The adaptive stop, by a threshold or a probe budget, with the fewest mean probes at ``target``.

    None when no stop reaches it; else a row with ``rule``, ``mean``, ``mean_probes``, ``mean_cost_s``.
    """
    fields = ("mean", "mean_probes", "mean_cost_s")
    options = [{"rule": f"threshold {r['threshold']:g}", **{k: r[k] for k in fields}} for r in thresholds]
    options += [{"rule": f"a budget of {r['probes']} probes", "mean": r["mean"],
                 "mean_probes": float(r["probes"]), "mean_cost_s": r["mean_cost_s"]}
                for r in curve if r["strategy"] == "adaptive"]
    reached = [o for o in options if o["mean"] >= target - 1e-12]
    return min(reached, key=lambda o: (o["mean_probes"], o["mean_cost_s"])) if reached else None


def saving_sentence(config: AdaptiveConfig, target: float, attention_cost: float, best: dict | None,
                    default: dict, ece_at_stop: float) -> str:
    """Say what attention's fixed budget reaches and what adaptive needs for as much."""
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
    fewer = 100 * (1 - default["mean_probes"] / config.max_probes)
    faster = 100 * (1 - default["mean_cost_s"] / attention_cost)
    return out + (
        f" At the default threshold {config.threshold:g} it reaches {pct(default)} % with "
        f"{default['mean_probes']:.2f} probes and {default['mean_cost_s']:.1f} s ({fewer:.0f} % fewer probes "
        f"and {faster:.0f} % less time than attention's budget, {100 * (default['mean'] - target):+.1f} "
        f"points against it); the ECE of its posterior at the stop is {ece_at_stop:.3f} (the product "
        "treats an object's samples as independent, so it is over-confident where they are not).")


def pct(row: Mapping[str, float]) -> str:
    return number(Interval(100 * row["mean"], 100 * row["ci_low"], 100 * row["ci_high"], row["count"]), 1)


def number(interval: Interval, digits: int) -> str:
    if not np.isfinite(interval.mean):
        return "-"
    if not np.isfinite(interval.low):
        return f"{interval.mean:.{digits}f}"
    return f"{interval.mean:.{digits}f} [{interval.low:.{digits}f}, {interval.high:.{digits}f}]"


def write_adaptive_sections(
    store: FoldStore, settings: StudySettings, n_labels: int, output: Path, config: AdaptiveConfig
) -> tuple[list[str], dict]:
    """Both sections' Markdown and their metrics (``metrics.json``'s calibration and adaptive)."""
    models = load_models(store, settings, n_labels)
    calibration_lines, calibration_metrics = calibration_section(models, settings, output)
    adaptive_lines, adaptive_metrics = adaptive_section(models, settings, config, n_labels, output)
    return [*calibration_lines, *adaptive_lines], {
        "calibration": calibration_metrics,
        "adaptive": adaptive_metrics,
    }
