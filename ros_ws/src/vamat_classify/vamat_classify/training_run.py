"""Train the modality classifiers (and the fusion MLP) of one run from recorded cell bags.

Used by ``scripts/train.py`` and by the cell's main job. Every modality shares one split by
object (stratified grouped k-fold), so no test object is ever seen in training. Writes into the
run folder: ``config.json``, ``<modality>/{checkpoint.pt, curves.csv, curves.png, metrics.json}``,
``fusion/...`` and ``summary.json``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from vamat_classify.checkpoint import save_checkpoint
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import ObjectSplit, object_materials, split_by_object
from vamat_classify.core.experiment import train_classifier, train_fusion_payload
from vamat_classify.core.fusion import FusionConfig
from vamat_classify.core.plots import plot_learning_curves, write_curves_csv
from vamat_classify.core.priors import initialisation_name
from vamat_classify.core.recognisers import RecogniserSpec, kind_of
from vamat_classify.dataset_cache import load_bags
from vamat_classify.model_store import (
    DEFAULT_BATCH_SIZE,
    DEFAULT_EPOCHS,
    DEFAULT_FUSION_EPOCHS,
    DEFAULT_INPUT_SIZE,
    FUSION,
    checkpoint_path,
    config_path,
    model_folder,
    summary_path,
)

LOGGER = logging.getLogger(__name__)
#: The candidates a run trains unless told otherwise: the paper's recipe is the study's reference,
#: which it loses to the tuned one (results/study63), so a run within the cell's budget leaves it out.
JOB_CANDIDATES: tuple[str, ...] = ("tuned", "features", "hybrid")


@dataclass(frozen=True)
class TrainingOptions:
    """Everything that decides a training run (the flags of scripts/train.py)."""

    bags: tuple[Path, ...]  # rosbag2 MCAP bag folders of the cell
    modalities: tuple[str, ...] = ("vision", "touch", "audio")
    kinds: tuple[str, ...] = JOB_CANDIDATES  # the candidate recognisers; the validation objects choose one
    backbone: str = "resnet18"  # resnet18, densenet121 or efficientnet_b0
    input_size: str = DEFAULT_INPUT_SIZE  # "cpu": 128 -> 112 (64 mel bands); "224": 256 -> crop 224
    strategy: str = "all"  # train on the samples of one sampling strategy only, or all
    epochs: int = DEFAULT_EPOCHS  # epochs of the paper's recipe; the most epochs of the tuned one
    batch_size: int = DEFAULT_BATCH_SIZE
    seed: int = 0  # seeds the split, the weights and the loaders
    n_splits: int = 5  # folds of the object split
    fold: int = 0  # the test fold; the next one validates
    hold_out_test: bool = True  # False: the test fold trains too (the cell tests on other objects)
    init_weights: Path | None = None  # a prior folder or one local state dict; None: from scratch
    fusion: bool = False  # also train the feature-fusion MLP
    fusion_epochs: int = DEFAULT_FUSION_EPOCHS
    device: str = "cpu"
    cache_dir: Path = Path("runs/cache")  # extracted bag samples, keyed by bag content

    def as_dict(self) -> dict:
        return {
            key: [str(b) for b in value]
            if key == "bags"
            else (str(value) if isinstance(value, Path) else value)
            for key, value in dataclasses.asdict(self).items()
        }


def make_split(materials: dict[str, str], options: TrainingOptions) -> ObjectSplit:
    split = split_by_object(materials, n_splits=options.n_splits, fold=options.fold, seed=options.seed)
    if options.hold_out_test:
        return split
    return dataclasses.replace(
        split, train_objects=tuple(sorted(split.train_objects + split.test_objects)), test_objects=()
    )


def train_models(options: TrainingOptions, run: Path) -> dict:
    """Train every requested model into the run folder ``run`` (model_store's layout); return its summary."""
    strategy = None if options.strategy == "all" else options.strategy
    datasets = {
        m: d.select(strategy=strategy) for m, d in load_bags(list(options.bags), options.cache_dir).items()
    }
    split = make_split(object_materials([datasets[m] for m in options.modalities]), options)
    run.mkdir(parents=True, exist_ok=True)  # only once the bags are read: a refused bag leaves nothing
    config_path(run).write_text(json.dumps(options.as_dict(), indent=2))
    initialisation = initialisation_name(options.init_weights)
    LOGGER.info(
        "split: %d train, %d val, %d test objects; initialisation: %s",
        len(split.train_objects),
        len(split.val_objects),
        len(split.test_objects),
        initialisation,
    )
    summary: dict = {
        "run": str(run),
        "initialisation": initialisation,
        "split": split.as_dict(),
        "models": {},
    }
    classifiers = {}
    for modality in options.modalities:
        payload = train_modality(options, datasets[modality], split, modality, strategy, run)
        metrics = {k: v for k, v in payload["metrics"].items() if k != "history"}
        summary["models"][modality] = metrics | {"checkpoint": str(checkpoint_path(run, modality))}
        classifiers[modality] = MaterialClassifier.from_checkpoint(payload, options.device)
    if options.fusion:
        payload = train_fusion_payload(
            classifiers,
            datasets,
            split,
            FusionConfig(epochs=options.fusion_epochs, seed=options.seed),
            strategy,
        )
        save_checkpoint(checkpoint_path(run, FUSION), "fusion", **payload)
        write_outputs(payload["metrics"], "feature fusion MLP", model_folder(run, FUSION))
        summary["models"][FUSION] = {k: v for k, v in payload["metrics"].items() if k != "history"} | {
            "checkpoint": str(checkpoint_path(run, FUSION))
        }
    summary_path(run).write_text(json.dumps(summary, indent=2))
    LOGGER.info("wrote %s", run)
    return summary


def train_modality(
    options: TrainingOptions,
    data: object,
    split: ObjectSplit,
    modality: str,
    strategy: str | None,
    run: Path,
) -> dict:
    """Train one modality's candidates with a progress bar; save the one the validation objects chose."""
    spec = RecogniserSpec(
        options.backbone,
        options.input_size,
        options.epochs,
        options.epochs,
        options.batch_size,
        options.seed,
        options.init_weights,
        options.device,
        options.cache_dir / "prepared",
    )
    kinds = [k for k in options.kinds if options.init_weights or not kind_of(k).needs_prior]
    networks = sum(kind_of(k).form == "network" for k in kinds) + ("hybrid" in kinds and "tuned" not in kinds)
    with tqdm(total=networks * options.epochs, desc=f"{modality} {'/'.join(kinds)}", unit="epoch") as bar:

        def progress(kind: str, stats) -> None:
            bar.update(1)
            bar.set_postfix(kind=kind, loss=f"{stats.train_loss:.3f}", val_acc=f"{stats.val_accuracy:.3f}")

        trained = train_classifier(data, split, spec, kinds=kinds, strategy=strategy, on_epoch=progress)
    save_checkpoint(checkpoint_path(run, modality), "classifier", **trained.payload)
    metrics = trained.payload["metrics"]
    curves = f", curves of {metrics['curves_of']}" if metrics["curves_of"] != metrics["selected"] else ""
    write_outputs(
        metrics,
        f"{modality} ({metrics['selected']}{curves}, {options.strategy} sampling)",
        model_folder(run, modality),
    )
    LOGGER.info(
        "%s: selected %s (validation accuracy %s), test accuracy %s",
        modality,
        metrics["selected"],
        {k: round(c["val_accuracy"], 3) for k, c in metrics["candidates"].items()},
        metrics.get("test_accuracy"),
    )
    return trained.payload


def write_outputs(metrics: dict, title: str, folder: Path) -> None:
    """Write a model's metrics (JSON) and a network's learning curves (CSV, PNG) beside its checkpoint."""
    folder.mkdir(parents=True, exist_ok=True)
    if metrics.get("history"):
        write_curves_csv(metrics["history"], folder / "curves.csv")
        plot_learning_curves(metrics["history"], title, folder / "curves.png")
    (folder / "metrics.json").write_text(
        json.dumps({k: v for k, v in metrics.items() if k != "history"}, indent=2)
    )
