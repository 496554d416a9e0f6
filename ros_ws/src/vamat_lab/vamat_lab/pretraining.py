"""Pretrain each modality's backbone on an object pool's categories: a prior that knows no material.

No ImageNet weights can be downloaded here, so vamat builds its own analogue: a network per
modality learns the household *category* of the pool's objects (cup, pan, board, ...) from the
pool's bags, never their material. Its backbone, without the category head, is saved as a
torchvision state dict, the format ``--init-weights`` (and ImageNet weights) come in, in a prior
folder ``<pool>-<key>/`` beside ``prior.json`` (what it learnt from and in which world, how, on
which inputs, how long). A prior fits any world its inputs fit (``core.priors.fit_prior``).

Run as one process or under ``torchrun`` (DistributedDataParallel over the gloo backend, each
process on its shard of the samples; only rank 0 writes).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from torch import distributed as dist
from tqdm import tqdm

from vamat_classify.core.dataset import DatasetError, ModalityDataset
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor
from vamat_classify.core.priors import PRIOR_INFO, prior_weights
from vamat_classify.core.training import PreparedDataset, fit, recipe
from vamat_common.vocabulary import MODALITIES

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class PretrainSettings:
    """Everything that decides a prior once its pool's samples are fixed (part of its key)."""

    modalities: tuple[str, ...] = MODALITIES
    backbone: str = "resnet18"
    epochs: int = 2  # passes over the pool's samples per modality
    batch_size: int = 32
    input_size: str = "cpu"  # as the classifiers that start from it
    samples_per_object: int = 4  # per modality and object, the first by strategy and index; 0: all
    val_share: float = 0.05  # share of the pool's objects that validate the category accuracy
    seed: int = 0

    def validate(self) -> PretrainSettings:
        unknown = [m for m in self.modalities if m not in MODALITIES]
        if unknown or not self.modalities:
            raise DatasetError(f"unknown or no modalities {unknown}; known: {list(MODALITIES)}")
        if self.epochs < 1 or self.batch_size < 1 or self.samples_per_object < 0:
            raise DatasetError("epochs and batch size must be positive, samples per object not negative")
        if not 0 < self.val_share < 0.5:
            raise DatasetError(f"the validation share must lie in (0, 0.5), got {self.val_share}")
        return self

    def as_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass
class ModalityPrior:
    """What pretraining one modality gave."""

    weights: Path
    categories: list[str]
    samples: dict[str, int]
    epoch_s: list[float] = field(default_factory=list)
    val_accuracy: list[float] = field(default_factory=list)
    chance: float = 0.0  # the validation accuracy of always answering the commonest category
    preprocessing: dict = field(default_factory=dict)  # the inputs it learnt on (PreprocessConfig.as_dict)


def category_labels(data: ModalityDataset) -> tuple[np.ndarray, list[str]]:
    """Return every sample's category index and the sorted category names; refuse material names."""
    names = sorted(set(data.categories))
    if "" in names:
        raise DatasetError("some samples have no category (bags recorded without scene/object)")
    leaking = [name for name in names if any(material in name for material in data.label_names)]
    if leaking:
        raise DatasetError(f"categories {leaking} name a material: the prior must not learn materials")
    index = {name: i for i, name in enumerate(names)}
    return np.array([index[c] for c in data.categories], dtype=np.int64), names


def thin(data: ModalityDataset, per_object: int) -> ModalityDataset:
    """Keep the first ``per_object`` samples of each object, ordered by strategy and index."""
    if not per_object:
        return data
    order = sorted(range(len(data)), key=lambda i: (data.object_ids[i], data.strategies[i], data.indices[i]))
    kept: dict[str, int] = {}
    rows = []
    for i in order:
        if kept.get(data.object_ids[i], 0) < per_object:
            kept[data.object_ids[i]] = kept.get(data.object_ids[i], 0) + 1
            rows.append(i)
    return data.subset(rows)


def validation_objects(objects: Sequence[str], share: float, seed: int) -> set[str]:
    """Pick a seeded share of the objects (at least one) to validate on."""
    ordered = sorted(set(objects))
    count = max(1, round(share * len(ordered)))
    picked = np.random.default_rng(seed).choice(len(ordered), size=count, replace=False)
    return {ordered[i] for i in picked}


def split_rows(data: ModalityDataset, settings: PretrainSettings) -> dict[str, list[int]]:
    """Return the rows of the training and of the validation objects (``validation_objects``)."""
    val = validation_objects(data.object_ids, settings.val_share, settings.seed)
    return {
        "train": [i for i in range(len(data)) if data.object_ids[i] not in val],
        "val": [i for i in range(len(data)) if data.object_ids[i] in val],
    }


def rank() -> int:
    return dist.get_rank() if dist.is_initialized() else 0


def pretrain_modality(data: ModalityDataset, settings: PretrainSettings, folder: Path) -> ModalityPrior:
    """Pretrain one modality's backbone on categories; rank 0 saves its state dict into ``folder``."""
    data = thin(data, settings.samples_per_object)
    labels, names = category_labels(data)
    rows = split_rows(data, settings)
    config = replace(
        recipe(
            data.modality,
            epochs=settings.epochs,
            batch_size=settings.batch_size,
            seed=settings.seed,
            backbone=settings.backbone,
        ),
        weighted_sampler=False,
        early_stopping_patience=0,
    )
    preprocess = PreprocessConfig.for_size(data.modality, settings.input_size)
    started = time.perf_counter()
    train = PreparedDataset(
        data.subset(rows["train"]), Preprocessor(preprocess, augment=config.augment), labels[rows["train"]]
    )
    val_data = PreparedDataset(data.subset(rows["val"]), Preprocessor(preprocess), labels[rows["val"]])
    LOGGER.info(
        "%s: %d train and %d validation samples of %d categories prepared in %.0f s",
        data.modality,
        len(train),
        len(val_data),
        len(names),
        time.perf_counter() - started,
    )
    torch.manual_seed(config.seed)
    model = MaterialNet(config.backbone, len(names), preprocess.in_channels)
    prior = ModalityPrior(
        prior_weights(folder, data.modality, config.backbone),
        names,
        {"train": len(train), "val": len(val_data)},
        preprocessing=preprocess.as_dict(),
    )
    val_counts = np.bincount(labels[rows["val"]], minlength=len(names))
    prior.chance = float(val_counts.max() / max(val_counts.sum(), 1))
    with tqdm(
        total=config.epochs, desc=f"pretrain {data.modality}", unit="epoch", disable=rank() != 0
    ) as bar:

        def progress(stats) -> None:
            prior.epoch_s.append(stats.seconds)
            prior.val_accuracy.append(stats.val_accuracy)
            bar.update(1)
            bar.set_postfix(loss=f"{stats.train_loss:.3f}", val_acc=f"{stats.val_accuracy:.3f}")

        fit(model, train, val_data, config, on_epoch=progress)
    if rank() == 0:
        folder.mkdir(parents=True, exist_ok=True)
        partial = prior.weights.with_name(prior.weights.name + ".partial")
        torch.save(model.backbone.state_dict(), partial)
        partial.replace(prior.weights)
    return prior


def build_prior(
    datasets: Mapping[str, ModalityDataset], settings: PretrainSettings, folder: Path, source: dict
) -> dict:
    """Pretrain every modality of ``settings`` into ``folder``; write and return ``prior.json``.

    ``source`` says what the pool is (its name, bags, the digest of the world they were recorded
    in: ``vamat_lab.pools.pool_source``); it is stored as given. Each modality's entry records its
    preprocessing, the input format networks that start from the prior must take.
    """
    settings.validate()
    info: dict = {
        "source": source,
        "settings": settings.as_dict(),
        "modalities": {},
        "processes": dist.get_world_size() if dist.is_initialized() else 1,
    }
    for modality in settings.modalities:
        prior = pretrain_modality(datasets[modality], settings, folder)
        info["modalities"][modality] = {**asdict(prior), "weights": prior.weights.name}
    if rank() == 0:
        (folder / PRIOR_INFO).write_text(json.dumps(info, indent=2))
    return info
