"""Pinhole intrinsics, the OpenGL matrices built from them, look-at poses and pose validation."""

import math

import numpy as np
import pytest

from vamat_common.geometry import look_at
from vamat_sensors.core.camera_model import (
    CameraPoseError,
    PinholeIntrinsics,
    depth_buffer_to_metric,
    opengl_projection_matrix,
    opengl_view_matrix,
    pose_from_position_quaternion,
    validate_camera_pose,
)

NEAR_M, FAR_M = 0.01, 10.0


def test_intrinsics_from_vertical_fov_are_centred_with_square_pixels() -> None:
    intrinsics = PinholeIntrinsics.from_vertical_fov(256, 192, 45.0)
    assert intrinsics.fx == intrinsics.fy == pytest.approx(96.0 / math.tan(math.radians(22.5)))
    assert (intrinsics.cx, intrinsics.cy) == (127.5, 95.5)
    top_edge_row = -0.5  # pixel rows span [-0.5, H - 0.5]
    assert math.degrees(math.atan((intrinsics.cy - top_edge_row) / intrinsics.fy)) == pytest.approx(22.5)
    ray = intrinsics.pixel_rays()[95, 127]  # the pixel up-left of the principal point
    np.testing.assert_allclose(ray, [-0.5 / intrinsics.fx, -0.5 / intrinsics.fy, 1.0])


@pytest.mark.parametrize("bad", [dict(width=0), dict(fx=-1.0)])
def test_invalid_intrinsics_are_refused(bad: dict) -> None:
    values = dict(width=64, height=64, fx=50.0, fy=50.0, cx=31.5, cy=31.5) | bad
    with pytest.raises(ValueError):
        PinholeIntrinsics(**values)


@pytest.mark.parametrize("intrinsics", [
    PinholeIntrinsics.from_vertical_fov(256, 256, 45.0),
    PinholeIntrinsics(320, 240, 300.0, 310.0, 150.2, 130.7),
])
@pytest.mark.parametrize("offset", [(0.5, 0.5), (0.0, 1.0)])
def test_opengl_matrices_image_points_where_the_intrinsics_do(intrinsics: PinholeIntrinsics,
                                                             offset: tuple[float, float]) -> None:
    rng = np.random.default_rng(1)
    pose = look_at(np.array([0.4, -0.3, 0.2]))
    pixels = rng.uniform([0, 0], [intrinsics.width, intrinsics.height], size=(50, 2))
    depth = rng.uniform(0.2, 2.0, size=50)
    rays = np.column_stack([(pixels - [intrinsics.cx, intrinsics.cy]) / [intrinsics.fx, intrinsics.fy],
                            np.ones(50)])
    points_world = (pose[:3, :3] @ (rays * depth[:, None]).T).T + pose[:3, 3]
    clip = opengl_projection_matrix(intrinsics, NEAR_M, FAR_M, offset) @ opengl_view_matrix(pose) @ \
        np.column_stack([points_world, np.ones(50)]).T
    ndc = clip[:3] / clip[3]
    column = (ndc[0] + 1.0) / 2.0 * intrinsics.width - offset[0]
    row = (1.0 - ndc[1]) / 2.0 * intrinsics.height - offset[1]
    np.testing.assert_allclose(np.column_stack([column, row]), pixels, atol=1e-6)
    window_depth = (ndc[2] + 1.0) / 2.0
    np.testing.assert_allclose(depth_buffer_to_metric(window_depth, NEAR_M, FAR_M), depth, rtol=1e-9)
    np.testing.assert_allclose(intrinsics.project(rays * depth[:, None]), pixels, atol=1e-9)


@pytest.mark.parametrize("eye", [[0.3, 0.2, 0.1], [0.0, 0.0, 0.5], [0.0, 0.0, -0.5], [-0.2, 0.0, 0.0]])
def test_look_at_points_the_optical_axis_at_the_target(eye: list[float]) -> None:
    pose = look_at(np.array(eye), target=(0.01, 0.0, 0.02))
    rotation = pose[:3, :3]
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    forward = np.array([0.01, 0.0, 0.02]) - np.array(eye)
    np.testing.assert_allclose(rotation[:, 2], forward / np.linalg.norm(forward), atol=1e-12)
    if abs(rotation[2, 2]) < 0.99:  # image down (optical y) points down the world when it can
        assert rotation[2, 1] < 0.0
    validate_camera_pose(pose, 0.05)


@pytest.mark.parametrize(("pose", "reason"), [
    (look_at(np.array([0.02, 0.0, 0.0])), "inside the object's bounding sphere"),
    (look_at(np.array([0.3, 0.0, 0.0]), target=(0.6, 0.0, 0.0)), "not looking at the object"),
    (look_at(np.array([0.3, 0.0, 0.0]), target=(0.0, 0.3, 0.0)), "not looking at the object"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "not a rotation"),
    (np.full((4, 4), np.nan), "NaN"),
])
def test_invalid_poses_are_refused_with_a_reason(pose: np.ndarray, reason: str) -> None:
    with pytest.raises(CameraPoseError, match=reason):
        validate_camera_pose(pose, bounding_radius_m=0.05)


@pytest.mark.parametrize("distance_m", [9.96, 100.0, 1e9])
def test_a_camera_beyond_the_far_plane_is_refused(distance_m: float) -> None:
    with pytest.raises(CameraPoseError, match="beyond the far clipping plane at 10 m"):
        validate_camera_pose(look_at(np.array([distance_m, 0.0, 0.0])), bounding_radius_m=0.05, far_m=10.0)
    validate_camera_pose(look_at(np.array([9.9, 0.0, 0.0])), bounding_radius_m=0.05, far_m=10.0)


def test_pose_from_position_quaternion_refuses_bad_values() -> None:
    pose = pose_from_position_quaternion(np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]))
    np.testing.assert_allclose(pose, np.eye(4) + np.pad(np.array([[0.1], [0.2], [0.3]]), ((0, 1), (3, 0))))
    with pytest.raises(CameraPoseError, match="NaN"):
        pose_from_position_quaternion(np.array([np.nan, 0, 0]), np.array([0, 0, 0, 1.0]))
    with pytest.raises(CameraPoseError, match="unit quaternion"):
        pose_from_position_quaternion(np.zeros(3), np.array([0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(CameraPoseError, match="unit quaternion"):
        pose_from_position_quaternion(np.zeros(3), np.array([0.0, 0.0, 0.5, 1.0]))
