"""Plans to messages and camera responses to captures, without a ROS graph."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

from vamat_attention import conversions
from vamat_attention.core.overlay import saliency_overlay
from vamat_attention.core.planner import Plan
from vamat_attention.core.projection import SurfacePoints
from vamat_common import conversions as sensor_conversions
from vamat_common.geometry import look_at
from vamat_msgs.srv import CaptureView


def make_plan() -> Plan:
    rng = np.random.default_rng(10)
    points = SurfacePoints(rng.random((5, 3)), np.tile([0.0, 0.0, 1.0], (5, 1)), np.linspace(1, 0.2, 5))
    poses = np.stack([look_at(np.array([0.3, 0.0, 0.1])), look_at(np.array([0.0, -0.3, -0.1]))])
    return Plan("attention", points, poses, np.array([5.0, 4.0]), {"intensity": 1.0}, [], {})


def test_plan_messages_carry_points_poses_and_scores() -> None:
    plan, header = make_plan(), Header(frame_id="object")
    points = conversions.interest_points_msg(plan, header, "ep7")
    views = conversions.viewpoints_msg(plan, header, "ep7")
    assert points.episode_id == views.episode_id == "ep7" and points.strategy == "attention"
    sent = [sensor_conversions.point_to_array(p) for p in points.points]
    np.testing.assert_allclose(sent, plan.interest.points)
    np.testing.assert_allclose(np.asarray(points.saliency), plan.interest.saliency, rtol=1e-6)
    for msg, pose in zip(views.poses, plan.viewpoint_poses, strict=True):
        np.testing.assert_allclose(sensor_conversions.pose_to_matrix(msg), pose, atol=1e-9)
    assert list(views.scores) == [5.0, 4.0]


def test_markers_show_points_and_viewpoint_arrows() -> None:
    markers = conversions.plan_markers(make_plan(), Header(frame_id="object"), 0.005, 0.05).markers
    assert markers[0].action == Marker.DELETEALL
    assert markers[1].type == Marker.SPHERE_LIST and len(markers[1].points) == len(markers[1].colors) == 5
    assert markers[1].colors[0].r > markers[1].colors[-1].r  # most salient is reddest
    arrows = [m for m in markers if m.ns == "viewpoints"]
    assert len(arrows) == 2 and all(m.type == Marker.ARROW for m in arrows) and arrows[0].points[0].x == 0.3


def test_capture_response_round_trip() -> None:
    rng = np.random.default_rng(11)
    rgb = rng.integers(0, 256, size=(6, 8, 3), dtype=np.uint8)
    depth = np.where(rng.random((6, 8)) > 0.5, 0.3, np.inf).astype(np.float32)
    pose = look_at(np.array([0.2, 0.1, 0.1]))
    k = np.array([[50.0, 0, 3.5], [0, 50.0, 2.5], [0, 0, 1]])
    response = CaptureView.Response(success=True, color=sensor_conversions.image_to_msg(rgb, "rgb8"),
                                    depth=sensor_conversions.image_to_msg(depth, "32FC1"),
                                    camera_info=CameraInfo(k=k.ravel().tolist()),
                                    pose=PoseStamped(pose=sensor_conversions.matrix_to_pose(pose)))
    capture = conversions.capture_from_response(response)
    assert capture.rgb.tobytes() == rgb.tobytes() and capture.depth_m.tobytes() == depth.tobytes()
    np.testing.assert_allclose(capture.camera_matrix, k)
    np.testing.assert_allclose(capture.pose, pose, atol=1e-9)


def test_overlay_is_an_rgb_image_of_the_view_size() -> None:
    overlay = saliency_overlay(np.zeros((32, 40, 3), np.uint8), np.random.default_rng(12).random((32, 40)),
                               np.array([[10, 10], [20, 30]]))
    assert overlay.shape == (32, 40, 3) and overlay.dtype == np.uint8 and overlay.any()
