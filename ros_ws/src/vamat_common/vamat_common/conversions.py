"""Convert between standard ROS messages and numpy / trimesh values.

The one place of vamat_sensors where message types meet core types. The functions that read a
message only use its fields, so they accept rclpy messages and rosbags-deserialised ones alike
(offline datasets read bags without rclpy). Other vamat packages import these too.
"""

from __future__ import annotations

import array

import numpy as np
import trimesh
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Image
from shape_msgs.msg import Mesh, MeshTriangle
from std_msgs.msg import Header

from vamat_msgs.msg import AudioClip, Sample

#: Image encodings vamat produces, with their numpy dtype and channel count.
ENCODINGS: dict[str, tuple[np.dtype, int]] = {
    "rgb8": (np.dtype(np.uint8), 3),
    "bgr8": (np.dtype(np.uint8), 3),
    "mono8": (np.dtype(np.uint8), 1),
    "32FC1": (np.dtype(np.float32), 1),
}


class ConversionError(ValueError):
    """A message cannot be converted (unknown encoding, inconsistent sizes)."""


def image_to_msg(array: np.ndarray, encoding: str, header: Header | None = None) -> Image:
    """Pack an HxW or HxWxC array into a sensor_msgs/Image of the given encoding."""
    if encoding not in ENCODINGS:
        raise ConversionError(f"unsupported encoding {encoding!r}; known: {sorted(ENCODINGS)}")
    dtype, channels = ENCODINGS[encoding]
    data = np.ascontiguousarray(array, dtype=dtype)
    if data.ndim == 2:
        data = data[:, :, None]
    if data.ndim != 3 or data.shape[2] != channels:
        raise ConversionError(f"{encoding} needs {channels} channel(s), got shape {array.shape}")
    msg = Image()
    if header is not None:
        msg.header = header
    msg.height, msg.width = int(data.shape[0]), int(data.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(data.shape[1] * channels * dtype.itemsize)
    msg.data = data.tobytes()
    return msg


def msg_to_image(msg: Image) -> np.ndarray:
    """Unpack a sensor_msgs/Image into an HxWxC (or HxW for one channel) array."""
    if msg.encoding not in ENCODINGS:
        raise ConversionError(f"unsupported encoding {msg.encoding!r}; known: {sorted(ENCODINGS)}")
    dtype, channels = ENCODINGS[msg.encoding]
    if msg.is_bigendian and dtype.itemsize > 1:
        dtype = dtype.newbyteorder(">")
    row = msg.width * channels * dtype.itemsize
    buffer = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if msg.step < row or buffer.size != msg.step * msg.height:
        raise ConversionError(
            f"image data of {buffer.size} bytes does not match {msg.height} rows of step {msg.step}"
        )
    rows = buffer.reshape(msg.height, msg.step)[:, :row]
    array = np.ascontiguousarray(rows).view(dtype).reshape(msg.height, msg.width, channels)
    return array[:, :, 0] if channels == 1 else array


def mesh_to_msg(mesh: trimesh.Trimesh) -> Mesh:
    """Convert a triangle mesh (metres) to shape_msgs/Mesh."""
    msg = Mesh()
    msg.vertices = [Point(x=x, y=y, z=z) for x, y, z in mesh.vertices.tolist()]
    # uint32 rows are taken as they are; a list would be converted to an array per triangle.
    msg.triangles = [MeshTriangle(vertex_indices=row) for row in mesh.faces.astype(np.uint32)]
    return msg


def msg_to_mesh(msg: Mesh) -> trimesh.Trimesh:
    """Convert shape_msgs/Mesh to a trimesh mesh, keeping vertex order and faces as sent."""
    vertices = np.array([[p.x, p.y, p.z] for p in msg.vertices], dtype=np.float64).reshape(-1, 3)
    faces = np.array([list(t.vertex_indices) for t in msg.triangles], dtype=np.int64).reshape(-1, 3)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ConversionError("mesh triangles index vertices that do not exist")
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def pose_to_matrix(pose: Pose) -> np.ndarray:
    """Return the 4x4 homogeneous transform of a pose (child frame in parent frame)."""
    q = pose.orientation
    quaternion = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
    if not np.all(np.isfinite(quaternion)) or np.linalg.norm(quaternion) < 1e-9:
        raise ConversionError("pose orientation is not a valid quaternion")
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat(quaternion).as_matrix()
    matrix[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return matrix


def matrix_to_pose(matrix: np.ndarray) -> Pose:
    """Return the pose of a 4x4 homogeneous transform."""
    x, y, z, w = Rotation.from_matrix(np.asarray(matrix)[:3, :3]).as_quat()
    tx, ty, tz = (float(v) for v in np.asarray(matrix)[:3, 3])
    return Pose(
        position=Point(x=tx, y=ty, z=tz),
        orientation=Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)),
    )


def point_to_array(point: Point | Vector3) -> np.ndarray:
    return np.array([point.x, point.y, point.z], dtype=np.float64)


def array_to_point(values: np.ndarray) -> Point:
    x, y, z = (float(v) for v in values)
    return Point(x=x, y=y, z=z)


def array_to_vector3(values: np.ndarray) -> Vector3:
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def audio_to_msg(samples: np.ndarray, sample_rate_hz: int, header: Header | None = None) -> AudioClip:
    """Pack a mono (N,) or interleaved (N, channels) float clip in [-1, 1] into an AudioClip."""
    data = np.asarray(samples, dtype=np.float32)
    channels = 1 if data.ndim == 1 else int(data.shape[1])
    msg = AudioClip()
    if header is not None:
        msg.header = header
    msg.sample_rate = int(sample_rate_hz)
    msg.channels = channels
    # From bytes: assigning the ndarray would build the array.array element by element (~10 ms a 2 s clip).
    msg.samples = array.array("f", np.clip(data.reshape(-1), -1.0, 1.0).tobytes())
    return msg


def msg_to_audio(msg: AudioClip) -> tuple[np.ndarray, int]:
    """Return (samples, sample_rate_hz); samples is (N,) for mono, else (N, channels)."""
    data = np.asarray(msg.samples, dtype=np.float32)
    channels = max(int(msg.channels), 1)
    if data.size % channels:
        raise ConversionError(f"{data.size} samples do not split into {channels} channels")
    return (data if channels == 1 else data.reshape(-1, channels)), int(msg.sample_rate)


def sample_array(sample: Sample) -> tuple[np.ndarray, int]:
    """Return (raw array, sample rate) of a Sample message: the image, or the mono audio clip."""
    if sample.modality == "audio":
        clip, rate = msg_to_audio(sample.audio)
        return (clip if clip.ndim == 1 else clip.mean(axis=1)).astype(np.float32), rate
    image = msg_to_image(sample.image)
    if sample.image.encoding == "bgr8":
        image = image[:, :, ::-1]
    return np.ascontiguousarray(image), 0
