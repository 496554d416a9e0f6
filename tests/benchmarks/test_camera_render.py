"""Benchmark: one camera capture at 256x256 (target: under 20 ms of render time on 2 cores).

Reported against a baseline measured in the same run: PyBullet's bare getCameraImage of an
empty scene at the same size (the renderer's fixed cost), and the same capture at 64x64.
TinyRenderer is single-threaded and its cost grows with the pixels the object covers, so the
camera frames the object as ObjectFolder did (distance 3 bounding radii, about 40 % of the
image covered). Times are medians of CPU time (the process's own, so that other jobs on a
shared machine do not count) with wall time beside them.
"""

import time

import numpy as np
import pybullet
import pytest

from vamat_common.geometry import look_at
from vamat_sensors.core.camera_model import (
    PinholeIntrinsics,
    opengl_projection_matrix,
    opengl_view_matrix,
)
from vamat_sensors.core.renderer import Renderer, RendererConfig
from vamat_sensors.core.scene_object import SceneObject

object_library = pytest.importorskip("vamat_sensors.core.object_library",
                                     reason="vamat_sensors.core.object_library is not written yet")

REPEATS = 30
TARGET_MS = 20.0


DISTANCE_RADII = 3.0


def median_ms(function, repeats: int = REPEATS) -> tuple[float, float]:
    """Median (CPU time, wall time) of ``function(index)`` over ``repeats`` calls, ms."""
    times = []
    for index in range(repeats):
        start_cpu, start_wall = time.process_time(), time.perf_counter()
        function(index)
        times.append((time.process_time() - start_cpu, time.perf_counter() - start_wall))
    cpu_ms, wall_ms = 1e3 * np.median(np.array(times), axis=0)
    return float(cpu_ms), float(wall_ms)


def empty_scene_ms(size: int) -> tuple[float, float]:
    """Median time of PyBullet's getCameraImage with nothing in the scene, ms."""
    client = pybullet.connect(pybullet.DIRECT)
    intrinsics = PinholeIntrinsics.from_vertical_fov(size, size, 45.0)
    view = opengl_view_matrix(look_at(np.array([0.0, -0.5, 0.2]))).T.reshape(-1).tolist()
    projection = opengl_projection_matrix(intrinsics, 0.01, 10.0).T.reshape(-1).tolist()
    try:
        return median_ms(lambda _: pybullet.getCameraImage(
            size, size, viewMatrix=view, projectionMatrix=projection, shadow=0,
            renderer=pybullet.ER_TINY_RENDERER, physicsClientId=client))
    finally:
        pybullet.disconnect(physicsClientId=client)


def capture_ms(obj: SceneObject, size: int) -> tuple[float, tuple[float, float], float]:
    """Return (first capture including loading, wall ms), (median CPU, wall ms), covered fraction."""
    direction = np.array([0.8, -0.5, 0.6]) / np.linalg.norm([0.8, -0.5, 0.6])
    pose = look_at(DISTANCE_RADII * obj.bounding_radius_m * direction)
    with Renderer(RendererConfig(width=size, height=size)) as renderer:
        start = time.perf_counter()
        covered = float(renderer.render(obj, pose, seed=0).object_mask.mean())
        first_ms = 1e3 * (time.perf_counter() - start)
        return first_ms, median_ms(lambda seed: renderer.render(obj, pose, seed=seed)), covered


@pytest.mark.benchmark
def test_one_capture_at_256x256() -> None:
    objects = object_library.load_object_set("study63")
    by_faces = sorted(objects.values(), key=lambda obj: len(obj.mesh.faces))
    baseline_ms, baseline_wall_ms = empty_scene_ms(256)
    print(f"\nbaseline: empty-scene getCameraImage 256x256 {baseline_ms:.2f} ms CPU "
          f"({baseline_wall_ms:.2f} ms wall)")
    for label, obj in [("median mesh", by_faces[len(by_faces) // 2]), ("largest mesh", by_faces[-1])]:
        first_ms, (full_ms, full_wall_ms), covered = capture_ms(obj, 256)
        _, (small_ms, _), _ = capture_ms(obj, 64)
        print(f"{label} {obj.object_id} ({len(obj.mesh.faces)} faces, {covered:.0%} of the image): "
              f"256x256 {full_ms:.2f} ms CPU ({full_wall_ms:.2f} ms wall) = "
              f"{full_ms / baseline_ms:.1f}x empty scene, {full_ms / small_ms:.1f}x the 64x64 capture "
              f"({small_ms:.2f} ms); first capture incl. loading the object {first_ms:.0f} ms wall")
        assert full_ms < TARGET_MS
