"""Where a contact meets an object's surface, decided one way for the planners and the sensors.

The convention (docs/objects.md): an object is one closed solid whose face normals point out
(vamat_sensors' mesh repair makes every loaded mesh one); the outward normal at a surface point
is the normal of the face the point lies on; an approach direction is valid when it goes into
that face. Where several faces are equally close (an edge, a corner), it is valid when it goes
into any of them, so that a planner's point on an edge is never refused for the neighbour face.
The planners check what they plan with the same function the sensors check requests with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

#: Faces closer to a point than the closest one plus this share of the object's size are "as close".
TIE_SHARE = 1e-9


class SurfaceError(ValueError):
    """A contact does not meet the surface as the convention requires; the message says why."""


@dataclass(frozen=True)
class SurfaceContact:
    """A contact snapped onto the surface, in the object frame (metres)."""

    point_m: np.ndarray  # (3,) closest surface point
    normal: np.ndarray  # (3,) outward unit normal of the face the contact goes into
    distance_m: float  # how far the given point was from the surface


def surface_contact(mesh: trimesh.Trimesh, point_m: np.ndarray, direction: np.ndarray | None,
                    tolerance_m: float) -> SurfaceContact:
    """Snap a finite point onto the surface and find the face it goes into; raise SurfaceError if it cannot.

    ``direction`` (finite, not zero) must point into the surface; None takes the closest face.
    """
    point = np.asarray(point_m, dtype=np.float64).reshape(3)
    low, high = mesh.bounds
    outside = float(np.hypot.reduce(np.maximum(np.maximum(low - point, point - high), 0.0)))  # no overflow
    if outside > tolerance_m:
        raise SurfaceError(f"point is at least {outside * 1e3:.4g} mm from the surface, outside the object's "
                           f"bounding box (tolerance {tolerance_m * 1e3:.2f} mm)")
    candidates = np.asarray(trimesh.proximity.nearby_faces(mesh, point[None, :])[0], dtype=np.int64)
    closest = trimesh.triangles.closest_point(mesh.triangles[candidates], np.repeat(point[None, :],
                                                                                   len(candidates), axis=0))
    distances = np.linalg.norm(closest - point, axis=1)
    nearest = int(np.argmin(distances))
    distance_m = float(distances[nearest])
    if distance_m > tolerance_m:
        raise SurfaceError(f"point is {distance_m * 1e3:.2f} mm from the surface "
                           f"(tolerance {tolerance_m * 1e3:.2f} mm)")
    tied = np.flatnonzero(distances <= distance_m + TIE_SHARE * float(mesh.scale))
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[candidates[tied]]
    if direction is None:
        chosen = int(np.argmin(distances[tied]))
    else:
        approach = np.asarray(direction, dtype=np.float64).reshape(3)
        alignment = normals @ (approach / np.abs(approach).max())  # scaled: the norm of 1e300 overflows
        chosen = int(np.argmin(alignment))
        if alignment[chosen] >= 0.0:
            raise SurfaceError("direction points away from the surface (it must go into the object)")
    return SurfaceContact(point_m=closest[nearest], normal=normals[chosen], distance_m=distance_m)


def accepted_approaches(mesh: trimesh.Trimesh, points_m: np.ndarray, directions: np.ndarray,
                        tolerance_m: float) -> np.ndarray:
    """Mask of the (point, direction) pairs a sensor would accept, checked by ``surface_contact``."""
    accepted = np.zeros(len(points_m), dtype=bool)
    for index, (point, direction) in enumerate(zip(points_m, directions, strict=True)):
        try:
            surface_contact(mesh, point, direction, tolerance_m)
        except SurfaceError:
            continue
        accepted[index] = True
    return accepted
