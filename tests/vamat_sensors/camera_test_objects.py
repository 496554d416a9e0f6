"""SceneObjects built from plain trimesh shapes, for the camera, renderer and gallery tests.

They keep those tests independent of the object library: simple shapes whose depth is easy to
check against ray casts, with a seeded random texture.
"""

from __future__ import annotations

import numpy as np
import trimesh

from vamat_sensors.core.scene_object import Appearance, PhysicalMaterial, SceneObject, SurfaceTexture

SHAPES = {
    "box": lambda: trimesh.creation.box((0.10, 0.06, 0.04)),
    "sphere": lambda: trimesh.creation.icosphere(subdivisions=3, radius=0.05),
    "cup": lambda: trimesh.creation.annulus(r_min=0.03, r_max=0.04, height=0.09, sections=48),
}


def make_object(shape: str = "box", seed: int = 0, object_id: str | None = None,
                base_color_rgb: tuple[float, float, float] = (0.8, 0.6, 0.4)) -> SceneObject:
    """Return a plastic test object of one of SHAPES with a seeded random texture."""
    rng = np.random.default_rng(seed)
    texture = rng.integers(64, 256, size=(32, 32, 3), dtype=np.uint8)
    return SceneObject(
        object_id=object_id or f"test_{shape}_{seed}", name=f"test {shape}", category=shape,
        material="plastic", mesh=SHAPES[shape](),
        physical=PhysicalMaterial(1070.0, 1.4e9, 0.35, 30.0, 1e-6),
        appearance=Appearance(base_color_rgb, texture, "painted", ambient_coeff=0.5, diffuse_coeff=0.6,
                              specular_coeff=0.3),
        surface=SurfaceTexture("smooth", 1e-6, 1e-3, 0.0, seed))
