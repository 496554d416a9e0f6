"""Camera geometry of the attention model: viewing spheres, exploration poses and pixel rays.

Look-at poses come from the shared ``vamat_common.geometry.look_at``, the one the camera drivers
use too, so planned poses are exactly the ones a camera accepts. Poses are 4x4 transforms of the
camera optical frame (z forward, x right, y down; REP 103) in the object frame;
``camera_matrix`` is the 3x3 pinhole K of sensor_msgs/CameraInfo.
"""

from __future__ import annotations

import numpy as np
import trimesh

from vamat_common.geometry import look_at


def sphere_directions(azimuth_deg: np.ndarray, elevation_deg: np.ndarray) -> np.ndarray:
    """Return unit vectors (N, 3) for azimuth about +z from +x and elevation above the xy plane."""
    az, el = np.deg2rad(np.asarray(azimuth_deg, float)), np.deg2rad(np.asarray(elevation_deg, float))
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)


def exploration_poses(count: int, elevations_deg: tuple[float, ...], distance_m: float,
                      azimuth_offset_deg: float = 0.0) -> np.ndarray:
    """Return ``count`` look-at poses around the object, azimuths evenly spread, elevations cycled."""
    if count < 1 or not elevations_deg or distance_m <= 0:
        raise ValueError("need count >= 1, at least one elevation and a positive distance")
    azimuths = azimuth_offset_deg + 360.0 * np.arange(count) / count
    elevations = np.array([elevations_deg[i % len(elevations_deg)] for i in range(count)])
    eyes = distance_m * sphere_directions(azimuths, elevations)
    return np.stack([look_at(eye) for eye in eyes])


def pixel_rays(pixels_rc: np.ndarray, camera_matrix: np.ndarray, pose: np.ndarray,
               orthographic: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Return ray origins and unit directions (object frame) through pixel centres (row, col).

    Perspective: every ray starts at the camera centre and passes through its pixel.
    Orthographic (the paper's section 3.2.3 reading): every ray is parallel to the optical axis;
    the pixel's lateral offset is the one the pinhole gives on the plane through the target
    (the origin, perpendicular to the axis), so the two readings agree at the object's centre.
    """
    pixels = np.asarray(pixels_rc, dtype=np.float64).reshape(-1, 2)
    k = np.asarray(camera_matrix, dtype=np.float64)
    x = (pixels[:, 1] - k[0, 2]) / k[0, 0]
    y = (pixels[:, 0] - k[1, 2]) / k[1, 1]
    rotation, centre = pose[:3, :3], pose[:3, 3]
    if orthographic:
        depth = float(np.dot(-centre, rotation[:, 2]))  # distance to the plane through the origin
        offsets = np.stack([x * depth, y * depth, np.zeros_like(x)], axis=1)
        origins = centre + offsets @ rotation.T
        directions = np.repeat(rotation[:, 2][None, :], len(pixels), axis=0)
        return origins, directions
    camera_dirs = np.stack([x, y, np.ones_like(x)], axis=1)
    directions = camera_dirs @ rotation.T
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return np.repeat(centre[None, :], len(pixels), axis=0), directions


def cast_rays(mesh: trimesh.Trimesh, origins: np.ndarray,
              directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return, per ray, the first hit face (-1 for a miss) and its location (NaN for a miss)."""
    faces = np.full(len(origins), -1, dtype=np.int64)
    locations = np.full((len(origins), 3), np.nan)
    if len(origins) == 0:
        return faces, locations
    hit_faces, ray_ids, hit_locations = mesh.ray.intersects_id(
        origins, directions, multiple_hits=False, return_locations=True)
    faces[ray_ids] = hit_faces
    locations[ray_ids] = hit_locations
    return faces, locations
