"""What a simulator (and the attention node) reads of a serialized ObjectInfo, against rclpy's own."""

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from vamat_common.announcements import read_announcement, read_object_mesh
from vamat_common.conversions import ConversionError, msg_to_mesh
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.scene_conversions import object_info_msg


@pytest.fixture(scope="module")
def objects() -> dict:
    return load_object_set("pybullet_examples")


@pytest.mark.parametrize("frame_id", ["", "o", "object", "an_object_frame"])  # every padding of a string
def test_announcement_reads_what_the_scene_published(objects: dict, frame_id: str) -> None:
    for scene_object in objects.values():
        msg = object_info_msg(scene_object, Header(frame_id=frame_id))
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1_797_000_000, 123
        announcement = read_announcement(serialize_message(msg))
        assert announcement.object_id == scene_object.object_id
        assert announcement.name == scene_object.name
        assert announcement.bounding_radius_m == scene_object.bounding_radius_m


def test_announcement_of_an_empty_mesh() -> None:
    from vamat_msgs.msg import ObjectInfo

    data = serialize_message(ObjectInfo(object_id="x", name="ü", bounding_radius_m=0.25))
    assert read_announcement(data) == read_announcement(bytes(data))
    assert (read_announcement(data).name, read_announcement(data).bounding_radius_m) == ("ü", 0.25)


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"\x07\x07\x00\x00" + bytes(40),
                                  b"\x00\x01\x00\x00" + bytes(8) + b"\xff\xff\xff\x7f" + bytes(12)])
def test_unreadable_announcement_is_refused(data: bytes) -> None:
    with pytest.raises(ConversionError):
        read_announcement(data)


def test_truncated_announcement_is_refused(objects: dict) -> None:
    data = serialize_message(object_info_msg(next(iter(objects.values())), Header(frame_id="object")))
    with pytest.raises(ConversionError):
        read_announcement(data[:-3])


@pytest.mark.parametrize("frame_id", ["", "o", "object", "an_object_frame"])
def test_mesh_read_from_the_bytes_is_rclpys_mesh(objects: dict, frame_id: str) -> None:
    for scene_object in objects.values():
        msg = object_info_msg(scene_object, Header(frame_id=frame_id))
        msg.category = "c" * len(frame_id)  # the fourth string, before the mesh: every padding too
        announcement, mesh = read_object_mesh(serialize_message(msg))
        assert announcement == read_announcement(serialize_message(msg))
        expected = msg_to_mesh(msg.mesh)
        np.testing.assert_array_equal(mesh.vertices, expected.vertices)
        np.testing.assert_array_equal(mesh.faces, expected.faces)
        assert mesh.vertices.flags.writeable and mesh.faces.dtype == np.int64


def test_mesh_of_an_empty_announcement_is_empty() -> None:
    from vamat_msgs.msg import ObjectInfo

    announcement, mesh = read_object_mesh(serialize_message(ObjectInfo(object_id="x", bounding_radius_m=0.5)))
    assert (announcement.object_id, announcement.bounding_radius_m) == ("x", 0.5)
    assert mesh.vertices.shape == (0, 3) and mesh.faces.shape == (0, 3)


def test_mesh_with_a_bad_triangle_or_cut_short_is_refused(objects: dict) -> None:
    msg = object_info_msg(next(iter(objects.values())), Header(frame_id="object"))
    data = serialize_message(msg)
    with pytest.raises(ConversionError, match="ends inside"):
        read_object_mesh(data[:4 + len(data) // 16 * 8])  # half the body, still 8-byte whole
    msg.mesh.triangles[0].vertex_indices[0] = len(msg.mesh.vertices)
    with pytest.raises(ConversionError, match="vertices that do not exist"):
        read_object_mesh(serialize_message(msg))
