"""How sure the decision of a whole episode may be: the object-level posterior before and after tempering.

By object, every test object's samples are combined into one posterior: each modality's alone
and all three together (the cell's episode decision over all its samples). "Before" takes the
samples as independent (the plain product of calibrated probabilities); "after" tempers each
modality's samples by the exponent its validation objects chose (``fold_models``). Each row
pools the test objects of every fold: NLL, ECE and the decision's accuracy.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from vamat_classify.core import calibration
from vamat_classify.core.evaluation import markdown_table
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_models import PROTOCOL, FoldModel
from vamat_lab.study.settings import FUSION, StudySettings

ALL = "all three"  # the row of all modalities' samples together


def episode_groups(
    models: Mapping[tuple, FoldModel],
    settings: StudySettings,
    strategy: str,
    modalities: tuple[str, ...],
    tempered: bool,
) -> tuple[list[np.ndarray], list[int]]:
    """Every by-object test object's samples of ``modalities`` (over all folds) and its label."""
    groups, labels = [], []
    for fold in range(settings.folds):
        objects = sorted(models[(PROTOCOL, strategy, fold, MODALITIES[0])].test)
        for object_id in objects:
            samples = []
            for modality in modalities:
                model = models[(PROTOCOL, strategy, fold, modality)]
                if object_id in model.test:
                    samples += model.test[object_id][1] if tempered else model.untempered[object_id]
            if samples:
                groups.append(np.stack(samples))
                labels.append(models[(PROTOCOL, strategy, fold, modalities[0])].test[object_id][0])
    return groups, labels


def object_rows(models: Mapping[tuple, FoldModel], settings: StudySettings) -> list[dict]:
    """Per strategy and modality (and all three): objects, exponent, NLL, ECE, accuracy before and after."""
    rows = []
    for strategy in settings.strategies:
        for name, modalities in [*((m, (m,)) for m in MODALITIES), (ALL, MODALITIES)]:
            row: dict = {"strategy": strategy, "modality": FUSION if name == ALL else name}
            for when, tempered in (("before", False), ("after", True)):
                groups, labels = episode_groups(models, settings, strategy, modalities, tempered)
                posterior = calibration.object_posteriors(groups)
                truth = np.asarray(labels, np.int64)
                row |= {
                    "objects": len(labels),
                    f"nll {when}": calibration.nll(posterior, truth),
                    f"ece {when}": calibration.reliability(posterior, truth).ece,
                    f"accuracy {when}": float((posterior.argmax(1) == truth).mean()) if len(truth) else 0.0,
                }
            exponents = [
                models[(PROTOCOL, strategy, f, m)].exponent for f in range(settings.folds) for m in modalities
            ]
            row["exponent"] = float(np.mean(exponents))
            rows.append(row)
    return rows


def object_calibration_section(
    models: Mapping[tuple, FoldModel], settings: StudySettings
) -> tuple[list[str], list]:
    """The section's Markdown and its rows (``metrics.json``'s calibration ``objects``)."""
    rows = object_rows(models, settings)
    table = [
        [
            r["strategy"],
            ALL if r["modality"] == FUSION else r["modality"],
            str(r["objects"]),
            f"{r['exponent']:.2f}",
            *(f"{r[f'{score} {when}']:.3f}" for score in ("nll", "ece") for when in ("before", "after")),
            f"{100 * r['accuracy after']:.1f}",
        ]
        for r in rows
    ]
    return [
        "### The posterior of a whole episode",
        "By object: each test object's samples combined into one posterior, per modality and all three "
        "together (the episode decision over all its samples). *Before*: the product of the calibrated "
        "samples, as if independent; *after*: each modality's samples tempered by the exponent a (mean "
        "over folds) that minimises the NLL of its validation objects' posteriors. Test objects of every "
        "fold pooled. Tempering changes no single-modality decision; accuracy is the decision's, after.",
        markdown_table(
            [
                "strategy",
                "modality",
                "objects",
                "a",
                "NLL before",
                "NLL after",
                "ECE before",
                "ECE after",
                "accuracy %",
            ],
            table,
        ),
    ], rows
