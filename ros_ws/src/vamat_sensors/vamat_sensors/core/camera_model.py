"""Pinhole camera geometry: intrinsics and validation of requested poses (look-at: vamat_common.geometry).

Poses are the camera *optical* frame (REP 103: z forward, x right, y down) expressed in the
object frame, as 4x4 homogeneous matrices. Pixel coordinates follow ROS CameraInfo / OpenCV:
pixel (u, v) = (column, row) has its centre at integer coordinates, so a symmetric camera of
width W has ``cx = (W - 1) / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

#: How far a requested quaternion's norm may stray from 1 before the pose is refused.
QUATERNION_NORM_TOLERANCE = 1e-3


class CameraPoseError(ValueError):
    """A requested camera pose cannot be rendered; the message says why."""


@dataclass(frozen=True)
class PinholeIntrinsics:
    """Ideal pinhole camera (no distortion); focal lengths and principal point in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")

    @classmethod
    def from_vertical_fov(cls, width: int, height: int, vertical_fov_deg: float) -> PinholeIntrinsics:
        """Build a centred camera with square pixels and the given vertical field of view."""
        if not 0.0 < vertical_fov_deg < 180.0:
            raise ValueError(f"vertical field of view must be in (0, 180) deg, got {vertical_fov_deg}")
        focal = 0.5 * height / math.tan(math.radians(vertical_fov_deg) / 2.0)
        return cls(width, height, focal, focal, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def matrix(self) -> np.ndarray:
        """Return the 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def pixel_rays(self) -> np.ndarray:
        """Return HxWx3 ray directions through every pixel centre, optical frame, with z = 1.

        A point at depth z along the ray through (u, v) is ``z * ray[v, u]``.
        """
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        return np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones(u.shape)], axis=-1)

    def project(self, points_optical: np.ndarray) -> np.ndarray:
        """Project Nx3 points of the optical frame (z > 0) to Nx2 pixel coordinates (u, v)."""
        points = np.asarray(points_optical, dtype=np.float64)
        return np.stack([self.fx * points[:, 0] / points[:, 2] + self.cx,
                         self.fy * points[:, 1] / points[:, 2] + self.cy], axis=-1)


def pose_from_position_quaternion(position: np.ndarray, quaternion_xyzw: np.ndarray) -> np.ndarray:
    """Return the 4x4 pose of a position and a unit quaternion (x, y, z, w), refusing bad values."""
    position = np.asarray(position, dtype=np.float64)
    quaternion = np.asarray(quaternion_xyzw, dtype=np.float64)
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion))):
        raise CameraPoseError("camera pose contains NaN or infinite values")
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise CameraPoseError(f"camera orientation is not a unit quaternion (norm {norm:.6g})")
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_quat(quaternion / norm).as_matrix()
    pose[:3, 3] = position
    return pose


def validate_camera_pose(pose: np.ndarray, bounding_radius_m: float, far_m: float = math.inf) -> None:
    """Refuse a pose that cannot show the object, raising CameraPoseError with the reason.

    The object is represented by its bounding sphere (centred on the object frame's origin):
    the camera must be outside it, the sphere must lie within ``far_m`` (the far clipping plane:
    nothing beyond it is imaged) and the optical axis (+z) must pass through it, otherwise the
    object is not what the view shows.
    """
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise CameraPoseError("camera pose contains NaN or infinite values")
    rotation = pose[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0:
        raise CameraPoseError("camera orientation is not a rotation")
    offset = -pose[:3, 3]  # from the camera to the object's centre
    distance = float(np.linalg.norm(offset))
    if distance <= bounding_radius_m:
        raise CameraPoseError(
            f"camera is inside the object's bounding sphere ({distance:.3f} m from the centre, "
            f"radius {bounding_radius_m:.3f} m)")
    if distance + bounding_radius_m > far_m:
        raise CameraPoseError(
            f"camera is {distance:.4g} m from the object's centre: the object would lie beyond the far "
            f"clipping plane at {far_m:g} m")
    axis = rotation[:, 2]
    along = float(offset @ axis)
    miss = float(np.linalg.norm(offset - along * axis))
    if along <= 0.0 or miss > bounding_radius_m:
        raise CameraPoseError(
            f"camera is not looking at the object: its optical axis passes {miss:.3f} m from the "
            f"centre{' behind the camera' if along <= 0.0 else ''} (radius {bounding_radius_m:.3f} m)")


def opengl_projection_matrix(intrinsics: PinholeIntrinsics, near_m: float, far_m: float,
                             sample_offset_px: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Return the OpenGL projection matrix that images like ``intrinsics`` between near and far.

    The OpenGL camera looks along -z with y up and the rendered image's first row is the top
    (as PyBullet returns it). ``sample_offset_px`` is where, within a pixel, the rasteriser
    samples (0.5, 0.5 for the pixel centre of a square [0, 1) pixel): the matrix is shifted so
    that this sample lies on the ray through the pixel centre of ``intrinsics``.
    """
    if not 0.0 < near_m < far_m:
        raise ValueError(f"need 0 < near < far, got near={near_m}, far={far_m}")
    width, height = intrinsics.width, intrinsics.height
    # Normalised device x of column u (sampled at u + offset) is 2 (u + ox) / W - 1; the ray
    # through the CameraInfo pixel centre u is x/z = (u - cx) / fx.  Same for rows, top down.
    ox, oy = sample_offset_px
    projection = np.zeros((4, 4))
    projection[0, 0] = 2.0 * intrinsics.fx / width
    projection[0, 2] = -(2.0 * (intrinsics.cx + ox) - width) / width
    projection[1, 1] = 2.0 * intrinsics.fy / height
    projection[1, 2] = (2.0 * (intrinsics.cy + oy) - height) / height
    projection[2, 2] = -(far_m + near_m) / (far_m - near_m)
    projection[2, 3] = -2.0 * far_m * near_m / (far_m - near_m)
    projection[3, 2] = -1.0
    return projection


def opengl_view_matrix(camera_pose: np.ndarray) -> np.ndarray:
    """Return the OpenGL view matrix (world to GL camera) of an optical-frame pose."""
    optical_to_gl = np.diag([1.0, -1.0, -1.0, 1.0])  # x right, y down, z forward -> y up, z back
    return np.linalg.inv(np.asarray(camera_pose, dtype=np.float64) @ optical_to_gl)


def depth_buffer_to_metric(depth_buffer: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """Convert an OpenGL window depth buffer in [0, 1] to depth along the optical axis, m."""
    buffer = np.asarray(depth_buffer, dtype=np.float64)
    return far_m * near_m / (far_m - (far_m - near_m) * buffer)
