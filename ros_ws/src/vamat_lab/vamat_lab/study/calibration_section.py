"""The study's calibration section: temperatures, test NLL and ECE before and after, reliability diagrams.

``calibration_rows`` and ``reliability_panels`` compute; ``calibration_section`` renders. The
tables of the rest of the report stay on the uncalibrated probabilities the networks gave.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vamat_classify.core import calibration
from vamat_classify.core.evaluation import markdown_table
from vamat_classify.core.plots import plot_reliability
from vamat_classify.core.statistics import Interval, t_interval
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_models import PROTOCOL, FoldModel
from vamat_lab.study.object_calibration import object_calibration_section
from vamat_lab.study.report_format import interval_text
from vamat_lab.study.settings import StudySettings

#: What each fold scores, in the table's order: the temperature, then NLL and ECE before and after it.
SCORES = ("T", "nll before", "nll after", "ece before", "ece after")
RELIABILITY_IMAGE = "reliability_by_object.png"


@dataclass(frozen=True)
class CalibrationRow:
    """One protocol, strategy and modality: each score's mean over folds with its interval."""

    protocol: str
    strategy: str
    modality: str
    fitted: bool  # every fold had a validation fold to fit its temperature on
    scores: dict[str, Interval]  # SCORES -> interval over folds

    def as_dict(self) -> dict:
        return {
            "protocol": self.protocol,
            "strategy": self.strategy,
            "modality": self.modality,
            "fitted": self.fitted,
            **{name: i.as_dict() for name, i in self.scores.items()},
        }


def fold_scores(folds: Sequence[FoldModel]) -> dict[str, list[float]]:
    """Each fold's temperature and its test NLL and ECE before and after scaling."""
    scores: dict[str, list[float]] = {name: [] for name in SCORES}
    for model in folds:
        probabilities, labels = model.raw_test
        after = model.calibrated_test()
        scores["T"].append(model.temperature)
        scores["nll before"].append(calibration.nll(probabilities, labels))
        scores["nll after"].append(calibration.nll(after, labels))
        scores["ece before"].append(calibration.reliability(probabilities, labels).ece)
        scores["ece after"].append(calibration.reliability(after, labels).ece)
    return scores


def calibration_rows(models: Mapping[tuple, FoldModel], settings: StudySettings) -> list[CalibrationRow]:
    """Score every protocol, strategy and modality over its folds."""
    rows = []
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            for modality in MODALITIES:
                folds = [models[(protocol, strategy, f, modality)] for f in range(settings.folds)]
                scores = {
                    name: t_interval(values, limits=(0.0, np.inf))
                    for name, values in fold_scores(folds).items()
                }
                fitted = all(m.fitted for m in folds)
                rows.append(CalibrationRow(protocol, strategy, modality, fitted, scores))
    return rows


def reliability_panels(models: Mapping[tuple, FoldModel]) -> list:
    """Per modality, the reliability of the pooled by-object test samples before and after scaling."""
    panels = []
    for modality in MODALITIES:
        chosen = [
            model for (protocol, _, _, m), model in models.items() if protocol == PROTOCOL and m == modality
        ]
        y = np.concatenate([model.raw_test[1] for model in chosen])
        lines = []
        for name, p in (
            ("before", np.concatenate([model.raw_test[0] for model in chosen])),
            ("after", np.concatenate([model.calibrated_test() for model in chosen])),
        ):
            bins = calibration.reliability(p, y)
            lines.append((f"{name} (ECE {bins.ece:.3f})", bins.confidence, bins.accuracy))
        panels.append((modality, lines))
    return panels


def calibration_section(
    models: Mapping[tuple, FoldModel], settings: StudySettings, output: Path
) -> tuple[list[str], dict]:
    """The section's Markdown and its metrics (``metrics.json``'s calibration), plotting the diagram."""
    rows = calibration_rows(models, settings)
    metrics = [row.as_dict() for row in rows]
    if not any(m.fitted for m in models.values()):
        return [
            "## Calibration",
            f"Not calibrated: no validation fold ({settings.folds} folds; a study needs 3 or more for a fold "
            "to validate while another tests). Every temperature is 1, every likelihood uniform.",
        ], {"fitted": False, "rows": metrics}
    object_lines, object_metrics = (
        object_calibration_section(models, settings) if PROTOCOL in settings.protocols else ([], [])
    )
    plot_reliability(
        reliability_panels(models),
        "by object: test samples of every fold, before and after temperature scaling",
        output / RELIABILITY_IMAGE,
    )
    table = [
        [
            row.protocol.replace("_", " "),
            row.strategy,
            row.modality,
            *(interval_text(row.scores[name], 2) for name in SCORES),
        ]
        for row in rows
    ]
    return [
        "## Calibration: temperature scaling on validation objects",
        "Of the selected recognisers (the cell's). Each fold's recogniser gets the temperature T that "
        "minimises the NLL of its validation fold (the fold after the test fold: objects it was not trained "
        "on); T > 1 softens an over-confident recogniser. "
        "Test NLL and expected calibration error (10 equal-width bins of the top probability) before and "
        "after, mean over folds [95 % interval over folds]. T changes no prediction; the other tables use "
        "the probabilities before scaling. The adaptive stop rule trusts the calibrated ones.",
        markdown_table(
            ["protocol", "strategy", "modality", "T", "NLL before", "NLL after", "ECE before", "ECE after"],
            table,
        ),
        f"![reliability]({RELIABILITY_IMAGE})",
        *object_lines,
    ], {"fitted": True, "rows": metrics, "objects": object_metrics}
