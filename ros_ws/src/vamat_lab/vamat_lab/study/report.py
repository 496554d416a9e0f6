"""Write a study's report: the paper's Tables 2-6 beside vamat's, with intervals, figures and data.

``write_study_report`` writes into the output folder ``report.md``, ``metrics.json``,
``summary.csv``, ``split.json`` and small PNGs (confusion matrices summed over folds, learning
curves per fold, the attention-minus-random intervals). Every number says its protocol.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import yaml

from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.evaluation import markdown_table
from vamat_classify.core.plots import plot_confusion_grid, plot_fold_curves, plot_intervals
from vamat_classify.core.priors import prior_info
from vamat_lab.study.adaptive import write_adaptive_sections
from vamat_lab.study.results import (
    SUMMARY_COLUMNS,
    VOTES,
    Difference,
    Result,
    collect_results,
    find,
    group_confusion,
    init_differences,
    paired_differences,
    plain,
    study_labels,
    summary_rows,
)
from vamat_lab.study.run import (
    BASELINE,
    FUSION,
    MODALITIES,
    FoldStore,
    StudySettings,
    StudySplits,
    prior_model,
)

#: The paper's numbers (reference/benchmarks.md): ObjectFolder objects, ImageNet-pretrained networks,
#: a random split of the samples (the by-sample protocol, most likely), no intervals given.
PAPER_TABLE_2 = {
    "attention": {"vision": 81.5, "touch": 74.21, "audio": 98.91},
    "random": {"vision": 66.1, "touch": 66.38, "audio": 94.87},
}
PAPER_VOTING = {
    "random": {1: (70.27, 66.33, 94.87), 3: (86.49, 71.75, 95.80), 5: (87.84, 76.67, 97.22)},
    "attention": {1: (81.63, 74.21, 98.91), 3: (91.84, 84.65, 99.20), 5: (91.84, 88.33, 100.0)},
}
PAPER_FUSION = {1: 98.92, 3: 99.58, 5: 100.0}
#: Table 3: accuracy (%) and training time (s, NVIDIA T4) per backbone, attention / random.
PAPER_TABLE_3 = {
    "resnet18": {
        "vision": ((81.50, 66.10), (1401, 1520)),
        "touch": ((74.21, 66.38), (649, 976)),
        "audio": ((98.91, 94.87), (2587, 2731)),
    },
    "densenet121": {
        "vision": ((92.07, 88.38), (2105, 2578)),
        "touch": ((65.48, 61.04), (1135, 1646)),
        "audio": ((97.61, 88.88), (3206, 3710)),
    },
    "efficientnet_b0": {
        "vision": ((89.01, 76.38), (1565, 1975)),
        "touch": ((71.26, 69.12), (655, 992)),
        "audio": ((94.61, 90.18), (2100, 2501)),
    },
}
PROTOCOL_NAMES = {"by_object": "by object (unseen objects)", "by_sample": "by sample (seen objects)"}
COLUMNS = (*MODALITIES, FUSION)
#: The headings every report has, in order (a reader and the tests can rely on them).
SECTIONS = (
    "The answer: attention minus random",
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


def pct(value: float) -> str:
    return "-" if not np.isfinite(value) else f"{100.0 * value:.1f}"


def with_interval(result: Result | None, voted: int = 1) -> str:
    if result is None:
        return "-"
    interval = result.accuracy(voted)
    if not np.isfinite(interval.low):
        return pct(interval.mean)
    return f"{pct(interval.mean)} [{pct(interval.low)}, {pct(interval.high)}]"


def signed(value: float) -> str:
    return "-" if not np.isfinite(value) else f"{100.0 * value:+.1f}"


def difference_cell(d: Difference) -> str:
    folds = d.over_folds
    bounds = f" [{signed(folds.low)}, {signed(folds.high)}]" if np.isfinite(folds.low) else ""
    return f"{signed(folds.mean)}{bounds}"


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


def table_3(
    results: Sequence[Result], settings: StudySettings, datasets: Mapping[str, ModalityDataset]
) -> list[str]:
    """Accuracy and time per backbone, and the training time against the paper's on a T4."""
    rows = []
    for backbone in settings.backbones:
        for modality in MODALITIES:
            for index, strategy in enumerate(settings.strategies):
                paper = PAPER_TABLE_3.get(backbone, {}).get(modality)
                for protocol in settings.protocols:
                    r = find(results, protocol, strategy, modality, backbone)
                    total = sum(1 for s in datasets[modality].strategies if s == strategy)
                    train_s = float(np.mean(r.train_time_s))
                    # the paper trains once on (most of) all samples: scale one fold's time to all of them
                    scaled_s = train_s * total / max(float(np.mean(r.train_samples)), 1.0)
                    paper_s = paper[1][index] if paper and index < 2 else float("nan")
                    rows.append(
                        [
                            backbone,
                            modality,
                            strategy,
                            PROTOCOL_NAMES[protocol],
                            with_interval(r),
                            f"{paper[0][index]:.1f}" if paper and index < 2 else "-",
                            f"{train_s:.1f}",
                            f"{np.mean(r.test_time_s):.2f}",
                            f"{int(np.mean(r.train_samples))} / {total}",
                            f"{scaled_s / paper_s:.3g}" if np.isfinite(paper_s) else "-",
                        ]
                    )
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


def figures(
    results: Sequence[Result],
    differences: Sequence[Difference],
    settings: StudySettings,
    output: Path,
    labels: Sequence[str],
) -> list[str]:
    out = []
    for model in (settings.backbones[0], BASELINE):
        for protocol in settings.protocols:
            panels = [
                [(f"{s} {m}", find(results, protocol, s, m, model).confusion) for m in COLUMNS]
                for s in settings.strategies
            ]
            name = f"confusion_{protocol}_{model}.png"
            plot_confusion_grid(
                panels, labels, f"{model}, {PROTOCOL_NAMES[protocol]}: summed over folds", output / name
            )
            out.append(f"![confusion {protocol} {model}]({name})")
    for protocol in settings.protocols:
        panels = [
            [(f"{s} {m}", find(results, protocol, s, m, settings.backbones[0]).histories) for m in MODALITIES]
            for s in settings.strategies
        ]
        name = f"curves_{protocol}.png"
        plot_fold_curves(
            panels, f"{settings.backbones[0]}, {PROTOCOL_NAMES[protocol]}: one line per fold", output / name
        )
        out.append(f"![learning curves {protocol}]({name})")
    plot_intervals(
        [
            (f"{d.protocol} {d.modality} {d.model}", d.over_folds.mean, d.over_folds.low, d.over_folds.high)
            for d in differences
        ],
        "attention minus random, 95 % interval over folds",
        "accuracy difference",
        output / "differences.png",
    )
    return [
        "## Confusion matrices (rows true, columns predicted, summed over folds) and learning curves",
        *out,
    ]


def verdict(d: Difference) -> str:
    """Say in words what a paired difference shows: both intervals must agree for a finding."""
    sides = [1 if i.low > 0 else -1 if i.high < 0 else 0 for i in (d.over_folds, d.over_objects)]
    better = "attention" if sum(sides) > 0 else "random"
    if sides[0] == sides[1] != 0:
        finding = f"{better} is better (both intervals exclude 0)"
    elif any(sides) and 0 in sides:
        finding = f"weak evidence that {better} is better (one of the two intervals excludes 0)"
    elif any(sides):
        finding = "the two intervals disagree in direction: no finding"
    else:
        finding = "no difference can be told from noise"
    return (
        f"attention minus random {signed(d.over_folds.mean)} points (p = {d.folds_test.p_value:.3f} over "
        f"folds, {d.objects_test.p_value:.3f} over objects): {finding}."
    )


def discussion(
    differences: Sequence[Difference], results: Sequence[Result], settings: StudySettings
) -> list[str]:
    """Say what the numbers show, generated from them, and why they differ from the paper's."""
    lines = [
        f"- {PROTOCOL_NAMES[d.protocol]}, {d.modality}: {verdict(d)}"
        for d in differences
        if d.model == settings.backbones[0]
    ]
    gaps = []
    for protocol in settings.protocols:
        for modality in MODALITIES:
            net = np.mean(
                [
                    find(results, protocol, s, modality, settings.backbones[0]).accuracy().mean
                    for s in settings.strategies
                ]
            )
            base = np.mean(
                [find(results, protocol, s, modality, BASELINE).accuracy().mean for s in settings.strategies]
            )
            gaps.append(
                f"{modality} {PROTOCOL_NAMES[protocol]}: network {pct(net)} %, baseline {pct(base)} %"
            )
    lines.append(
        f"- With {settings.folds} folds the smallest p a sign-flip test over folds can give is "
        f"2 / 2^{settings.folds} = {2 / 2**settings.folds:.4f}; the test over objects resolves finer."
    )
    return [
        "## Discussion",
        "\n".join(lines),
        "- Networks against the signal baseline (mean of both strategies): " + "; ".join(gaps) + ".",
        "- Why the numbers differ from the paper's: the paper fine-tunes ImageNet weights, which cannot be "
        "loaded here, so every network starts from scratch on a few hundred samples; its objects are "
        "ObjectFolder's scanned meshes and recordings, vamat's are generated and simulated; its split is "
        "most likely by sample, which the by-sample rows approximate and which lets a network recognise "
        "an object it has seen. The by-object rows are the ones that say whether a material is recognised.",
        "- The simulated world was fixed before this study ran and nothing in it was tuned to reproduce "
        "the paper's numbers.",
    ]


def prior_section(
    results: Sequence[Result], differences: Sequence[Difference], settings: StudySettings
) -> list[str]:
    """Scratch against the pool prior: every modality and strategy, both protocols, paired."""
    info = prior_info(Path(settings.prior))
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


def finish_section(
    results: Sequence[Result],
    store: FoldStore,
    settings: StudySettings,
    finishes: Mapping[str, str],
    output: Path,
    labels: Sequence[str],
) -> list[str]:
    """Touch of unseen objects by the objects' surface finish: what the tactile sensor felt of each."""
    protocol, modality = "by_object", "touch"
    if protocol not in settings.protocols:
        return []
    names = sorted(set(finishes.values()))
    models = (BASELINE, settings.backbones[0])
    rows = []
    for name in names:
        members = [o for o, finish in finishes.items() if finish == name]
        row = [name, str(len(members))]
        for model in models:
            for strategy in settings.strategies:
                counts = find(results, protocol, strategy, modality, model).per_object
                correct = sum(counts.get(o, (0, 0))[0] for o in members)
                seen = sum(counts.get(o, (0, 0))[1] for o in members)
                row.append(f"{pct(correct / seen)} ({seen})" if seen else "-")
        rows.append(row)
    panels = [
        [
            (
                f"{strategy} {model}",
                group_confusion(
                    store, settings, (protocol, strategy, modality, model), finishes, names, len(labels)
                ),
            )
            for strategy in settings.strategies
        ]
        for model in models
    ]
    name = "touch_by_finish.png"
    plot_confusion_grid(
        panels, labels, f"touch, {PROTOCOL_NAMES[protocol]}", output / name, rows=("surface finish", names)
    )
    header = [
        "finish",
        "objects",
        *(f"{model} {strategy}" for model in models for strategy in settings.strategies),
    ]
    return [
        "## Touch by surface finish (unseen objects)",
        "The finish is the simulated world's ground truth, which no classifier sees: what the tactile "
        "sensor can feel of an object is its relief, and the finishes differ in it (glaze, polished "
        "steel, enamel and moulded plastic are smooth; wood grain, cast iron, bisque, textured plastic "
        "and brushed steel are not). Accuracy % of single touch samples (samples), summed over folds.",
        markdown_table(header, rows),
        f"![touch by finish]({name})",
    ]


def world_section(
    world: dict, stages: Mapping[str, float], collection: dict, settings: StudySettings
) -> list[str]:
    stage_rows = [[name, f"{seconds:.0f}"] for name, seconds in stages.items()]
    return [
        "## The world and the settings",
        f"World digest `{world['digest']}` (object set, materials, simulator and attention code and "
        f"parameters, sampling); bags {', '.join(world['bags'])}.",
        f"- Objects: {world['objects']} of `{world['object_set']}`, by material {world['materials']}.",
        "- Collection: "
        + json.dumps({k: len(v) if k == "objects" else v for k, v in collection.items()})
        + " (the objects are listed in `metrics.json`).",
        f"- Study: {json.dumps(settings.as_dict())}.",
        f"- Code digest of the simulators, the attention model and the messages: "
        f"`{world.get('code_digest', '-')}`.",
        "<details><summary>The world's parameters (the simulators', the attention node's and the "
        "orchestrator's YAML)</summary>\n\n```yaml\n"
        + yaml.safe_dump(world.get("parameters", {}), sort_keys=True, width=100)
        + "```\n</details>",
        "### Wall time per stage (s)",
        "Folds: the summed time of each kind of task (a resumed study adds the tasks it ran to those that "
        "ran before). Collection: this run's (0 when the bags were reused) and the bags' recorded time.",
        markdown_table(["stage", "s"], stage_rows),
    ]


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
    adaptive_lines, adaptive_metrics = write_adaptive_sections(store, settings, len(labels), output,
                                                               adaptive or AdaptiveConfig())
    results = collect_results(store, settings, len(labels))
    differences = paired_differences(results, settings)
    init_diffs = init_differences(results, settings)
    counts = {
        m: {s: sum(1 for x in d.strategies if x == s) for s in settings.strategies}
        for m, d in datasets.items()
    }
    sections = [
        f"# Study `{output.name}`: does attention-guided sampling help?",
        f"{sum(len(fold) for fold in splits.by_object)} objects; samples per modality "
        f"and strategy {json.dumps(counts)}. Two protocols, always side by side: **by object** "
        f"(stratified grouped {settings.folds}-fold: a test object is never seen in training; this "
        f"measures recognising a material) and **by sample** (stratified {settings.folds}-fold over the "
        "samples: an object's other samples may be in training; this measures recognising an object seen "
        "before, not a material). "
        + (
            f"Every network runs twice: from scratch (the tables' `{settings.backbones[0]}`) and from the "
            f"pool prior `{Path(settings.prior).name}` (`{prior_model(settings.backbones[0])}`, compared in "
            "*Scratch against the pool prior*)."
            if settings.prior
            else "Every network starts from scratch (no prior was given)."
        ),
        *answer_section(differences, settings),
        *table_2(results, settings),
        *table_3(results, settings, datasets),
        *voting_tables(results, settings),
        *baseline_table(results, settings),
        *(prior_section(results, init_diffs, settings) if settings.prior else []),
        *figures(results, differences, settings, output, labels),
        *(finish_section(results, store, settings, finishes, output, labels) if finishes else []),
        *adaptive_lines,
        *discussion(differences, results, settings),
        *world_section(world, stages, collection, settings),
    ]
    (output / "report.md").write_text("\n\n".join(sections) + "\n")
    with (output / "summary.csv").open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=SUMMARY_COLUMNS)
        writer.writeheader()
        writer.writerows(summary_rows(results, [*differences, *init_diffs]))
    (output / "split.json").write_text(json.dumps(splits.as_dict()))
    metrics = {
        "settings": settings.as_dict(),
        "collection": collection,
        "world": world,
        "stages_s": dict(stages),
        "samples": counts,
        "results": [plain(r) for r in results],
        "differences": [plain(d) for d in (*differences, *init_diffs)],
        **adaptive_metrics,
    }
    (output / "metrics.json").write_text(json.dumps(metrics, indent=1))
    return output / "report.md"
