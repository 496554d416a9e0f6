#!/usr/bin/env python3
"""Pretrain a prior: each modality's backbone learns the object category of a pool, never its material.

    python3 scripts/pretrain.py                                # the default prior, on pool1k's bag
    python3 scripts/pretrain.py --pool pool1k --epochs 4 --samples-per-object 0
    python3 scripts/pretrain.py --bags bags/mypool-0123456789ab --output models/priors/mine
    torchrun --standalone --nproc_per_node=2 scripts/pretrain.py ...    # DistributedDataParallel

The pool's merged bag comes from ``scripts/collect.py --object-set <pool> --merge``. The prior
is written to models/priors/<pool>-<key>/ (the key covers the bag, so its world, and the
settings): one torchvision state dict per modality (<modality>-<backbone>.pt) and prior.json
(the pool, the settings, the world digest, each modality's input format). The main job
(run_cell.py) and the study (run_study.py) start their networks from the default prior (pool1k,
default settings) when it exists, preferring one built in this world and using one built in
another with a warning; train.py takes any prior with --init-weights. An existing prior is kept;
delete its folder to pretrain it again. Under torchrun every process trains on its
share of the samples (gloo backend, CPU or GPU) and rank 0 writes.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

import bootstrap


def get_args_parser() -> argparse.ArgumentParser:
    from vamat_classify import model_store

    from_defaults = "(default: %(default)s)"
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--pool", default="pool1k", help=f"object pool whose merged bag to learn {from_defaults}"
    )
    parser.add_argument(
        "--bags",
        type=Path,
        nargs="+",
        default=None,
        help="learn from these bags instead of the pool's merged bag",
    )
    parser.add_argument(
        "--output", type=Path, default=None, help="prior folder (default: <models-dir>/priors/<pool>-<key>/)"
    )
    parser.add_argument(
        "--models-dir", type=Path, default=model_store.MODELS_DIR, help=f"models root {from_defaults}"
    )
    parser.add_argument("--modalities", default="vision,touch,audio", help="comma-separated modalities")
    parser.add_argument("--backbone", default="resnet18", help=f"torchvision backbone {from_defaults}")
    parser.add_argument("--epochs", type=int, default=None, help="passes over the samples (default: 2)")
    parser.add_argument(
        "--samples-per-object", type=int, default=None, help="per modality and object, 0: all (default: 4)"
    )
    parser.add_argument(
        "--input-size",
        choices=["cpu", "224", "64"],
        default="cpu",
        help=f"network input, as the classifiers that start from it {from_defaults}",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help=f"seeds the split and the training {from_defaults}"
    )
    parser.add_argument("--verbose", action="store_true", help="also print debug messages")
    return parser


def settings_from(args: argparse.Namespace):
    from dataclasses import replace

    from vamat_lab.pretraining import PretrainSettings

    given = {"epochs": args.epochs, "samples_per_object": args.samples_per_object}
    return replace(
        PretrainSettings(),
        modalities=tuple(m for m in args.modalities.split(",") if m),
        backbone=args.backbone,
        input_size=args.input_size,
        seed=args.seed,
        **{k: v for k, v in given.items() if v is not None},
    ).validate()


def main(args: argparse.Namespace) -> int:
    import torch.distributed as dist

    from vamat_bag.reader import BagReadError
    from vamat_classify.core.dataset import DatasetError
    from vamat_classify.core.priors import PRIOR_INFO
    from vamat_classify.dataset_cache import load_bags
    from vamat_lab.pools import pool_source
    from vamat_lab.pretraining import build_prior

    distributed = int(os.environ.get("WORLD_SIZE", "1")) > 1
    if distributed:
        dist.init_process_group("gloo")
    rank = dist.get_rank() if distributed else 0
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format=f"[pretrain{f' {rank}' if distributed else ''}] %(message)s",
        stream=sys.stderr,
    )
    try:
        settings = settings_from(args)
        bags, source = pool_source(args.pool, args.bags)
        if args.output:
            output = args.output
        else:
            from vamat_lab.pools import prior_folder

            output = prior_folder(args.models_dir, bags[0], settings.as_dict())
        if (output / PRIOR_INFO).is_file():
            print(f"prior: {output} (exists; delete it to pretrain again)")
            return 0
        started = time.perf_counter()
        datasets = load_bags(bags, Path("runs/cache"))
        logging.info(
            "read %s in %.0f s",
            ", ".join(f"{len(d)} {m}" for m, d in datasets.items()),
            time.perf_counter() - started,
        )
        info = build_prior(datasets, settings, output, source)
    except (DatasetError, FileNotFoundError, ValueError, BagReadError) as error:
        print(f"pretrain.py: error: {error}", file=sys.stderr)
        return 2
    finally:
        if distributed:
            dist.destroy_process_group()
    if rank == 0:
        for modality, entry in info["modalities"].items():
            print(
                f"{modality}: {len(entry['categories'])} categories, {entry['samples']['train']} samples, "
                f"validation accuracy {entry['val_accuracy'][-1]:.3f} (commonest category "
                f"{entry['chance']:.3f}), {sum(entry['epoch_s']) / len(entry['epoch_s']):.0f} s per epoch"
            )
        print(f"prior: {output} ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    bootstrap.enter()
    raise SystemExit(main(get_args_parser().parse_args()))
