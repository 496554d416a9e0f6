"""Itti-Koch-Niebur multiscale machinery: Gaussian pyramid, centre-surround, normalisation N(.).

Reading taken of the paper (section 3.2.1): it says "eight levels" with centres 2, 3, 4 compared
with surrounds 5, 6, 7 "respectively", i.e. a pyramid of levels 0-7 and delta = 3 only (three
centre-surround pairs, each giving an on-centre and an off-centre map: "six maps in total").
Itti et al. (1998) use nine levels and delta in {3, 4}; ``PyramidSpec(deltas=(3, 4))`` gives that.
Across-scale sums are formed at the finest centre level (Itti sums at level 4, which at vamat's
capture size of a few hundred pixels is a 16x16 map: too coarse to pick salient pixels from), and
conspicuity maps are returned at the input size so that all eight share one pixel grid.

Borders: every filter reflects the image at the frame (the mirror line on the frame itself), so a
uniform background stays uniform up to the edge and an element at the frame keeps its full
response; nothing near the frame is attenuated (SaliencyToolbox's border attenuation would ramp an
odd element at the frame towards zero). Two alternatives measured worse on the pop-out displays
and the study objects: averaging over the in-frame pixels only (normalised convolution) turns a
thin strip of background between an object and the frame into a bar, and replicating the edge
pixels smears texture into streaks. What let the frame win before was N(.) stretching the
coarsest pair, whose surround is 2x2 pixels, to full range: ``across_scale_sum`` weights the pairs
of a feature by their strength instead. The one remaining way the frame can win is the mirrored
twin of an object a coarse pixel from the frame, which the coarsest oriented filters see as a bar
across it (1 of 378 study63 exploration views). Window statistics (contrast, entropy) have a
plateau the size of their window around a feature; near the frame its maximum may lie on the
frame, still within the window of the feature. The pyramid is registered on pixel centres, so
every map is mirror-true.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import cv2
import numpy as np

#: Local maxima below this fraction of the map's maximum are ignored by N(.) (Walther's
#: SaliencyToolbox ``maxNormalizeStd`` uses the same 10 % threshold).
LOCAL_MAXIMA_THRESHOLD = 0.1
#: Centre-surround differences of image features (inputs in [0, 1]) up to this size are float
#: rounding, not features (one grey level is 3.9e-3): N(.) would stretch them into a full map.
FEATURE_FLOOR = 1e-5
#: The 5-tap binomial kernel of Burt and Adelson's pyramid (and of cv2.pyrDown).
BINOMIAL_KERNEL = np.array([1.0, 4.0, 6.0, 4.0, 1.0], dtype=np.float32) / 16.0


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
    """Return a dyadic Gaussian pyramid (level 0 = the image) of float32 maps, registered on pixel centres.

    Each level blurs the previous one with the binomial kernel of ``cv2.pyrDown`` (reflecting
    at the frame) and then averages it over 2x2 pixels (``cv2.resize``, INTER_AREA), so that a
    coarse pixel sits at the centre of the fine pixels it summarises: the convention
    ``resize_to`` upsamples with. (``cv2.pyrDown`` keeps every other pixel, which puts a surround
    (2^k - 1) / 2 pixels towards the bottom right of its centre, k levels apart.) Odd sizes round
    up. Levels that would be smaller than 1x1 repeat the last level, so tiny images still work.
    """
    pyramid = [np.asarray(image, dtype=np.float32)]
    for _ in range(1, levels):
        previous = pyramid[-1]
        if min(previous.shape[:2]) < 2:
            pyramid.append(previous)
            continue
        blurred = cv2.sepFilter2D(previous, cv2.CV_32F, BINOMIAL_KERNEL, BINOMIAL_KERNEL,
                                  borderType=cv2.BORDER_REFLECT)
        rows, cols = previous.shape[:2]
        pyramid.append(cv2.resize(blurred, ((cols + 1) // 2, (rows + 1) // 2), interpolation=cv2.INTER_AREA))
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
    """Return Itti's (+): the point-by-point sum of the normalised maps, each resized to ``shape``.

    The maps are the centre-surround pairs of one feature, so they share a unit: each N(map)
    is weighted by its peak relative to the strongest pair's. (Itti stretches every pair to the
    same range, which lets the coarsest pair, whose 2x2 px surround sees only the outline of a
    texture and the frame, outvote the pair that resolves the odd element.) A feature whose pairs
    never exceed FEATURE_FLOOR is absent and sums to zero.
    """
    total = np.zeros(shape, dtype=np.float32)
    resized = [resize_to(feature_map, shape) for feature_map in maps]
    peaks = [float(np.max(m)) if m.size else 0.0 for m in resized]
    strongest = max(peaks, default=0.0)
    if strongest <= FEATURE_FLOOR:
        return total
    for feature_map, peak in zip(resized, peaks, strict=True):
        total += normalise(feature_map) * (peak / strongest)
    return total


def conspicuity(maps: list[np.ndarray], spec: PyramidSpec, pyramid_shapes: list[tuple[int, int]],
                output_shape: tuple[int, int]) -> np.ndarray:
    """Return N((+) N(maps)) formed at the finest centre level and resized to ``output_shape``."""
    working = pyramid_shapes[min(spec.centre_levels)]
    return resize_to(normalise(across_scale_sum(maps, working)), output_shape)
