"""The bag player: republish a recorded run's episodes and samples, for evaluation without simulators.

The recorded CDR bytes are published unchanged, with each topic's recorded type and QoS (reliable
and deep enough that nothing is dropped; transient local where the recording was latched).
Before the first message the player waits until every replayed topic of the cell has its
subscribers; after an episode's END it can wait for that episode's ``fusion/decision`` before
going on, so that a replay as fast as possible decides exactly what the live run decided.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.duration import Duration
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from vamat_bag.message_definitions import resolve_message_class
from vamat_bag.playback import (
    CELL_LATCHED,
    DEFAULT_TOPICS,
    Pacer,
    PlaybackError,
    PlaybackReader,
    PlaybackTopic,
    TopicSelection,
)
from vamat_bag.reader import BagReadError
from vamat_cell.core.decisions import DecisionBoard
from vamat_common.nodes import NodeJob, declare_parameters, spin_node
from vamat_common.parameters import config_from_parameters, described, parameter_table
from vamat_common.qos import VOTES_INPUT
from vamat_common.spinning import SpinningThread
from vamat_msgs.msg import EpisodeEvent, MaterialDecision

#: Exit status when the bag cannot be replayed (missing, unreadable, no wanted topic).
EXIT_BAD_BAG = 2
#: Exit status when stopped by Ctrl-C/SIGTERM before the end of the bag.
EXIT_INTERRUPTED = 130
#: How long the end of the replay waits for subscribers to acknowledge what they have not yet, s.
ACK_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class BagPlayerConfig:
    """The player's parameters, validated."""

    bag: str = described("", "the bag folder (or its .mcap file) to replay; required")
    rate: float = described(1.0, "speed: 1.0 the recorded timing, 2.0 twice as fast, 0 as fast as possible")
    topics: tuple[str, ...] = described(DEFAULT_TOPICS, "regular expressions of the recorded topics to "
                                        "replay (whole name, leading '/' optional); never ground truth")
    subscriber_timeout_s: float = described(30.0, "longest wait for the replayed topics' subscribers, s")
    min_subscribers: int = described(
        1, "matched subscribers each replayed cell or volatile topic needs to start")
    start_delay_s: float = described(1.0, "pause once they are there, s: the rest of the graph (votes to "
                                          "fusion) matches meanwhile")
    wait_for_decision: bool = described(True, "after an episode's END wait for its fusion/decision")
    decision_timeout_s: float = described(
        60.0, "longest wait for one decision, s (then go on with a warning)")
    queue_depth: int = described(1000, "keep-last depth of every publisher, messages")
    exit_when_done: bool = described(True, "exit (status 0) once every message is published")

    def __post_init__(self) -> None:
        if not self.bag:
            raise ValueError("parameter 'bag' is required: the bag folder or .mcap file to replay")
        if min(self.rate, self.subscriber_timeout_s, self.start_delay_s, self.decision_timeout_s) < 0:
            raise ValueError("rate, subscriber_timeout_s, start_delay_s and decision_timeout_s must be >= 0")
        if self.min_subscribers < 0 or self.queue_depth < 1:
            raise ValueError("min_subscribers must be >= 0 and queue_depth >= 1")
        _ = self.selection  # refuses a bad pattern

    @property
    def selection(self) -> TopicSelection:
        return TopicSelection(self.topics)


class BagPlayerNode(Node):
    """Publishes one bag's selected topics once, paced by ``rate``."""

    def __init__(self, spinning: SpinningThread) -> None:
        super().__init__("bag_player")
        self.spinning = spinning
        values = declare_parameters(self, parameter_table(BagPlayerConfig))
        self.config: BagPlayerConfig = config_from_parameters(BagPlayerConfig, values)
        self.reader = PlaybackReader(Path(self.config.bag), self.config.selection)
        self._outputs = {topic.topic: self._create_publisher(topic)
                            for topic in self.reader.playback_topics}
        self._decisions = DecisionBoard()
        self.create_subscription(MaterialDecision, "fusion/decision",
                                 lambda msg: self._decisions.post(msg.episode_id, msg), VOTES_INPUT)
        names = ", ".join(self._outputs)
        self.get_logger().info(f"replaying {names} of {self.reader.path} at rate {self.config.rate or 'max'}")

    def _create_publisher(self, topic: PlaybackTopic):
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=max(topic.depth, self.config.queue_depth),
            reliability=ReliabilityPolicy.RELIABLE if topic.reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.latched else DurabilityPolicy.VOLATILE)
        return self.create_publisher(resolve_message_class(topic.type_name), topic.topic, qos)

    def play(self) -> int:
        """Publish every message of the bag; return the number published."""
        self._wait_for_subscribers()
        time.sleep(self.config.start_delay_s)
        pacer = Pacer(self.config.rate)
        published = 0
        for message in self.reader.playback_messages():
            delay_s = pacer.delay_s(message.log_time_ns, time.monotonic())
            if delay_s > 0:
                time.sleep(delay_s)
            self._outputs[message.topic].publish(message.data)
            published += 1
            if self.config.wait_for_decision and message.episode_event is not None:
                episode_id, event = message.episode_event
                if event == EpisodeEvent.END:
                    self._wait_for_decision(episode_id)
                    pacer.restart()
        self._wait_for_acknowledgements()
        self.get_logger().info(f"replay done: {published} messages published")
        return published

    def _wait_for_acknowledgements(self) -> None:
        """Keep the process until reliable subscribers have every message (an exit would drop them)."""
        for topic, publisher in self._outputs.items():
            if not publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
                self.get_logger().warning(
                    f"{topic}: not every message was acknowledged within {ACK_TIMEOUT_S} s")

    def _wait_for_subscribers(self) -> None:
        """Wait, bounded, until every replayed topic of the cell's and every volatile one has its subscribers.

        The cell's topics (events, samples) are latched, but a message written before its writer
        matched a reader reaches that reader only through DDS's late-joiner path, which Fast DDS
        does not always take (eProsima/Fast-DDS#3822): a replay's first episode then stays
        undecided. Other latched topics (ground truth, the object) go to whoever comes.
        """
        optional = {topic.topic for topic in self.reader.playback_topics
                    if topic.latched and not CELL_LATCHED.accepts(topic.topic)}
        deadline = time.monotonic() + self.config.subscriber_timeout_s
        while True:
            short = [topic for topic, publisher in self._outputs.items() if topic not in optional
                     and publisher.get_subscription_count() < self.config.min_subscribers]
            if not short:
                return
            if time.monotonic() >= deadline:
                self.get_logger().warning(f"starting although {short} have fewer than "
                                          f"{self.config.min_subscribers} subscribers")
                return
            time.sleep(0.05)

    def _wait_for_decision(self, episode_id: str) -> None:
        if self._decisions.wait(episode_id, self.config.decision_timeout_s) is None:
            self.get_logger().warning(f"no decision for {episode_id} within "
                                      f"{self.config.decision_timeout_s} s; going on")


def replay(node: BagPlayerNode) -> int:
    """Publish the bag; unless the player exits when done, serve on until shut down."""
    node.play()
    if not node.config.exit_when_done:
        node.spinning.join()
    return 0


def main(args: list[str] | None = None) -> int:
    # Several threads spin the node: a replay's publishers and the decisions it waits for.
    bad_bag = dict.fromkeys((BagReadError, PlaybackError, ValueError, OSError), EXIT_BAD_BAG)
    job = NodeJob(replay, executor=MultiThreadedExecutor, failures=bad_bag, failure="cannot replay",
                  interrupted=EXIT_INTERRUPTED)
    return spin_node(BagPlayerNode, args, logger_name="bag_player", job=job)


if __name__ == "__main__":
    sys.exit(main())
