#!/usr/bin/env python3
"""Train vamat's material classifiers (and the fusion MLP) from recorded cell bags.

    python3 scripts/train.py --bag bags/run1 --modality vision touch audio --fusion
    python3 scripts/train.py --bag bags/run1 --modality touch --input-size cpu --epochs 5

Every modality uses the paper's recipe (vision: Adam 1e-4, StepLR 7/0.1, augmentation; touch:
SGD 1e-3 momentum 0.9, weighted sampler, early stopping; audio: log-Mel with masking). All
modalities share one split by object (stratified grouped k-fold), so test objects are unseen.
Writes models/<run>/, the one home of models (the main job's, ``run_cell.py --replay``'s and
``scripts/evaluate.py``'s): config.json, <modality>/{checkpoint.pt, curves.csv, curves.png,
metrics.json}, fusion/... and summary.json. The defaults are the main job's.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import bootstrap


def get_args_parser() -> argparse.ArgumentParser:
    from vamat_classify import model_store
    from vamat_common.vocabulary import MODALITIES

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--bag", type=Path, nargs="+", required=True, help="rosbag2 MCAP bag folder(s) of the cell"
    )
    parser.add_argument(
        "--modality", nargs="+", default=list(MODALITIES), choices=MODALITIES, help="modalities to train"
    )
    parser.add_argument(
        "--backbone",
        default="resnet18",
        choices=["resnet18", "densenet121", "efficientnet_b0"],
        help="torchvision backbone of every modality classifier",
    )
    parser.add_argument(
        "--input-size",
        default=model_store.DEFAULT_INPUT_SIZE,
        choices=["cpu", "224"],
        help="cpu: 128 -> 112 (and 64 mel bands); 224: the paper's 256 -> centre crop 224",
    )
    parser.add_argument(
        "--strategy",
        default="all",
        choices=["all", "attention", "random"],
        help="train on the samples of one sampling strategy only",
    )
    add_recipe_arguments(parser)
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument(
        "--output-dir", type=Path, default=model_store.MODELS_DIR, help="parent of the run folder"
    )
    parser.add_argument("--run-name", default="", help="run folder name (default: time stamp)")
    parser.add_argument(
        "--cache-dir",
        type=Path,
        default=Path("runs/cache"),
        help="where extracted bag samples are cached, keyed by bag content",
    )
    return parser


def add_recipe_arguments(parser: argparse.ArgumentParser) -> None:
    """How the recognisers train: candidates, epochs, batches, seed, split, initial weights, fusion."""
    from vamat_classify import model_store
    from vamat_classify.core.recognisers import KINDS
    from vamat_classify.training_run import JOB_CANDIDATES

    parser.add_argument("--epochs", type=int, default=model_store.DEFAULT_EPOCHS,
                        help="epochs of the paper recipe; the most epochs of the tuned one")
    parser.add_argument("--batch-size", type=int, default=model_store.DEFAULT_BATCH_SIZE,
                        help="samples per batch")
    parser.add_argument("--kinds", type=kind_list, default=JOB_CANDIDATES,
                        help=f"comma-separated candidate recognisers, of {', '.join(KINDS)}; the validation "
                        f"objects choose the one each modality ships (default: {','.join(JOB_CANDIDATES)})")
    parser.add_argument("--seed", type=int, default=0, help="seed of the split, the weights and the loaders")
    parser.add_argument("--n-splits", type=int, default=5, help="folds of the object split (test = 1 fold)")
    parser.add_argument("--fold", type=int, default=0, help="which fold tests; the next one validates")
    parser.add_argument(
        "--init-weights",
        type=Path,
        default=None,
        help="initial backbone weights: a prior folder of scripts/pretrain.py (its file per modality) "
        "or one local torchvision state dict, e.g. ImageNet's; without: from scratch",
    )
    parser.add_argument("--fusion", action="store_true", help="also train the feature-fusion MLP")
    parser.add_argument("--fusion-epochs", type=int, default=model_store.DEFAULT_FUSION_EPOCHS,
                        help="epochs of the fusion MLP")


def kind_list(text: str) -> tuple[str, ...]:
    """Parse ``--kinds``: known recogniser kinds, comma-separated."""
    from vamat_classify.core.recognisers import KINDS

    kinds = tuple(k for k in text.split(",") if k)
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        raise argparse.ArgumentTypeError(f"unknown or no kinds {unknown}; known: {', '.join(KINDS)}")
    return kinds


def main(args: argparse.Namespace) -> dict:
    from vamat_classify import model_store
    from vamat_classify.training_run import TrainingOptions, train_models

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    options = TrainingOptions(
        bags=tuple(args.bag),
        modalities=tuple(args.modality),
        backbone=args.backbone,
        input_size=args.input_size,
        strategy=args.strategy,
        epochs=args.epochs,
        batch_size=args.batch_size,
        kinds=args.kinds,
        seed=args.seed,
        n_splits=args.n_splits,
        fold=args.fold,
        init_weights=args.init_weights,
        fusion=args.fusion,
        fusion_epochs=args.fusion_epochs,
        device=args.device,
        cache_dir=args.cache_dir,
    )
    return train_models(options, model_store.run_folder(args.run_name, args.output_dir))


if __name__ == "__main__":
    bootstrap.enter()
    from vamat_lab.command_line import refusing_bad_bags

    with refusing_bad_bags("train.py"):
        main(get_args_parser().parse_args())
