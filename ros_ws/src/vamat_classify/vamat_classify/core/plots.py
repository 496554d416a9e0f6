"""Figures of training and evaluation: learning curves (the paper's Figures 5-10) and confusion matrices."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402


def save(figure: plt.Figure, path: Path, dpi: int) -> Path:
    """Lay out, write and close a figure."""
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path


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
    return save(figure, path, dpi=100)


def draw_confusion(axis: plt.Axes, matrix: np.ndarray, labels: Sequence[str], title: str,
                   rows: tuple[str, Sequence[str]] | None = None) -> plt.Axes:
    """Draw a confusion matrix with counts in the cells: rows the true class, or ``rows`` (name, labels)."""
    image = axis.imshow(matrix, cmap="Blues")
    row_name, row_labels = rows or ("true", labels)
    axis.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
    axis.set_yticks(range(matrix.shape[0]), row_labels)
    axis.set_xlabel("predicted")
    axis.set_ylabel(row_name)
    axis.set_title(title)
    for (i, j), count in np.ndenumerate(matrix):
        axis.text(j, i, str(count), ha="center", va="center",
                  color="white" if count > matrix.max() / 2 else "black")
    return image


def plot_confusion_matrix(matrix: np.ndarray, labels: Sequence[str], title: str, path: Path) -> Path:
    """Plot one confusion matrix with its colour bar."""
    figure, axis = plt.subplots(figsize=(6, 5))
    figure.colorbar(draw_confusion(axis, matrix, labels, title), ax=axis)
    return save(figure, path, dpi=100)


def plot_confusion_grid(panels: Sequence[Sequence[tuple[str, np.ndarray]]], labels: Sequence[str], title: str,
                        path: Path, rows: tuple[str, Sequence[str]] | None = None) -> Path:
    """Plot rows of (title, confusion matrix) panels in one figure; ``rows`` as in ``draw_confusion``."""
    figure_rows, columns = len(panels), max(len(row) for row in panels)
    height = 3.4 if rows is None else 1.2 + 0.3 * len(rows[1])
    figure, axes = plt.subplots(figure_rows, columns, figsize=(3.6 * columns, height * figure_rows),
                                squeeze=False)
    for axis_row, row in zip(axes, panels, strict=True):
        for axis, (name, matrix) in zip(axis_row, row, strict=False):
            draw_confusion(axis, matrix, labels, name, rows)
    figure.suptitle(title)
    return save(figure, path, dpi=70)


def plot_fold_curves(panels: Sequence[Sequence[tuple[str, Sequence[Sequence[dict]]]]], title: str,
                     path: Path) -> Path:
    """Plot training and validation accuracy per epoch, one thin line per fold, in rows of panels."""
    rows, columns = len(panels), max(len(row) for row in panels)
    figure, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 2.8 * rows), squeeze=False)
    for axis_row, row in zip(axes, panels, strict=True):
        for axis, (name, histories) in zip(axis_row, row, strict=False):
            for fold, history in enumerate(histories):
                epochs = [h["epoch"] for h in history]
                axis.plot(epochs, [h["train_accuracy"] for h in history], color="tab:blue", alpha=0.6,
                          label="training" if fold == 0 else None)
                if any(np.isfinite(h.get("val_accuracy", np.nan)) for h in history):
                    axis.plot(epochs, [h["val_accuracy"] for h in history], color="tab:orange", alpha=0.6,
                              label="validation" if fold == 0 else None)
            axis.set_title(name)
            axis.set_ylim(0.0, 1.0)
            axis.set_xlabel("epoch")
            axis.xaxis.set_major_locator(MaxNLocator(integer=True))
            axis.grid(alpha=0.3)
            if histories:
                axis.legend(fontsize=7)
    figure.suptitle(title)
    return save(figure, path, dpi=70)


def plot_intervals(rows: Sequence[tuple[str, float, float, float]], title: str, xlabel: str,
                   path: Path) -> Path:
    """Plot (name, mean, low, high) rows as points with interval bars, with a line at zero."""
    figure, axis = plt.subplots(figsize=(7, 0.35 * len(rows) + 1.2))
    positions = np.arange(len(rows))[::-1]
    for y, (_, mean, low, high) in zip(positions, rows, strict=True):
        if np.isfinite(low) and np.isfinite(high):
            axis.plot([low, high], [y, y], color="tab:blue")
        axis.plot([mean], [y], "o", color="tab:blue")
    axis.axvline(0.0, color="black", linewidth=0.8)
    axis.set_yticks(positions, [row[0] for row in rows], fontsize=8)
    axis.set_xlabel(xlabel)
    axis.set_title(title)
    axis.grid(axis="x", alpha=0.3)
    return save(figure, path, dpi=80)


def plot_reliability(panels: Sequence[tuple[str, Sequence[tuple[str, np.ndarray, np.ndarray]]]], title: str,
                     path: Path) -> Path:
    """Plot reliability diagrams: per panel, (name, bin confidence, bin accuracy) lines and the diagonal."""
    figure, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.6), squeeze=False)
    for axis, (name, lines) in zip(axes[0], panels, strict=True):
        axis.plot([0, 1], [0, 1], color="black", linewidth=0.8, linestyle=":", label="calibrated")
        for label, confidence, accuracy in lines:
            used = np.isfinite(confidence)
            axis.plot(confidence[used], accuracy[used], marker="o", label=label)
        axis.set_xlim(0, 1)
        axis.set_ylim(0, 1)
        axis.set_xlabel("confidence (top probability)")
        axis.set_ylabel("accuracy")
        axis.set_title(name)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    figure.suptitle(title)
    return save(figure, path, dpi=80)


def plot_budget_curves(curves: Sequence[tuple[str, *tuple[np.ndarray, ...]]], title: str, path: Path) -> Path:
    """Plot accuracy against probes and against cost: (name, probes, cost, mean, low, high) per strategy."""
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name, probes, cost, mean, low, high in curves:
        for axis, x in ((axes[0], probes), (axes[1], cost)):
            line, = axis.plot(x, mean, marker="o", label=name)
            finite = np.isfinite(low) & np.isfinite(high)
            axis.fill_between(x[finite], low[finite], high[finite], color=line.get_color(), alpha=0.15)
    for axis, xlabel in ((axes[0], "probes per object"), (axes[1], "mean cost per object (s)")):
        axis.set_xlabel(xlabel)
        axis.set_ylabel("accuracy")
        axis.set_ylim(0, 1)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    axes[0].xaxis.set_major_locator(MaxNLocator(integer=True))
    figure.suptitle(title)
    return save(figure, path, dpi=80)
