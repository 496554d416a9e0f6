"""A DIGIT-like vision-based tactile sensor pressed onto a mesh: geometry in, rgb8 image out.

One probe: the sensor's optical frame is set up with z along the approach direction; the gel's
pixel grid is ray cast along z against the object (Embree through trimesh) to get the local
height map of the surface under the gel, lifted from the mesh's facets onto the smooth surface
they stand for (Phong tessellation; creases sharper than 30 degrees stay edges). The gel is
pressed onto that shape with the requested force (``gel``); where it touches, it takes on the
object's micro-relief (``surface_relief``) as far as its elastic layer can under the local
pressure (``gel_relief``), each relief wave averaged over a pixel's footprint; the three
coloured LEDs light the gel's surface with the relief's exact slopes (``tactile_shading``), so
the image changes in proportion to the slope along each LED's direction. What makes a finish
visible is therefore the physics (its slopes, the pressure, the layer, the pixel pitch, the
lens blur against the pixel noise), not a gain of its own. Nothing here knows the material's
name: wood grain and glaze differ because their relief statistics differ.

Resolution: TACTO's DIGIT rendering, 120 wide x 160 high over the 20 mm x 30 mm gel (the study
used TACTO's images), or the real DIGIT's QVGA stream (320 x 240, i.e. 240 wide x 320 high in
this portrait frame: ``config/tactile_qvga.yaml``), which halves the pixel pitch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from vamat_sensors.core.gel import (
    GelConfig,
    GelPress,
    dome_offset,
    first_touch_gap,
    pixel_grid,
    press,
    press_depth_for_force,
)
from vamat_sensors.core.scene_object import SurfaceTexture
from vamat_sensors.core.surface_relief import ReliefWaves, relief_waves
from vamat_sensors.core.tactile_shading import ShadingConfig, TactileShader

#: Mesh edges bending more than this are real edges; gentler ones are facets of a smooth surface.
CREASE_ANGLE_DEG = 30.0
#: Phong tessellation's shape factor. 1/2 makes a triangle whose corners lie on a circle (a
#: sphere) with radial normals follow it to second order; Boubekeur & Alexa's 3/4 is a visual choice
#: that bulges such facets by half their sagitta again.
PHONG_ALPHA = 0.5
#: How far beyond the smooth shape's press surface detail is still worked out: more than a
#: facet's bulge (a 64-gon of 5 cm radius: 0.06 mm).
DETAIL_MARGIN_M = 5e-4


@dataclass(frozen=True)
class TactileConfig:
    """Everything that fixes the sensor's behaviour."""

    gel: GelConfig = field(default_factory=GelConfig)
    shading: ShadingConfig = field(default_factory=ShadingConfig)
    standoff_m: float = 0.02  # rays start this far behind the point: material closer to the sensor blocks it
    reach_m: float = 0.002  # how far past the point the gel travels looking for a surface

    def validate(self) -> TactileConfig:
        """Return self, or raise ValueError naming the first invalid field."""
        self.gel.validate()
        self.shading.validate()
        if not (self.standoff_m > 0 and self.reach_m >= 0):
            raise ValueError(f"standoff_m must be positive and reach_m not negative, got "
                             f"{self.standoff_m}, {self.reach_m}")
        return self


@dataclass(frozen=True)
class TactileReading:
    """The outcome of one probe."""

    image: np.ndarray  # HxWx3 uint8 rgb8
    contact: bool  # whether the gel touched the object
    press_depth_m: float  # depth pressed beyond the first touch
    force_n: float  # force the gel carries (less than asked only when it bottomed out)
    contact_area_m2: float
    contact_mask: np.ndarray = field(repr=False)  # HxW bool
    deformation_m: np.ndarray = field(repr=False)  # HxW float32: the press plus the relief the gel took on
    sensor_pose: np.ndarray = field(repr=False)  # 4x4 optical frame of the gel in the object frame


def sensor_rotation(direction: np.ndarray) -> np.ndarray:
    """Return the 3x3 rotation of the optical frame (columns x, y, z) for an approach direction.

    z is the approach direction; image 'down' (y) points as close to the object's -z as possible
    (gravity, for an object standing on its base), or to the object's -y when approaching along z.
    """
    z = np.asarray(direction, dtype=np.float64)
    z = z / np.linalg.norm(z)
    down = np.array([0.0, 0.0, -1.0])
    y = down - down.dot(z) * z
    if np.linalg.norm(y) < 1e-6:
        down = np.array([0.0, -1.0, 0.0])
        y = down - down.dot(z) * z
    y /= np.linalg.norm(y)
    return np.stack([np.cross(y, z), y, z], axis=1)


@dataclass(frozen=True)
class SmoothSurface:
    """A mesh with vertices split at creases, so that its vertex normals are the smooth surface's.

    Flat faces keep their normal and real edges stay sharp; a cup's facets get the normals of
    the cylinder they approximate.
    """

    mesh: trimesh.Trimesh
    curved_faces: np.ndarray  # per face: whether its corner normals differ from its own (Phong lifts it)

    @classmethod
    def of(cls, mesh: trimesh.Trimesh) -> SmoothSurface:
        smooth = trimesh.graph.smooth_shade(mesh, angle=np.radians(CREASE_ANGLE_DEG))
        spread = np.abs(smooth.vertex_normals[smooth.faces] - smooth.face_normals[:, None, :])
        return cls(smooth, spread.max(axis=(1, 2)) > 1e-6)


class TactileSensor:
    """A simulated DIGIT: build once per configuration, probe any mesh many times."""

    def __init__(self, config: TactileConfig | None = None) -> None:
        self.config = (config or TactileConfig()).validate()
        self._shader = TactileShader(self.config.gel, self.config.shading)
        x, y = pixel_grid(self.config.gel)
        self._grid = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
        self._dome = dome_offset(self.config.gel)
        self._surface: tuple[trimesh.Trimesh, SmoothSurface] | None = None  # the last mesh probed

    def smooth_surface(self, mesh: trimesh.Trimesh) -> SmoothSurface:
        """Return the smooth surface a mesh stands for (the Embree scene with it), built once while
        the mesh is probed: only the last mesh's is kept, so probing many objects holds one."""
        if self._surface is None or self._surface[0] is not mesh:
            self._surface = (mesh, SmoothSurface.of(mesh))
        return self._surface[1]

    @property
    def background(self) -> np.ndarray:
        """The sensor's image at rest (no contact, no noise), HxWx3 float32 levels."""
        return self._shader.background

    def height_map(self, mesh: trimesh.Trimesh, pose: np.ndarray, force_n: float) -> np.ndarray:
        """Return HxW heights (metres, towards the sensor, from the gel plane) of the surface under the gel.

        Each pixel's ray starts ``standoff_m`` behind the gel plane; its first hit gives the
        height. A first hit on a back face means the ray started inside material (a wall closer
        than the stand-off): that pixel counts as blocked at the stand-off. Pixels whose rays
        miss get -inf; so do all when the point's own line of approach starts inside material
        (the sensor would come from within the object). Where the gel can touch (the smooth
        shape's press for ``force_n`` plus a margin), the hits are lifted from the facets onto
        the smooth surface they stand for by Phong tessellation (a cup's wall feels round, not
        polygonal; real edges stay sharp).
        """
        gel = self.config.gel
        rotation, axis = pose[:3, :3], pose[:3, 2]
        grid = np.vstack([self._grid, np.zeros((1, 3))])  # the last ray runs through the point itself
        origins = rotate(grid, rotation) + (pose[:3, 3] - self.config.standoff_m * axis)
        smooth = self.smooth_surface(mesh)
        triangles, rays, locations = smooth.mesh.ray.intersects_id(
            origins, np.broadcast_to(axis, origins.shape), multiple_hits=False, return_locations=True)
        facing_away = np.einsum("ij,j->i", smooth.mesh.face_normals[triangles], axis) > 0.0
        if facing_away[rays == len(origins) - 1].any():
            return np.full((gel.height_px, gel.width_px), -np.inf)
        heights = np.full(len(origins), -np.inf)
        heights[rays] = self.config.standoff_m - np.einsum("ij,j->i", locations - origins[rays], axis)
        heights[rays[facing_away]] = self.config.standoff_m
        heights = heights[:-1]
        gap = first_touch_gap(heights.reshape(gel.height_px, gel.width_px), self._dome).ravel()
        if not np.isfinite(gap).any():
            return heights.reshape(gel.height_px, gel.width_px)
        margin = press_depth_for_force(gap, force_n, gel) + DETAIL_MARGIN_M
        hit = rays < len(heights)
        detailed = hit & (gap[np.minimum(rays, len(heights) - 1)] > -margin)
        lifted = detailed & ~facing_away & smooth.curved_faces[triangles]
        heights[rays[lifted]] -= np.einsum("ij,j->i", phong_lift(smooth.mesh, triangles[lifted],
                                                                 locations[lifted]), axis)
        return heights.reshape(gel.height_px, gel.width_px)

    def probe(self, mesh: trimesh.Trimesh, surface: SurfaceTexture, point: np.ndarray, direction: np.ndarray,
              force_n: float, seed: int) -> TactileReading:
        """Press the sensor onto ``mesh``, whose surface has the texture ``surface``, at ``point``.

        Requests come checked by ``probe_request`` (point on the surface, direction into it,
        force in range); what would break the computation (NaN, a zero direction, a force that
        is not positive) raises ValueError here too. The gel's apex starts at the point and
        travels at most ``reach_m`` further along ``direction``; if it meets nothing, the
        reading has no contact and shows the sensor at rest. Same inputs and seed give the same
        image, byte for byte.
        """
        return self.probe_relief(mesh, relief_waves(surface), point, direction, force_n, seed)

    def probe_relief(self, mesh: trimesh.Trimesh, relief: ReliefWaves, point: np.ndarray,
                     direction: np.ndarray, force_n: float, seed: int) -> TactileReading:
        """As ``probe``, with the micro-relief given wave by wave (a single sinusoid, in the tests)."""
        if not (np.all(np.isfinite(point)) and np.all(np.isfinite(direction)) and np.any(direction)
                and force_n > 0):
            raise ValueError("a probe needs a finite point, a non-zero direction and a positive force")
        gel = self.config.gel
        pose = np.eye(4)
        pose[:3, :3] = sensor_rotation(direction)
        pose[:3, 3] = np.asarray(point, dtype=np.float64)
        heights = self.height_map(mesh, pose, force_n)
        if not np.max(heights - self._dome) >= -self.config.reach_m:
            heights = np.full(heights.shape, -np.inf)  # nothing within reach: the gel stays at rest
        pressed = press(heights, force_n, gel, self._dome)
        deformation, slopes = pressed.deformation_m, None
        if pressed.contact and relief.amplitude_m > 0.0:
            relief_m, slopes = self._relief_on_gel(relief, pose, heights, pressed)
            deformation = deformation + relief_m
        # The shading takes the relief's exact slopes; its height (micrometres) moves nothing else.
        image = self._shader.shade(pressed.deformation_m, np.random.default_rng(seed), slopes)
        return reading(image, pressed, deformation, gel, pose)

    def _relief_on_gel(self, relief: ReliefWaves, pose: np.ndarray, heights: np.ndarray,
                       pressed: GelPress) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Return the HxW relief the pressed gel takes on (zero where it does not touch) and its slopes."""
        gel = self.config.gel
        pixel_w, pixel_h = gel.pixel_size_m
        pixels = np.flatnonzero(pressed.contact_mask)
        with np.errstate(invalid="ignore"):  # -inf beside a silhouette: no slope known there
            shape_slopes = np.nan_to_num(np.gradient(heights, pixel_h, pixel_w), nan=0.0, posinf=0.0,
                                         neginf=0.0)
        local = self._grid[pixels].copy()
        local[:, 2] = -heights.ravel()[pixels]
        slope_y, slope_x = (slope.ravel()[pixels] for slope in shape_slopes)
        on_gel = relief.on_gel(pose[:3, 3], pose[:3, :3], rotate(local, pose[:3, :3]),
                               np.stack([slope_x, slope_y], axis=1), (pixel_w, pixel_h),
                               pressed.pressure_pa.ravel()[pixels], gel)
        planes = [np.zeros(heights.shape, np.float32) for _ in range(3)]
        for plane, values in zip(planes, (on_gel.height_m, on_gel.slope_x, on_gel.slope_y), strict=True):
            plane.ravel()[pixels] = values
        return planes[0], (planes[1], planes[2])


def phong_lift(mesh: trimesh.Trimesh, triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Return Nx3 displacements from points on flat triangles to the Phong-tessellated surface.

    Each corner's tangent plane (from its vertex normal) pulls the point; the pulls blend by the
    barycentric weights (Boubekeur & Alexa, "Phong Tessellation", 2008). Zero on a triangle
    whose corners share its normal; zero on degenerate triangles. Written with N-vectors per
    component: numpy is slow on many tiny last axes.
    """
    faces = mesh.faces[triangles]
    corners = [mesh.vertices[faces[:, k]] for k in range(3)]
    normals = [mesh.vertex_normals[faces[:, k]] for k in range(3)]
    edge_b, edge_c, to_point = corners[1] - corners[0], corners[2] - corners[0], points - corners[0]
    d_bb, d_bc, d_cc = (np.einsum("ij,ij->i", u, v) for u, v in ((edge_b, edge_b), (edge_b, edge_c),
                                                                 (edge_c, edge_c)))
    d_pb, d_pc = np.einsum("ij,ij->i", to_point, edge_b), np.einsum("ij,ij->i", to_point, edge_c)
    denominator = d_bb * d_cc - d_bc**2
    valid = denominator > 1e-30
    inverse = np.divide(1.0, denominator, out=np.zeros_like(denominator), where=valid)
    weight_b = (d_cc * d_pb - d_bc * d_pc) * inverse
    weight_c = (d_bb * d_pc - d_bc * d_pb) * inverse
    weights = (np.where(valid, 1.0 - weight_b - weight_c, 0.0), weight_b, weight_c)
    lift = np.zeros_like(points)
    for weight, corner, normal in zip(weights, corners, normals, strict=True):
        lift -= (PHONG_ALPHA * weight * np.einsum("ij,ij->i", points - corner, normal))[:, None] * normal
    return lift


def rotate(points: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Return Nx3 points rotated by a 3x3 matrix, written out (BLAS threads cost more than N x 3 work)."""
    return points[:, 0:1] * rotation[:, 0] + points[:, 1:2] * rotation[:, 1] + points[:, 2:3] * rotation[:, 2]


def reading(image: np.ndarray, pressed: GelPress, deformation_m: np.ndarray, gel: GelConfig,
            pose: np.ndarray) -> TactileReading:
    """Bundle a pressed gel, the deformation the camera saw and its image into a reading."""
    pixel_w, pixel_h = gel.pixel_size_m
    return TactileReading(
        image=image, contact=pressed.contact, press_depth_m=pressed.press_depth_m, force_n=pressed.force_n,
        contact_area_m2=float(pressed.contact_mask.sum()) * pixel_w * pixel_h,
        contact_mask=pressed.contact_mask, deformation_m=deformation_m, sensor_pose=pose)
