"""One tactile probe on study63 objects against the bare ray cast of its pixel grid (target: < 50 ms).

At TACTO's 120 x 160 render and at the DIGIT's 320 x 240 stream (240 x 320 here). The baseline
is the Embree ray cast (trimesh, first hits) of the same grid from the same pose, the part of a
probe no CPU renderer avoids; the ratio says what the smooth-surface lift, the gel mechanics,
the relief the gel takes on and the shading add. Figures are printed (run with
``scripts/run_tests.py --benchmarks``).
"""

import statistics

import numpy as np
import pytest
import trimesh
from timing import best_of_ms

from vamat_sensors.core.gel import GelConfig, pixel_grid
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.tactile import TactileConfig, TactileSensor, rotate, sensor_rotation

OBJECT_STRIDE = 7  # every 7th of the 63 objects: all categories, a few seconds in all
POINTS_PER_OBJECT = 4
REPEATS = 3


@pytest.mark.benchmark
@pytest.mark.parametrize(("width_px", "height_px", "limit_ms"), [(120, 160, 50.0), (240, 320, 200.0)])
def test_one_tactile_probe(width_px: int, height_px: int, limit_ms: float) -> None:
    objects = list(load_object_set("study63").values())[::OBJECT_STRIDE]
    sensor = TactileSensor(TactileConfig(gel=GelConfig(width_px=width_px, height_px=height_px)))
    x, y = pixel_grid(sensor.config.gel)
    grid = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    probe_ms, ray_ms = [], []
    for index, obj in enumerate(objects):
        points, faces = trimesh.sample.sample_surface(obj.mesh, POINTS_PER_OBJECT, seed=index)
        for point, face in zip(points, faces, strict=True):
            direction = -obj.mesh.face_normals[face]
            rotation = sensor_rotation(direction)
            origins = rotate(grid, rotation) + point - sensor.config.standoff_m * rotation[:, 2]
            rays = np.broadcast_to(rotation[:, 2], origins.shape)
            sensor.probe(obj.mesh, obj.surface, point, direction, 10.0, 0)  # warm: Embree scene, relief
            embree = sensor.smooth_surface(obj.mesh).mesh.ray
            ray_ms.append(best_of_ms(lambda e=embree, o=origins, r=rays: e.intersects_id(
                o, r, multiple_hits=False, return_locations=True), REPEATS))
            probe_ms.append(best_of_ms(
                lambda o=obj, p=point, d=direction: sensor.probe(o.mesh, o.surface, p, d, 10.0, 0), REPEATS))
    probe, ray = statistics.median(probe_ms), statistics.median(ray_ms)
    gel = sensor.config.gel
    print(f"\ntactile probe, {len(probe_ms)} probes on {len(objects)} study63 objects, "
          f"{gel.width_px}x{gel.height_px} px: median {probe:.1f} ms (max {max(probe_ms):.1f}); "
          f"baseline ray cast of the grid {ray:.1f} ms; probe / ray cast = {probe / ray:.2f}")
    assert probe < limit_ms
