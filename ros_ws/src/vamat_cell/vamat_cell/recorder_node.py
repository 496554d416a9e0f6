"""The recorder: write every topic of the graph, service events included, into an MCAP bag.

Topics are discovered periodically, so those that appear later are recorded too. Messages are
taken as raw CDR (``raw=True``) and written as they are; the bag is flushed periodically and
closed cleanly (MCAP summary, ``metadata.yaml``) on SIGINT/SIGTERM. A recorder respawned after
a crash finds its run's bag unfinished: it reindexes the crashed recorder's file and records on
into the next file of the same bag (``resume``), so a crash loses at most one flush interval.
"""

from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from vamat_bag.message_definitions import MessageDefinitionError, resolve_message_class
from vamat_bag.metadata import QosProfile
from vamat_bag.writer import BagExistsError, BagWriter, BagWriterConfig
from vamat_cell.core.topic_selection import SubscriptionQos, TopicFilter, adapted_qos
from vamat_common.nodes import declare_parameters, spin_node
from vamat_common.parameters import config_from_parameters, described, parameter_table

#: Exit status when the run directory exists already (nothing was recorded).
EXIT_BAG_EXISTS = 2


@dataclass(frozen=True)
class RecorderConfig:
    """The recorder's parameters, validated."""

    output_dir: str = described("bags", "folder that holds one bag folder per run")
    run_id: str = described("", "name of this run's bag folder; empty: the start time, YYYYmmdd-HHMMSS")
    exclude_topics: tuple[str, ...] = described((), "regular expressions of topics not to record")
    include_hidden: bool = described(False, "record hidden topics (a name part starting with '_'); "
                                            "service events <srv>/_service_event are always recorded")
    discovery_period_s: float = described(0.5, "how often the graph is searched for new topics, s")
    queue_depth: int = described(1000, "keep-last depth of every subscription, messages")
    chunk_size: int = described(256 * 1024, "MCAP chunk size, bytes")
    compression: str = described(
        "none", "MCAP chunk compression: none (least CPU), lz4 or zstd (smaller bags)")
    flush_interval_s: float = described(
        0.5, "flush the bag to disk at least this often, s (what a crash can lose)")
    resume: bool = described(
        True, "continue an unfinished bag of the same run id in a new file (after a crash)")

    def __post_init__(self) -> None:
        if not self.run_id or "/" in self.run_id:
            raise ValueError(f"run_id must be a non-empty folder name, got {self.run_id!r}")
        if self.discovery_period_s <= 0 or self.queue_depth <= 0:
            raise ValueError("discovery_period_s and queue_depth must be positive")
        _, _ = self.topics, self.writer  # refuse a bad pattern, chunk size, compression or interval

    @property
    def bag_dir(self) -> Path:
        return Path(self.output_dir) / self.run_id

    @functools.cached_property
    def topics(self) -> TopicFilter:
        return TopicFilter(self.exclude_topics, self.include_hidden)

    @functools.cached_property
    def writer(self) -> BagWriterConfig:
        return BagWriterConfig(self.chunk_size, self.compression, self.flush_interval_s)


def offered_profile(qos: QoSProfile) -> QosProfile:
    """Convert a publisher's offered rclpy QoS into the bag's description of it."""
    return QosProfile(
        history=qos.history.name.lower(), depth=qos.depth, reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(), deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds, liveliness=qos.liveliness.name.lower(),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def requested_profile(qos: SubscriptionQos, depth: int) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy[qos.reliability.upper()],
                      durability=DurabilityPolicy[qos.durability.upper()])


class RecorderNode(Node):
    """Subscribe to every accepted topic as it appears and write its messages to the bag."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.config = self._read_config()
        self.writer = BagWriter(self.config.bag_dir, self.config.writer,
                                custom_data={"run_id": self.config.run_id}, resume=self.config.resume)
        self._recorded: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._discovery = self.create_timer(self.config.discovery_period_s, self._discover)
        self._flusher = self.create_timer(self.config.writer.flush_interval_s, self.writer.flush)
        self.get_logger().info(f"recording to {self.writer.path}")
        self._discover()

    def _read_config(self) -> RecorderConfig:
        values = declare_parameters(self, parameter_table(RecorderConfig))
        values["run_id"] = values["run_id"] or time.strftime("%Y%m%d-%H%M%S")
        return config_from_parameters(RecorderConfig, values)

    def _discover(self) -> None:
        """Subscribe to the accepted topics that have publishers and are not recorded yet."""
        for topic, types in self.get_topic_names_and_types():
            known = topic in self._recorded or topic in self._skipped
            if known or not self.config.topics.accepts(topic):
                continue
            if len(types) != 1:
                self._skip(topic, f"it has several types {types}")
                continue
            offers = [offered_profile(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
            if offers:
                self._subscribe(topic, types[0], offers)

    def _subscribe(self, topic: str, type_name: str, offers: list[QosProfile]) -> None:
        try:
            message_class = resolve_message_class(type_name)
            channel = self.writer.add_topic(topic, type_name, offers)
        except (ImportError, AttributeError, ValueError, MessageDefinitionError) as error:
            self._skip(topic, f"its type {type_name} is unavailable: {error}")
            return
        qos = adapted_qos(offers)
        # The QoS requested is what every publisher offers, so rclpy's default QoS event handlers
        # (two per subscription) would only add to the wait set the executor rebuilds per message.
        self._recorded[topic] = self.create_subscription(
            message_class, topic, functools.partial(self._on_message, topic, channel),
            requested_profile(qos, self.config.queue_depth), raw=True,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        self.get_logger().info(f"recording {topic} ({type_name}, {qos.reliability}, {qos.durability})")

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f"not recording {topic}: {reason}")

    def _on_message(self, topic: str, channel: int, data: bytes, info: dict) -> None:
        received_ns = info.get("received_timestamp") or time.time_ns()
        sent_ns = info.get("source_timestamp") or received_ns
        if self.writer.recorded_before(topic, sent_ns):  # a latched message, again after a respawn
            return
        self.writer.write(channel, data, received_ns, sent_ns)

    def destroy_node(self) -> None:
        """Close the bag (MCAP summary and metadata.yaml) before the node goes."""
        summary = self.writer.close()
        self.get_logger().info(
            f"closed {self.config.bag_dir}: {summary.message_count} messages on {len(summary.topics)} topics")
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    # A run's bag that exists already is refused (a recording is never overwritten), as is a bad parameter.
    return spin_node(RecorderNode, args, refusals={BagExistsError: EXIT_BAG_EXISTS, ValueError: 1},
                     logger_name="recorder")


if __name__ == "__main__":
    sys.exit(main())
