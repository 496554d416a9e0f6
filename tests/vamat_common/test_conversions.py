"""Round trips of vamat_common.conversions (message <-> numpy/trimesh)."""

import numpy as np
import pytest
import trimesh

from vamat_common import conversions


@pytest.mark.parametrize(("encoding", "shape", "dtype"), [
    ("rgb8", (5, 7, 3), np.uint8), ("mono8", (5, 7), np.uint8), ("32FC1", (4, 6), np.float32),
])
def test_image_round_trip(encoding: str, shape: tuple[int, ...], dtype: type) -> None:
    rng = np.random.default_rng(0)
    array = (rng.random(shape) * 200).astype(dtype)
    msg = conversions.image_to_msg(array, encoding)
    assert (msg.height, msg.width, msg.encoding) == (shape[0], shape[1], encoding)
    np.testing.assert_array_equal(conversions.msg_to_image(msg), array)


def test_image_with_wrong_channels_is_refused() -> None:
    with pytest.raises(conversions.ConversionError, match="3 channel"):
        conversions.image_to_msg(np.zeros((4, 4), np.uint8), "rgb8")


def test_image_with_inconsistent_data_is_refused() -> None:
    msg = conversions.image_to_msg(np.zeros((4, 4, 3), np.uint8), "rgb8")
    msg.height = 5
    with pytest.raises(conversions.ConversionError, match="does not match"):
        conversions.msg_to_image(msg)


def test_mesh_round_trip() -> None:
    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.05)
    back = conversions.msg_to_mesh(conversions.mesh_to_msg(mesh))
    np.testing.assert_allclose(back.vertices, mesh.vertices)
    np.testing.assert_array_equal(back.faces, mesh.faces)


def test_pose_round_trip() -> None:
    matrix = trimesh.transformations.random_rotation_matrix(np.random.default_rng(1).random(3))
    matrix[:3, 3] = [0.1, -0.2, 0.3]
    back = conversions.pose_to_matrix(conversions.matrix_to_pose(matrix))
    np.testing.assert_allclose(back, matrix, atol=1e-12)


def test_audio_round_trip_clips_to_unit_range() -> None:
    samples = np.array([0.5, -2.0, 2.0], np.float32)
    data, rate = conversions.msg_to_audio(conversions.audio_to_msg(samples, 44100))
    assert rate == 44100
    np.testing.assert_allclose(data, [0.5, -1.0, 1.0])
