"""The study's recogniser section: every candidate kind per modality and protocol, and the one selected.

Each fold chooses its recogniser on its validation objects only (``fold_tasks.select_task``); the
``selected`` row is what that choice gives on the test objects, the recogniser the cell would
ship. The logistic baseline is the yardstick every kind is measured against.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from vamat_classify.core.evaluation import markdown_table
from vamat_classify.core.recognisers import KINDS, SELECTED
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.report_format import PROTOCOL_NAMES, with_interval
from vamat_lab.study.results import Result, find
from vamat_lab.study.settings import BASELINE, StudySettings


def selected_kinds(
    store: FoldStore, settings: StudySettings, protocol: str, strategy: str, modality: str
) -> list[str]:
    """The kind each fold's validation objects chose, in fold order."""
    return [
        store.load(TaskKey(protocol, strategy, fold, modality, SELECTED))[1]["selected_kind"]
        for fold in range(settings.folds)
    ]


def model_title(model: str, settings: StudySettings) -> str:
    if model in settings.backbones:
        return f"paper ({model})"
    return BASELINE if model == BASELINE else model


def recogniser_metrics(store: FoldStore, settings: StudySettings) -> dict:
    """``metrics.json``'s ``selected``: per protocol, strategy and modality, the kind of every fold."""
    return {
        protocol: {
            strategy: {m: selected_kinds(store, settings, protocol, strategy, m) for m in MODALITIES}
            for strategy in settings.strategies
        }
        for protocol in settings.protocols
    }


def recogniser_section(results: Sequence[Result], store: FoldStore, settings: StudySettings) -> list[str]:
    """Per protocol: a table of every candidate's accuracy (one sample) per modality and strategy."""
    models = (settings.backbones[0], *settings.kinds, SELECTED, BASELINE)
    columns = [f"{m} {s}" for m in MODALITIES for s in settings.strategies]
    lines = [
        "## Recognisers: every candidate and the selected one",
        "Accuracy % of one sample, mean over folds [95 % interval over folds]. Every kind trains on the "
        "fold's training objects; each fold's validation objects choose the kind it ships (`selected`, the "
        "cell's choice), its test objects only test. Kinds: "
        + "; ".join(
            f"**{k.name}**: {k.summary}" for k in KINDS.values() if k.name in (*settings.kinds, "paper")
        )
        + "; **baseline**: the study's logistic regression on the hand-made features.",
    ]
    for protocol in settings.protocols:
        rows = [
            [
                model_title(model, settings),
                *(
                    with_interval(find(results, protocol, s, m, model))
                    for m in MODALITIES
                    for s in settings.strategies
                ),
            ]
            for model in models
        ]
        chosen = [
            f"{m} {s}: "
            + ", ".join(
                f"{k} {n}" for k, n in Counter(selected_kinds(store, settings, protocol, s, m)).most_common()
            )
            for m in MODALITIES
            for s in settings.strategies
        ]
        lines += [
            f"### {PROTOCOL_NAMES[protocol]}",
            markdown_table(["recogniser", *columns], rows),
            f"Folds choosing each kind: {'; '.join(chosen)}.",
        ]
    return lines
