"""Pose geometry every package shares: where a camera at a point looks (REP 103 optical frame).

Poses are 4x4 homogeneous matrices of the camera *optical* frame (z forward, x right, y down)
in the object frame.
"""

from __future__ import annotations

import numpy as np


def look_at(
    eye: np.ndarray,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    up: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """Return the optical-frame pose at ``eye`` looking at ``target``, image 'up' towards ``up``.

    When the view direction is parallel to ``up`` another up vector is chosen, so any eye
    other than the target gives a valid pose.
    """
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    distance = np.linalg.norm(forward)
    if distance < 1e-12:
        raise ValueError("eye and target coincide")
    z_axis = forward / distance
    up_axis = np.asarray(up, dtype=np.float64)
    if np.linalg.norm(np.cross(z_axis, up_axis)) < 1e-6 * np.linalg.norm(up_axis):
        up_axis = np.array([0.0, 1.0, 0.0]) if abs(z_axis[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x_axis = np.cross(z_axis, up_axis)  # right = forward x up; down = forward x right
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x_axis, y_axis, z_axis])
    pose[:3, 3] = eye
    return pose
