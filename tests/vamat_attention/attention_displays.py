"""Test images for the attention model's properties: odd-one-out displays and random scenes.

A display is a grid of identical distractors with one odd element that differs in one feature
only (Treisman's visual search displays, as Itti and Koch (2001) use them). Image size, element
size, pitch, the grid's offset from the border, the background and the odd element's place are
parameters, so a test can draw them (Hypothesis) instead of trusting one texture. A scene is a
random clutter of coloured ellipses and bars, for the mirror tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from vamat_attention.core import feature_maps
from vamat_attention.core.symmetry import symmetry_map

#: The image conspicuity maps (all but curvature, which needs a mesh), keyed by feature name.
MAPS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "intensity": feature_maps.intensity_map,
    "colour": feature_maps.colour_map,
    "orientation": feature_maps.orientation_map,
    "contrast": feature_maps.contrast_map,
    "entropy": feature_maps.entropy_map,
    "dkl": feature_maps.dkl_map,
    "symmetry": symmetry_map,
}
#: The channels a display can test, with the conspicuity map that should pop the odd element out.
CHANNELS = ("intensity", "colour", "orientation", "contrast", "entropy", "symmetry")
#: Half-extent range of the elements per channel (px). A bar must be a few Gabor wavelengths long
#: at the finest centre level (4 px at a quarter of the image size: 16 px) to have an orientation.
ELEMENT_PX = {"orientation": (12, 18)}
DEFAULT_ELEMENT_PX = (6, 12)
#: The smallest pitch per channel: the contrast map's 80 px window must not hold two elements.
MIN_PITCH_PX = {"contrast": 88}


@dataclass(frozen=True)
class DisplaySpec:
    """Where the elements go: a grid of ``pitch_px`` starting ``offset_px`` from the top-left corner."""

    channel: str
    rows_px: int
    cols_px: int
    element_px: int  # half the element's extent (bar half-length, disc radius, patch half-side)
    pitch_px: int
    offset_px: tuple[int, int]  # (row, col) of the first element's centre
    background: int  # grey level 0-255
    odd_index: int  # which element (row-major) is the odd one
    seed: int  # textures, polarity and the distractors' feature value

    def centres(self) -> np.ndarray:
        """Return the (row, col) centres of every element that fits wholly inside the image."""
        margin = self.element_px + 1
        rows = np.arange(self.offset_px[0], self.rows_px - margin, self.pitch_px)
        cols = np.arange(self.offset_px[1], self.cols_px - margin, self.pitch_px)
        grid = np.stack(np.meshgrid(rows, cols, indexing="ij"), axis=-1).reshape(-1, 2)
        return grid[(grid >= margin).all(axis=1)]


@dataclass(frozen=True)
class Display:
    """A rendered odd-one-out display and where its elements are."""

    spec: DisplaySpec
    image: np.ndarray  # HxWx3 uint8 RGB
    centres: np.ndarray  # (n, 2) row, col of every element
    odd: int  # index of the odd element in ``centres``

    def winner(self, feature_map: np.ndarray) -> int:
        """Return the index of the element whose grid cell holds the map's maximum (-1: none).

        A cell is the square of one pitch around an element's centre, so a maximum on the frame
        or between elements belongs to no element.
        """
        peak = np.array(np.unravel_index(int(np.argmax(feature_map)), feature_map.shape))
        distances = np.abs(self.centres - peak).max(axis=1)
        nearest = int(np.argmin(distances))
        return nearest if distances[nearest] <= self.spec.pitch_px / 2 else -1


def render(spec: DisplaySpec) -> Display:
    """Draw the display of ``spec``."""
    if spec.channel not in CHANNELS:
        raise ValueError(f"unknown channel {spec.channel!r}; known: {', '.join(CHANNELS)}")
    centres = spec.centres()
    if len(centres) < 4:
        raise ValueError("a display needs at least four elements")
    rng = np.random.default_rng(spec.seed)
    image = np.full((spec.rows_px, spec.cols_px, 3), spec.background, dtype=np.uint8)
    odd = spec.odd_index % len(centres)
    paint = PAINTERS[spec.channel](spec, rng)
    for index, centre in enumerate(centres):
        paint(image, (int(centre[1]), int(centre[0])), index == odd, rng)
    return Display(spec, image, centres, odd)


Painter = Callable[[np.ndarray, tuple[int, int], bool, np.random.Generator], None]


def _intensity(spec: DisplaySpec, rng: np.random.Generator) -> Painter:
    """Discs darker than the background, the odd one as much brighter (or the reverse)."""
    sign = 1 if rng.random() < 0.5 else -1
    step = 60

    def paint(image, centre, odd, _rng):
        level = spec.background + (sign if odd else -sign) * step
        cv2.circle(image, centre, spec.element_px, (level,) * 3, -1)

    return paint


def _colour(spec: DisplaySpec, rng: np.random.Generator) -> Painter:
    """Discs of one hue, the odd one of the opponent hue, all of the background's intensity."""
    d = 35
    b = spec.background
    hues = {
        "red": (b + 2 * d, b - d, b - d),
        "green": (b - d, b + 2 * d, b - d),
        "blue": (b - d, b - d, b + 2 * d),
        "yellow": (b + d, b + d, b - 2 * d),
    }
    pair = [("red", "green"), ("green", "red"), ("blue", "yellow"), ("yellow", "blue")][int(rng.integers(4))]

    def paint(image, centre, odd, _rng):
        cv2.circle(image, centre, spec.element_px, hues[pair[1] if odd else pair[0]], -1)

    return paint


def _orientation(spec: DisplaySpec, rng: np.random.Generator) -> Painter:
    """Bars at one angle (0/45/90/135 degrees), the odd one at right angles; light or dark."""
    angle = np.deg2rad(45.0 * int(rng.integers(4)))
    level = spec.background + (70 if spec.background < 128 else -70)
    thickness = max(2, spec.element_px // 3)

    def paint(image, centre, odd, _rng):
        a = angle + (np.pi / 2 if odd else 0.0)
        dx, dy = spec.element_px * np.cos(a), -spec.element_px * np.sin(a)
        start = (round(centre[0] - dx), round(centre[1] - dy))
        end = (round(centre[0] + dx), round(centre[1] + dy))
        cv2.line(image, start, end, (level,) * 3, thickness)

    return paint


def _noise_patch(
    image: np.ndarray,
    centre: tuple[int, int],
    half: int,
    amplitude: int,
    rng: np.random.Generator,
    block_px: int = 1,
) -> None:
    side = 2 * half + 1
    blocks = -(-side // block_px)
    noise = rng.integers(-amplitude, amplitude + 1, size=(blocks, blocks))
    noise = np.kron(noise, np.ones((block_px, block_px), dtype=np.int64))[:side, :side]
    col, row = centre
    patch = image[row - half : row + half + 1, col - half : col + half + 1].astype(np.int64)
    image[row - half : row + half + 1, col - half : col + half + 1] = np.clip(
        patch + noise[..., None], 0, 255
    )


def _contrast(spec: DisplaySpec, rng: np.random.Generator) -> Painter:
    """Noise patches of the background's mean, faint ones and one of high contrast."""

    def paint(image, centre, odd, noise_rng):
        _noise_patch(image, centre, spec.element_px, 80 if odd else 12, noise_rng)

    return paint


def _entropy(spec: DisplaySpec, rng: np.random.Generator) -> Painter:
    """Flat squares, the odd one a square of coarse noise with the same mean (many grey levels)."""
    level = spec.background + (50 if spec.background < 128 else -50)

    def paint(image, centre, odd, noise_rng):
        col, row = centre
        half = spec.element_px
        image[row - half : row + half + 1, col - half : col + half + 1] = level
        if odd:
            _noise_patch(image, centre, half, 45, noise_rng, block_px=3)

    return paint


def _symmetry(spec: DisplaySpec, rng: np.random.Generator) -> Painter:
    """Right triangles (no centre of symmetry), the odd element a disc of the same area."""
    level = spec.background + (90 if spec.background < 128 else -90)
    turn = int(rng.integers(4))

    def paint(image, centre, odd, _rng):
        col, row = centre
        h = spec.element_px
        if odd:
            cv2.circle(image, centre, round(h * np.sqrt(2.0 / np.pi)), (level,) * 3, -1)
            return
        corners = np.array([(-h, -h), (h, -h), (-h, h)])
        corners = np.rot90(np.eye(2), turn).astype(int) @ corners.T
        cv2.fillPoly(image, [np.array([(col + x, row + y) for x, y in corners.T], np.int32)], (level,) * 3)

    return paint


PAINTERS: dict[str, Callable[[DisplaySpec, np.random.Generator], Painter]] = {
    "intensity": _intensity,
    "colour": _colour,
    "orientation": _orientation,
    "contrast": _contrast,
    "entropy": _entropy,
    "symmetry": _symmetry,
}


def drawn_spec(channel: str, draw: Callable[[int, int], int]) -> DisplaySpec:
    """Return a display spec over the ranges the model is meant for; ``draw(low, high)`` picks an int.

    ``draw`` is a seeded generator (``seeded_spec``) or a Hypothesis strategy (the property tests).
    """
    low, high = ELEMENT_PX.get(channel, DEFAULT_ELEMENT_PX)
    element = draw(low, high)
    shortest = max(MIN_PITCH_PX.get(channel, 0), 3 * element + 4)
    pitch = draw(shortest, max(shortest, 60))
    offset = (draw(element + 2, pitch), draw(element + 2, pitch))
    rows, cols = draw(192, 512), draw(192, 512)
    return DisplaySpec(
        channel,
        rows,
        cols,
        element,
        pitch,
        offset,
        background=draw(60, 195),
        odd_index=draw(0, 2**16),
        seed=draw(0, 2**32 - 1),
    )


def seeded_spec(channel: str, seed: int) -> DisplaySpec:
    """Return the display spec drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return drawn_spec(channel, lambda low, high: int(rng.integers(low, high + 1)))


def random_scene(rows: int, cols: int, seed: int) -> np.ndarray:
    """Return a synthetic scene: coloured ellipses and bars of every orientation on a coloured ground."""
    rng = np.random.default_rng(seed)
    image = np.empty((rows, cols, 3), dtype=np.uint8)
    image[:] = rng.integers(0, 256, size=3)
    for _ in range(int(rng.integers(3, 12))):
        colour = tuple(int(v) for v in rng.integers(0, 256, size=3))
        centre = (int(rng.integers(0, cols)), int(rng.integers(0, rows)))
        if rng.random() < 0.5:
            axes = (int(rng.integers(3, 40)), int(rng.integers(3, 40)))
            cv2.ellipse(image, centre, axes, float(rng.uniform(0, 180)), 0, 360, colour, -1)
        else:
            end = (centre[0] + int(rng.integers(-60, 61)), centre[1] + int(rng.integers(-60, 61)))
            cv2.line(image, centre, end, colour, int(rng.integers(1, 8)))
    return image


def mirror_correlation(mapper: Callable[[np.ndarray], np.ndarray], image: np.ndarray, axis: int) -> float:
    """Return Pearson's r between the map of the mirrored image and the mirrored map of the image."""
    mirrored_map = np.flip(mapper(image), axis).ravel()
    map_of_mirrored = mapper(np.ascontiguousarray(np.flip(image, axis))).ravel()
    if mirrored_map.std() == 0 and map_of_mirrored.std() == 0:
        return 1.0
    return float(np.corrcoef(mirrored_map, map_of_mirrored)[0, 1])
