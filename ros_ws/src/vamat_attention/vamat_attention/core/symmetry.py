"""Symmetry conspicuity: Loy and Zelinsky's fast radial symmetry transform (FRST, PAMI 2003).

The paper's reference [32] for "bilateral and radial symmetric points" cannot be identified; FRST
is the published detector chosen here. With alpha = 1 (its least strict radial setting) it also
responds on the axis between pairs of parallel opposing edges, i.e. to bilateral symmetry, and
with both gradient polarities (dark and bright centres) counted. The transform map, bright on
dark as the paper describes, then goes through the centre-surround path like the other features.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vamat_attention.core.feature_maps import intensity_image
from vamat_attention.core.pyramid import (
    PyramidSpec,
    centre_surround,
    conspicuity,
    gaussian_pyramid,
    resize_to,
)


@dataclass(frozen=True)
class SymmetryConfig:
    """FRST parameters (Loy and Zelinsky's names)."""

    radii_px: tuple[int, ...] = (2, 4, 8, 16)  # radii n at the working scale
    working_level: int = 1  # pyramid level the transform runs at (1 = half the capture size)
    alpha: float = 1.0  # radial strictness; 1 admits bilateral symmetry
    gradient_threshold: float = 0.1  # beta: ignore gradients below this fraction of the largest
    pyramid: PyramidSpec = PyramidSpec()

    def __post_init__(self) -> None:
        if not self.radii_px or min(self.radii_px) < 1:
            raise ValueError("radii_px must be positive")
        if self.working_level < 0 or self.alpha <= 0 or not 0 <= self.gradient_threshold < 1:
            raise ValueError("working_level >= 0, alpha > 0 and gradient_threshold in [0, 1) required")


def radial_symmetry(grey: np.ndarray, config: SymmetryConfig = SymmetryConfig()) -> np.ndarray:
    """Return the FRST map S = mean_n (F_n * A_n) of a grey image, dark and bright symmetry alike."""
    image = np.asarray(grey, dtype=np.float32)
    gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3)
    magnitude = np.hypot(gx, gy)
    rows, cols = image.shape
    total = np.zeros((rows, cols), dtype=np.float32)
    peak = float(magnitude.max())
    if peak <= 1e-12:
        return total
    ys, xs = np.nonzero(magnitude > config.gradient_threshold * peak)
    mag = magnitude[ys, xs]
    ux, uy = gx[ys, xs] / mag, gy[ys, xs] / mag
    for n in config.radii_px:
        orientation = np.zeros(rows * cols, dtype=np.float64)
        strength = np.zeros(rows * cols, dtype=np.float64)
        for sign in (1.0, -1.0):  # positively and negatively affected pixels
            px = np.round(xs + sign * n * ux).astype(np.int64)
            py = np.round(ys + sign * n * uy).astype(np.int64)
            inside = (px >= 0) & (px < cols) & (py >= 0) & (py < rows)  # a vote off the frame is lost
            index = py[inside] * cols + px[inside]
            orientation += sign * np.bincount(index, minlength=rows * cols)
            strength += sign * np.bincount(index, weights=mag[inside], minlength=rows * cols)
        kappa = 8.0 if n == 1 else 9.9
        clipped = np.clip(orientation, -kappa, kappa)
        f_n = (strength / kappa) * (np.abs(clipped) / kappa) ** config.alpha
        f_n = np.abs(f_n).reshape(rows, cols).astype(np.float32)  # both polarities
        total += cv2.GaussianBlur(f_n, (0, 0), sigmaX=0.25 * n + 1e-3)
    return total / len(config.radii_px)


def symmetry_map(rgb: np.ndarray, config: SymmetryConfig = SymmetryConfig()) -> np.ndarray:
    """Return C_sym: FRST at the working scale, then centre-surround and N(.), at the input size."""
    intensity = intensity_image(rgb)
    working = gaussian_pyramid(intensity, config.working_level + 1)[-1]
    transform = resize_to(radial_symmetry(working, config), intensity.shape[:2])
    pyramid = gaussian_pyramid(transform, config.pyramid.levels)
    maps = centre_surround(pyramid, config.pyramid)
    return conspicuity(maps, config.pyramid, [p.shape[:2] for p in pyramid], intensity.shape[:2])
