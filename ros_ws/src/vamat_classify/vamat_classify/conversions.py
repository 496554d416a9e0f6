"""Map vamat_classify's core types to and from messages: samples in, votes and decisions out.

The readers only use message fields, so they take rclpy messages and rosbags-deserialised ones alike.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time

from vamat_classify.core.classifier import Prediction
from vamat_classify.core.episode import Decision, Posterior, Vote
from vamat_msgs.msg import MaterialDecision, MaterialPosterior, MaterialVote, Sample


def prediction_to_msg(prediction: Prediction, sample: Sample, labels: tuple[str, ...], model_id: str,
                      stamp: Time) -> MaterialVote:
    msg = MaterialVote()
    msg.header.stamp = stamp
    msg.header.frame_id = sample.header.frame_id
    msg.episode_id = sample.episode_id
    msg.sample_index = sample.index
    msg.modality = sample.modality
    msg.model_id = model_id
    msg.labels = list(labels)
    msg.probabilities = prediction.probabilities.astype(np.float32)
    msg.predicted = labels[prediction.predicted]
    msg.embedding = prediction.embedding.astype(np.float32)
    return msg


def msg_to_vote(msg: MaterialVote) -> Vote:
    return Vote(msg.modality, int(msg.sample_index), tuple(msg.labels),
                np.asarray(msg.probabilities, np.float64), np.asarray(msg.embedding, np.float32))


def decision_to_msg(decision: Decision, stamp: Time) -> MaterialDecision:
    msg = MaterialDecision()
    msg.header.stamp = stamp
    msg.episode_id = decision.episode_id
    msg.predicted = decision.predicted
    msg.labels = list(decision.labels)
    msg.probabilities = decision.probabilities.astype(np.float32)
    msg.modalities = list(decision.modalities)
    msg.modality_predictions = list(decision.modality_predictions)
    msg.samples_used = [int(n) for n in decision.samples_used]
    msg.method = decision.method
    msg.stop_reason = decision.stop_reason
    msg.cost_s = float(decision.cost_s)
    return msg


def posterior_to_msg(posterior: Posterior, stamp: Time, message: str = "") -> MaterialPosterior:
    msg = MaterialPosterior(episode_id=posterior.episode_id, method="calibrated_product", message=message)
    msg.header.stamp = stamp
    msg.n_vision, msg.n_touch, msg.n_audio = (posterior.counts[m] for m in ("vision", "touch", "audio"))
    msg.labels = list(posterior.labels)
    msg.probabilities = posterior.probabilities.astype(np.float32)
    msg.modalities = list(posterior.gains)
    msg.expected_gain_bits = np.asarray(list(posterior.gains.values()), np.float32)
    return msg
