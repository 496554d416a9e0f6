"""Build the cell's messages (episode events, samples, adaptive steps) from core episode values."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Vector3
from sensor_msgs.msg import Image

from vamat_cell.core.adaptive_episode import PosteriorView, Step
from vamat_cell.core.episodes import EpisodeSpec
from vamat_classify.core.adaptive import AdaptiveConfig, Probe
from vamat_common.vocabulary import MODALITIES
from vamat_msgs.msg import AdaptiveStep, AudioClip, EpisodeEvent, MaterialPosterior, Sample

OBJECT_FRAME = "object"


def episode_event(spec: EpisodeSpec, event: int, counts: dict[str, int], message: str,
                  stamp: Time, stop_reason: str = "", cost_s: float = 0.0) -> EpisodeEvent:
    msg = EpisodeEvent(episode_id=spec.episode_id, object_id=spec.object_id, strategy=spec.strategy,
                       event=event, message=message, stop_reason=stop_reason, cost_s=float(cost_s))
    msg.header.stamp = stamp
    msg.n_vision = counts.get(Sample.MODALITY_VISION, 0)
    msg.n_touch = counts.get(Sample.MODALITY_TOUCH, 0)
    msg.n_audio = counts.get(Sample.MODALITY_AUDIO, 0)
    return msg


def posterior_view(msg: MaterialPosterior) -> PosteriorView:
    return PosteriorView(tuple(msg.labels), np.asarray(msg.probabilities, np.float64),
                         dict(zip(msg.modalities, (float(g) for g in msg.expected_gain_bits), strict=True)))


def adaptive_step(spec: EpisodeSpec, step: Step, config: AdaptiveConfig, stamp: Time) -> AdaptiveStep:
    """Record one decision: its inputs (counts, posterior, gains, costs, what is left) and its action."""
    msg = AdaptiveStep(episode_id=spec.episode_id, step=step.step, threshold=float(config.threshold),
                       max_probes=config.max_probes, max_cost_s=float(config.max_cost_s),
                       spent_cost_s=float(step.spent_cost_s))
    msg.header.stamp = stamp
    msg.n_vision, msg.n_touch, msg.n_audio = (step.counts[m] for m in MODALITIES)
    msg.labels = list(step.posterior.labels)
    msg.probabilities = step.posterior.probabilities.astype(np.float32)
    msg.modalities = list(MODALITIES)
    msg.expected_gain_bits = np.array([step.posterior.gains.get(m, 0.0) for m in MODALITIES], np.float32)
    msg.cost_s = [float(config.costs_s[m]) for m in MODALITIES]
    msg.candidates_left = [int(step.candidates_left[m]) for m in MODALITIES]
    if isinstance(step.action, Probe):
        msg.action, msg.modality, msg.candidate = "probe", step.action.modality, step.action.rank
    else:
        msg.action, msg.stop_reason = "stop", step.action.reason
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
