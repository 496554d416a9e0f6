#!/usr/bin/env python3
"""Train vamat's material classifiers (and the fusion MLP) from recorded cell bags.

    python3 scripts/train.py --bag bags/run1 --modality vision touch audio --fusion
    python3 scripts/train.py --bag bags/run1 --modality touch --input-size cpu --epochs 5

Every modality uses the seed's recipe (vision: Adam 1e-4, StepLR 7/0.1, augmentation; touch:
SGD 1e-3 momentum 0.9, weighted sampler, early stopping; audio: log-Mel with masking). All
modalities share one split by object (stratified grouped k-fold), so test objects are unseen.
Writes under runs/train/<run>/: config.json, <modality>/{checkpoint.pt, curves.csv, curves.png,
metrics.json}, fusion/... and summary.json.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import bootstrap

LOGGER = logging.getLogger("train")


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bag", type=Path, nargs="+", required=True,
                        help="rosbag2 MCAP bag folder(s) of the cell")
    parser.add_argument("--modality", nargs="+", default=["vision", "touch", "audio"],
                        choices=["vision", "touch", "audio"], help="modalities to train")
    parser.add_argument("--backbone", default="resnet18",
                        choices=["resnet18", "densenet121", "efficientnet_b0"],
                        help="torchvision backbone of every modality classifier")
    parser.add_argument("--input-size", default="224", choices=["224", "cpu"],
                        help="224: the seed's 256 -> centre crop 224; cpu: 128 -> 112 (and 64 mel bands)")
    parser.add_argument("--strategy", default="all", choices=["all", "attention", "random"],
                        help="train on the samples of one sampling strategy only")
    parser.add_argument("--epochs", type=int, default=20, help="maximum epochs per modality")
    parser.add_argument("--batch-size", type=int, default=16, help="samples per batch")
    parser.add_argument("--lr", type=float, default=None, help="override the recipe's learning rate")
    parser.add_argument("--seed", type=int, default=0, help="seed of the split, the weights and the loaders")
    parser.add_argument("--n-splits", type=int, default=5, help="folds of the object split (test = 1 fold)")
    parser.add_argument("--fold", type=int, default=0, help="which fold tests; the next one validates")
    parser.add_argument("--imagenet-weights", type=Path, default=None,
                        help="local torchvision ImageNet state dict of the backbone; without: from scratch")
    parser.add_argument("--fusion", action="store_true", help="also train the feature-fusion MLP")
    parser.add_argument("--fusion-epochs", type=int, default=60, help="epochs of the fusion MLP")
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument("--output-dir", type=Path, default=Path("runs/train"),
                        help="parent of the run folder")
    parser.add_argument("--run-name", default="", help="run folder name (default: time stamp)")
    parser.add_argument("--cache-dir", type=Path, default=Path("runs/cache"),
                        help="where extracted bag samples are cached, keyed by bag content")
    return parser


def main(args: argparse.Namespace) -> dict:
    from tqdm import tqdm

    from vamat_classify.bags import load_bags
    from vamat_classify.checkpoint import save_checkpoint
    from vamat_classify.core.classifier import MaterialClassifier
    from vamat_classify.core.dataset import object_materials, split_by_object
    from vamat_classify.core.experiment import train_classifier, train_fusion_payload
    from vamat_classify.core.fusion import FusionConfig
    from vamat_classify.core.plots import plot_learning_curves, write_curves_csv
    from vamat_classify.core.preprocess import PreprocessConfig
    from vamat_classify.core.training import recipe

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    run = args.output_dir / (args.run_name or time.strftime("%Y%m%d-%H%M%S"))
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.json").write_text(json.dumps({k: str(v) if isinstance(v, Path) else v for k, v in vars(
        args).items()} | {"bag": [str(b) for b in args.bag]}, indent=2))
    strategy = None if args.strategy == "all" else args.strategy
    datasets = {m: d.select(strategy=strategy) for m, d in load_bags(args.bag, args.cache_dir).items()}
    split = split_by_object(object_materials([datasets[m] for m in args.modality]), n_splits=args.n_splits,
                            fold=args.fold, seed=args.seed)
    initialisation = (f"ImageNet weights from {args.imagenet_weights}" if args.imagenet_weights
                      else "from scratch")
    LOGGER.info("split: %d train, %d val, %d test objects; backbones start %s", len(split.train_objects),
                len(split.val_objects), len(split.test_objects), initialisation)
    summary: dict = {"run": str(run), "initialisation": initialisation, "split": split.as_dict(),
                     "models": {}}
    classifiers = {}
    for modality in args.modality:
        overrides = {"backbone": args.backbone, "epochs": args.epochs, "batch_size": args.batch_size,
                     "seed": args.seed} | ({"lr": args.lr} if args.lr else {})
        config = recipe(modality, **overrides)
        bar = tqdm(total=config.epochs, desc=f"{modality} {args.backbone}", unit="epoch")

        def progress(stats, bar=bar) -> None:
            bar.set_postfix(loss=f"{stats.train_loss:.3f}", val_acc=f"{stats.val_accuracy:.3f}",
                            refresh=False)
            bar.update(1)

        trained = train_classifier(datasets[modality], split, config,
                                   PreprocessConfig.for_size(modality, args.input_size),
                                   imagenet_weights=args.imagenet_weights, strategy=strategy,
                                   device=args.device, on_epoch=progress)
        bar.close()
        folder = run / modality
        save_checkpoint(folder / "checkpoint.pt", "classifier", **trained.payload)
        history = trained.payload["metrics"]["history"]
        write_curves_csv(history, folder / "curves.csv")
        plot_learning_curves(history, f"{modality} ({args.backbone}, {args.strategy} sampling)",
                             folder / "curves.png")
        metrics = {k: v for k, v in trained.payload["metrics"].items() if k != "history"}
        (folder / "metrics.json").write_text(json.dumps(metrics, indent=2))
        summary["models"][modality] = metrics | {"checkpoint": str(folder / "checkpoint.pt")}
        classifiers[modality] = MaterialClassifier.from_checkpoint(trained.payload, args.device)
        LOGGER.info("%s: test accuracy %s, %.1f s training", modality, metrics.get("test_accuracy"),
                    metrics["train_time_s"])
    if args.fusion:
        payload = train_fusion_payload(classifiers, datasets, split,
                                       FusionConfig(epochs=args.fusion_epochs, seed=args.seed), strategy)
        save_checkpoint(run / "fusion" / "checkpoint.pt", "fusion", **payload)
        write_curves_csv(payload["metrics"]["history"], run / "fusion" / "curves.csv")
        plot_learning_curves(payload["metrics"]["history"], "feature fusion MLP",
                             run / "fusion" / "curves.png")
        summary["models"]["fusion"] = {k: v for k, v in payload["metrics"].items() if k != "history"} | {
            "checkpoint": str(run / "fusion" / "checkpoint.pt")}
    (run / "summary.json").write_text(json.dumps(summary, indent=2))
    LOGGER.info("wrote %s", run)
    return summary


if __name__ == "__main__":
    bootstrap.enter()
    main(get_args_parser().parse_args())
