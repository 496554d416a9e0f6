"""The gel's mechanics: the Winkler press solve, the dome, the elastomer skirt."""

import numpy as np
import pytest

from vamat_sensors.core.gel import GelConfig, dome_offset, first_touch_gap, press, press_depth_for_force

GEL = GelConfig(width_px=40, height_px=60)


def carried_force(gap: np.ndarray, depth: float, config: GelConfig) -> float:
    pixel_w, pixel_h = config.pixel_size_m
    return float(np.maximum(gap + depth, 0.0).sum()) * config.spring_rate_pa_per_m * pixel_w * pixel_h


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("force_n", [0.1, 3.0, 40.0])
def test_press_depth_carries_the_force(seed: int, force_n: float) -> None:
    rng = np.random.default_rng(seed)
    heights = rng.normal(0.0, 1e-3, (GEL.height_px, GEL.width_px))
    heights[rng.random(heights.shape) < 0.3] = -np.inf  # pixels with nothing under them
    gap = first_touch_gap(heights, dome_offset(GEL))
    depth = press_depth_for_force(gap, force_n, GEL)
    assert 0.0 < depth <= GEL.max_press_depth_m
    if depth < GEL.max_press_depth_m:
        assert carried_force(gap, depth, GEL) == pytest.approx(force_n, rel=1e-9)


def test_flat_face_follows_the_dome_contact_law() -> None:
    """A dome of radius R pressed by d into a flat face: contact radius^2 = 2 R d, F = pi R k d^2."""
    gel = GelConfig(width_px=200, height_px=300)
    flat = np.zeros((gel.height_px, gel.width_px))
    pressed = press(flat, 2.0, gel)
    expected = np.sqrt(2.0 / (np.pi * gel.dome_radius_m * gel.spring_rate_pa_per_m))
    assert pressed.press_depth_m == pytest.approx(expected, rel=0.02)
    pixel_w, pixel_h = gel.pixel_size_m
    area = pressed.contact_mask.sum() * pixel_w * pixel_h
    assert area == pytest.approx(2.0 * np.pi * gel.dome_radius_m * pressed.press_depth_m, rel=0.03)


def test_a_gel_that_bottoms_out_reports_the_force_it_carries() -> None:
    point = np.full((GEL.height_px, GEL.width_px), -np.inf)
    point[30, 20] = 0.0  # a needle: one pixel carries everything
    pressed = press(point, 50.0, GEL)
    assert pressed.press_depth_m == GEL.max_press_depth_m
    assert 0.0 < pressed.force_n < 50.0


def test_nothing_under_the_gel_is_no_contact() -> None:
    pressed = press(np.full((GEL.height_px, GEL.width_px), -np.inf), 5.0, GEL)
    assert not pressed.contact
    assert pressed.press_depth_m == 0.0
    assert not pressed.deformation_m.any()


def test_elastomer_never_passes_through_the_object_and_spreads_around_it() -> None:
    step = np.full((GEL.height_px, GEL.width_px), -0.01)
    step[:, 20:] = 0.0  # half the gel over a raised block
    pressed = press(step, 5.0, GEL)
    indentation = np.maximum(first_touch_gap(step, dome_offset(GEL)) + pressed.press_depth_m, 0.0)
    assert np.all(pressed.deformation_m >= indentation.astype(np.float32))
    assert pressed.deformation_m[:, 19].mean() > 0.0  # a skirt beyond the block's edge
    assert pressed.deformation_m[:, :19].max() < pressed.deformation_m[:, 19].max()
    assert not pressed.contact_mask[:, :20].any()


def test_invalid_config_is_refused() -> None:
    with pytest.raises(ValueError, match="stiffness_pa"):
        GelConfig(stiffness_pa=0.0).validate()
