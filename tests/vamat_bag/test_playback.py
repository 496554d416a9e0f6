"""Replay planning: topic selection, recorded QoS, log-time order, raw bytes, pacing.

``write_run_bag`` writes a small recorded run (episodes, samples, ground truth, decisions) with
the cell's bag writer; the bag player and run report tests use it too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message

from vamat_bag.metadata import QosProfile
from vamat_bag.playback import (
    CELL_LATCHED,
    EPISODE_TOPICS,
    Pacer,
    PlaybackError,
    PlaybackMessage,
    PlaybackReader,
    TopicSelection,
    check_replayable,
    in_episode_order,
)
from vamat_bag.writer import BagWriter
from vamat_msgs.msg import AudioClip, EpisodeEvent, MaterialDecision, MaterialLabel, Sample

RELIABLE = QosProfile(history="keep_last", depth=50, reliability="reliable", durability="volatile")
LATCHED = QosProfile(history="keep_last", depth=1, reliability="reliable", durability="transient_local")
STEP_NS = 20_000_000  # recorded distance between two messages


@dataclass
class RunEpisode:
    """One recorded episode: what the live run explored and what it decided."""

    object_id: str
    strategy: str
    material: str
    predicted: str | None  # None: no decision recorded
    modality_predictions: tuple[str, str, str] = ("wood", "wood", "wood")
    aborted: bool = False
    n_samples: int = 2
    stop_reason: str = "plan"
    cost_s: float = 16.0

    @property
    def episode_id(self) -> str:
        return f"{self.object_id}:{self.strategy}"


@dataclass
class RunBag:
    """A written bag and what was written, topic by topic, in log-time order."""

    path: Path
    written: dict[str, list[bytes]] = field(default_factory=dict)
    log_times: dict[str, list[int]] = field(default_factory=dict)


def stamp(time_ns: int) -> Time:
    return Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000)


def wire_bytes(msg: object) -> bytes:
    """Serialize ``msg`` as a raw subscription (the recorder) receives it: padded to 4 bytes by the rmw."""
    data = serialize_message(msg)
    return data + bytes(-len(data) % 4)


def sample(episode: RunEpisode, modality: str, index: int, rng: np.random.Generator) -> Sample:
    msg = Sample(episode_id=episode.episode_id, index=index, modality=modality, strategy=episode.strategy)
    if modality == Sample.MODALITY_AUDIO:
        msg.audio = AudioClip(sample_rate=8000, channels=1,
                              samples=rng.uniform(-1, 1, 64).astype(np.float32).tolist())
    else:
        pixels = rng.integers(0, 256, size=(4, 5, 3), dtype=np.uint8)
        msg.image.height, msg.image.width, msg.image.encoding, msg.image.step = 4, 5, "rgb8", 15
        msg.image.data = pixels.tobytes()
    return msg


def write_run_bag(path: Path, episodes: list[RunEpisode], seed: int = 0, with_truth: bool = True,
                  late_touch: bool = False) -> RunBag:
    """Record ``episodes`` as the live cell would: ground truth, events, samples, decisions.

    Without ``with_truth`` it is the bag of a replay, which holds no ground truth. With
    ``late_touch`` each episode's last touch sample is logged after its END, as a recorder's
    touch subscription can deliver it.
    """
    rng = np.random.default_rng(seed)
    bag = RunBag(path)
    time_ns = 1_700_000_000_000_000_000
    with BagWriter(path) as writer:
        topics = {"/scene/ground_truth": ("MaterialLabel", LATCHED),
                  "/cell/episode": ("EpisodeEvent", RELIABLE),
                  "/fusion/decision": ("MaterialDecision", RELIABLE),
                  **{f"/cell/samples/{m}": ("Sample", RELIABLE) for m in ("vision", "touch", "audio")}}
        channels = {topic: writer.add_topic(topic, f"vamat_msgs/msg/{name}", [qos])
                    for topic, (name, qos) in topics.items()}

        def write(topic: str, msg: object) -> None:
            nonlocal time_ns
            time_ns += STEP_NS
            data = wire_bytes(msg)
            writer.write(channels[topic], data, time_ns)
            bag.written.setdefault(topic, []).append(data)
            bag.log_times.setdefault(topic, []).append(time_ns)

        for episode in episodes:
            if with_truth:
                write("/scene/ground_truth", MaterialLabel(object_id=episode.object_id,
                                                           material=episode.material))
            event = EpisodeEvent(episode_id=episode.episode_id, object_id=episode.object_id,
                                 strategy=episode.strategy, event=EpisodeEvent.START)
            write("/cell/episode", event)
            samples = [(modality, index) for index in range(episode.n_samples)
                       for modality in (Sample.MODALITY_VISION, Sample.MODALITY_TOUCH, Sample.MODALITY_AUDIO)]
            late = [("touch", episode.n_samples - 1)] if late_touch else []
            for modality, index in [item for item in samples if item not in late]:
                write(f"/cell/samples/{modality}", sample(episode, modality, index, rng))
            event.header.stamp = stamp(time_ns)
            event.event = EpisodeEvent.ABORT if episode.aborted else EpisodeEvent.END
            event.n_vision = event.n_touch = event.n_audio = episode.n_samples
            write("/cell/episode", event)
            for modality, index in late:
                write(f"/cell/samples/{modality}", sample(episode, modality, index, rng))
            if episode.predicted is not None:
                write("/fusion/decision", MaterialDecision(
                    episode_id=episode.episode_id, predicted=episode.predicted, method="feature_mlp",
                    modalities=["vision", "touch", "audio"],
                    modality_predictions=list(episode.modality_predictions),
                    samples_used=[episode.n_samples] * 3, stop_reason=episode.stop_reason,
                    cost_s=episode.cost_s))
    return bag


EPISODES = [RunEpisode("mug_1", "attention", "ceramic", "ceramic"),
            RunEpisode("mug_1", "random", "ceramic", "plastic"),
            RunEpisode("pan_2", "attention", "iron", "iron", n_samples=3)]


@pytest.fixture
def run_bag(tmp_path: Path) -> RunBag:
    return write_run_bag(tmp_path / "run", EPISODES)


@pytest.mark.parametrize(("pattern", "topic", "accepted"), [
    ("cell/episode", "/cell/episode", True),
    ("/cell/episode", "/cell/episode", True),
    ("cell/samples/.*", "/cell/samples/touch", True),
    ("cell/samples/.*", "/scene/ground_truth", False),
    ("cell", "/cell/episode", False),  # whole names only
])
def test_selection_matches_whole_names(pattern: str, topic: str, accepted: bool) -> None:
    assert TopicSelection((pattern,)).accepts(topic) is accepted


@pytest.mark.parametrize("patterns", [(), ("cell/(",)])
def test_selection_refuses_bad_patterns(patterns: tuple[str, ...]) -> None:
    with pytest.raises(PlaybackError):
        TopicSelection(patterns)


def test_default_replay_holds_episodes_and_samples_but_no_ground_truth(run_bag: RunBag) -> None:
    with PlaybackReader(run_bag.path) as reader:
        topics = {topic.topic: topic for topic in reader.playback_topics}
    assert sorted(topics) == ["/cell/episode", "/cell/samples/audio", "/cell/samples/touch",
                              "/cell/samples/vision"]
    episode = topics["/cell/episode"]
    # This bag recorded events and samples volatile, as the cell did before it latched them.
    assert (episode.type_name, episode.reliable, episode.latched, episode.depth) == \
        ("vamat_msgs/msg/EpisodeEvent", True, True, 50)
    assert all(topics[f"/cell/samples/{m}"].latched for m in ("vision", "touch", "audio"))


@pytest.mark.parametrize(("topic", "latched"), [
    ("/cell/episode", True), ("/cell7/cell/episode", True), ("/cell/samples/audio", True),
    ("/cell/samples/audio/extra", False), ("/fusion/decision", False), ("/mycell/episode", False)])
def test_the_cells_latched_topics_in_any_namespace(topic: str, latched: bool) -> None:
    assert CELL_LATCHED.accepts(topic) == latched
    assert EPISODE_TOPICS.accepts(topic) == (latched and topic.endswith("/cell/episode"))


def test_latched_topics_stay_latched(run_bag: RunBag) -> None:
    with PlaybackReader(run_bag.path, TopicSelection(("scene/ground_truth",))) as reader:
        (topic,) = reader.playback_topics
    assert topic.latched and topic.reliable


def test_messages_are_the_recorded_bytes_in_log_time_order(run_bag: RunBag) -> None:
    with PlaybackReader(run_bag.path) as reader:
        messages = list(reader.playback_messages())
    times = [message.log_time_ns for message in messages]
    assert times == sorted(times)
    for topic in ("/cell/episode", "/cell/samples/vision", "/cell/samples/audio"):
        assert [m.data for m in messages if m.topic == topic] == run_bag.written[topic]
    events = [m.episode_event for m in messages if m.episode_event is not None]
    assert events == [(episode.episode_id, event) for episode in EPISODES
                      for event in (EpisodeEvent.START, EpisodeEvent.END)]
    assert all(m.episode_event is None for m in messages if m.topic != "/cell/episode")


def test_an_episode_ends_after_every_sample_it_counts(tmp_path: Path) -> None:
    bag = write_run_bag(tmp_path / "late", EPISODES, late_touch=True)
    with PlaybackReader(bag.path) as reader:
        messages = list(reader.playback_messages())
    replayed = [topic for topic in bag.written if reader.selection.accepts(topic)]
    assert len(messages) == sum(len(bag.written[topic]) for topic in replayed)
    for episode in EPISODES:
        mine = [m for m in messages if m.episode_id == episode.episode_id]
        assert mine[0].episode_event == (episode.episode_id, EpisodeEvent.START)
        assert mine[-1].episode_event == (episode.episode_id, EpisodeEvent.END)
        assert sum(1 for m in mine if m.modality == "touch") == episode.n_samples
    ids = [m.episode_id for m in messages]
    assert ids == sorted(ids, key=[e.episode_id for e in EPISODES].index), "episodes must not interleave"


def _event(episode_id: str, event: int, touches: int = 0) -> PlaybackMessage:
    return PlaybackMessage("/cell/episode", b"", 0, (episode_id, event), episode_id,
                           counts=(("touch", touches),))


def _touch(episode_id: str) -> PlaybackMessage:
    return PlaybackMessage("/cell/samples/touch", b"", 0, episode_id=episode_id, modality="touch")


def test_episode_order_holds_an_end_only_until_its_samples_or_the_next_end() -> None:
    start_a, end_a, touch_a = _event("a", EpisodeEvent.START), _event("a", EpisodeEvent.END, 2), _touch("a")
    start_b, abort_b = _event("b", EpisodeEvent.START), _event("b", EpisodeEvent.ABORT, 1)
    touch_b = _touch("b")
    late = [start_a, touch_a, end_a, start_b, touch_a, touch_b, abort_b]
    assert list(in_episode_order(late)) == [start_a, touch_a, touch_a, end_a, start_b, touch_b, abort_b]
    missing = [start_a, touch_a, end_a, start_b, abort_b, touch_b]  # a's second touch is not in the bag
    assert list(in_episode_order(missing)) == [start_a, touch_a, end_a, start_b, touch_b, abort_b]
    cut = [start_a, end_a, start_b]  # the bag ends first
    assert list(in_episode_order(cut)) == cut


def test_a_killed_recording_replays_up_to_its_last_chunk(run_bag: RunBag, tmp_path: Path) -> None:
    mcap = next(run_bag.path.glob("*.mcap"))
    truncated = tmp_path / "killed.mcap"
    truncated.write_bytes(mcap.read_bytes()[: int(mcap.stat().st_size * 0.98)])
    with PlaybackReader(truncated) as reader:
        assert not reader.complete
        messages = list(reader.playback_messages())
    assert messages, "the complete chunks must replay"
    recorded = [data for topic in sorted(run_bag.written) for data in run_bag.written[topic]]
    assert all(message.data in recorded for message in messages)


def test_a_replay_is_checked_before_it_starts(run_bag: RunBag, tmp_path: Path) -> None:
    replayed = [topic for topic in run_bag.written if TopicSelection().accepts(topic)]
    assert check_replayable(run_bag.path) == sum(len(run_bag.written[topic]) for topic in replayed)
    (tmp_path / "empty").mkdir()
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage_0.mcap").write_bytes(np.random.default_rng(1).bytes(5000))
    cut = tmp_path / "cut"
    cut.mkdir()
    mcap = next(run_bag.path.glob("*.mcap"))
    (cut / "cut_0.mcap").write_bytes(mcap.read_bytes()[:200])
    refusals = {tmp_path / "empty": "holds no .mcap file", garbage: "damaged bag|not a bag|MCAP",
                cut: "no topic matching|no message"}
    for folder, reason in refusals.items():
        with pytest.raises(PlaybackError, match=reason) as refused:
            check_replayable(folder)
        assert "\n" not in str(refused.value)


def test_a_bag_without_wanted_topics_is_refused(run_bag: RunBag) -> None:
    with pytest.raises(PlaybackError, match="no topic matching"):
        PlaybackReader(run_bag.path, TopicSelection(("camera/.*",)))


@pytest.mark.parametrize(("rate", "expected"), [(1.0, [0.0, 1.0, 2.0]), (2.0, [0.0, 0.5, 1.0]),
                                                (0.0, [0.0, 0.0, 0.0])])
def test_pacer_scales_recorded_distances(rate: float, expected: list[float]) -> None:
    pacer = Pacer(rate)
    assert [pacer.delay_s(second * 1_000_000_000, now_s=10.0) for second in range(3)] == expected


def test_pacer_restart_does_not_rush_after_a_pause() -> None:
    pacer = Pacer(1.0)
    assert pacer.delay_s(0, now_s=0.0) == 0.0
    assert pacer.delay_s(1_000_000_000, now_s=5.0) == 0.0  # late after a pause
    pacer.restart()
    assert pacer.delay_s(2_000_000_000, now_s=5.0) == 0.0
    assert pacer.delay_s(3_000_000_000, now_s=5.0) == pytest.approx(1.0)


def test_pacer_refuses_a_negative_rate() -> None:
    with pytest.raises(PlaybackError):
        Pacer(-1.0)
