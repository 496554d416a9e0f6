"""Classifier node: one material vote (probabilities and embedding) per sample of its modality.

One class serves vision, touch and audio; the console scripts ``vision_classifier``,
``touch_classifier`` and ``audio_classifier`` fix the modality and the node name. Without a
usable checkpoint the node refuses to start and says how to train one. A respawned classifier
classifies the samples of the running episode that were sent before it started (``OpenEpisode``).
"""

from __future__ import annotations

import sys
import traceback
from dataclasses import dataclass

from rclpy.node import Node

from vamat_classify import conversions
from vamat_classify.checkpoint import HOW_TO_TRAIN, CheckpointError, load_checkpoint
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.latched_inputs import OpenEpisode, StartTime
from vamat_common.conversions import sample_array
from vamat_common.nodes import declare_parameters, spin_node
from vamat_common.parameters import config_from_parameters, described, parameter_table
from vamat_common.qos import CELL_STREAM_INPUT, VOTES
from vamat_common.vocabulary import MODALITIES
from vamat_msgs.msg import EpisodeEvent, MaterialVote, Sample


class ClassifierStartError(RuntimeError):
    """The node cannot classify (no checkpoint, wrong modality, unreadable file)."""


@dataclass(frozen=True)
class ClassifierConfig:
    modality: str  # the node's entry point decides it, not a parameter
    checkpoint: str = described("", "path of a vamat classifier checkpoint.pt written by scripts/train.py")
    device: str = described("cpu", "torch device to classify on, e.g. cpu or cuda")

    def __post_init__(self) -> None:
        if self.modality not in MODALITIES:
            raise ClassifierStartError(f"unknown modality {self.modality!r}; known: {list(MODALITIES)}")
        if not self.checkpoint:
            raise ClassifierStartError(f"no checkpoint configured for the {self.modality} classifier; "
                                       f"{HOW_TO_TRAIN} as -p checkpoint:=<path>")


class ClassifierNode(Node):
    def __init__(self, modality: str) -> None:
        super().__init__(f"{modality}_classifier")
        self.started = StartTime()
        values = declare_parameters(self, parameter_table(ClassifierConfig))  # read-only: loaded at start
        self.config: ClassifierConfig = config_from_parameters(ClassifierConfig, values, modality=modality)
        try:
            payload = load_checkpoint(self.config.checkpoint, kind="classifier")
        except CheckpointError as error:
            raise ClassifierStartError(str(error)) from error
        if payload["modality"] != modality:
            raise ClassifierStartError(f"{self.config.checkpoint} classifies {payload['modality']}, "
                                       f"not {modality}; {HOW_TO_TRAIN}")
        self.classifier = MaterialClassifier.from_checkpoint(payload, self.config.device)
        self.publisher = self.create_publisher(MaterialVote, f"classify/{modality}/votes", VOTES)
        self.open_episode = OpenEpisode()
        self.create_subscription(EpisodeEvent, "cell/episode", self.on_episode, CELL_STREAM_INPUT)
        self.subscription = self.create_subscription(Sample, f"cell/samples/{modality}", self.on_sample,
                                                     CELL_STREAM_INPUT)
        self.get_logger().info(f"classifying {modality} samples with {self.classifier.model_id} "
                               f"({self.config.checkpoint})")

    def on_episode(self, event: EpisodeEvent, info: dict) -> None:
        if event.event == EpisodeEvent.START:
            for sample in self.open_episode.started(event.episode_id, live=not self.started.predates(info)):
                self.classify(sample)

    def on_sample(self, sample: Sample, info: dict) -> None:
        if self.started.predates(info) and not self.open_episode.admit(sample.episode_id, sample):
            self.get_logger().debug(f"not classifying {sample.episode_id}/{sample.index}: sent before "
                                    "we started, and not of the running episode")
            return
        self.classify(sample)

    def classify(self, sample: Sample) -> None:
        """Classify one sample and publish its vote; a bad sample is logged, never fatal."""
        if sample.modality != self.config.modality:
            self.get_logger().warning(
                f"ignoring a {sample.modality} sample on the {self.config.modality} topic")
            return
        try:
            array, rate = sample_array(sample)
            prediction = self.classifier.classify(array, rate)
        except Exception:  # noqa: BLE001 - one bad sample must not stop the node
            self.get_logger().error(f"cannot classify sample {sample.episode_id}/{sample.index}:\n"
                                    f"{traceback.format_exc()}")
            return
        stamp = self.get_clock().now().to_msg()
        self.publisher.publish(conversions.prediction_to_msg(
            prediction, sample, self.classifier.labels, self.classifier.model_id, stamp))


def main(args: list[str] | None = None, modality: str = "vision") -> int:
    return spin_node(lambda: ClassifierNode(modality), args, refusals={ClassifierStartError: 1},
                     logger_name=f"{modality}_classifier")


def main_vision(args: list[str] | None = None) -> int:
    return main(args, "vision")


def main_touch(args: list[str] | None = None) -> int:
    return main(args, "touch")


def main_audio(args: list[str] | None = None) -> int:
    return main(args, "audio")


if __name__ == "__main__":
    sys.exit(main())
