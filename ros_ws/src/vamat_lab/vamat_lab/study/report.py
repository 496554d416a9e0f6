"""Write a study's report: the paper's Tables 2-6 beside vamat's, with intervals, figures and data.

``write_study_report`` writes into the output folder ``report.md``, ``metrics.json``,
``summary.csv``, ``split.json`` and small PNGs (confusion matrices summed over folds, learning
curves per fold, the attention-minus-random intervals). Every number says its protocol.

It computes first (``report_numbers``; the calibration and adaptive sections in ``adaptive``)
and renders after: tables (``report_tables``), figures (``report_plots``), prose (``report_prose``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_classify.core.dataset import ModalityDataset
from vamat_lab.study.adaptive import write_adaptive_sections
from vamat_lab.study.fold_store import FoldStore
from vamat_lab.study.recogniser_section import recogniser_metrics, recogniser_section
from vamat_lab.study.report_format import write_csv
from vamat_lab.study.report_numbers import StudyNumbers, study_numbers
from vamat_lab.study.report_plots import figures, plot_finish
from vamat_lab.study.report_prose import discussion, opening, world_section
from vamat_lab.study.report_tables import (
    answer_section,
    baseline_table,
    finish_section,
    prior_section,
    table_2,
    table_3,
    voting_tables,
)
from vamat_lab.study.results import SUMMARY_COLUMNS, plain, study_labels, summary_rows
from vamat_lab.study.run import StudySplits
from vamat_lab.study.settings import StudySettings

#: The headings every report has, in order (a reader and the tests can rely on them).
SECTIONS = (
    "The answer: attention minus random",
    "Recognisers: every candidate and the selected one",
    "Table 2",
    "Table 3",
    "Table 4",
    "Table 5",
    "Table 6",
    "the signal baseline",
    "Confusion matrices",
    "Calibration",
    "Adaptive probing",
    "Discussion",
    "The world and the settings",
)


def write_study_report(
    output: Path,
    store: FoldStore,
    splits: StudySplits,
    settings: StudySettings,
    datasets: Mapping[str, ModalityDataset],
    *,
    world: dict,
    stages: Mapping[str, float],
    collection: dict,
    finishes: Mapping[str, str] | None = None,
    adaptive: AdaptiveConfig | None = None,
) -> Path:
    """Aggregate the finished folds and write the report, its figures and its data into ``output``.

    ``finishes`` (object -> surface finish, from the simulated world) adds touch by finish;
    ``adaptive`` is the stop rule and costs of the adaptive-probing section (defaults if None).
    """
    output.mkdir(parents=True, exist_ok=True)
    labels = study_labels(store, settings)
    adaptive_lines, adaptive_metrics = write_adaptive_sections(
        store, settings, len(labels), output, adaptive or AdaptiveConfig()
    )
    numbers = study_numbers(store, splits, settings, datasets, labels, finishes)
    sections = [
        *opening(numbers, settings, output.name),
        *answer_section(numbers.differences, settings),
        *recogniser_section(numbers.results, store, settings),
        *table_2(numbers.results, settings),
        *table_3(numbers.times),
        *voting_tables(numbers.results, settings),
        *baseline_table(numbers.results, settings),
        *(
            prior_section(numbers.results, numbers.init_differences, settings, numbers.prior)
            if numbers.prior
            else []
        ),
        *figures(numbers, settings, output),
        *(
            finish_section(numbers.finish, settings, plot_finish(numbers.finish, labels, settings, output))
            if numbers.finish
            else []
        ),
        *adaptive_lines,
        *discussion(numbers.differences, numbers.gaps, settings),
        *world_section(world, stages, collection, settings),
    ]
    (output / "report.md").write_text("\n\n".join(sections) + "\n")
    adaptive_metrics["selected"] = recogniser_metrics(store, settings)
    write_data(output, numbers, splits, settings, world, stages, collection, adaptive_metrics)
    return output / "report.md"


def write_data(
    output: Path,
    numbers: StudyNumbers,
    splits: StudySplits,
    settings: StudySettings,
    world: dict,
    stages: Mapping[str, float],
    collection: dict,
    adaptive_metrics: dict,
) -> None:
    """Write the report's data: ``summary.csv``, ``split.json`` and ``metrics.json``."""
    differences = [*numbers.differences, *numbers.init_differences]
    write_csv(output / "summary.csv", SUMMARY_COLUMNS, summary_rows(numbers.results, differences))
    (output / "split.json").write_text(json.dumps(splits.as_dict()))
    metrics = {
        "settings": settings.as_dict(),
        "collection": collection,
        "world": world,
        "stages_s": dict(stages),
        "samples": numbers.samples,
        "sample_digests": numbers.sample_digests,
        "results": [plain(r) for r in numbers.results],
        "differences": [plain(d) for d in differences],
        **adaptive_metrics,
    }
    (output / "metrics.json").write_text(json.dumps(metrics, indent=1))
