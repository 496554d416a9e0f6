#!/usr/bin/env python3
"""Run the study: does attention-guided sampling beat random sampling, by how much, and how surely?

    python3 scripts/run_study.py                    # the default study on study63 (about 55 min on 2 cores)
    python3 scripts/run_study.py --preset tiny      # 2 objects per material, 2 folds, 1 epoch (CI)
    python3 scripts/run_study.py --backbones resnet18,densenet121,efficientnet_b0   # Table 3

Stages, each with progress:
1. **collect**: both strategies on every object through the real cell (every node its own
   process), recorded to bags/<study>-<digest>-e<k>/; bags of the same world and settings are
   reused.
2. **folds**: under both protocols (by object: unseen objects; by sample: an object's other
   samples may be in training), for each strategy and fold, one network per modality and
   backbone, the feature-fusion MLP and the signal baseline. Finished tasks are kept under
   --work-dir, so an interrupted study continues where it stopped with the same numbers.
3. **report**: results/<study>/report.md with every table of the paper beside vamat's (95 %
   intervals over folds, a bootstrap over objects, attention minus random with a paired
   permutation test), PNG figures, metrics.json, summary.csv and split.json.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

import bootstrap

#: Presets of the flags that are not given: the default study and the tiny one CI runs.
PRESETS: dict[str, dict] = {
    "default": {
        "objects_per_material": 0,
        "episodes_per_object": 1,
        "folds": 5,
        "epochs": 6,
        "tuned_epochs": 12,
        "fusion_epochs": 60,
        "input_size": "cpu",
    },
    "tiny": {
        "objects_per_material": 2,
        "episodes_per_object": 1,
        "folds": 2,
        "epochs": 1,
        "tuned_epochs": 1,
        "fusion_epochs": 5,
        "input_size": "64",
    },
}


def get_args_parser() -> argparse.ArgumentParser:

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="default",
        help="defaults of the flags below that are not given (default: default)",
    )
    parser.add_argument(
        "--name",
        default=None,
        help="the study's name: results/<name>/, bags/<name>-*/ (default: the object set's "
        "name, with -<preset> unless the preset is default)",
    )
    parser.add_argument("--object-set", default="study63", help="packaged object set name or manifest path")
    parser.add_argument(
        "--objects-per-material",
        type=int,
        default=None,
        help="use only the first N objects of each material (0: all)",
    )
    parser.add_argument(
        "--episodes-per-object",
        type=int,
        default=None,
        help="episodes per object and strategy (each a collection run with its own seed)",
    )
    add_training_arguments(parser)
    parser.add_argument(
        "--seed", type=int, default=0, help="seeds the episodes, the folds and every training"
    )
    parser.add_argument("--output", type=Path, default=None, help="report folder (default: results/<name>/)")
    parser.add_argument(
        "--work-dir",
        type=Path,
        default=Path("runs/studies"),
        help="parent of the study's resumable fold results (default: runs/studies/)",
    )
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID of the collection cell")
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument(
        "--adaptive-threshold",
        type=float,
        default=None,
        help="adaptive probing stops when the top probability reaches this (default 0.95)",
    )
    parser.add_argument(
        "--adaptive-max-probes",
        type=int,
        default=None,
        help="adaptive probing's probe budget per object, and the longest budget curve (default 12)",
    )
    parser.add_argument("--verbose", action="store_true", help="also print debug messages")
    return parser


def add_training_arguments(parser: argparse.ArgumentParser) -> None:
    """How the study's folds train: folds, epochs, input size, backbones, protocols, prior."""
    from vamat_classify import model_store

    parser.add_argument("--folds", type=int, default=None, help="k of the k-fold of both protocols")
    parser.add_argument("--epochs", type=int, default=None, help="training epochs of the paper's recipe")
    parser.add_argument("--tuned-epochs", type=int, default=None, help="epochs of the tuned recipe")
    parser.add_argument("--fusion-epochs", type=int, default=None, help="epochs of the fusion MLP")
    parser.add_argument(
        "--input-size",
        choices=["cpu", "224", "64"],
        default=None,
        help="network input: cpu (112 px, 64 mel bands), the paper's 224 (128 bands) or "
        "64 (32 bands, smoke runs)",
    )
    parser.add_argument(
        "--backbones",
        default="resnet18",
        help="comma-separated: resnet18 (the paper's), densenet121, efficientnet_b0",
    )
    parser.add_argument("--protocols", default="by_object,by_sample", help="comma-separated protocols")
    parser.add_argument(
        "--prior",
        default="auto",
        help="also train the prior kinds (prior_tuned, prior_linear) from this prior folder "
        f"(scripts/pretrain.py); auto: the default prior under {model_store.priors_dir()}/ if one was "
        "built, in any world (another world's with a warning); none: no prior kinds",
    )


def resolve(args: argparse.Namespace) -> argparse.Namespace:
    """Fill the flags that were not given from the preset and derive the name and output folder."""
    values = {key: value for key, value in PRESETS[args.preset].items() if getattr(args, key) is None}
    args = argparse.Namespace(**{**vars(args), **values})
    if args.name is None:
        stem = Path(args.object_set).stem
        args.name = stem if args.preset == "default" else f"{stem}-{args.preset}"
    args.output = args.output or Path("results") / args.name
    return args


def main(args: argparse.Namespace) -> int:
    from vamat_cell import launcher
    from vamat_classify.core.dataset import DatasetError
    from vamat_lab.study.collection import CollectionError, StudyCollection, study_bags, world_digest
    from vamat_lab.world_truth import object_materials

    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="[study] %(message)s", stream=sys.stderr
    )
    args = resolve(args)
    try:
        settings = study_settings(args)
        args.adaptive = adaptive_config(args)
        materials = object_materials(args.object_set, args.objects_per_material)
    except (DatasetError, ValueError, FileNotFoundError) as error:
        print(f"run_study.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_BAD_INPUT
    collection = StudyCollection(
        args.name,
        args.object_set,
        tuple(sorted(materials)),
        episodes_per_object=args.episodes_per_object,
        seed=args.seed,
    )
    logging.info(
        "stage 1/3 collect: %d objects, %d episode(s) per object and strategy",
        len(materials),
        args.episodes_per_object,
    )
    started = time.perf_counter()
    base = launcher.LaunchOptions(config_path=launcher.default_config_path(), domain_id=args.domain_id)
    try:
        bags = study_bags(collection, materials, base)
    except (CollectionError, launcher.CellConfigError) as error:
        print(f"run_study.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_FAILED
    stages = {
        "collect (this run)": time.perf_counter() - started,
        "collect (recorded, from the bags)": sum(recorded_seconds(bag) for bag in bags),
    }
    world = {"digest": world_digest(collection, materials)[:12], "bags": [bag.name for bag in bags]}
    report = evaluate(args, settings, collection, materials, bags, world, stages)
    print(f"\nreport: {report}\nsummary: {args.output / 'summary.csv'}")
    return launcher.EXIT_OK


def study_settings(args: argparse.Namespace):
    from vamat_lab.study.settings import StudySettings

    return StudySettings(
        folds=args.folds,
        epochs=args.epochs,
        tuned_epochs=args.tuned_epochs,
        input_size=args.input_size,
        backbones=tuple(b for b in args.backbones.split(",") if b),
        protocols=tuple(p for p in args.protocols.split(",") if p),
        fusion_epochs=args.fusion_epochs,
        seed=args.seed,
        prior=resolve_prior(args.prior, args.input_size),
        device=args.device,
    ).validate()


def adaptive_config(args: argparse.Namespace):
    """The stop rule of the adaptive-probing section (it trains nothing: no fold depends on it)."""
    from vamat_classify.core.adaptive import AdaptiveConfig

    given = {"threshold": args.adaptive_threshold, "max_probes": args.adaptive_max_probes}
    return AdaptiveConfig(**{key: value for key, value in given.items() if value is not None})


def resolve_prior(choice: str, input_size: str | None = None) -> str:
    """Return the prior folder the study uses ("" for none), saying which.

    A prior built in another world is used with a warning; one that lacks a modality, or was
    pretrained on other inputs than ``input_size`` (when given), is refused (``PriorError``).
    """
    from vamat_classify import model_store
    from vamat_lab.pools import checked_prior, default_prior

    if choice == "auto":
        folder = default_prior(model_store.MODELS_DIR, input_size=input_size or "cpu")
    else:
        folder = None if choice == "none" else checked_prior(Path(choice), input_size)
    logging.info("initialisation: scratch%s", f" and the prior {folder}" if folder else " only (no prior)")
    return str(folder) if folder else ""


def recorded_seconds(bag: Path) -> float:
    """Return how long the cell recorded a bag (its metadata's duration)."""
    import yaml

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return info["duration"]["nanoseconds"] / 1e9


def evaluate(args, settings, collection, materials, bags: list[Path], world: dict, stages: dict) -> Path:
    """Stages 2 and 3: run the folds (resumable under --work-dir) and write the report."""
    from vamat_lab.study.code_digest import module_digest
    from vamat_lab.study.collection import world_parameters
    from vamat_lab.study.fold_store import FoldStore
    from vamat_lab.study.report import write_study_report
    from vamat_lab.study.run import load_study_datasets, make_splits, run_study_folds
    from vamat_lab.study.settings import stable_digest
    from vamat_lab.world_truth import object_finishes

    started = time.perf_counter()
    datasets = load_study_datasets(bags, Path("runs/cache"))
    stages["read bags"] = time.perf_counter() - started
    # the folds depend on the samples (the bags), the settings, the classifiers' code and the numerics
    numerics = {name: os.environ.get(name, "") for name in ("OMP_NUM_THREADS", *bootstrap.AVX2_KERNELS)}
    key = stable_digest(*world["bags"], settings.as_dict(), module_digest("vamat_lab.study.run"), numerics)
    work = args.work_dir / f"{args.name}-{key[:12]}"
    logging.info(
        "stage 2/3 folds: %s; results kept in %s",
        ", ".join(f"{m} {len(d)} samples" for m, d in datasets.items()),
        work,
    )
    splits = make_splits(datasets, settings)
    store = FoldStore(work / "folds")
    fold_stages = run_study_folds(datasets, splits, settings, store, work)
    stages.update({f"folds: {stage}": seconds for stage, seconds in fold_stages.items()})
    logging.info("stage 3/3 report into %s", args.output)
    started = time.perf_counter()
    report = write_study_report(
        args.output,
        store,
        splits,
        settings,
        datasets,
        world=world_parameters(collection, materials) | world,
        stages=stages,
        collection=collection.settings(),
        finishes=object_finishes(args.object_set, sorted(materials)),
        adaptive=args.adaptive,
    )
    logging.info(
        "report written in %.1f s; stage times (s): %s",
        time.perf_counter() - started,
        ", ".join(f"{k} {v:.1f}" for k, v in stages.items()),
    )
    return report


if __name__ == "__main__":
    bootstrap.enter(pinned_numerics=True)  # numbers that two machines can compare
    raise SystemExit(main(get_args_parser().parse_args()))
