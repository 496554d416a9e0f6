"""What a node reads of the scene's ``ObjectInfo`` announcement, and whether a request is about it.

Every node that follows ``scene/object`` (simulators, drivers, the attention node) reads the
serialized message itself: rclpy turns an ObjectInfo's mesh into thousands of Python objects,
which costs milliseconds right when an episode starts.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
import trimesh

from vamat_common.conversions import ConversionError
from vamat_common.text import shown

#: CDR encapsulation identifiers (the first two bytes of serialized data) -> struct byte order.
CDR_BYTE_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}


@dataclass(frozen=True)
class Announcement:
    """What a simulator needs of an ObjectInfo: it loads the same object set, mesh included."""

    object_id: str
    name: str
    bounding_radius_m: float


class _CdrReader:
    """Reads plain CDR (XCDR1) fields in order from a serialized message; alignment is from the body."""

    def __init__(self, data: bytes) -> None:
        self.order = CDR_BYTE_ORDER.get(bytes(data[:2]))
        self.body = memoryview(data)[4:]
        if self.order is None or len(self.body) < 8 or len(self.body) % 8:
            raise ConversionError(f"not a CDR-serialized ObjectInfo ({len(data)} bytes)")
        self.offset = 0

    def skip(self, size: int, align: int) -> int:
        """Return the offset of the next ``size`` bytes aligned to ``align``, and skip them."""
        start = self.offset + -self.offset % align
        if start + size > len(self.body):
            raise ConversionError("ObjectInfo ends inside its fields")
        self.offset = start + size
        return start

    def uint32(self) -> int:
        return struct.unpack_from(self.order + "I", self.body, self.skip(4, 4))[0]

    def string(self) -> str:
        length = self.uint32()  # with the terminating NUL
        if not 1 <= length <= len(self.body) - self.offset:
            raise ConversionError(f"ObjectInfo has a string of impossible length {length}")
        start = self.skip(length, 1)
        return bytes(self.body[start : start + length - 1]).decode()

    def array(self, dtype: str, shape: tuple[int, int]) -> np.ndarray:
        """A sequence of ``shape[0]`` elements of ``shape[1]`` ``dtype`` numbers, copied out."""
        item = np.dtype(dtype).newbyteorder(self.order)
        if shape[0] == 0:
            return np.empty(shape, dtype=item.newbyteorder("="))
        count = shape[0] * shape[1]
        values = np.frombuffer(self.body, item, count, self.skip(count * item.itemsize, item.itemsize))
        return values.reshape(shape).astype(item.newbyteorder("="))

    def float64(self) -> float:
        return struct.unpack_from(self.order + "d", self.body, self.skip(8, 8))[0]

    def last_float64(self) -> float:
        """The message's final float64, which is 8-aligned at the end of the body."""
        return struct.unpack_from(self.order + "d", self.body, len(self.body) - 8)[0]


def read_announcement(data: bytes) -> Announcement:
    """Read object_id, name and bounding_radius_m from a serialized (CDR) ObjectInfo.

    rclpy turns the mesh of an ObjectInfo into thousands of Python objects (5 to 9 ms per
    announcement), in every simulator, right when an episode starts; a simulator takes the
    message raw instead. The fields it reads are the leading strings (after the header's stamp
    and frame_id) and the final float64, so the mesh between them is skipped, whatever its size.
    """
    reader = _CdrReader(data)
    reader.skip(8, 4)  # header.stamp: int32 sec, uint32 nanosec
    _, object_id, name = (reader.string() for _ in range(3))  # header.frame_id first
    return Announcement(object_id=object_id, name=name, bounding_radius_m=reader.last_float64())


def read_object_mesh(data: bytes) -> tuple[Announcement, trimesh.Trimesh]:
    """Read a serialized (CDR) ObjectInfo's announcement and mesh, as numpy arrays straight from the bytes.

    For a node that needs the mesh (the attention node): the same mesh as ``msg_to_mesh`` of
    rclpy's message, without the 5 to 9 ms of Python objects per announcement.
    """
    reader = _CdrReader(data)
    reader.skip(8, 4)
    _, object_id, name, _ = (reader.string() for _ in range(4))  # frame_id, object_id, name, category
    faces = reader.array("u4", (reader.uint32(), 3)).astype(np.int64)  # MeshTriangle: uint32[3]
    vertices = reader.array("f8", (reader.uint32(), 3))  # geometry_msgs/Point: x, y, z
    radius = reader.float64()
    if reader.offset != len(reader.body):
        raise ConversionError("ObjectInfo has bytes after its bounding radius")
    if faces.size and faces.max() >= len(vertices):
        raise ConversionError("mesh triangles index vertices that do not exist")
    announcement = Announcement(object_id=object_id, name=name, bounding_radius_m=radius)
    return announcement, trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def wrong_object(requested_id: str, current_id: str | None) -> str | None:
    """Say why a request about ``requested_id`` cannot be served while ``current_id`` is loaded.

    Requests name the object they are about, because ``scene/load_object`` answers before every
    node has received the new ``scene/object``; a node asked too early refuses and the caller
    retries, instead of sensing the previous object. An empty ``requested_id`` asks for no check.
    """
    if not requested_id or requested_id == current_id:
        return None
    return f"object {shown(requested_id)} is not loaded here yet (current: {current_id or 'none'})"
