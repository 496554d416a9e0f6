"""Benchmark: how well the attention maps do what Itti-Koch's do, counted over many images.

The property tests (tests/vamat_attention/test_attention_popout.py) assert on a few dozen cases;
this counts over more and prints the figures the docs quote: the pop-out success rate per channel
over seeded odd-one-out displays, the odd vertical bar among horizontal ones, the worst mirror
correlation per map (rendered study63 views and random scenes), and how often the combined map of
a study63 exploration view peaks on the object. Point PYTHONPATH at another vamat_attention to
measure that one on the same images.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vamat_attention.core import feature_maps
from vamat_attention.core.planner import AttentionPlanner, Capture, PlannerConfig, object_mask
from vamat_attention.core.view_geometry import exploration_poses
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.renderer import Renderer

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_attention"))
from attention_displays import (  # noqa: E402
    CHANNELS,
    MAPS,
    Display,
    DisplaySpec,
    mirror_correlation,
    random_scene,
    render,
    seeded_spec,
)

pytestmark = pytest.mark.benchmark
DISPLAYS_PER_CHANNEL = 200
SCENES = 30


def test_popout_rates_per_channel() -> None:
    print(
        f"\npop-out over {DISPLAYS_PER_CHANNEL} seeded displays per channel (vamat_attention from "
        f"{Path(feature_maps.__file__).parents[2]})"
    )
    rates, shown = {}, []
    for channel in CHANNELS:
        wins = 0
        for seed in range(DISPLAYS_PER_CHANNEL):
            display = render(seeded_spec(channel, seed))
            feature_map = MAPS[channel](display.image)
            wins += display.winner(feature_map) == display.odd
            if seed == 0:
                shown.append((channel, display, feature_map))
        rates[channel] = wins / DISPLAYS_PER_CHANNEL
        print(f"  {channel:12s} odd element wins {wins}/{DISPLAYS_PER_CHANNEL} ({rates[channel]:.1%})")
    wins = total = 0
    for half_length in (10, 12):
        for size in (256, 512):
            for pitch in (32, 40, 48):
                spec = DisplaySpec(
                    "orientation", size, size, half_length, pitch, (pitch // 2,) * 2, 255, 0, 11
                )
                for odd in range(len(spec.centres())):
                    display = render(replace(spec, odd_index=odd))
                    wins += display.winner(feature_maps.orientation_map(display.image)) == display.odd
                    total += 1
    print(
        f"  horizontal bars on white, one vertical (256/512 px, pitch 32-48): odd bar wins {wins}/{total} "
        f"({wins / total:.1%})"
    )
    print(f"  figure: {save_popout_figure(shown)}")
    assert min(rates.values()) >= 0.95 and wins >= 0.95 * total


def save_popout_figure(shown: list[tuple[str, Display, np.ndarray]]) -> Path:
    """Draw each channel's first display over its map, the map's maximum circled; return the PNG's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, len(shown), figsize=(2.6 * len(shown), 5.4))
    for column, (channel, display, feature_map) in enumerate(shown):
        peak = np.unravel_index(int(np.argmax(feature_map)), feature_map.shape)
        axes[0, column].imshow(display.image)
        axes[0, column].set_title(channel)
        axes[1, column].imshow(feature_map, cmap="magma")
        for row in (0, 1):
            axes[row, column].plot(peak[1], peak[0], "o", mfc="none", mec="cyan", ms=14, mew=2)
            axes[row, column].set_axis_off()
    figure.suptitle("odd-one-out displays (top) and their conspicuity maps (bottom), the maximum circled")
    figure.tight_layout()
    path = REPO / "runs" / "benchmarks" / "attention_popout.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=80)
    plt.close(figure)
    return path


def study_views(objects: dict, every: int = 8, per_object: int = 2) -> list[np.ndarray]:
    """Return rendered exploration-like views of every ``every``-th study object."""
    views = []
    with Renderer() as renderer:
        for obj in list(objects.values())[::every]:
            radius = float(np.linalg.norm(obj.mesh.vertices, axis=1).max())
            for seed, pose in enumerate(exploration_poses(4, (20.0,), 2.5 * radius)[:per_object]):
                views.append(renderer.render(obj, pose, seed).color_rgb)
    return views


def test_worst_mirror_correlation_per_map() -> None:
    objects = load_object_set("study63")
    images = {
        "rendered study63 views": study_views(objects),
        "random scenes": [random_scene(96 + 7 * k, 320 - 5 * k, k) for k in range(SCENES)],
    }
    print("\nworst mirror correlation (map of the flipped image against the flipped map, both flips)")
    worst = {}
    for kind, pictures in images.items():
        for name, mapper in MAPS.items():
            worst[name, kind] = min(
                mirror_correlation(mapper, image, axis) for image in pictures for axis in (0, 1)
            )
        print(f"  {kind} ({len(pictures)}): " + ", ".join(f"{name} {worst[name, kind]:.3f}" for name in MAPS))
    assert min(worst.values()) >= 0.99


def test_combined_map_peaks_on_the_object() -> None:
    objects = load_object_set("study63")
    config = PlannerConfig()
    views, off = 0, []
    start = time.perf_counter()
    with Renderer() as renderer:
        for index, (object_id, obj) in enumerate(objects.items()):

            def capture(pose: np.ndarray, seed: int, obj=obj) -> Capture:
                shot = renderer.render(obj, pose, seed)
                return Capture(shot.color_rgb, shot.depth_m, renderer.intrinsics.matrix, shot.camera_pose)

            for number, view in enumerate(
                AttentionPlanner(config).plan("attention", obj.mesh, 4, 6, index, capture).views
            ):
                views += 1
                if not object_mask(view.capture.depth_m, 0).flat[int(np.argmax(view.saliency))]:
                    off.append(f"{object_id}/{number}")
    print(
        f"\ncombined map of {views} exploration views of {len(objects)} study63 objects: peak on object in "
        f"{views - len(off)} ({(views - len(off)) / views:.1%}); off: {', '.join(off) or 'none'} "
        f"({time.perf_counter() - start:.0f} s)"
    )
    assert len(off) <= 0.02 * views
