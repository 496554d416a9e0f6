"""Render a SceneObject's colour and metric depth with PyBullet's TinyRenderer (CPU, no GUI).

One renderer owns one PyBullet DIRECT client; the client id is passed to every call, so several
renderers live side by side in one process. The scene holds one object at a time (a temporary
OBJ with texture coordinates plus its texture): a new object resets the simulation, and
PyBullet's file cache is off, since with it every OBJ ever loaded stays in memory (about
0.4 MB per object, measured over 60 objects) however the scene is reset.

Lighting is drawn per capture from a seed, as ObjectFolder varied its light:
one white light from a random direction of the hemisphere facing the camera.
"""

from __future__ import annotations

import logging
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pybullet
import trimesh

from vamat_sensors.core.camera_model import (
    PinholeIntrinsics,
    depth_buffer_to_metric,
    opengl_projection_matrix,
    opengl_view_matrix,
    validate_camera_pose,
)
from vamat_sensors.core.scene_object import SceneObject

LOGGER = logging.getLogger(__name__)

#: Where TinyRenderer samples pixel (u, v), relative to its top-left corner: it rasterises at
#: integer window coordinates and PyBullet flips the rows, hence (0, 1), not the centre
#: (0.5, 0.5). Measured: with it, depth agrees with ray casts through CameraInfo pixel centres
#: to a few micrometres and the silhouettes match pixel for pixel (tests/vamat_sensors).
TINY_RENDERER_SAMPLE_OFFSET_PX = (0.0, 1.0)
#: Physical size of one texture tile on the surface, m (textures are tileable).
TEXTURE_TILE_M = 0.10
#: Faces whose normal is steeper than this (|n_z|) take planar cap coordinates, not cylindrical.
CAP_NORMAL_Z = 0.75
#: Faces meeting at less than this angle are shaded smoothly; sharper edges stay crisp.
SMOOTH_SHADING_ANGLE_RAD = math.radians(35.0)


class RenderError(RuntimeError):
    """PyBullet refused to load or render an object."""


@dataclass(frozen=True)
class RendererConfig:
    """Camera optics shared by every capture of a renderer."""

    width: int = 256  # pixels
    height: int = 256  # pixels
    vertical_fov_deg: float = 45.0  # vertical field of view
    near_m: float = 0.01  # near clipping plane, m
    far_m: float = 10.0  # far clipping plane, m; nothing beyond is seen
    light_distance_m: float = 2.0  # TinyRenderer's light distance (shadow map only), m

    def __post_init__(self) -> None:
        if not 0.0 < self.near_m < self.far_m:
            raise ValueError(f"need 0 < near_m < far_m, got {self.near_m}, {self.far_m}")
        if self.light_distance_m <= 0.0:
            raise ValueError(f"light_distance_m must be positive, got {self.light_distance_m}")

    @property
    def intrinsics(self) -> PinholeIntrinsics:
        return PinholeIntrinsics.from_vertical_fov(self.width, self.height, self.vertical_fov_deg)


@dataclass(frozen=True)
class RenderedView:
    """One capture: colour, depth along the optical axis and what it was taken with."""

    color_rgb: np.ndarray  # HxWx3 uint8
    depth_m: np.ndarray  # HxW float32, m along the optical axis; +inf where nothing is hit
    camera_pose: np.ndarray  # 4x4 optical frame in the object frame
    light_direction: np.ndarray  # unit vector towards the light, object frame

    @property
    def object_mask(self) -> np.ndarray:
        return np.isfinite(self.depth_m)


def sample_light_direction(camera_pose: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Draw a unit direction towards the light, uniform on the hemisphere facing the camera.

    The object sits at the origin, so the hemisphere is the one around the direction from
    the object to the camera: whatever the draw, part of what the camera sees is lit.
    """
    towards_camera = np.asarray(camera_pose, dtype=np.float64)[:3, 3]
    towards_camera = towards_camera / np.linalg.norm(towards_camera)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    return direction if direction @ towards_camera >= 0.0 else -direction


def texture_coordinates(mesh: trimesh.Trimesh, tile_m: float = TEXTURE_TILE_M) -> np.ndarray:
    """Return per-corner texture coordinates (F x 3 x 2) of a mesh that has none.

    Household objects are mostly round about z: side faces take cylindrical coordinates
    (arc length at the mean radius, height), caps planar (x, y), both in tiles of ``tile_m``.
    Faces straddling the cylindrical seam are unwrapped so no face spans the whole texture;
    textures are tileable, so coordinates beyond 1 simply repeat.
    """
    corners = mesh.vertices[mesh.faces]  # F x 3 x 3
    radius = max(float(np.linalg.norm(mesh.vertices[:, :2], axis=1).mean()), 1e-6)
    angle = np.arctan2(corners[..., 1], corners[..., 0])  # F x 3 in (-pi, pi]
    span = angle.max(axis=1, keepdims=True) - angle.min(axis=1, keepdims=True)
    angle = np.where((span > math.pi) & (angle < 0.0), angle + 2.0 * math.pi, angle)
    side = np.stack([(angle + math.pi) * radius, corners[..., 2]], axis=-1)
    cap = corners[..., :2]
    is_cap = np.abs(mesh.face_normals[:, 2]) > CAP_NORMAL_Z
    uv = np.where(is_cap[:, None, None], cap, side) / tile_m
    return uv - np.floor(uv.min(axis=(0, 1)))  # keep coordinates positive for TinyRenderer's wrap


def write_textured_obj(mesh: trimesh.Trimesh, path: Path) -> None:
    """Write a mesh as an OBJ with per-corner texture coordinates and shading normals."""
    shaded = trimesh.graph.smooth_shade(mesh, angle=SMOOTH_SHADING_ANGLE_RAD, facet_minarea=None)
    uv = texture_coordinates(shaded)
    faces = shaded.faces
    count = len(faces)
    corner = np.arange(3 * count).reshape(count, 3) + 1  # OBJ indices are 1-based
    vertex = faces + 1
    lines = ["# vamat: generated for PyBullet TinyRenderer"]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in shaded.vertices]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in shaded.vertex_normals]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in uv.reshape(-1, 2)]
    lines += [f"f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}"
              for (a, b, c), (ta, tb, tc) in zip(vertex, corner, strict=True)]
    path.write_text("\n".join(lines) + "\n")


class Renderer:
    """Colour and depth of one object at a time, from any optical-frame pose (object frame)."""

    def __init__(self, config: RendererConfig = RendererConfig()) -> None:
        self.config = config
        self.intrinsics = config.intrinsics
        projection = opengl_projection_matrix(self.intrinsics, config.near_m, config.far_m,
                                              TINY_RENDERER_SAMPLE_OFFSET_PX)
        self._projection = projection.T.reshape(-1).tolist()  # PyBullet reads column-major
        self._client = pybullet.connect(pybullet.DIRECT)
        if self._client < 0:
            raise RenderError("could not start a PyBullet DIRECT client")
        self._files = tempfile.TemporaryDirectory(prefix="vamat_renderer_")
        self._shown: str | None = None  # id of the object in the scene
        self._reset()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the PyBullet client and delete the temporary files."""
        if self._client >= 0:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = -1
        self._files.cleanup()

    def _reset(self) -> None:
        """Empty the scene; PyBullet frees the meshes only with its file cache off."""
        pybullet.resetSimulation(physicsClientId=self._client)
        pybullet.setPhysicsEngineParameter(enableFileCaching=0, physicsClientId=self._client)
        self._shown = None

    def prepare(self, obj: SceneObject) -> None:
        """Make ``obj`` the only body in the scene now, so that its first render does not load it."""
        self._show(obj)

    def _show(self, obj: SceneObject) -> None:
        """Make ``obj`` the only body in the scene, at the origin of the world (= object frame)."""
        if self._shown == obj.object_id:
            return
        self._reset()
        folder = Path(self._files.name)
        mesh_path, texture_path = folder / "mesh.obj", folder / "texture.png"
        write_textured_obj(obj.mesh, mesh_path)
        texture = np.ascontiguousarray(obj.appearance.texture_rgb, dtype=np.uint8)
        if not cv2.imwrite(str(texture_path), cv2.cvtColor(texture, cv2.COLOR_RGB2BGR)):
            raise RenderError(f"could not write the texture of {obj.object_id}")
        visual = pybullet.createVisualShape(pybullet.GEOM_MESH, fileName=str(mesh_path),
                                            physicsClientId=self._client)
        texture_id = pybullet.loadTexture(str(texture_path), physicsClientId=self._client)
        if visual < 0 or texture_id < 0:
            raise RenderError(f"PyBullet could not load the mesh or texture of {obj.object_id}")
        body = pybullet.createMultiBody(baseMass=0.0, baseVisualShapeIndex=visual,
                                        physicsClientId=self._client)
        if body < 0:
            raise RenderError(f"PyBullet could not create a body for {obj.object_id}")
        red, green, blue = (float(c) for c in obj.appearance.base_color_rgb)
        pybullet.changeVisualShape(body, -1, textureUniqueId=texture_id, rgbaColor=[red, green, blue, 1.0],
                                   physicsClientId=self._client)
        self._shown = obj.object_id
        LOGGER.debug("loaded %s into the renderer (%d faces)", obj.object_id, len(obj.mesh.faces))

    def render(self, obj: SceneObject, camera_pose: np.ndarray, seed: int) -> RenderedView:
        """Render ``obj`` from ``camera_pose`` (optical frame in object frame) lit as ``seed`` says.

        Raises CameraPoseError for a pose that cannot show the object.
        """
        camera_pose = np.asarray(camera_pose, dtype=np.float64)
        validate_camera_pose(camera_pose, obj.bounding_radius_m, self.config.far_m)
        self._show(obj)
        light = sample_light_direction(camera_pose, np.random.default_rng(seed))
        appearance = obj.appearance
        config = self.config
        _, _, rgba, depth_buffer, segmentation = pybullet.getCameraImage(
            config.width, config.height,
            viewMatrix=opengl_view_matrix(camera_pose).T.reshape(-1).tolist(),
            projectionMatrix=self._projection,
            lightDirection=light.tolist(), lightColor=[1.0, 1.0, 1.0],
            lightDistance=config.light_distance_m, shadow=0,
            lightAmbientCoeff=appearance.ambient_coeff, lightDiffuseCoeff=appearance.diffuse_coeff,
            lightSpecularCoeff=appearance.specular_coeff,
            renderer=pybullet.ER_TINY_RENDERER, physicsClientId=self._client)
        shape = (config.height, config.width)
        color = np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4)[:, :, :3]
        hit = np.asarray(segmentation).reshape(shape) >= 0
        depth = depth_buffer_to_metric(np.asarray(depth_buffer).reshape(shape), config.near_m, config.far_m)
        depth = np.where(hit, depth, np.inf).astype(np.float32)
        return RenderedView(np.ascontiguousarray(color), depth, camera_pose, light)
