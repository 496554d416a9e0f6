"""Building blocks of procedural household objects: shells of revolution, extrusions, handles.

Every part is a closed, outward-oriented trimesh in metres. Vessels are revolved from a closed
(radius, height) profile that holds both the outer and the inner surface, so that the wall has a
real thickness (a modal analysis of a mug must see a shell, not a solid). Parts are joined with
manifold3d booleans through trimesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely.geometry
import trimesh

#: Angular sections of every surface of revolution: ~3k faces for a vessel.
SECTIONS = 40

#: Fewest faces of a finished shape: flat-sided ones are subdivided up to it, so that surface
#: sampling (curvature, saliency, touch points) has vertices everywhere, not only at corners.
MIN_FACES = 1000


class ShapeError(ValueError):
    """A procedural shape came out broken (not watertight or not a positive volume)."""


@dataclass(frozen=True)
class Shape:
    """A generated object shape and a material-free word describing it ("tall", "shallow")."""

    mesh: trimesh.Trimesh
    descriptor: str


def uniform(rng: np.random.Generator, low: float, high: float) -> tuple[float, float]:
    """Draw a value in [low, high]; also return where it fell (0..1), to choose a descriptor."""
    fraction = float(rng.random())
    return low + fraction * (high - low), fraction


def describe(fraction: float, small: str, large: str) -> str:
    """Pick the word of the end of a range that a drawn value is nearer to."""
    return large if fraction >= 0.5 else small


@dataclass(frozen=True)
class Shell:
    """A vessel of revolution and the cavity it encloses (to keep attached parts out of it)."""

    mesh: trimesh.Trimesh
    cavity: trimesh.Trimesh  # solid filling the inside, extended above the rim


def chaikin(points: np.ndarray, iterations: int = 2) -> np.ndarray:
    """Round the corners of an open polyline by corner cutting, keeping both end points."""
    curve = np.asarray(points, dtype=np.float64)
    for _ in range(iterations):
        a, b = curve[:-1], curve[1:]
        cut = np.empty((2 * len(a), curve.shape[1]))
        cut[0::2] = 0.75 * a + 0.25 * b
        cut[1::2] = 0.25 * a + 0.75 * b
        curve = np.vstack([curve[:1], cut[1:-1], curve[-1:]])
    return curve


def offset_profile(outer: np.ndarray, distance_m: float) -> np.ndarray:
    """Offset an outer (r, z) profile by ``distance_m`` into the cavity, mitring the corners.

    Walking the profile from the axis outwards and up, the cavity lies to the left, so the
    offset direction is the tangent turned by +90 degrees.
    """
    tangents = np.diff(outer, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normals = np.stack([-tangents[:, 1], tangents[:, 0]], axis=1)
    vertex_normals = np.vstack([normals[:1], normals[:-1] + normals[1:], normals[-1:]])
    vertex_normals /= np.linalg.norm(vertex_normals, axis=1, keepdims=True)
    segment = np.vstack([normals[:1], normals])
    miter = np.clip(np.einsum("ij,ij->i", vertex_normals, segment), 0.5, 1.0)
    inner = outer + vertex_normals * (distance_m / miter)[:, None]
    inner[0, 0] = 0.0  # the inner bottom starts on the axis, as the outer one does
    return inner


def revolve_closed(profile: np.ndarray) -> trimesh.Trimesh:
    """Revolve a closed (r, z) profile whose ends lie on the axis into a watertight solid."""
    mesh = trimesh.creation.revolve(np.asarray(profile, dtype=np.float64), sections=SECTIONS)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def vessel(outer: np.ndarray, wall_m: float) -> Shell:
    """Build an open vessel from its outer profile (axis point first, rim last) and wall thickness.

    The outer profile must start on the axis at the bottom, e.g. ``[(0, 0), (r, 0), ..., (r_rim, h)]``;
    it is rounded by corner cutting before the inner surface is offset from it.
    """
    curve = chaikin(outer)
    inner = offset_profile(curve, wall_m)
    rim_z = curve[-1, 1]
    inner[-1, 1] = rim_z  # a flat rim, level with the outer lip
    profile = np.vstack([curve, inner[::-1]])
    mesh = revolve_closed(profile)
    top = rim_z + 1.0
    cavity_profile = np.vstack([inner[:-1], [[inner[-1, 0], top], [0.0, top]]])
    return Shell(mesh=mesh, cavity=revolve_closed(cavity_profile))


def solid_of_revolution(outline: np.ndarray, iterations: int = 2) -> trimesh.Trimesh:
    """Revolve a solid from its (r, z) outline running from the bottom axis point to the top one."""
    return revolve_closed(chaikin(outline, iterations))


def rounded_rectangle(length_m: float, width_m: float, corner_m: float) -> shapely.geometry.Polygon:
    """Return a rectangle centred on the origin with rounded corners (x along the length)."""
    core = shapely.geometry.box(-length_m / 2 + corner_m, -width_m / 2 + corner_m,
                                length_m / 2 - corner_m, width_m / 2 - corner_m)
    return core.buffer(corner_m, quad_segs=6)


def extrude(polygon: shapely.geometry.Polygon, height_m: float, z0_m: float = 0.0) -> trimesh.Trimesh:
    """Extrude a polygon (holes allowed) along z from ``z0_m`` by ``height_m``."""
    mesh = trimesh.creation.extrude_polygon(polygon, height_m)
    mesh.apply_translation([0.0, 0.0, z0_m])
    return mesh


def open_box(polygon: shapely.geometry.Polygon, height_m: float, wall_m: float,
             base_m: float) -> trimesh.Trimesh:
    """Hollow a prism into an open-top container with walls ``wall_m`` and floor ``base_m`` thick."""
    outer = extrude(polygon, height_m)
    inner = extrude(polygon.buffer(-wall_m, quad_segs=6), height_m, base_m)
    return outer.difference(inner)


def loop_handle(center: np.ndarray, radius_m: float, thickness_m: float, yaw_rad: float = 0.0,
                scale_z: float = 1.0) -> trimesh.Trimesh:
    """Return a ring in the vertical plane (a handle) centred at ``center``, facing ``yaw_rad``."""
    ring = trimesh.creation.torus(radius_m, thickness_m / 2, major_sections=28, minor_sections=10)
    ring.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1.0, 0.0, 0.0]))
    ring.apply_scale([1.0, 1.0, scale_z])
    ring.apply_transform(trimesh.transformations.rotation_matrix(yaw_rad, [0.0, 0.0, 1.0]))
    ring.apply_translation(center)
    return ring


def rod(start: np.ndarray, end: np.ndarray, radius_m: float) -> trimesh.Trimesh:
    """Return a cylinder between two points."""
    return trimesh.creation.cylinder(radius_m, sections=16, segment=np.array([start, end], dtype=np.float64))


def attach(shell: Shell, parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Join parts (handles) to a vessel, cutting away whatever of them reaches into its cavity."""
    trimmed = [part.difference(shell.cavity) for part in parts]
    return trimesh.boolean.union([shell.mesh, *trimmed])


def finish(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Centre a shape on its bounding-box centre, densify it and check it is a closed volume."""
    mesh = mesh.copy()  # no re-processing: merging near vertices of a boolean result can break it
    while len(mesh.faces) < MIN_FACES:
        mesh = mesh.subdivide()
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    if not mesh.is_watertight or not mesh.is_volume or mesh.volume <= 0:
        raise ShapeError(f"procedural mesh is not a closed volume (watertight={mesh.is_watertight})")
    return mesh
