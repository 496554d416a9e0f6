"""CameraInfo and requested poses of the camera node, without a running node."""

import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, Quaternion
from std_msgs.msg import Header

from vamat_common import conversions
from vamat_common.geometry import look_at
from vamat_sensors import camera_conversions
from vamat_sensors.core.camera_model import CameraPoseError, PinholeIntrinsics


def test_camera_info_is_an_undistorted_pinhole_matching_the_intrinsics() -> None:
    intrinsics = PinholeIntrinsics.from_vertical_fov(256, 256, 45.0)
    msg = camera_conversions.camera_info_msg(
        intrinsics, Header(frame_id="camera_color_optical_frame"))
    assert (msg.width, msg.height, msg.header.frame_id) == (256, 256, "camera_color_optical_frame")
    assert msg.distortion_model == "plumb_bob" and list(msg.d) == [0.0] * 5
    np.testing.assert_allclose(np.reshape(msg.k, (3, 3)), intrinsics.matrix)
    np.testing.assert_allclose(np.reshape(msg.r, (3, 3)), np.eye(3))
    np.testing.assert_allclose(np.reshape(msg.p, (3, 4))[:, :3], intrinsics.matrix)
    np.testing.assert_allclose(np.reshape(msg.p, (3, 4))[:, 3], 0.0)
    assert camera_conversions.msg_to_intrinsics(msg) == intrinsics


def test_requested_pose_round_trips() -> None:
    pose = look_at(np.array([0.3, -0.2, 0.1]))
    np.testing.assert_allclose(camera_conversions.requested_camera_pose(conversions.matrix_to_pose(pose)),
                               pose, atol=1e-12)


@pytest.mark.parametrize(("position", "orientation", "reason"), [
    (Point(x=float("nan")), Quaternion(w=1.0), "NaN"),
    (Point(x=0.3), Quaternion(x=0.0, y=0.0, z=0.0, w=0.0), "unit quaternion"),
    (Point(x=0.3), Quaternion(x=0.3, y=0.0, z=0.0, w=2.0), "unit quaternion"),
])
def test_invalid_requested_poses_are_refused(position: Point, orientation: Quaternion, reason: str) -> None:
    with pytest.raises(CameraPoseError, match=reason):
        camera_conversions.requested_camera_pose(Pose(position=position, orientation=orientation))
