"""Graph test: the scene and camera nodes as processes, captures requested from the test process."""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from sensor_msgs.msg import CameraInfo, Image

from vamat_common import conversions
from vamat_common.geometry import look_at
from vamat_msgs.srv import CaptureView, LoadObject

OBJECT_ID = "study63_001"
TOPICS = {"camera/color/image_raw": Image, "camera/color/camera_info": CameraInfo,
          "camera/depth/image_rect_raw": Image, "camera/pose": PoseStamped}


def capture_request(pose: Pose, seed: int = 0) -> CaptureView.Request:
    return CaptureView.Request(camera_pose=pose, seed=seed)


def capture_once_announced(ros_client, request: CaptureView.Request, timeout_s: float = 20.0):
    """Capture until the camera has received scene/object (it arrives asynchronously)."""
    deadline = time.monotonic() + timeout_s
    while True:
        response = ros_client.call(CaptureView, "camera/capture", request)
        if response.success or time.monotonic() > deadline:
            return response
        time.sleep(0.1)


@pytest.mark.graph
def test_camera_captures_the_loaded_object_from_another_process(start_node, ros_client) -> None:
    scene = start_node("vamat_sensors", "scene")
    camera = start_node("vamat_sensors", "camera")
    received = {topic: ros_client.subscribe(msg_type, topic) for topic, msg_type in TOPICS.items()}
    pose = conversions.matrix_to_pose(look_at(np.array([0.25, -0.2, 0.15])))

    early = ros_client.call(CaptureView, "camera/capture", capture_request(pose), timeout_s=90)
    assert not early.success and "no object loaded" in early.message, camera.log()

    loaded = ros_client.call(LoadObject, "scene/load_object", LoadObject.Request(object_id=OBJECT_ID))
    assert loaded.success, scene.log()
    response = capture_once_announced(ros_client, capture_request(pose, seed=3))
    assert response.success, response.message + camera.log()

    color, depth = conversions.msg_to_image(response.color), conversions.msg_to_image(response.depth)
    assert response.color.encoding == "rgb8" and response.depth.encoding == "32FC1"
    assert response.color.header.frame_id == "camera_color_optical_frame"
    assert response.depth.header.frame_id == "camera_depth_optical_frame"
    assert color.shape == (256, 256, 3) and depth.shape == (256, 256)
    info = response.camera_info
    assert (info.width, info.height, info.header.frame_id) == (256, 256, "camera_color_optical_frame")
    assert info.k[2] == pytest.approx(127.5) and info.k[5] == pytest.approx(127.5)
    assert response.pose.header.frame_id == "object"
    np.testing.assert_allclose(conversions.pose_to_matrix(response.pose.pose),
                               conversions.pose_to_matrix(pose), atol=1e-9)
    visible = np.isfinite(depth)
    assert 0.03 < visible.mean() < 0.9  # the object is in view, framed, not filling it
    assert np.all((depth[visible] > 0.15) & (depth[visible] < 0.45))
    assert np.all(depth[~visible] == math.inf) and (color[visible] < 250).any(axis=-1).mean() > 0.9

    for bad_pose, reason in [
        (Pose(position=Point(x=math.nan), orientation=Quaternion(w=1.0)), "NaN"),
        (conversions.matrix_to_pose(look_at(np.array([0.01, 0.0, 0.0]))), "inside"),
        (conversions.matrix_to_pose(look_at(np.array([0.3, 0.0, 0.0]), target=(0.0, 0.5, 0.0))),
         "not looking at the object"),
    ]:
        refused = ros_client.call(CaptureView, "camera/capture", capture_request(bad_pose))
        assert not refused.success and reason in refused.message
    ros_client.wait_for(lambda: all(received.values()), timeout_s=10, what="the camera topics")
    assert received["camera/color/image_raw"][-1].header.frame_id == "camera_color_optical_frame"
    assert camera.alive() and scene.alive(), camera.log()
