"""The random baseline: viewpoints on the viewing sphere and area-uniform surface points, seeded."""

from __future__ import annotations

import numpy as np
import trimesh

from vamat_attention.core.projection import SurfacePoints
from vamat_common.geometry import look_at


def random_viewpoints(rng: np.random.Generator, count: int, distance_m: float) -> np.ndarray:
    """Return ``count`` look-at poses at directions uniform over the sphere of radius ``distance_m``.

    Uniform over the sphere's area (z uniform in [-1, 1], azimuth uniform), rather than uniform in
    the elevation angle, which would crowd the poles.
    """
    if count < 1 or distance_m <= 0:
        raise ValueError("count must be >= 1 and distance_m > 0")
    z = rng.uniform(-1.0, 1.0, count)
    azimuth = rng.uniform(0.0, 2.0 * np.pi, count)
    ring = np.sqrt(1.0 - z**2)
    eyes = distance_m * np.stack([ring * np.cos(azimuth), ring * np.sin(azimuth), z], axis=1)
    return np.stack([look_at(eye) for eye in eyes])


def random_surface_points(mesh: trimesh.Trimesh, rng: np.random.Generator, count: int) -> SurfacePoints:
    """Return ``count`` points uniform over the surface area, with their face normals (saliency 0)."""
    if count < 1:
        raise ValueError("count must be >= 1")
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=rng)
    normals = np.asarray(mesh.face_normals)[faces]
    return SurfacePoints(np.asarray(points, dtype=np.float64), normals, np.zeros(count))
