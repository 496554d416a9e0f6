"""One home for trained models: ``models/<run>/``, one folder per training run, with one set of defaults.

``scripts/train.py`` and the main job write here, ``run_cell.py --replay`` and
``scripts/evaluate.py`` read from here. A run folder holds ``<modality>/checkpoint.pt`` (with its
curves and metrics), ``fusion/checkpoint.pt``, ``config.json`` and ``summary.json``; it is
complete when every classifier and the fusion MLP are there. Priors live under
``models/priors/``, benchmark runs under ``models/benchmarks/``.

This module is the only one that knows that layout: every other module and script asks it for a
run's folder, a model's checkpoint, a prior's folder or a benchmark's run instead of joining the
names itself, so the layout (and a user's existing ``models/`` folder) stays one thing.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping
from pathlib import Path

from vamat_common.vocabulary import MODALITIES

#: Where models live, relative to the working directory.
MODELS_DIR = Path("models")
#: The folders of the priors (scripts/pretrain.py) and of the benchmarks' runs, under the models root.
PRIORS = "priors"
BENCHMARKS = "benchmarks"
#: The model a run trains beside its modality classifiers, and every model of a complete run.
FUSION = "fusion"
MODELS: tuple[str, ...] = (*(modality.value for modality in MODALITIES), FUSION)
#: Each model's checkpoint, in the model's own folder of the run (beside its curves and metrics).
CHECKPOINT = "checkpoint.pt"
#: The checkpoint of each model, inside a run folder.
MODEL_FILES = {model: f"{model}/{CHECKPOINT}" for model in MODELS}
#: What a run was asked for (the training options) and what it gave, in the run folder.
RUN_CONFIG = "config.json"
RUN_SUMMARY = "summary.json"
#: The defaults of every training run (a 2-core CPU budget; --input-size 224 is the paper's).
DEFAULT_EPOCHS = 12
DEFAULT_FUSION_EPOCHS = 60
DEFAULT_INPUT_SIZE = "cpu"
DEFAULT_BATCH_SIZE = 16


def keyed_name(stem: str, identity: Mapping) -> str:
    """Name a folder ``<stem>-<key>`` for what made it; the key is 12 hex digits of its SHA-256.

    ``identity`` (JSON, hashed with sorted keys) says what the folder's models were made from and
    how, so the same inputs find the same folder again and other inputs another one.
    """
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:12]
    return f"{stem}-{digest}"


def run_folder(name: str = "", models_dir: Path = MODELS_DIR) -> Path:
    """Return the folder of the training run ``name`` (empty: a new time stamp, ``YYYYmmdd-HHMMSS``)."""
    return Path(models_dir) / (name or time.strftime("%Y%m%d-%H%M%S"))


def model_folder(run: Path, model: str) -> Path:
    """Return the folder of one model of a run: its checkpoint, learning curves and metrics."""
    return Path(run) / model


def checkpoint_path(run: Path, model: str) -> Path:
    """Return the checkpoint of one model of a run (a modality's classifier or ``fusion``)."""
    return model_folder(run, model) / CHECKPOINT


def checkpoints(run: Path) -> dict[str, Path]:
    """Return the checkpoint path of every model of a run folder."""
    return {model: checkpoint_path(run, model) for model in MODELS}


def config_path(run: Path) -> Path:
    """Return the file holding the options a run was trained with."""
    return Path(run) / RUN_CONFIG


def summary_path(run: Path) -> Path:
    """Return the file holding a run's split, initialisation and each model's metrics."""
    return Path(run) / RUN_SUMMARY


def is_complete(run: Path) -> bool:
    """Tell whether every classifier and the fusion MLP of a run folder are there."""
    return all(path.is_file() for path in checkpoints(run).values())


def newest_run(models_dir: Path = MODELS_DIR) -> Path | None:
    """Return the most recently trained complete run folder under ``models_dir``, if any."""
    complete = [folder for folder in Path(models_dir).glob("*") if is_complete(folder)]
    return max(complete, key=lambda folder: checkpoint_path(folder, FUSION).stat().st_mtime, default=None)


def priors_dir(models_dir: Path = MODELS_DIR) -> Path:
    """Return the folder holding every prior, one folder each."""
    return Path(models_dir) / PRIORS


def prior_folder(name: str, models_dir: Path = MODELS_DIR) -> Path:
    """Return the folder of the prior ``name`` (``<pool>-<key>``)."""
    return priors_dir(models_dir) / name


def benchmark_run(name: str, models_dir: Path = MODELS_DIR) -> Path:
    """Return the run folder of the benchmark models ``name`` (``<benchmark>-<key>``)."""
    return Path(models_dir) / BENCHMARKS / name
