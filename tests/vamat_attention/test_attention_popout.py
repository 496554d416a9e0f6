"""The attention model's maps as properties: mirror-true, the odd element of a display wins, and
the saliency of a rendered study object peaks on the object.

Hypothesis draws the images (derandomised: the same cases on every machine); each test prints
how many cases it tried. The displays and scenes come from ``attention_displays``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from attention_displays import (
    CHANNELS,
    MAPS,
    DisplaySpec,
    drawn_spec,
    mirror_correlation,
    random_scene,
    render,
)
from attention_scenes import renderer_capture
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vamat_attention.core import feature_maps
from vamat_attention.core.planner import AttentionPlanner, PlannerConfig, object_mask
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.renderer import Renderer
from vamat_sensors.core.scene_object import SceneObject

#: Bilinear resampling at odd sizes and float32 sums leave this much of a mirrored map unequal.
MIRROR_CORRELATION = 0.995
CASES = 30
#: The same cases on every machine and every run: a fixed seed and no database of past failures.
PROPERTY = settings(
    max_examples=CASES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@st.composite
def scenes(draw: st.DrawFn) -> np.ndarray:
    """A random scene (``attention_displays.random_scene``) of 96 to 320 px a side."""
    return random_scene(
        draw(st.integers(96, 320)), draw(st.integers(96, 320)), draw(st.integers(0, 2**32 - 1))
    )


@pytest.mark.parametrize("name", sorted(MAPS))
def test_every_map_of_a_mirrored_scene_is_the_mirrored_map(name: str) -> None:
    tried = []

    @PROPERTY
    @given(image=scenes(), axis=st.sampled_from((0, 1)))
    def mirror_true(image: np.ndarray, axis: int) -> None:
        tried.append(mirror_correlation(MAPS[name], image, axis))
        assert tried[-1] >= MIRROR_CORRELATION, f"r = {tried[-1]:.3f} for a {image.shape} scene, axis {axis}"

    mirror_true()
    print(f"{name}: mirror-true in {len(tried)} scenes, worst r = {min(tried):.4f}")


@pytest.fixture(scope="module")
def study_objects() -> dict[str, SceneObject]:
    return load_object_set("study63")


def test_every_map_of_a_mirrored_study_view_is_the_mirrored_map(study_objects) -> None:
    config = PlannerConfig()
    worst = dict.fromkeys(MAPS, 1.0)
    views = 0
    with Renderer() as renderer:
        for obj in list(study_objects.values())[::12]:
            capture = renderer_capture(renderer, obj)
            for pose, seed in AttentionPlanner(config).exploration_requests(obj.mesh, 0)[::3]:
                image = capture(pose, seed).rgb
                views += 1
                for name, mapper in MAPS.items():
                    worst[name] = min(
                        worst[name], *(mirror_correlation(mapper, image, axis) for axis in (0, 1))
                    )
    print(
        f"{views} rendered study63 views, both flips: worst r "
        + ", ".join(f"{k} {v:.4f}" for k, v in worst.items())
    )
    assert min(worst.values()) >= MIRROR_CORRELATION


@st.composite
def display_specs(draw: st.DrawFn, channel: str) -> DisplaySpec:
    """A display of ``channel`` (``attention_displays.drawn_spec``)."""
    return drawn_spec(channel, lambda low, high: draw(st.integers(low, high)))


@pytest.mark.parametrize("channel", CHANNELS)
def test_the_odd_element_of_a_display_is_the_maximum_of_its_map(channel: str) -> None:
    tried = []

    @PROPERTY
    @given(spec=display_specs(channel))
    def odd_element_wins(spec: DisplaySpec) -> None:
        tried.append(spec)
        display = render(spec)
        winner = display.winner(MAPS[channel](display.image))
        assert winner == display.odd, f"element {winner} wins, not the odd {display.odd}"

    odd_element_wins()
    at_frame = sum(min(*s.offset_px) <= s.element_px + 8 for s in tried)
    print(f"{channel}: the odd element won in {len(tried)} displays ({at_frame} with the grid at the frame)")


def test_an_odd_bar_among_horizontal_bars_on_white_wins_almost_wherever_it_is() -> None:
    """The case that opened this: horizontal bars on white, 256 and 512 px, pitch 32-48.

    Centre-surround makes a texture's edge conspicuous, so an odd bar on the grid's outer row can
    lose to the grid's most isolated corner bar; everywhere else it must win.
    """
    horizontal = 11  # a seed whose distractor bars lie at 0 degrees (checked below)
    wins, lost = 0, []
    for half_length in (10, 12):
        for size in (256, 512):
            for pitch in (32, 40, 48):
                spec = DisplaySpec(
                    "orientation", size, size, half_length, pitch, (pitch // 2,) * 2, 255, 0, horizontal
                )
                for odd in range(len(spec.centres())):
                    display = render(replace(spec, odd_index=odd))
                    row, col = display.centres[1 if odd == 0 else 0]
                    assert (display.image[row, col - 8 : col + 9] < 255).all()  # a horizontal bar
                    if display.winner(feature_maps.orientation_map(display.image)) == display.odd:
                        wins += 1
                        continue
                    lost.append((half_length, size, pitch, tuple(int(v) for v in display.centres[odd])))
                    rows, cols = display.centres.max(axis=0)
                    assert display.centres[odd][0] in (pitch // 2, rows) or display.centres[odd][1] in (
                        pitch // 2,
                        cols,
                    ), f"an odd bar inside the grid lost: {lost[-1]}"
    print(f"odd vertical bar won in {wins} of {wins + len(lost)} displays; lost on the grid's edge: {lost}")
    assert wins >= 0.97 * (wins + len(lost))


def test_the_combined_map_of_rendered_study_views_peaks_on_the_object(study_objects) -> None:
    """Every exploration view of every third study63 object, unmasked: the frame (almost) never wins.

    Two traits of the model can still put a view's peak beside the object: the on-centre intensity
    halo of white background between the parts of a thin dark object, and the mirrored twin of an
    object a coarse pixel from the frame, a bar across the frame for the coarsest oriented filters
    (see vamat_attention.core.pyramid). Hence 98 %; the benchmark counts all 63 objects.
    """
    config = PlannerConfig()
    views, off_object = 0, []
    with Renderer() as renderer:
        for index, (object_id, obj) in enumerate(list(study_objects.items())[::3]):
            capture = renderer_capture(renderer, obj)
            plan = AttentionPlanner(config).plan("attention", obj.mesh, 4, 6, index, capture)
            for number, view in enumerate(plan.views):
                on_object = object_mask(view.capture.depth_m, erosion_px=0)
                peak = np.unravel_index(int(np.argmax(view.saliency)), on_object.shape)
                views += 1
                if not on_object[peak]:
                    off_object.append(f"{object_id} view {number} at {tuple(int(v) for v in peak)}")
    print(
        f"combined map peaked on the object in {views - len(off_object)} of {views} views; off: {off_object}"
    )
    assert len(off_object) <= 0.02 * views
