"""Train a material classifier with the paper's per-modality recipes, seeded and repeatable.

Recipes (section 3.3 of the paper): vision Adam 1e-4 (betas 0.9/0.999, eps 1e-8, no weight
decay) with StepLR 7/0.1 and augmentation; touch SGD 1e-3 momentum 0.9, StepLR 7/0.1, a
weighted random sampler and early stopping; audio time and frequency masking. The paper names no
optimiser for audio: it uses the vision one. Those are fine-tuning recipes for ImageNet weights;
``tuned_recipe`` is one for networks that start from scratch: AdamW 1e-3 with weight decay, a
one-cycle schedule, label smoothing, early stopping, and only geometric augmentation (colour
jitter and grey images would blur the colour that tells materials apart). Early stopping
watches the validation loss, of validation objects (never the test objects).
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import torch
from torch import distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Dataset, DistributedSampler, WeightedRandomSampler

from vamat_classify.core.dataset import DatasetError, ModalityDataset
from vamat_classify.core.models import BACKBONES
from vamat_classify.core.preprocess import Preprocessor
from vamat_classify.tensor_cache import prepared_inputs
from vamat_common.vocabulary import MODALITIES

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    """Everything that decides a training run; stored in the checkpoint as a dict."""

    modality: str
    backbone: str = "resnet18"
    epochs: int = 20
    batch_size: int = 16
    optimizer: str = "adam"  # "adam", "adamw" or "sgd"
    lr: float = 1e-4
    momentum: float = 0.9  # sgd only
    betas: tuple[float, float] = (0.9, 0.999)  # adam only
    eps: float = 1e-8  # adam only
    weight_decay: float = 0.0
    schedule: str = "step"  # "step" (StepLR) or "onecycle" (OneCycleLR peaking at lr)
    step_size: int = 7  # StepLR: epochs between decays
    gamma: float = 0.1  # StepLR: decay factor
    label_smoothing: float = 0.0
    augment: bool = True  # vision and touch: flips, rotation; audio: masks
    photometric: bool = True  # with augment, vision also: colour jitter, blur, grey (the paper's)
    freeze_backbone: bool = False  # train the head only (a prior's features with a linear head)
    weighted_sampler: bool = False  # draw training samples inversely to their class frequency
    early_stopping_patience: int = 0  # epochs without a better validation loss before stopping; 0: off
    keep_best: bool = True  # end with the best validation loss's weights; False: the last epoch's
    seed: int = 0

    def validate(self) -> TrainConfig:
        if self.modality not in MODALITIES:
            raise DatasetError(f"unknown modality {self.modality!r}; known: {list(MODALITIES)}")
        if self.backbone not in BACKBONES:
            raise DatasetError(f"unknown backbone {self.backbone!r}; known: {list(BACKBONES)}")
        if self.optimizer not in OPTIMIZERS:
            raise DatasetError(f"unknown optimizer {self.optimizer!r}; known: {list(OPTIMIZERS)}")
        if self.schedule not in SCHEDULES:
            raise DatasetError(f"unknown schedule {self.schedule!r}; known: {list(SCHEDULES)}")
        if not 0.0 <= self.label_smoothing < 1.0:
            raise DatasetError(f"label_smoothing must be in [0, 1), got {self.label_smoothing}")
        if self.epochs < 1 or self.batch_size < 1 or self.lr <= 0 or self.step_size < 1:
            raise DatasetError("epochs, batch_size, lr and step_size must be positive")
        return self

    def as_dict(self) -> dict:
        values = asdict(self)
        values["betas"] = list(self.betas)
        return values


OPTIMIZERS = ("adam", "adamw", "sgd")
SCHEDULES = ("step", "onecycle")


def recipe(modality: str, **overrides: object) -> TrainConfig:
    """Return the paper's recipe for a modality, with ``overrides`` applied."""
    base = {
        "vision": TrainConfig("vision", optimizer="adam", lr=1e-4, augment=True),
        "touch": TrainConfig("touch", optimizer="sgd", lr=1e-3, momentum=0.9, augment=False,
                             weighted_sampler=True, early_stopping_patience=5),
        "audio": TrainConfig("audio", optimizer="adam", lr=1e-4, augment=True),
    }
    if modality not in base:
        raise DatasetError(f"unknown modality {modality!r}; known: {list(base)}")
    return replace(base[modality], **overrides).validate()


def tuned_recipe(modality: str, **overrides: object) -> TrainConfig:
    """Return the from-scratch recipe for a modality, with ``overrides`` applied.

    The same for every modality but for the input: geometric augmentation of images, masks of
    the log-Mel, and the weighted sampler for touch, whose materials are unevenly pressed. The
    one-cycle schedule runs its course and the last weights are kept: it ends at its lowest
    rate, and its early epochs, at a low rate near the initial weights, would win a comparison
    of validation losses that stops early.
    """
    base = TrainConfig(modality, epochs=12, optimizer="adamw", lr=1e-3, weight_decay=0.05,
                       schedule="onecycle", label_smoothing=0.1, augment=True, photometric=False,
                       weighted_sampler=modality == "touch", keep_best=False)
    return replace(base, **overrides).validate()


class PreparedDataset(Dataset):
    """Samples prepared once (crop or log-Mel), finished (augmented, normalised) per draw.

    With ``cache_dir`` the prepared samples are kept on disk by content (``tensor_cache``).
    """

    def __init__(self, data: ModalityDataset, preprocessor: Preprocessor,
                 labels: np.ndarray | None = None, cache_dir: Path | None = None) -> None:
        self.preprocessor = preprocessor
        self.inputs = prepared_inputs(data, preprocessor, cache_dir)
        self.labels = torch.from_numpy(data.labels if labels is None else labels)  # default: the materials

    def __len__(self) -> int:
        return len(self.inputs)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.preprocessor.finish(self.inputs[i]), self.labels[i]


@dataclass(frozen=True)
class EpochStats:
    epoch: int
    train_loss: float
    train_accuracy: float
    val_loss: float  # nan without validation samples
    val_accuracy: float
    lr: float
    seconds: float


@dataclass
class TrainResult:
    history: list[EpochStats]
    best_epoch: int  # the epoch whose weights the model holds at the end
    train_time_s: float


@contextlib.contextmanager
def deterministic(seed: int) -> Iterator[torch.Generator]:
    """Seed torch and force deterministic kernels for the block; yield a seeded generator."""
    previous = torch.are_deterministic_algorithms_enabled()
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True, warn_only=True)
    try:
        yield torch.Generator().manual_seed(seed)
    finally:
        torch.use_deterministic_algorithms(previous)


def make_loader(dataset: PreparedDataset, config: TrainConfig, generator: torch.Generator,
                train: bool, distributed: bool = False) -> DataLoader:
    """Return a single-process loader; training draws with the weighted sampler if configured.

    ``distributed`` training gives each process of the group its own shard of every epoch
    (``DistributedSampler``, seeded; the weighted sampler is not used then).
    """
    if train and distributed:
        sampler = DistributedSampler(dataset, shuffle=True, seed=config.seed)
        return DataLoader(dataset, batch_size=config.batch_size, sampler=sampler)
    if train and config.weighted_sampler:
        counts = torch.bincount(dataset.labels, minlength=int(dataset.labels.max()) + 1).clamp(min=1)
        weights = (1.0 / counts.double())[dataset.labels]
        sampler = WeightedRandomSampler(weights, len(dataset), replacement=True, generator=generator)
        return DataLoader(dataset, batch_size=config.batch_size, sampler=sampler)
    return DataLoader(dataset, batch_size=config.batch_size, shuffle=train, generator=generator)


def make_optimizer(model: nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    """The config's optimiser over the parameters that train (the head only when the backbone is frozen)."""
    parameters = [p for p in model.parameters() if p.requires_grad]
    if config.optimizer == "sgd":
        return torch.optim.SGD(parameters, lr=config.lr, momentum=config.momentum,
                               weight_decay=config.weight_decay)
    adam = torch.optim.AdamW if config.optimizer == "adamw" else torch.optim.Adam
    return adam(parameters, lr=config.lr, betas=config.betas, eps=config.eps,
                weight_decay=config.weight_decay)


def make_scheduler(optimizer: torch.optim.Optimizer, config: TrainConfig,
                   steps_per_epoch: int) -> tuple[torch.optim.lr_scheduler.LRScheduler, bool]:
    """Return the schedule and whether it steps per batch (one-cycle) rather than per epoch."""
    if config.schedule == "onecycle":
        return torch.optim.lr_scheduler.OneCycleLR(optimizer, max_lr=config.lr, epochs=config.epochs,
                                                   steps_per_epoch=max(steps_per_epoch, 1)), True
    return torch.optim.lr_scheduler.StepLR(optimizer, step_size=config.step_size, gamma=config.gamma), False


def freeze_backbone(model: nn.Module) -> None:
    """Keep a backbone's weights and batch-norm statistics as they are; only the head learns."""
    backbone = getattr(model, "backbone", None)
    if backbone is None:
        raise DatasetError("freeze_backbone needs a model with a backbone")
    for parameter in backbone.parameters():
        parameter.requires_grad_(False)


def channels_last(x: torch.Tensor, device: str) -> torch.Tensor:
    """Move a batch to ``device`` in the memory format oneDNN's CPU convolutions are fastest in."""
    return x.to(device, memory_format=torch.channels_last) if x.dim() == 4 else x.to(device)


def train_one_epoch(model: nn.Module, criterion: nn.Module, optimizer: torch.optim.Optimizer,
                    loader: DataLoader, device: str, *, frozen_backbone: bool = False,
                    batch_scheduler: torch.optim.lr_scheduler.LRScheduler | None = None,
                    ) -> tuple[float, float]:
    """Run one pass over ``loader``; return (mean loss, accuracy), over every process when distributed.

    A frozen backbone stays in eval mode, so its batch-norm statistics are not updated either.
    """
    model.train()
    if frozen_backbone:
        getattr(model, "module", model).backbone.eval()
    total_loss, correct, seen = 0.0, 0, 0
    for x, y in loader:
        x, y = channels_last(x, device), y.to(device)
        optimizer.zero_grad()
        logits = model(x)
        loss = criterion(logits, y)
        loss.backward()
        optimizer.step()
        if batch_scheduler is not None:
            batch_scheduler.step()
        total_loss += loss.item() * len(y)
        correct += int((logits.argmax(1) == y).sum())
        seen += len(y)
    if dist.is_initialized():
        totals = torch.tensor([total_loss, correct, seen], dtype=torch.float64)
        dist.all_reduce(totals)
        total_loss, correct, seen = totals.tolist()
    return total_loss / max(seen, 1), correct / max(seen, 1)


def evaluate(model: nn.Module, criterion: nn.Module, loader: DataLoader, device: str) -> tuple[float, float]:
    """Return (mean loss, accuracy) of ``model`` on ``loader``; nan for an empty loader."""
    model.eval()
    total_loss, correct, seen = 0.0, 0, 0
    with torch.no_grad():
        for x, y in loader:
            x, y = channels_last(x, device), y.to(device)
            logits = model(x)
            total_loss += criterion(logits, y).item() * len(y)
            correct += int((logits.argmax(1) == y).sum())
            seen += len(y)
    if not seen:
        return float("nan"), float("nan")
    return total_loss / seen, correct / seen


def fit(model: nn.Module, train_data: PreparedDataset, val_data: PreparedDataset | None,
        config: TrainConfig, *, device: str = "cpu",
        on_epoch: Callable[[EpochStats], None] | None = None) -> TrainResult:
    """Train ``model`` in place under ``config``; keep the weights of the best validation loss.

    Without validation samples, or with ``keep_best`` off, the last epoch's weights are kept.
    In a ``torch.distributed`` process group (``torchrun``) the model trains as
    DistributedDataParallel, each process on its shard of the training samples; every process
    validates on all validation samples, so all keep the same weights.
    """
    config.validate()
    if not len(train_data):
        raise DatasetError("no training samples")
    with deterministic(config.seed) as generator:
        model.to(device, memory_format=torch.channels_last)
        if config.freeze_backbone:
            freeze_backbone(model)
        distributed = dist.is_initialized()
        trained = DistributedDataParallel(model) if distributed else model
        criterion = nn.CrossEntropyLoss(label_smoothing=config.label_smoothing)
        val_criterion = nn.CrossEntropyLoss()  # early stopping compares plain validation losses
        optimizer = make_optimizer(model, config)
        train_loader = make_loader(train_data, config, generator, train=True, distributed=distributed)
        scheduler, per_batch = make_scheduler(optimizer, config, len(train_loader))
        val_loader = make_loader(val_data, config, generator, train=False) if val_data else None
        history: list[EpochStats] = []
        best_loss, best_epoch, best_state, stale = float("inf"), 0, None, 0
        started = time.perf_counter()
        for epoch in range(1, config.epochs + 1):
            t0 = time.perf_counter()
            lr = optimizer.param_groups[0]["lr"]
            if isinstance(train_loader.sampler, DistributedSampler):
                train_loader.sampler.set_epoch(epoch)
            train_loss, train_acc = train_one_epoch(trained, criterion, optimizer, train_loader, device,
                                                    frozen_backbone=config.freeze_backbone,
                                                    batch_scheduler=scheduler if per_batch else None)
            if not per_batch:
                scheduler.step()
            val_loss, val_acc = (evaluate(model, val_criterion, val_loader, device) if val_loader
                                 else (float("nan"), float("nan")))
            stats = EpochStats(epoch, train_loss, train_acc, val_loss, val_acc, lr, time.perf_counter() - t0)
            history.append(stats)
            if on_epoch:
                on_epoch(stats)
            if np.isfinite(val_loss) and val_loss < best_loss:
                best_loss, best_epoch, stale = val_loss, epoch, 0
                best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            elif np.isfinite(val_loss):
                stale += 1
                if config.early_stopping_patience and stale >= config.early_stopping_patience:
                    LOGGER.info("early stop after epoch %d (best %d)", epoch, best_epoch)
                    break
        if best_state is not None and config.keep_best:
            model.load_state_dict(best_state)
        else:
            best_epoch = history[-1].epoch
        return TrainResult(history, best_epoch, time.perf_counter() - started)
