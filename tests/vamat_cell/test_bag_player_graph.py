"""The bag player node against subscribers in the test: recorded bytes, order, timing, decision pacing."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from test_playback import EPISODES, RunBag, write_run_bag

from vamat_msgs.msg import EpisodeEvent, MaterialDecision, Sample

pytestmark = pytest.mark.graph

REPLAYED = ("/cell/episode", "/cell/samples/vision", "/cell/samples/touch", "/cell/samples/audio")
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
EXIT_TIMEOUT_S = 60.0


def subscribe_raw(ros_client, received: list[tuple[str, bytes, float]]) -> None:
    """Collect (topic, raw bytes, arrival time) of every replayed topic into ``received``."""
    for topic in REPLAYED:
        msg_type = EpisodeEvent if topic == "/cell/episode" else Sample
        ros_client.node.create_subscription(
            msg_type, topic, lambda data, topic=topic: received.append((topic, data, time.monotonic())),
            QOS, raw=True)


def wait_for_exit(player) -> int:
    try:
        return player.process.wait(timeout=EXIT_TIMEOUT_S)
    except Exception:
        pytest.fail(f"the player did not exit:\n{player.log()}")


def recorded_span_s(bag: RunBag) -> float:
    times = [time_ns for topic in REPLAYED for time_ns in bag.log_times[topic]]
    return (max(times) - min(times)) / 1e9


def test_replay_as_fast_as_possible_waits_for_each_decision(start_node, ros_client, tmp_path: Path) -> None:
    from rclpy.serialization import deserialize_message

    bag = write_run_bag(tmp_path / "run", EPISODES)
    received: list[tuple[str, bytes, float]] = []
    decided: dict[str, float] = {}
    decisions = ros_client.node.create_publisher(MaterialDecision, "/fusion/decision", QOS)

    def decide_later(data: bytes) -> None:  # plays the fusion node: decides 0.3 s after END
        event = deserialize_message(data, EpisodeEvent)
        if event.event == EpisodeEvent.END:
            def publish() -> None:
                decided[event.episode_id] = time.monotonic()
                decisions.publish(MaterialDecision(episode_id=event.episode_id, predicted="wood"))
            threading.Timer(0.3, publish).start()

    ros_client.node.create_subscription(EpisodeEvent, "/cell/episode", decide_later, QOS, raw=True)
    subscribe_raw(ros_client, received)
    player = start_node("vamat_cell", "bag_player", params={
        "bag": str(bag.path), "rate": 0.0, "min_subscribers": 1, "decision_timeout_s": 20.0})
    assert wait_for_exit(player) == 0, player.log()
    ros_client.wait_for(lambda: len(received) == sum(len(bag.written[t]) for t in REPLAYED), 10,
                        "every replayed message")

    for topic in REPLAYED:
        assert [data for name, data, _ in received if name == topic] == bag.written[topic], topic
    starts = [(deserialize_message(data, EpisodeEvent), at) for name, data, at in received
              if name == "/cell/episode"]
    starts = [(event.episode_id, at) for event, at in starts if event.event == EpisodeEvent.START]
    for (previous, _), (_, started_at) in zip(starts, starts[1:], strict=False):
        assert started_at >= decided[previous], f"the episode after {previous} started before its decision"
    assert "/scene/ground_truth" not in player.log()


def test_rate_one_keeps_the_recorded_timing(start_node, ros_client, tmp_path: Path) -> None:
    bag = write_run_bag(tmp_path / "run", EPISODES)
    received: list[tuple[str, bytes, float]] = []
    subscribe_raw(ros_client, received)
    player = start_node("vamat_cell", "bag_player", params={
        "bag": str(bag.path), "rate": 1.0, "min_subscribers": 1, "wait_for_decision": False})
    assert wait_for_exit(player) == 0, player.log()
    ros_client.wait_for(lambda: len(received) == sum(len(bag.written[t]) for t in REPLAYED), 10,
                        "every replayed message")
    span_s = received[-1][2] - received[0][2]
    assert span_s >= 0.9 * recorded_span_s(bag), player.log()


def test_an_unreadable_bag_exits_with_a_reason(start_node, tmp_path: Path) -> None:
    player = start_node("vamat_cell", "bag_player", params={"bag": str(tmp_path / "missing")})
    assert wait_for_exit(player) == 2
    assert "cannot replay" in player.log() and "not a bag" in player.log()
