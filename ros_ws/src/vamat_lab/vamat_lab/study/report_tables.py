"""Render the study report's tables: the answer, the paper's Tables 2-6, the baseline, the prior, finishes.

Each section takes numbers already computed (``results``, ``report_numbers``) and returns its
Markdown blocks: a heading, a paragraph that says how to read the table, the table.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from vamat_classify.core.evaluation import markdown_table
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.paper_numbers import PAPER_FUSION, PAPER_TABLE_2, PAPER_VOTING
from vamat_lab.study.report_format import (
    COLUMNS,
    PROTOCOL_NAMES,
    difference_cell,
    pct,
    signed,
    with_interval,
)
from vamat_lab.study.report_numbers import FinishTable, TrainingTime
from vamat_lab.study.results import VOTES, Difference, Result, find
from vamat_lab.study.settings import BASELINE, FUSION, StudySettings, prior_model


def answer_section(differences: Sequence[Difference], settings: StudySettings) -> list[str]:
    """The headline: attention minus random, per protocol, modality and model."""
    rows = [
        [
            PROTOCOL_NAMES[d.protocol],
            d.modality,
            d.model,
            difference_cell(d),
            f"{signed(d.over_objects.mean)} [{signed(d.over_objects.low)}, {signed(d.over_objects.high)}]",
            f"{d.folds_test.p_value:.3f}",
            f"{d.objects_test.p_value:.3f}",
        ]
        for d in differences
    ]
    return [
        "## The answer: attention minus random (accuracy points, one sample)",
        "Paired over the same folds and objects. Intervals: 95 % Student-t over the "
        f"{settings.folds} folds, and 95 % percentile bootstrap over objects of the per-object "
        "differences. p: two-sided sign-flip permutation test over folds and over objects. "
        "By object both strategies test the same objects in each fold; by sample each strategy's "
        "folds hold its own samples, so there the pairing over objects is the one that matches. "
        "A difference whose interval holds 0 is not evidence that either strategy is better.",
        markdown_table(
            [
                "protocol",
                "modality",
                "model",
                "over folds",
                "over objects (bootstrap)",
                "p (folds)",
                "p (objects)",
            ],
            rows,
        ),
        "![attention minus random](differences.png)",
    ]


def table_2(results: Sequence[Result], settings: StudySettings) -> list[str]:
    """One-sample accuracy per protocol, strategy and modality, beside the paper's."""
    model = settings.backbones[0]
    rows = []
    for protocol in settings.protocols:
        for strategy in settings.strategies:
            rows.append(
                [
                    PROTOCOL_NAMES[protocol],
                    strategy,
                    *(with_interval(find(results, protocol, strategy, m, model)) for m in COLUMNS),
                ]
            )
    rows += [
        [
            "paper (ImageNet, random split)",
            s,
            *(f"{PAPER_TABLE_2[s][m]:.1f}" for m in MODALITIES),
            f"{PAPER_FUSION[1]:.1f}" if s == "attention" else "-",
        ]
        for s in settings.strategies
        if s in PAPER_TABLE_2
    ]
    return [
        f"## Table 2: accuracy (%) per strategy and modality, one sample ({model})",
        "Mean over folds [95 % interval over folds]. The paper's fusion figure is its Table 6.",
        markdown_table(["protocol", "strategy", *COLUMNS], rows),
    ]


def table_3(times: Sequence[TrainingTime]) -> list[str]:
    """Accuracy and time per backbone, and the training time against the paper's on a T4."""
    rows = [
        [
            t.backbone,
            t.modality,
            t.strategy,
            PROTOCOL_NAMES[t.protocol],
            with_interval(t.result),
            "-" if t.paper_accuracy is None else f"{t.paper_accuracy:.1f}",
            f"{t.train_s:.1f}",
            f"{t.test_s:.2f}",
            f"{t.train_samples} / {t.all_samples}",
            "-" if t.over_t4 is None else f"{t.over_t4:.3g}",
        ]
        for t in times
    ]
    return [
        "## Table 3: accuracy and time per backbone",
        "Training and test time: mean per fold on this machine's CPU (the paper's on an NVIDIA T4). "
        "*vamat / T4*: one fold's training time scaled to the strategy's whole sample count, over the "
        "paper's training time; the paper does not say how many epochs it trained, so this compares "
        "runs, not hardware.",
        markdown_table(
            [
                "backbone",
                "modality",
                "strategy",
                "protocol",
                "acc %",
                "paper acc %",
                "train s",
                "test s",
                "train / all samples",
                "vamat / T4",
            ],
            rows,
        ),
    ]


def voting_tables(results: Sequence[Result], settings: StudySettings) -> list[str]:
    """Tables 4 and 5 (majority voting per modality and strategy) and 6 (voting with the fusion)."""
    model = settings.backbones[0]
    out = []
    for number, strategy in (("4", "random"), ("5", "attention")):
        if strategy not in settings.strategies:
            continue
        rows = [
            [
                PROTOCOL_NAMES[p],
                str(n),
                *(with_interval(find(results, p, strategy, m, model), n) for m in MODALITIES),
            ]
            for p in settings.protocols
            for n in VOTES
        ]
        rows += [["paper", str(n), *(f"{v:.1f}" for v in PAPER_VOTING[strategy][n])] for n in VOTES]
        out += [
            f"## Table {number}: majority voting over n samples, {strategy} sampling (accuracy %, {model})",
            markdown_table(["protocol", "n", *MODALITIES], rows),
        ]
    rows = [
        [
            PROTOCOL_NAMES[p],
            str(n),
            *(with_interval(find(results, p, s, FUSION, model), n) for s in settings.strategies),
        ]
        for p in settings.protocols
        for n in VOTES
    ]
    rows += [
        [
            "paper",
            str(n),
            *(f"{PAPER_FUSION[n]:.1f}" if s == "attention" else "-" for s in settings.strategies),
        ]
        for n in VOTES
    ]
    out += [
        f"## Table 6: voting with the feature-fusion MLP (accuracy %, {model} embeddings)",
        "The paper does not say which strategy its Table 6 used; it is listed under attention.",
        markdown_table(["protocol", "n", *settings.strategies], rows),
    ]
    return out


def baseline_table(results: Sequence[Result], settings: StudySettings) -> list[str]:
    """The first backbone beside the signal baseline on the same folds."""
    model = settings.backbones[0]
    rows = [
        [
            PROTOCOL_NAMES[p],
            s,
            m,
            with_interval(find(results, p, s, m, model)),
            with_interval(find(results, p, s, m, BASELINE)),
        ]
        for p in settings.protocols
        for s in settings.strategies
        for m in COLUMNS
    ]
    return [
        "## How much of the signal the networks reach: the signal baseline",
        "Hand-made features (images: colour statistics, hue histogram, gradient and orientation "
        "statistics, band-pass texture energies; sound: band energies, band decay rates, spectral "
        "shape) with a standardised multinomial logistic regression, on the same folds; fused: "
        "the three feature vectors concatenated. One sample, accuracy % [95 % interval over folds].",
        markdown_table(["protocol", "strategy", "modality", model, "baseline"], rows),
    ]


def prior_section(
    results: Sequence[Result], differences: Sequence[Difference], settings: StudySettings, info: dict
) -> list[str]:
    """Scratch against the pool prior (``info``: its ``prior_info``): every modality and strategy, paired."""
    source = info["source"]
    pretrained = ", ".join(
        f"{m} {len(e['categories'])} categories, validation accuracy {pct(e['val_accuracy'][-1])} % "
        f"(commonest category {pct(e['chance'])} %)"
        for m, e in info["modalities"].items()
    )
    rows = [
        [
            PROTOCOL_NAMES[d.protocol],
            d.strategy,
            d.modality,
            with_interval(find(results, d.protocol, d.strategy, d.modality, d.model)),
            with_interval(find(results, d.protocol, d.strategy, d.modality, prior_model(d.model))),
            difference_cell(d),
            f"{d.folds_test.p_value:.3f}",
            f"{d.objects_test.p_value:.3f}",
        ]
        for d in differences
    ]
    return [
        "## Scratch against the pool prior",
        f"Each backbone also trained from the prior `{Path(settings.prior).name}`: pretrained on the object "
        f"categories (never the materials) of {source.get('objects', '?')} objects of "
        f"`{source.get('pool', source.get('bags'))}`, {info['settings']['epochs']} epoch(s), "
        f"{info['settings']['samples_per_object']} sample(s) per object and modality ({pretrained}). "
        "Accuracy % of one sample [95 % interval over folds]; prior minus scratch in points, paired over "
        "the same folds, p of the sign-flip test over folds and over objects.",
        markdown_table(
            [
                "protocol",
                "strategy",
                "modality",
                "scratch",
                "prior",
                "prior − scratch",
                "p (folds)",
                "p (objects)",
            ],
            rows,
        ),
    ]


def finish_section(table: FinishTable, settings: StudySettings, image: str) -> list[str]:
    """Touch of unseen objects by the objects' surface finish, with its confusion plot ``image``."""
    keys = [(model, strategy) for model in table.models for strategy in settings.strategies]
    rows = []
    for name in table.finishes:
        row = [name, str(table.objects[name])]
        for model, strategy in keys:
            correct, seen = table.counts[(name, model, strategy)]
            row.append(f"{pct(correct / seen)} ({seen})" if seen else "-")
        rows.append(row)
    return [
        "## Touch by surface finish (unseen objects)",
        "The finish is the simulated world's ground truth, which no classifier sees: what the tactile "
        "sensor can feel of an object is its relief, and the finishes differ in it (glaze, polished "
        "steel, enamel and moulded plastic are smooth; wood grain, cast iron, bisque, textured plastic "
        "and brushed steel are not). Accuracy % of single touch samples (samples), summed over folds.",
        markdown_table(["finish", "objects", *(f"{model} {strategy}" for model, strategy in keys)], rows),
        f"![touch by finish]({image})",
    ]
