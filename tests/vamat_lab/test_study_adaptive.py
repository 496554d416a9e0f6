"""The study's calibration and adaptive sections on fold results made by hand (no training)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_classify.core.calibration import apply_temperature
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.adaptive import write_adaptive_sections
from vamat_lab.study.fold_models import load_models
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.probing import simulate
from vamat_lab.study.settings import StudySettings

N_LABELS = 3
SETTINGS = StudySettings(folds=3, protocols=("by_object",))
SHARPNESS = {"vision": 1.0, "touch": 0.5, "audio": 2.0}  # audio tells materials apart best
COUNTS = {"attention": 4, "random": 6}


def over_confident(rng: np.random.Generator, labels: np.ndarray, modality: str) -> np.ndarray:
    """Over-confident probabilities: logits of the modality's signal plus noise, times 3."""
    logits = rng.normal(size=(len(labels), N_LABELS)) * 1.5
    logits[np.arange(len(labels)), labels] += SHARPNESS[modality]
    return apply_temperature(logits, 1 / 3)


def fake_store(root: Path, folds: int) -> FoldStore:
    """Every fold of both strategies and modalities: 2 test objects per material, and as many to validate."""
    rng = np.random.default_rng(0)
    store = FoldStore(root)
    for strategy, count in COUNTS.items():
        for fold in range(folds):
            for modality in MODALITIES:
                objects = [f"f{fold}_m{k}_{i}" for k in range(N_LABELS) for i in range(2)]
                rows = [(o, i) for o in objects for i in range(count)]
                labels = np.array([int(o.split("_m")[1][0]) for o, _ in rows])
                arrays = {"test_probabilities": over_confident(rng, labels, modality), "test_labels": labels}
                if folds >= 3:
                    arrays |= {
                        "val_probabilities": over_confident(rng, labels, modality),
                        "val_labels": labels,
                    }
                info = {
                    "test": {
                        "objects": [o for o, _ in rows],
                        "keys": [f"{o}:{strategy}#{i}" for o, i in rows],
                    },
                    "val": {"objects": [f"v{o}" for o, _ in rows] if folds >= 3 else []},
                    "labels": ["a", "b", "c"],
                }
                store.save(TaskKey("by_object", strategy, fold, modality, "selected"), arrays, info)
    return store


def test_calibration_softens_over_confident_networks_and_the_report_says_so(tmp_path: Path):
    store = fake_store(tmp_path / "folds", 3)
    lines, metrics = write_adaptive_sections(store, SETTINGS, N_LABELS, tmp_path, AdaptiveConfig())
    text = "\n".join(lines)
    assert "## Calibration: temperature scaling" in text and "## Adaptive probing" in text
    assert metrics["calibration"]["fitted"]
    rows = metrics["calibration"]["rows"]
    for row in rows:
        assert row["T"]["mean"] > 1.5  # made 3 times sharper
        assert row["nll after"]["mean"] < row["nll before"]["mean"]
    # 24 test samples a fold make one row's ECE noisy; over all rows it must fall
    assert np.mean([r["ece after"]["mean"] for r in rows]) < np.mean([r["ece before"]["mean"] for r in rows])
    for figure in ("reliability_by_object.png", "budget_curve.png"):
        assert (tmp_path / figure).stat().st_size > 1000 and f"]({figure})" in text
    assert (tmp_path / "budget_curve.csv").read_text().startswith("strategy,probes,mean_cost_s,mean")
    assert np.isfinite(metrics["adaptive"]["posterior_ece_at_stop"])


def test_adaptive_without_a_threshold_equals_attention_when_it_has_used_the_whole_plan(tmp_path: Path):
    store = fake_store(tmp_path, 3)
    models = load_models(store, SETTINGS, N_LABELS)
    curves, _ = simulate(models, SETTINGS, AdaptiveConfig(), N_LABELS)
    for attention, adaptive in zip(curves["attention"], curves["adaptive"], strict=True):
        assert [o.correct[-1] for o in attention] == [o.correct[-1] for o in adaptive]
        assert [o.cost_s[-1] for o in attention] == [o.cost_s[-1] for o in adaptive] == [32.0] * len(adaptive)


def test_adaptive_chooses_the_informative_modality_first(tmp_path: Path):
    store = fake_store(tmp_path, 3)
    models = load_models(store, SETTINGS, N_LABELS)
    curves, stops = simulate(models, SETTINGS, AdaptiveConfig(), N_LABELS)
    first_cost = {o.cost_s[0] for fold in curves["adaptive"] for o in fold}
    assert first_cost <= {1.0, 3.0}  # a view or a strike: touch says little per second
    default = [r for fold in stops[0.95] for r in fold]
    assert {r.reason for r in default} <= {"confident", "budget"}
    assert np.mean([r.probes for r in default]) < 12


def test_two_folds_have_no_validation_and_the_report_says_it_is_not_calibrated(tmp_path: Path):
    settings = StudySettings(folds=2, protocols=("by_object",))
    store = fake_store(tmp_path, 2)
    lines, metrics = write_adaptive_sections(store, settings, N_LABELS, tmp_path, AdaptiveConfig())
    assert not metrics["calibration"]["fitted"]
    assert "Not calibrated: no validation fold (2 folds" in "\n".join(lines)
    assert metrics["adaptive"]["curve"]  # adaptive still runs: every gain 0, cheapest first


@pytest.mark.parametrize("threshold", [0.95])
def test_the_saving_is_measured_against_attentions_fixed_budget(tmp_path: Path, threshold: float):
    store = fake_store(tmp_path, 3)
    _, metrics = write_adaptive_sections(
        store, SETTINGS, N_LABELS, tmp_path, AdaptiveConfig(threshold=threshold)
    )
    adaptive = metrics["adaptive"]
    assert adaptive["attention_fixed_cost_s"] == 32.0
    if adaptive["matched"]:
        assert adaptive["matched"]["mean"] >= adaptive["attention_fixed_accuracy"]
        assert adaptive["matched"]["mean_probes"] <= 12


def test_the_fewest_probes_come_from_a_threshold_or_a_budget():
    from vamat_lab.study.adaptive_figures import fewest_probes

    curve = [{"strategy": "adaptive", "probes": b, "mean": m, "mean_cost_s": 2.0 * b}
             for b, m in ((4, 0.40), (8, 0.55), (12, 0.55))]
    thresholds = [{"threshold": 0.9, "mean": 0.50, "mean_probes": 5.0, "mean_cost_s": 9.0},
                  {"threshold": 0.99, "mean": 0.56, "mean_probes": 9.5, "mean_cost_s": 20.0}]
    assert fewest_probes(curve, thresholds, 0.55)["rule"] == "a budget of 8 probes"
    assert fewest_probes(curve, thresholds, 0.56)["rule"] == "threshold 0.99"
    assert fewest_probes(curve, thresholds, 0.60) is None
