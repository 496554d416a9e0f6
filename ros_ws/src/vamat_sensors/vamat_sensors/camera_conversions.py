"""Convert the camera's core values (intrinsics, requested poses) to and from ROS messages."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Pose
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from vamat_sensors.core.camera_model import PinholeIntrinsics, pose_from_position_quaternion


def camera_info_msg(intrinsics: PinholeIntrinsics, header: Header) -> CameraInfo:
    """Return the CameraInfo of an ideal pinhole camera (plumb_bob with zero distortion)."""
    k = intrinsics.matrix
    msg = CameraInfo()
    msg.header = header
    msg.width, msg.height = intrinsics.width, intrinsics.height
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    msg.k = k.reshape(-1).tolist()
    msg.r = np.eye(3).reshape(-1).tolist()
    msg.p = np.hstack([k, np.zeros((3, 1))]).reshape(-1).tolist()
    return msg


def msg_to_intrinsics(msg: CameraInfo) -> PinholeIntrinsics:
    """Return the pinhole intrinsics of a CameraInfo (its K; distortion is not represented)."""
    k = np.asarray(msg.k, dtype=np.float64).reshape(3, 3)
    return PinholeIntrinsics(int(msg.width), int(msg.height), float(k[0, 0]), float(k[1, 1]),
                             float(k[0, 2]), float(k[1, 2]))


def requested_camera_pose(pose: Pose) -> np.ndarray:
    """Return the 4x4 pose of a request, refusing NaN and non-unit quaternions (CameraPoseError)."""
    q = pose.orientation
    return pose_from_position_quaternion(
        np.array([pose.position.x, pose.position.y, pose.position.z]), np.array([q.x, q.y, q.z, q.w]))
