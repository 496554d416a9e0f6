"""Figures of training and evaluation: learning curves (the seed's Figures 5-10) and confusion matrices."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402


def write_curves_csv(history: Sequence[dict], path: Path) -> Path:
    """Write one row per epoch with every field of the history."""
    with path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(history[0]))
        writer.writeheader()
        writer.writerows(history)
    return path


def plot_learning_curves(history: Sequence[dict], title: str, path: Path) -> Path:
    """Plot (a) loss and (b) accuracy over epochs, training and validation."""
    epochs = [h["epoch"] for h in history]
    figure, axes = plt.subplots(1, 2, figsize=(10, 4))
    for axis, metric, name in ((axes[0], "loss", "(a) loss"), (axes[1], "accuracy", "(b) accuracy")):
        axis.plot(epochs, [h[f"train_{metric}"] for h in history], marker="o", label="training")
        if any(np.isfinite(h.get(f"val_{metric}", np.nan)) for h in history):
            axis.plot(epochs, [h[f"val_{metric}"] for h in history], marker="o", label="validation")
        axis.set_xlabel("epoch")
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))
        axis.set_ylabel(metric)
        axis.set_title(name)
        axis.legend()
        axis.grid(alpha=0.3)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def plot_confusion_matrix(matrix: np.ndarray, labels: Sequence[str], title: str, path: Path) -> Path:
    """Plot a confusion matrix with counts in the cells (rows true, columns predicted)."""
    figure, axis = plt.subplots(figsize=(6, 5))
    image = axis.imshow(matrix, cmap="Blues")
    axis.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
    axis.set_yticks(range(len(labels)), labels)
    axis.set_xlabel("predicted")
    axis.set_ylabel("true")
    axis.set_title(title)
    for (i, j), count in np.ndenumerate(matrix):
        axis.text(j, i, str(count), ha="center", va="center",
                  color="white" if count > matrix.max() / 2 else "black")
    figure.colorbar(image, ax=axis)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
