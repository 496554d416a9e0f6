"""Test objects and a capture function for the attention tests, rendered by the real camera renderer.

The objects are small trimesh shapes (no object library needed) with a seeded texture carrying
a few planted colour patches, so the saliency maps have something to find.
"""

from __future__ import annotations

import numpy as np
import trimesh

from vamat_attention.core.planner import Capture, CaptureFn
from vamat_sensors.core.renderer import Renderer, RendererConfig
from vamat_sensors.core.scene_object import Appearance, PhysicalMaterial, SceneObject, SurfaceTexture

SHAPES = {
    "mug": lambda: trimesh.boolean.union([
        trimesh.creation.annulus(r_min=0.03, r_max=0.036, height=0.09, sections=40),
        trimesh.creation.cylinder(radius=0.036, height=0.008, sections=40).apply_translation((0, 0, -0.041)),
        trimesh.creation.torus(0.022, 0.005, major_sections=24, minor_sections=10).apply_transform(
            trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0))).apply_translation((0.05, 0, 0)),
    ]),
    "box": lambda: trimesh.creation.box((0.10, 0.06, 0.04)),
    "two_spheres": lambda: trimesh.util.concatenate([
        trimesh.creation.icosphere(subdivisions=2, radius=0.03).apply_translation((0.04, 0, 0)),
        trimesh.creation.icosphere(subdivisions=2, radius=0.03).apply_translation((-0.04, 0, 0)),
    ]),
}


def make_object(shape: str = "mug", seed: int = 0) -> SceneObject:
    """Return a test SceneObject: the shape, centred, with a textured surface and two colour patches."""
    mesh = SHAPES[shape]()
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    rng = np.random.default_rng(seed)
    texture = np.full((64, 64, 3), (200, 200, 190), dtype=np.uint8)
    texture += rng.integers(0, 20, size=texture.shape, dtype=np.uint8)
    texture[8:20, 8:20] = (220, 30, 30)
    texture[40:52, 36:48] = (30, 40, 200)
    return SceneObject(
        object_id=f"attention_{shape}_{seed}", name=f"attention test {shape}", category=shape,
        material="ceramic", mesh=mesh, physical=PhysicalMaterial(2700.0, 7.2e10, 0.19, 6.0, 1e-7),
        appearance=Appearance((1.0, 1.0, 1.0), texture, "painted", ambient_coeff=0.5, diffuse_coeff=0.6,
                              specular_coeff=0.2),
        surface=SurfaceTexture("glaze", 1e-6, 1e-3, 0.0, seed))


def renderer_capture(renderer: Renderer, obj: SceneObject) -> CaptureFn:
    """Return a planner capture function rendering ``obj`` with ``renderer``."""

    def capture(pose: np.ndarray, seed: int) -> Capture:
        view = renderer.render(obj, pose, seed)
        return Capture(view.color_rgb, view.depth_m, renderer.intrinsics.matrix, view.camera_pose)

    return capture


def small_renderer(size_px: int = 128) -> Renderer:
    """Return a renderer at a small test resolution."""
    return Renderer(RendererConfig(width=size_px, height=size_px))
