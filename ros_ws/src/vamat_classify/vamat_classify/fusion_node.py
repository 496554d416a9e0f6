"""Fusion node: one MaterialDecision per ended episode, from the classifiers' votes.

It never sees ground truth: it subscribes only to the vote topics and ``cell/episode``. With a
fusion checkpoint it fuses the backbones' embeddings with the trained MLP; without one it
averages the modalities' probabilities (the decision's ``method`` says which). For an adaptive
episode it publishes ``fusion/posterior`` at its START and after every vote (the calibrated
product, with each modality's expected information gain from the checkpoint's likelihoods), and
decides by that product.

``cell/episode`` is latched (see ``latched_inputs``): an END sent before this node's side of the
match completed still arrives, and events sent before the node started are skipped.
"""

from __future__ import annotations

import sys
import traceback
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from vamat_classify import conversions
from vamat_classify.checkpoint import CheckpointError, load_checkpoint
from vamat_classify.core.adaptive import LikelihoodModel
from vamat_classify.core.episode import EpisodeFuser
from vamat_classify.core.fusion import fusion_from_payload
from vamat_classify.latched_inputs import StartTime
from vamat_common.nodes import declare_parameters, spin_node
from vamat_common.parameters import config_from_parameters, described, parameter_table
from vamat_common.qos import CELL_STREAM_INPUT, VOTES, VOTES_INPUT
from vamat_common.vocabulary import MODALITIES
from vamat_msgs.msg import EpisodeEvent, MaterialDecision, MaterialPosterior, MaterialVote


@dataclass(frozen=True)
class FusionNodeConfig:
    fusion_checkpoint: str = described("", "fusion checkpoint of scripts/train.py --fusion; empty: average")
    grace_s: float = described(20.0, "seconds to wait after an episode END for votes still on their way")
    modalities: tuple[str, ...] = described(MODALITIES, "modalities whose votes are fused")

    def __post_init__(self) -> None:
        unknown = set(self.modalities) - set(MODALITIES)
        if unknown or not self.modalities:
            raise ValueError(f"modalities must be a non-empty subset of {list(MODALITIES)}, "
                             f"got {self.modalities}")
        if self.grace_s < 0:
            raise ValueError(f"grace_s must be >= 0, got {self.grace_s}")


class FusionNode(Node):
    def __init__(self) -> None:
        super().__init__("fusion")
        self.started = StartTime()
        # grace_s may change while the node runs (on_set_parameters); the others are refused there.
        values = declare_parameters(self, parameter_table(FusionNodeConfig), read_only=False)
        self.config: FusionNodeConfig = config_from_parameters(FusionNodeConfig, values)
        mlp, mlp_modalities, labels, likelihoods, exponents = None, (), (), {}, {}
        if self.config.fusion_checkpoint:
            payload = load_checkpoint(self.config.fusion_checkpoint, kind="fusion")
            mlp, mlp_modalities = fusion_from_payload(payload), payload["modalities"]
            labels = payload["labels"]
            calibrations = payload.get("likelihoods", {})
            likelihoods = {m: LikelihoodModel.from_counts(np.asarray(c["val_confusion"]))
                           for m, c in calibrations.items() if "val_confusion" in c}
            exponents = {m: float(c["object_exponent"]) for m, c in calibrations.items()
                         if "object_exponent" in c}
        self.fuser = EpisodeFuser(labels, grace_s=self.config.grace_s, mlp=mlp, mlp_modalities=mlp_modalities,
                                  likelihoods=likelihoods, exponents=exponents)
        missing = [m for m in self.config.modalities if m not in likelihoods]
        self.posterior_note = (f"no likelihood model for {missing} in the fusion checkpoint: they gain 0 bits"
                               if missing else "")
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.publisher = self.create_publisher(MaterialDecision, "fusion/decision", VOTES)
        self.posterior_publisher = self.create_publisher(MaterialPosterior, "fusion/posterior", VOTES)
        self.vote_subscriptions = [
            self.create_subscription(MaterialVote, f"classify/{m}/votes", self.on_vote, VOTES_INPUT)
            for m in self.config.modalities]
        self.episode_subscription = self.create_subscription(
            EpisodeEvent, "cell/episode", self.on_episode, CELL_STREAM_INPUT)
        self.timer = self.create_timer(0.1, self.publish_due)
        self.get_logger().info(f"fusing {list(self.config.modalities)} by "
                               f"{'feature MLP' if mlp else 'mean probability'}")

    def on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Let grace_s change live; the checkpoint and modalities are fixed at start."""
        for parameter in parameters:
            if parameter.name != "grace_s":
                return SetParametersResult(successful=False, reason=f"{parameter.name} is read at start only")
            if float(parameter.value) < 0:
                return SetParametersResult(successful=False, reason="grace_s must be >= 0")
        for parameter in parameters:
            self.fuser.grace_s = float(parameter.value)
        return SetParametersResult(successful=True)

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_vote(self, msg: MaterialVote) -> None:
        try:
            self.fuser.add_vote(msg.episode_id, conversions.msg_to_vote(msg))
        except ValueError as error:
            self.get_logger().warning(f"ignoring a vote of {msg.episode_id}: {error}")
        self.publish_posterior(msg.episode_id)
        self.publish_due()

    def on_episode(self, msg: EpisodeEvent, info: dict) -> None:
        if self.started.predates(info):
            self.get_logger().debug(f"skipping event {msg.event} of {msg.episode_id}: sent before we started")
            return
        if msg.event == EpisodeEvent.START:
            self.fuser.start(msg.episode_id, msg.strategy)
            self.publish_posterior(msg.episode_id)
        elif msg.event == EpisodeEvent.END:
            counts = {"vision": msg.n_vision, "touch": msg.n_touch, "audio": msg.n_audio}
            self.fuser.end(msg.episode_id, {m: counts[m] for m in self.config.modalities}, self.now_s(),
                           msg.stop_reason, msg.cost_s)
            self.publish_due()
        elif msg.event == EpisodeEvent.ABORT:
            self.fuser.abort(msg.episode_id)

    def publish_posterior(self, episode_id: str) -> None:
        """Publish an adaptive episode's posterior when its counts changed (a new vote or its START)."""
        posterior = self.fuser.posterior(episode_id)
        if posterior is not None:
            self.posterior_publisher.publish(
                conversions.posterior_to_msg(posterior, self.get_clock().now().to_msg(), self.posterior_note))

    def publish_due(self) -> None:
        for episode_id in self.fuser.due(self.now_s()):
            try:
                decision = self.fuser.decide(episode_id)
            except Exception:  # noqa: BLE001 - one bad episode must not stop the node
                self.get_logger().error(f"cannot fuse {episode_id}:\n{traceback.format_exc()}")
                continue
            if decision is None:
                self.get_logger().warning(f"episode {episode_id} ended without votes")
                continue
            self.publisher.publish(conversions.decision_to_msg(decision, self.get_clock().now().to_msg()))
            self.get_logger().info(f"{episode_id}: {decision.predicted} ({decision.method})")


def main(args: list[str] | None = None) -> int:
    # A bad parameter or fusion checkpoint is a refusal to start: one line, exit code 1.
    return spin_node(FusionNode, args, refusals={CheckpointError: 1, ValueError: 1}, logger_name="fusion")


if __name__ == "__main__":
    sys.exit(main())
