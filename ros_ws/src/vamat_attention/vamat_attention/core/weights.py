"""Feature weights of the saliency map by structural similarity (SSIM).

The paper computes the eight weights "based on the Structural Similarity Index method" of
Rouhafzay et al. (2018), who set each channel's weight by its agreement with points humans
marked as salient; neither their code nor their formula is public and vamat has no human
fixations. The method taken, deterministic and documented:

1. R = the equal-weight saliency map (equation 1 with w_k = 1/8) of every exploration view.
2. w_k = max(0, mean over views of SSIM(C_k, R)), normalised to sum 1; a map that agrees with
   the consensus of all features gains weight, an idiosyncratic one loses it.
3. R = equation 1 with the new weights; repeat step 2 ``iterations`` times in all.

SSIM (Wang et al. 2004) on maps scaled to [0, 1]: 11x11 Gaussian window, sigma 1.5, K1 = 0.01,
K2 = 0.03, data range 1. Maps larger than SSIM_MAX_SIDE_PX are first shrunk (area averaging) to
that side: the conspicuity maps carry no detail finer than pyramid level 1, and the weights then
cost a fifth. If every SSIM is <= 0 the weights fall back to equal.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import cv2
import numpy as np

from vamat_attention.core.saliency import FEATURE_NAMES, combine

SSIM_K1 = 0.01
SSIM_K2 = 0.03
SSIM_SIGMA = 1.5
SSIM_WINDOW = 11
SSIM_MAX_SIDE_PX = 128
WEIGHT_METHODS = ("ssim", "equal")


def unit_range(image: np.ndarray) -> np.ndarray:
    """Scale a map to [0, 1] (a constant map becomes zeros)."""
    values = np.asarray(image, dtype=np.float32)
    low, high = float(values.min()), float(values.max())
    return (values - low) / (high - low) if high - low > 1e-12 else np.zeros_like(values)


def ssim(first: np.ndarray, second: np.ndarray) -> float:
    """Return the mean structural similarity of two maps, each scaled to [0, 1] first."""
    a, b = unit_range(_shrink(first)), unit_range(_shrink(second))
    if a.shape != b.shape:
        raise ValueError(f"maps differ in shape: {a.shape} vs {b.shape}")

    def blur(x: np.ndarray) -> np.ndarray:
        return cv2.GaussianBlur(x, (SSIM_WINDOW, SSIM_WINDOW), SSIM_SIGMA, borderType=cv2.BORDER_REFLECT)

    c1, c2 = SSIM_K1**2, SSIM_K2**2
    mu_a, mu_b = blur(a), blur(b)
    var_a = blur(a * a) - mu_a**2
    var_b = blur(b * b) - mu_b**2
    cov = blur(a * b) - mu_a * mu_b
    index = ((2 * mu_a * mu_b + c1) * (2 * cov + c2)) / ((mu_a**2 + mu_b**2 + c1) * (var_a + var_b + c2))
    return float(index.mean())


def _shrink(image: np.ndarray) -> np.ndarray:
    values = np.asarray(image, dtype=np.float32)
    scale = SSIM_MAX_SIDE_PX / max(values.shape[:2])
    if scale >= 1.0:
        return values
    size = (max(1, round(values.shape[1] * scale)), max(1, round(values.shape[0] * scale)))
    return cv2.resize(values, size, interpolation=cv2.INTER_AREA)


def equal_weights(names: Sequence[str] = FEATURE_NAMES) -> dict[str, float]:
    """Return weights 1/K for every feature."""
    return {name: 1.0 / len(names) for name in names}


def ssim_weights(views: Sequence[Mapping[str, np.ndarray]], iterations: int = 3,
                 names: Sequence[str] = FEATURE_NAMES) -> dict[str, float]:
    """Return the SSIM weights (sum 1) of the features over the exploration views (see module doc)."""
    if not views:
        raise ValueError("ssim_weights needs at least one view")
    if iterations < 1:
        raise ValueError("iterations must be >= 1")
    weights = equal_weights(names)
    for _ in range(iterations):
        references = [combine(view, weights) for view in views]
        pairs = list(zip(views, references, strict=True))
        scores = {name: max(0.0, float(np.mean([ssim(view[name], reference) for view, reference in pairs])))
                  for name in names}
        total = sum(scores.values())
        if total <= 0:
            return equal_weights(names)
        weights = {name: score / total for name, score in scores.items()}
    return weights


def feature_weights(method: str, views: Sequence[Mapping[str, np.ndarray]],
                    iterations: int = 3) -> dict[str, float]:
    """Return the weights of ``method`` ("ssim" or "equal")."""
    if method == "equal":
        return equal_weights()
    if method == "ssim":
        return ssim_weights(views, iterations)
    raise ValueError(f"unknown weight method {method!r}; known: {', '.join(WEIGHT_METHODS)}")
