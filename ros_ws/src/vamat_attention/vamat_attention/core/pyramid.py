"""Itti-Koch-Niebur multiscale machinery: Gaussian pyramid, centre-surround, normalisation N(.).

Reading taken of the paper (section 3.2.1): it says "eight levels" with centres 2, 3, 4 compared
with surrounds 5, 6, 7 "respectively", i.e. a pyramid of levels 0-7 and delta = 3 only (three
centre-surround pairs, each giving an on-centre and an off-centre map: "six maps in total").
Itti et al. (1998) use nine levels and delta in {3, 4}; ``PyramidSpec(deltas=(3, 4))`` gives that.
Across-scale sums are formed at the finest centre level (Itti sums at level 4, which at vamat's
capture size of a few hundred pixels is a 16x16 map: too coarse to pick salient pixels from), and
conspicuity maps are returned at the input size so that all eight share one pixel grid.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import cv2
import numpy as np

#: Local maxima below this fraction of the map's maximum are ignored by N(.) (Walther's
#: SaliencyToolbox ``maxNormalizeStd`` uses the same 10 % threshold).
LOCAL_MAXIMA_THRESHOLD = 0.1


@dataclass(frozen=True)
class PyramidSpec:
    """Which pyramid levels are compared as centre and surround."""

    centre_levels: tuple[int, ...] = (2, 3, 4)  # c, Itti and the paper
    deltas: tuple[int, ...] = (3,)  # s = c + delta; the paper's reading (Itti: (3, 4))

    def __post_init__(self) -> None:
        if not self.centre_levels or not self.deltas:
            raise ValueError("centre_levels and deltas must not be empty")
        if min(self.centre_levels) < 0 or min(self.deltas) < 1:
            raise ValueError("centre levels must be >= 0 and deltas >= 1")

    @property
    def levels(self) -> int:
        """Number of pyramid levels needed (0 .. deepest surround)."""
        return max(self.centre_levels) + max(self.deltas) + 1

    def pairs(self) -> Iterator[tuple[int, int]]:
        """Yield the (centre, surround) level pairs."""
        for centre in self.centre_levels:
            for delta in self.deltas:
                yield centre, centre + delta


def gaussian_pyramid(image: np.ndarray, levels: int) -> list[np.ndarray]:
    """Return a dyadic Gaussian pyramid (level 0 = the image) of float32 maps.

    Levels that would be smaller than 1x1 repeat the last level, so tiny images still work.
    """
    pyramid = [np.asarray(image, dtype=np.float32)]
    for _ in range(1, levels):
        previous = pyramid[-1]
        if min(previous.shape[:2]) < 2:
            pyramid.append(previous)
        else:
            pyramid.append(cv2.pyrDown(previous))
    return pyramid


def resize_to(image: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Resize a map to (rows, cols) by bilinear interpolation (upsampling the coarser scale)."""
    if image.shape[:2] == tuple(shape):
        return image
    return cv2.resize(image, (int(shape[1]), int(shape[0])), interpolation=cv2.INTER_LINEAR)


def centre_surround(pyramid: list[np.ndarray], spec: PyramidSpec,
                    difference: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                    ) -> list[np.ndarray]:
    """Return the across-scale differences centre (-) surround, one map per pair, at the centre scale.

    ``difference(centre, surround_upsampled)`` defaults to the absolute difference.
    """
    diff = difference or (lambda c, s: np.abs(c - s))
    return [diff(pyramid[c], resize_to(pyramid[s], pyramid[c].shape[:2])) for c, s in spec.pairs()]


def on_off_centre_surround(pyramid: list[np.ndarray], spec: PyramidSpec) -> list[np.ndarray]:
    """Return the on-centre (increase) and off-centre (decrease) maps of every pair.

    This is the paper's "two contrast maps (one for intensity increase and one for decrease)".
    """
    on = centre_surround(pyramid, spec, lambda c, s: np.maximum(c - s, 0.0))
    off = centre_surround(pyramid, spec, lambda c, s: np.maximum(s - c, 0.0))
    return on + off


def normalise(feature_map: np.ndarray, maximum: float = 1.0) -> np.ndarray:
    """Apply Itti's N(.): scale to [0, M], then multiply by (M - m)^2.

    m is the mean of the local maxima (3x3 neighbourhood, above 10 % of M) other than the
    global one: a map with one strong peak keeps its weight, a map with many comparable peaks
    is suppressed. A constant map has no conspicuity and becomes zero.
    """
    values = np.asarray(feature_map, dtype=np.float32)
    low, high = float(values.min()), float(values.max())
    if not np.isfinite(high - low) or high - low <= 1e-12:
        return np.zeros_like(values)
    scaled = (values - low) * (maximum / (high - low))
    dilated = cv2.dilate(scaled, np.ones((3, 3), np.uint8))
    peaks = scaled[(scaled >= dilated) & (scaled > LOCAL_MAXIMA_THRESHOLD * maximum)]
    others = np.sort(peaks)[:-1]  # drop one instance of the global maximum
    mean_others = float(others.mean()) if others.size else 0.0
    return scaled * (maximum - mean_others) ** 2


def across_scale_sum(maps: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Return the point-by-point sum of the normalised maps, each resized to ``shape`` (Itti's (+))."""
    total = np.zeros(shape, dtype=np.float32)
    for feature_map in maps:
        total += normalise(resize_to(feature_map, shape))
    return total


def conspicuity(maps: list[np.ndarray], spec: PyramidSpec, pyramid_shapes: list[tuple[int, int]],
                output_shape: tuple[int, int]) -> np.ndarray:
    """Return N((+) N(maps)) formed at the finest centre level and resized to ``output_shape``."""
    working = pyramid_shapes[min(spec.centre_levels)]
    return resize_to(normalise(across_scale_sum(maps, working)), output_shape)
