"""What a simulator reads of a serialized ObjectInfo, against rclpy's own serialization."""

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from vamat_sensors.conversions import ConversionError
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.scene_conversions import object_info_msg, read_announcement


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
