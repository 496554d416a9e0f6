"""Best viewpoints by visible interest points: the paper's Algorithm 1, vectorised.

Candidates lie on a sphere around the object centre (azimuth 0-360, elevation -90..90 degrees,
both ends of the elevation range included and each pole counted once). A point is visible from
a viewpoint when it faces it (normal . (v - p) > 0) and the segment from the point (lifted by a
small offset) to the viewpoint hits no triangle: all V x P rays go to the ray caster in one call
(Embree through trimesh when ``embreex`` is installed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from vamat_attention.core.projection import SurfacePoints
from vamat_attention.core.view_geometry import sphere_directions
from vamat_common.geometry import look_at


@dataclass(frozen=True)
class ViewpointSearch:
    """The chosen viewpoints and the candidate scores they were chosen from."""

    poses: np.ndarray  # (K, 4, 4) optical-frame poses in the object frame, looking at the origin
    scores: np.ndarray  # (K,) visible interest points from each chosen pose
    candidate_directions: np.ndarray  # (V, 3) unit directions of every candidate
    candidate_scores: np.ndarray  # (V,) visible interest points from every candidate
    chosen: np.ndarray  # (K,) indices of the chosen candidates


def candidate_directions(step_deg: float) -> np.ndarray:
    """Return the unit directions of the candidate grid, azimuth-major, poles once each."""
    if not 0 < step_deg <= 90:
        raise ValueError("step_deg must be in (0, 90]")
    azimuths = np.arange(0.0, 360.0 - 1e-9, step_deg)
    elevations = np.arange(-90.0 + step_deg, 90.0 - 1e-9, step_deg)
    az, el = np.meshgrid(azimuths, elevations, indexing="ij")
    ring = sphere_directions(az.ravel(), el.ravel())
    poles = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    return np.concatenate([poles[:1], ring, poles[1:]])


def visibility_matrix(mesh: trimesh.Trimesh, eyes: np.ndarray, points: np.ndarray,
                      normals: np.ndarray, offset_m: float | None = None) -> np.ndarray:
    """Return a (V, P) boolean matrix: is point p visible from eye v.

    ``offset_m`` lifts each ray's origin off the surface towards the eye (default 1e-5 of the
    bounding-box diagonal) so the point's own triangle does not occlude it.
    """
    eyes = np.asarray(eyes, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(eyes) == 0 or len(points) == 0:
        return np.zeros((len(eyes), len(points)), dtype=bool)
    offset = 1e-5 * float(np.linalg.norm(mesh.extents)) if offset_m is None else offset_m
    to_eye = eyes[:, None, :] - points[None, :, :]
    directions = to_eye / np.linalg.norm(to_eye, axis=2, keepdims=True)
    facing = np.einsum("vpk,pk->vp", directions, np.asarray(normals, dtype=np.float64)) > 0
    origins = points[None, :, :] + offset * directions
    rays = facing.ravel()
    blocked = np.zeros(rays.size, dtype=bool)
    if rays.any():
        blocked[rays] = mesh.ray.intersects_any(origins.reshape(-1, 3)[rays], directions.reshape(-1, 3)[rays])
    return facing & ~blocked.reshape(facing.shape)


def select_viewpoints(scores: np.ndarray, tie_break: np.ndarray, directions: np.ndarray, count: int,
                      min_separation_deg: float) -> np.ndarray:
    """Return up to ``count`` candidate indices: best score first, near-duplicates skipped.

    Order: score descending, then ``tie_break`` descending (summed saliency of the visible points),
    then candidate index. A candidate within ``min_separation_deg`` of a chosen one is skipped.
    """
    order = np.lexsort((np.arange(len(scores)), -np.asarray(tie_break), -np.asarray(scores)))
    cos_limit = np.cos(np.deg2rad(min_separation_deg))
    chosen: list[int] = []
    for index in order:
        if len(chosen) == count:
            break
        if chosen and np.max(directions[chosen] @ directions[index]) > cos_limit:
            continue
        chosen.append(int(index))
    return np.array(chosen, dtype=np.int64)


def search_viewpoints(mesh: trimesh.Trimesh, interest: SurfacePoints, distance_m: float, count: int,
                      step_deg: float = 5.0, min_separation_deg: float = 20.0) -> ViewpointSearch:
    """Run Algorithm 1: score every candidate by visible interest points, keep the best ``count``."""
    if count < 1 or distance_m <= 0:
        raise ValueError("count must be >= 1 and distance_m > 0")
    directions = candidate_directions(step_deg)
    eyes = distance_m * directions
    visible = visibility_matrix(mesh, eyes, interest.points, interest.normals)
    scores = visible.sum(axis=1)
    tie_break = visible.astype(np.float64) @ np.asarray(interest.saliency, dtype=np.float64)
    chosen = select_viewpoints(scores, tie_break, directions, count, min_separation_deg)
    poses = np.stack([look_at(eyes[i]) for i in chosen]) if len(chosen) else np.zeros((0, 4, 4))
    return ViewpointSearch(poses, scores[chosen].astype(np.float64), directions, scores, chosen)
