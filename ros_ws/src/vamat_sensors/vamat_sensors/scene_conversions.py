"""The scene's messages: ObjectInfo (no material) and MaterialLabel from a SceneObject, and what a
simulator reads of an ObjectInfo announcement without converting its mesh."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from shape_msgs.msg import Mesh
from std_msgs.msg import Header

from vamat_msgs.msg import MaterialLabel, ObjectInfo
from vamat_sensors import conversions
from vamat_sensors.conversions import ConversionError
from vamat_sensors.core.scene_object import SceneObject

#: CDR encapsulation identifiers (the first two bytes of serialized data) -> struct byte order.
CDR_BYTE_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}


def object_info_msg(scene_object: SceneObject, header: Header, mesh: Mesh | None = None) -> ObjectInfo:
    """Describe an object as every node may see it: identity and mesh, never its material.

    ``mesh``: the object's mesh message when the caller keeps one (it depends only on the object).
    """
    return ObjectInfo(header=header, object_id=scene_object.object_id, name=scene_object.name,
                      category=scene_object.category,
                      mesh=mesh if mesh is not None else conversions.mesh_to_msg(scene_object.mesh),
                      bounding_radius_m=scene_object.bounding_radius_m)


def material_label_msg(scene_object: SceneObject, header: Header) -> MaterialLabel:
    """Return the ground-truth label of an object (only for scene/ground_truth)."""
    return MaterialLabel(header=header, object_id=scene_object.object_id, material=scene_object.material)


@dataclass(frozen=True)
class Announcement:
    """What a simulator needs of an ObjectInfo: it loads the same object set, mesh included."""

    object_id: str
    name: str
    bounding_radius_m: float


def read_announcement(data: bytes) -> Announcement:
    """Read object_id, name and bounding_radius_m from a serialized (CDR) ObjectInfo.

    rclpy turns the mesh of an ObjectInfo into thousands of Python objects (5 to 9 ms per
    announcement), in every simulator, right when an episode starts; a simulator takes the
    message raw instead. The fields it reads are the leading strings (after the header's stamp
    and frame_id) and the final float64, so the mesh between them is skipped, whatever its size.
    """
    order = CDR_BYTE_ORDER.get(bytes(data[:2]))
    body = memoryview(data)[4:]
    if order is None or len(body) < 8 or len(body) % 8:
        raise ConversionError(f"not a CDR-serialized ObjectInfo ({len(data)} bytes)")
    offset, strings = 8, []  # stamp: int32 sec, uint32 nanosec
    for _ in range(3):  # header.frame_id, object_id, name: uint32 length (with the NUL), bytes
        offset += -offset % 4
        if offset + 4 > len(body):
            raise ConversionError("ObjectInfo ends inside its leading strings")
        (length,) = struct.unpack_from(order + "I", body, offset)
        if not 1 <= length <= len(body) - offset - 4:
            raise ConversionError(f"ObjectInfo has a string of impossible length {length}")
        strings.append(bytes(body[offset + 4:offset + 3 + length]).decode())
        offset += 4 + length
    (radius,) = struct.unpack_from(order + "d", body, len(body) - 8)  # float64, last and 8-aligned
    return Announcement(object_id=strings[1], name=strings[2], bounding_radius_m=radius)
