"""Saliency overlays for people: the view with its saliency map and chosen pixels drawn on it."""

from __future__ import annotations

import cv2
import numpy as np


def saliency_overlay(rgb: np.ndarray, saliency: np.ndarray, pixels_rc: np.ndarray,
                     alpha: float = 0.55) -> np.ndarray:
    """Return an RGB uint8 image: the view blended with the saliency (inferno), chosen pixels ringed."""
    values = np.asarray(saliency, dtype=np.float32)
    peak = float(values.max())
    scaled = np.uint8(np.clip(values / peak if peak > 0 else values, 0, 1) * 255)
    heat = cv2.cvtColor(cv2.applyColorMap(scaled, cv2.COLORMAP_INFERNO), cv2.COLOR_BGR2RGB)
    image = cv2.addWeighted(np.ascontiguousarray(rgb, dtype=np.uint8), 1.0 - alpha, heat, alpha, 0.0)
    radius = max(2, min(image.shape[:2]) // 64)
    for rank, (row, col) in enumerate(np.asarray(pixels_rc, dtype=int).reshape(-1, 2)):
        cv2.circle(image, (int(col), int(row)), radius + 2, (0, 255, 0), 1, cv2.LINE_AA)
        cv2.putText(image, str(rank), (int(col) + radius + 2, int(row)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.3, (0, 255, 0), 1, cv2.LINE_AA)
    return image
