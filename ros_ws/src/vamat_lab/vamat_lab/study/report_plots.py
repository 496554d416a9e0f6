"""Plot the study report's figures into its folder and return the Markdown that shows them.

Confusion matrices summed over folds (the first backbone and the signal baseline, per protocol),
learning curves per fold, the attention-minus-random intervals and touch by surface finish; every
figure is drawn from numbers ``report_numbers`` computed.
"""

from __future__ import annotations

from pathlib import Path

from vamat_classify.core.plots import plot_confusion_grid, plot_fold_curves, plot_intervals
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.report_format import COLUMNS, PROTOCOL_NAMES
from vamat_lab.study.report_numbers import FINISH_PROTOCOL, FinishTable, StudyNumbers
from vamat_lab.study.results import find
from vamat_lab.study.settings import BASELINE, StudySettings


def figures(numbers: StudyNumbers, settings: StudySettings, output: Path) -> list[str]:
    """The section of the confusion matrices and learning curves (and the differences' plot it links)."""
    links = [*plot_confusions(numbers, settings, output), *plot_curves(numbers, settings, output)]
    plot_differences(numbers, output)
    return [
        "## Confusion matrices (rows true, columns predicted, summed over folds) and learning curves",
        *links,
    ]


def plot_confusions(numbers: StudyNumbers, settings: StudySettings, output: Path) -> list[str]:
    """One grid per model and protocol: every strategy (rows) and modality (columns), summed over folds."""
    links = []
    for model in (settings.backbones[0], BASELINE):
        for protocol in settings.protocols:
            panels = [
                [(f"{s} {m}", find(numbers.results, protocol, s, m, model).confusion) for m in COLUMNS]
                for s in settings.strategies
            ]
            name = f"confusion_{protocol}_{model}.png"
            plot_confusion_grid(
                panels,
                numbers.labels,
                f"{model}, {PROTOCOL_NAMES[protocol]}: summed over folds",
                output / name,
            )
            links.append(f"![confusion {protocol} {model}]({name})")
    return links


def plot_curves(numbers: StudyNumbers, settings: StudySettings, output: Path) -> list[str]:
    """The first backbone's learning curves per protocol, one line per fold."""
    model = settings.backbones[0]
    links = []
    for protocol in settings.protocols:
        panels = [
            [(f"{s} {m}", find(numbers.results, protocol, s, m, model).histories) for m in MODALITIES]
            for s in settings.strategies
        ]
        name = f"curves_{protocol}.png"
        plot_fold_curves(panels, f"{model}, {PROTOCOL_NAMES[protocol]}: one line per fold", output / name)
        links.append(f"![learning curves {protocol}]({name})")
    return links


def plot_differences(numbers: StudyNumbers, output: Path) -> None:
    """Attention minus random with its interval over folds (``differences.png``, linked by the answer)."""
    plot_intervals(
        [
            (f"{d.protocol} {d.modality} {d.model}", d.over_folds.mean, d.over_folds.low, d.over_folds.high)
            for d in numbers.differences
        ],
        "attention minus random, 95 % interval over folds",
        "accuracy difference",
        output / "differences.png",
    )


def plot_finish(table: FinishTable, labels: tuple[str, ...], settings: StudySettings, output: Path) -> str:
    """How each finish's touch samples were classified, per model and strategy; return the file's name."""
    panels = [
        [(f"{strategy} {model}", table.confusions[(model, strategy)]) for strategy in settings.strategies]
        for model in table.models
    ]
    name = "touch_by_finish.png"
    plot_confusion_grid(
        panels,
        labels,
        f"touch, {PROTOCOL_NAMES[FINISH_PROTOCOL]}",
        output / name,
        rows=("surface finish", table.finishes),
    )
    return name
