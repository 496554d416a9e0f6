"""Salient pixels to 3D interest points on the object surface, merged across views."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from vamat_attention.core.view_geometry import cast_rays, pixel_rays

PROJECTIONS = ("perspective", "orthographic")


@dataclass(frozen=True)
class SurfacePoints:
    """Points on the object surface (object frame, m) with outward unit normals and saliency."""

    points: np.ndarray  # (N, 3)
    normals: np.ndarray  # (N, 3)
    saliency: np.ndarray  # (N,)

    def __len__(self) -> int:
        return len(self.points)

    def take(self, index: np.ndarray) -> SurfacePoints:
        """Return the points at ``index`` (in that order)."""
        return SurfacePoints(self.points[index], self.normals[index], self.saliency[index])

    @staticmethod
    def concatenate(parts: list[SurfacePoints]) -> SurfacePoints:
        if not parts:
            return SurfacePoints(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        return SurfacePoints(np.concatenate([p.points for p in parts]),
                             np.concatenate([p.normals for p in parts]),
                             np.concatenate([p.saliency for p in parts]))


def project_pixels(mesh: trimesh.Trimesh, pixels_rc: np.ndarray, saliency: np.ndarray,
                   camera_matrix: np.ndarray, pose: np.ndarray,
                   projection: str = "perspective") -> SurfacePoints:
    """Cast each salient pixel's ray against the mesh; return the hits (misses are dropped).

    ``projection`` is "perspective" (the ray through the pixel from the camera centre, exact for
    the pinhole captures) or "orthographic" (the paper's reading: rays parallel to the optical
    axis, see ``pixel_rays``). The normal is the hit face's outward normal (vamat_common.surface),
    never turned: on the closed outward solids every loaded object is, a first hit faces the camera.
    """
    if projection not in PROJECTIONS:
        raise ValueError(f"unknown projection {projection!r}; known: {', '.join(PROJECTIONS)}")
    origins, directions = pixel_rays(pixels_rc, camera_matrix, pose, projection == "orthographic")
    faces, locations = cast_rays(mesh, origins, directions)
    hit = faces >= 0
    normals = np.asarray(mesh.face_normals)[faces[hit]]
    return SurfacePoints(locations[hit], normals, np.asarray(saliency, dtype=np.float64)[hit])


def merge_points(points: SurfacePoints, distance_m: float) -> SurfacePoints:
    """Fuse points closer than ``distance_m``: the most salient of a cluster is kept, most salient first.

    Greedy in decreasing saliency (stable, so ties keep their input order): a point is kept when no
    already kept point lies within the distance.
    """
    if len(points) == 0:
        return points
    order = np.argsort(-points.saliency, kind="stable")
    if distance_m <= 0:
        return points.take(order)
    tree = cKDTree(points.points)
    removed = np.zeros(len(points), dtype=bool)
    kept: list[int] = []
    for index in order:
        if removed[index]:
            continue
        kept.append(int(index))
        removed[tree.query_ball_point(points.points[index], distance_m)] = True
    return points.take(np.array(kept, dtype=np.int64))
