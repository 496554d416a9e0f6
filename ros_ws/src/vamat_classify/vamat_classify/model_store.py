"""One home for trained models: ``models/<run>/``, one folder per training run, with one set of defaults.

``scripts/train.py`` and the main job write here, ``run_cell.py --replay`` and
``scripts/evaluate.py`` read from here. A run folder holds ``<modality>/checkpoint.pt`` (with its
curves and metrics), ``fusion/checkpoint.pt``, ``config.json`` and ``summary.json``; it is
complete when every classifier and the fusion MLP are there. Priors live under
``models/priors/``, benchmark runs under ``models/benchmarks/``.
"""

from __future__ import annotations

from pathlib import Path

#: Where models live, relative to the working directory.
MODELS_DIR = Path("models")
#: The checkpoint of each model, inside a run folder.
MODEL_FILES = {
    "vision": "vision/checkpoint.pt",
    "touch": "touch/checkpoint.pt",
    "audio": "audio/checkpoint.pt",
    "fusion": "fusion/checkpoint.pt",
}
#: The defaults of every training run (a 2-core CPU budget; --input-size 224 is the paper's).
DEFAULT_EPOCHS = 12
DEFAULT_FUSION_EPOCHS = 60
DEFAULT_INPUT_SIZE = "cpu"
DEFAULT_BATCH_SIZE = 16


def checkpoints(run: Path) -> dict[str, Path]:
    """Return the checkpoint path of every model of a run folder."""
    return {model: Path(run) / name for model, name in MODEL_FILES.items()}


def is_complete(run: Path) -> bool:
    return all(path.is_file() for path in checkpoints(run).values())


def newest_run(models_dir: Path = MODELS_DIR) -> Path | None:
    """Return the most recently trained complete run folder under ``models_dir``, if any."""
    complete = [folder for folder in Path(models_dir).glob("*") if is_complete(folder)]
    return max(complete, key=lambda folder: (folder / MODEL_FILES["fusion"]).stat().st_mtime, default=None)
