"""Each conspicuity map peaks on the feature planted in a synthetic image; DKL and eq. 1 are exact."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vamat_attention.core import feature_maps
from vamat_attention.core.feature_maps import DKL_LMS0, DKL_RGB_TO_LMS, FeatureConfig, rgb_to_dkl
from vamat_attention.core.pyramid import PyramidSpec, across_scale_sum, gaussian_pyramid, normalise, resize_to
from vamat_attention.core.saliency import FEATURE_NAMES, combine, conspicuity_maps
from vamat_attention.core.symmetry import symmetry_map

SIZE = 128


def peak(feature_map: np.ndarray) -> np.ndarray:
    return np.array(np.unravel_index(int(np.argmax(feature_map)), feature_map.shape))


def grey(level: int = 90) -> np.ndarray:
    return np.full((SIZE, SIZE, 3), level, dtype=np.uint8)


def test_intensity_peaks_on_a_bright_blob() -> None:
    image = grey(60)
    cv2.circle(image, (90, 40), 6, (240, 240, 240), -1)  # centre (x, y) = (col, row)
    assert np.linalg.norm(peak(feature_maps.intensity_map(image)) - (40, 90)) <= 8


@pytest.mark.parametrize("mapper", [feature_maps.colour_map, feature_maps.dkl_map], ids=["colour", "dkl"])
def test_colour_maps_peak_on_a_red_patch_among_green(mapper) -> None:
    image = np.zeros((SIZE, SIZE, 3), dtype=np.uint8)
    image[:] = (30, 170, 30)
    image[80:94, 20:34] = (200, 30, 30)
    row, col = peak(mapper(image))
    assert 74 <= row <= 100 and 14 <= col <= 40


def test_orientation_peaks_on_the_odd_bar() -> None:
    """Bars at the scale of the centre levels (2-4: a quarter to a sixteenth of 256 px)."""
    image = np.full((256, 256, 3), 40, dtype=np.uint8)
    odd = (3, 2)
    for i in range(6):
        for j in range(6):
            r, c = 24 + 40 * i, 24 + 40 * j
            if (i, j) == odd:
                cv2.line(image, (c, r - 12), (c, r + 12), (220, 220, 220), 5)  # vertical
            else:
                cv2.line(image, (c - 12, r), (c + 12, r), (220, 220, 220), 5)  # horizontal
    expected = (24 + 40 * odd[0], 24 + 40 * odd[1])
    assert np.linalg.norm(peak(feature_maps.orientation_map(image)) - expected) <= 12


def test_contrast_is_high_on_texture_and_low_on_a_flat_region() -> None:
    rng = np.random.default_rng(1)
    image = grey(120)
    image[10:50, 70:110] = rng.integers(0, 256, size=(40, 40, 1), dtype=np.uint8)
    image[70:120, 10:60] = 120 + rng.integers(0, 4, size=(50, 50, 1), dtype=np.uint8)  # low contrast
    contrast = feature_maps.contrast_map(image, FeatureConfig(contrast_window_px=16))
    row, col = peak(contrast)
    assert 2 <= row <= 58 and 62 <= col <= 118
    assert contrast[80:110, 20:50].mean() < 0.05 * contrast[20:40, 80:100].mean()


def test_entropy_peaks_on_a_noisy_patch() -> None:
    rng = np.random.default_rng(2)
    image = grey(100)
    image[30:54, 80:104] = rng.integers(0, 256, size=(24, 24, 3), dtype=np.uint8)
    row, col = peak(feature_maps.entropy_map(image))
    assert 22 <= row <= 62 and 72 <= col <= 112


def test_symmetry_peaks_at_the_centre_of_a_symmetric_shape() -> None:
    image = grey(50)
    cv2.circle(image, (40, 84), 12, (230, 230, 230), -1)
    cv2.line(image, (80, 20), (120, 50), (230, 230, 230), 2)  # asymmetric distractors
    cv2.line(image, (90, 90), (100, 120), (230, 230, 230), 2)
    assert np.linalg.norm(peak(symmetry_map(image)) - (84, 40)) <= 6


def test_dkl_matches_the_published_transform() -> None:
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, size=(4, 5, 3), dtype=np.uint8)
    c = rgb.astype(np.float64) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    lms = np.einsum("ij,hwj->hwi", DKL_RGB_TO_LMS, linear) - DKL_LMS0
    l0, m0, s0 = DKL_LMS0
    fac = 1 / (l0 + m0)
    big_l, big_m, big_s = lms[..., 0], lms[..., 1], lms[..., 2]
    expected = np.stack([np.sqrt(3) * fac * (big_l + big_m),
                         fac * (np.hypot(l0, m0) / l0 * big_l - np.hypot(l0, m0) / m0 * big_m),
                         fac * (-big_l - big_m + (l0 + m0) / s0 * big_s)], axis=-1) * [0.5774, 2.7525, 0.4526]
    np.testing.assert_allclose(rgb_to_dkl(rgb), expected, rtol=1e-5, atol=1e-6)
    assert DKL_RGB_TO_LMS[0, 1] == 44.60077 and DKL_LMS0[2] == 0.5856108185


def test_combined_map_is_the_weighted_average_of_equation_1() -> None:
    rng = np.random.default_rng(4)
    image = rng.integers(0, 256, size=(64, 64, 3), dtype=np.uint8)
    maps = conspicuity_maps(image, rng.random((64, 64)).astype(np.float32))
    assert set(maps) == set(FEATURE_NAMES) and all(m.shape == (64, 64) for m in maps.values())
    weights = dict(zip(FEATURE_NAMES, rng.random(8) + 0.1, strict=True))
    expected = sum(weights[k] * maps[k] for k in FEATURE_NAMES) / sum(weights.values())
    np.testing.assert_allclose(combine(maps, weights), expected, rtol=1e-5, atol=1e-7)


def test_normalisation_promotes_a_single_peak_over_many() -> None:
    one, many = np.zeros((64, 64), np.float32), np.zeros((64, 64), np.float32)
    one[32, 32] = 1.0
    many[8::16, 8::16] = 1.0
    assert normalise(one).max() == pytest.approx(1.0)
    assert normalise(many).max() == pytest.approx(0.0, abs=1e-6)
    assert not normalise(np.full((8, 8), 3.0)).any()


def test_pyramid_spec_follows_the_seed_reading() -> None:
    spec = PyramidSpec()
    assert list(spec.pairs()) == [(2, 5), (3, 6), (4, 7)] and spec.levels == 8
    assert len(gaussian_pyramid(np.zeros((256, 256)), spec.levels)) == 8
    assert len(list(PyramidSpec(deltas=(3, 4)).pairs())) == 6


@pytest.mark.parametrize("shape", [(256, 256), (243, 317)])
def test_every_pyramid_level_is_registered_on_pixel_centres(shape) -> None:
    """A blob keeps its centroid at every level, upsampled back (cv2.pyrDown drifts 3.5 px by level 3)."""
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    centre = (101.0, 57.0)
    blob = np.exp(-((rows - centre[0]) ** 2 + (cols - centre[1]) ** 2) / (2 * 12.0**2)).astype(np.float32)
    for level, image in enumerate(gaussian_pyramid(blob, 6)):
        upsampled = resize_to(image, shape)
        weight = upsampled / upsampled.sum()
        centroid = ((weight * rows).sum(), (weight * cols).sum())
        assert np.allclose(centroid, centre, atol=0.5), f"level {level}: centroid {centroid}"


def test_the_pairs_of_a_feature_keep_their_relative_strength() -> None:
    strong, weak = np.zeros((32, 32), np.float32), np.zeros((32, 32), np.float32)
    strong[8, 8] = 2.0
    weak[24, 24] = 0.5
    total = across_scale_sum([strong, weak], (32, 32))
    assert total[8, 8] == pytest.approx(1.0) and total[24, 24] == pytest.approx(0.25)
    rounding = np.random.default_rng(5).normal(0.0, 1e-7, (32, 32)).astype(np.float32)
    assert not across_scale_sum([rounding, rounding], (32, 32)).any()  # noise, not a feature
