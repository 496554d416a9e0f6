"""Build the cell's messages (episode events, samples) from core episode values."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Vector3
from sensor_msgs.msg import Image

from vamat_cell.core.episodes import EpisodeSpec
from vamat_msgs.msg import AudioClip, EpisodeEvent, Sample

OBJECT_FRAME = "object"


def episode_event(spec: EpisodeSpec, event: int, counts: dict[str, int], message: str,
                  stamp: Time) -> EpisodeEvent:
    msg = EpisodeEvent(episode_id=spec.episode_id, object_id=spec.object_id, strategy=spec.strategy,
                       event=event, message=message)
    msg.header.stamp = stamp
    msg.n_vision = counts.get(Sample.MODALITY_VISION, 0)
    msg.n_touch = counts.get(Sample.MODALITY_TOUCH, 0)
    msg.n_audio = counts.get(Sample.MODALITY_AUDIO, 0)
    return msg


def vision_sample(spec: EpisodeSpec, index: int, pose: Pose, image: Image, stamp: Time) -> Sample:
    msg = _sample(spec, index, Sample.MODALITY_VISION, stamp)
    msg.pose = pose
    msg.image = image
    return msg


def probe_sample(spec: EpisodeSpec, index: int, modality: str, point: Point, direction: Vector3,
                 force_n: float, stamp: Time, image: Image | None = None,
                 audio: AudioClip | None = None) -> Sample:
    msg = _sample(spec, index, modality, stamp)
    msg.point, msg.direction, msg.force_n = point, direction, float(force_n)
    if image is not None:
        msg.image = image
    if audio is not None:
        msg.audio = audio
    return msg


def inward(normal: Vector3) -> Vector3:
    """Return the approach direction into the surface at an outward normal."""
    return Vector3(x=-normal.x, y=-normal.y, z=-normal.z)


def _sample(spec: EpisodeSpec, index: int, modality: str, stamp: Time) -> Sample:
    msg = Sample(episode_id=spec.episode_id, index=index, modality=modality, strategy=spec.strategy)
    msg.header.stamp = stamp
    msg.header.frame_id = OBJECT_FRAME
    return msg
