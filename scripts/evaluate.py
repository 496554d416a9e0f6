#!/usr/bin/env python3
"""Evaluate trained vamat classifiers and the fusion MLP on recorded bags, as the paper's Tables 2-6.

    python3 scripts/evaluate.py --bag bags/run1                  # the newest complete run under models/
    python3 scripts/evaluate.py --bag bags/run1 --models models/r1

Only objects a model neither trained nor validated on are evaluated (the split is read from
each checkpoint). Every strategy in the bags is evaluated on its own. Writes under
runs/evaluate/<run>/: report.md (tables, per-class precision and recall, figures),
metrics.json and confusion_<model>_<strategy>.png.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import bootstrap

LOGGER = logging.getLogger("evaluate")
VOTES = (1, 3, 5)


def get_args_parser() -> argparse.ArgumentParser:
    from vamat_classify import model_store

    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bag", type=Path, nargs="+", required=True, help="rosbag2 MCAP bag folder(s)")
    models = parser.add_mutually_exclusive_group()
    models.add_argument("--models", type=Path, default=None, metavar="RUN_DIR",
                        help=f"a run folder under {model_store.MODELS_DIR}/ "
                             "(default: the newest complete one)")
    models.add_argument("--checkpoint", type=Path, nargs="+", default=None,
                        help="classifier and fusion checkpoints, instead of a run folder")
    parser.add_argument("--n-combinations", type=int, default=10,
                        help="random voting combinations drawn per test sample (n > 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the voting combinations")
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument("--output-dir", type=Path, default=Path("runs/evaluate"),
                        help="parent of the run folder")
    parser.add_argument("--run-name", default="", help="run folder name (default: time stamp)")
    parser.add_argument("--cache-dir", type=Path, default=Path("runs/cache"), help="bag sample cache")
    return parser


def tables(results: list, strategies: list[str]) -> str:
    """Render the paper's Tables 2-6 from the evaluations."""
    from vamat_classify.core.evaluation import markdown_table, percent
    from vamat_common.vocabulary import MODALITIES

    def find(name: str, strategy: str, backbone: str | None = None):
        """Prefer a model trained on the evaluated strategy, then ResNet-18 (the paper's)."""
        hits = [r for r in results if r.name == name and r.strategy == strategy
                and (backbone is None or r.backbone == backbone)]
        hits.sort(key=lambda r: (r.trained_on != strategy, r.backbone != "resnet18"))
        return hits[0] if hits else None

    def accuracy(name: str, strategy: str, n: int = 1) -> str:
        result = find(name, strategy)
        return percent(result.voting[n]) if result else "-"

    modalities = [m for m in MODALITIES if any(r.name == m for r in results)]
    backbones = sorted({r.backbone for r in results if r.name != "fusion"})
    out = ["## Table 2: accuracy (%) per strategy and modality, one sample",
           markdown_table(["strategy", *modalities],
                          [[s, *(accuracy(m, s) for m in modalities)] for s in strategies])]
    columns = ("acc %", "train s", "test s")
    header = ["modality", "strategy", *(f"{b} {c}" for b in backbones for c in columns)]
    rows = []
    for m in modalities:
        for s in strategies:
            row = [m, s]
            for b in backbones:
                r = find(m, s, b)
                row += ([percent(r.voting[1]), f"{r.train_time_s:.1f}", f"{r.test_time_s:.2f}"] if r
                        else ["-", "-", "-"])
            rows.append(row)
    out += ["## Table 3: accuracy and training / test time per backbone", markdown_table(header, rows)]
    for s in strategies:
        number = {"random": "4", "attention": "5"}.get(s, f"4-5 ({s})")
        out += [f"## Table {number}: majority voting, {s} sampling (accuracy %)",
                markdown_table(["samples", *modalities],
                               [[str(n), *(accuracy(m, s, n) for m in modalities)] for n in VOTES])]
    if any(r.name == "fusion" for r in results):
        out += ["## Table 6: voting with the multimodal fused network (accuracy %)",
                markdown_table(["samples", *strategies],
                               [[str(n), *(accuracy("fusion", s, n) for s in strategies)] for n in VOTES])]
    return "\n\n".join(out)


def describe(path: Path, payload: dict) -> str:
    """One report line per checkpoint: what it is, what it trained on, how it started."""
    from vamat_classify.core.recognisers import recogniser_name

    config, test_objects = payload["config"], len(payload["split"]["test_objects"])
    if payload["kind"] == "fusion":
        return (f"- {path}: fusion MLP over {', '.join(payload['modalities'])} embeddings, trained on "
                f"{config['strategy']} samples of training objects, {test_objects} test objects")
    start = config.get("initialisation") or config.get("network", {}).get("initialisation", "")
    started = f" from {start}" if start else ""
    return (f"- {path}: {config['model_id']}, {recogniser_name(payload)} trained{started} "
            f"on {config['strategy']} samples, {test_objects} test objects")


def checkpoint_paths(args: argparse.Namespace) -> list[Path]:
    """The checkpoints to evaluate: those given, or every checkpoint of a run folder under models/."""
    from vamat_classify import model_store

    if args.checkpoint:
        return list(args.checkpoint)
    run = args.models or model_store.newest_run()
    if run is None:
        raise SystemExit(f"evaluate.py: no complete run under {model_store.MODELS_DIR}/: train one "
                         "(scripts/train.py --fusion) or give --models or --checkpoint")
    return [path for path in model_store.checkpoints(run).values() if path.is_file()]


def main(args: argparse.Namespace) -> dict:
    import numpy as np

    from vamat_classify.checkpoint import load_checkpoint
    from vamat_classify.core.classifier import MaterialClassifier
    from vamat_classify.core.evaluation import evaluate_classifier, evaluate_fused
    from vamat_classify.dataset_cache import load_bags

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    datasets = load_bags(args.bag, args.cache_dir)
    strategies = sorted({s for d in datasets.values() for s in d.strategies})
    payloads = [(path, load_checkpoint(path)) for path in checkpoint_paths(args)]
    classifiers = {}
    results = []
    for path, payload in (p for p in payloads if p[1]["kind"] == "classifier"):
        classifier = MaterialClassifier.from_checkpoint(payload, args.device)
        classifiers[payload["modality"], classifier.model_id] = classifier
        for strategy in strategies:
            rng = np.random.default_rng(args.seed)
            result = evaluate_classifier(classifier, payload, datasets[payload["modality"]], strategy, rng,
                                         VOTES, args.n_combinations)
            if result is None:
                LOGGER.warning("%s: no unseen %s samples", path, strategy)
            else:
                results.append(result)
    for path, payload in (p for p in payloads if p[1]["kind"] == "fusion"):
        wanted = payload["config"]["classifiers"]
        missing = [m for m in payload["modalities"] if (m, wanted[m]) not in classifiers]
        if missing:
            LOGGER.warning("%s: skipped, give the classifier checkpoints of %s too", path, missing)
            continue
        used = {m: classifiers[m, wanted[m]] for m in payload["modalities"]}
        for strategy in strategies:
            result = evaluate_fused(payload, used, datasets, strategy, np.random.default_rng(args.seed),
                                    VOTES, args.n_combinations)
            if result is not None:
                results.append(result)
    return write_report(args, results, strategies, payloads)


def write_report(args: argparse.Namespace, results: list, strategies: list[str], payloads: list) -> dict:
    """Write the run folder: config.json, report.md with its confusion matrices, metrics.json."""
    import numpy as np

    from vamat_classify.core.evaluation import per_class_table
    from vamat_classify.core.plots import plot_confusion_matrix

    run = args.output_dir / (args.run_name or time.strftime("%Y%m%d-%H%M%S"))
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.json").write_text(json.dumps({k: [str(p) for p in v] if isinstance(v, list) else str(v)
                                                 for k, v in vars(args).items()}, indent=2))
    report = ["# vamat material classification report",
              f"Bags: {', '.join(str(b) for b in args.bag)}. Checkpoints: "
              f"{', '.join(str(c) for c in args.checkpoint)}. Evaluated on unseen objects only; voting draws "
              f"{args.n_combinations} combinations per sample (seed {args.seed}).",
              tables(results, strategies)]
    report.append("## Models\n\n" + "\n".join(describe(path, payload) for path, payload in payloads))
    report.append("## Per-class precision and recall, confusion matrices (rows true, columns predicted)")
    for r in results:
        figure = f"confusion_{r.name}_{r.backbone}_{r.strategy}.png"
        plot_confusion_matrix(r.confusion, r.labels, f"{r.name} ({r.backbone}), {r.strategy} sampling",
                              run / figure)
        report += [f"### {r.name}, {r.backbone}, {r.strategy} sampling: {r.samples} samples of "
                   f"{r.objects} objects, {int(r.confusion.sum() - np.trace(r.confusion))} errors",
                   per_class_table(r.per_class), f"![confusion matrix]({figure})"]
    (run / "report.md").write_text("\n\n".join(report) + "\n")
    metrics = {"results": [r.as_dict() for r in results]}
    (run / "metrics.json").write_text(json.dumps(metrics, indent=2))
    LOGGER.info("wrote %s", run / "report.md")
    return metrics


if __name__ == "__main__":
    bootstrap.enter()
    from vamat_lab.command_line import refusing_bad_bags

    with refusing_bad_bags("evaluate.py"):
        main(get_args_parser().parse_args())
