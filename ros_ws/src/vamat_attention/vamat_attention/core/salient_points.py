"""Salient pixels by iterative non-maximum suppression of a saliency map."""

from __future__ import annotations

import numpy as np


def non_maximum_suppression(saliency: np.ndarray, count: int, window_px: int,
                            mask: np.ndarray | None = None,
                            min_fraction: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Return up to ``count`` salient pixels (row, col) and their saliency, most salient first.

    Repeatedly take the global maximum, keep it and zero the window x window square centred on it,
    so no two returned pixels lie within one window (|d row| and |d col| both <= window // 2).
    Stops early when the maximum falls to ``min_fraction`` of the first one or below (or to 0).
    Only pixels where ``mask`` is true are candidates; ties go to the first pixel in row-major order.
    """
    if count < 1 or window_px < 1:
        raise ValueError("count and window_px must be >= 1")
    work = np.array(saliency, dtype=np.float64)
    if mask is not None:
        work[~np.asarray(mask, dtype=bool)] = 0.0
    work[~np.isfinite(work)] = 0.0
    half = window_px // 2
    pixels: list[tuple[int, int]] = []
    values: list[float] = []
    first = None
    while len(pixels) < count:
        index = int(np.argmax(work))
        row, col = divmod(index, work.shape[1])
        value = float(work[row, col])
        if first is None:
            first = value
        if value <= 0.0 or value <= min_fraction * first:
            break
        pixels.append((row, col))
        values.append(value)
        work[max(row - half, 0):row + half + 1, max(col - half, 0):col + half + 1] = 0.0
    return np.array(pixels, dtype=np.int64).reshape(-1, 2), np.array(values, dtype=np.float64)
