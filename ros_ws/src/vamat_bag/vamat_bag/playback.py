"""Decide what a bag replay publishes, in which order and when.

The bag player republishes the recorded CDR bytes as they are, so what a classifier receives
in a replay is byte for byte what it received live. This module holds the plain parts: which
topics to replay (regular expressions, by default the episode events and the samples, never
ground truth), the QoS each topic was offered with, the messages in log-time order, and the
pacing (recorded timing scaled by a rate, or as fast as possible).

Messages of ``cell/episode`` also carry their decoded episode id and event, so the player can
hold the next episode back until the previous one is decided, and every message is replayed in
episode order: an episode's END or ABORT after every sample it counts.
"""

from __future__ import annotations

import logging
import re
import struct
import zlib
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel

from vamat_bag.cell_topics import ForeignChannelError, check_channels
from vamat_bag.reader import BagReader, BagReadError

logger = logging.getLogger(__name__)

#: What a replay for evaluation publishes: the episodes and their samples, nothing else.
DEFAULT_TOPICS = ("cell/episode", "cell/samples/.*")
_NS_PER_S = 1_000_000_000


class PlaybackError(ValueError):
    """A replay cannot be planned: bad patterns, a bag without the wanted topics."""


@dataclass(frozen=True)
class TopicSelection:
    """Which recorded topics to replay: regular expressions matched against the whole name.

    A pattern matches a topic with or without its leading slash, so ``cell/samples/.*``
    selects ``/cell/samples/vision``.
    """

    patterns: tuple[str, ...] = DEFAULT_TOPICS

    def __post_init__(self) -> None:
        if not self.patterns:
            raise PlaybackError("no topic patterns: nothing would be replayed")
        for pattern in self.patterns:
            try:
                re.compile(pattern)
            except re.error as error:
                raise PlaybackError(f"topic pattern {pattern!r} is not a regular expression: {error}") \
                    from None

    def accepts(self, topic: str) -> bool:
        """Whether ``topic`` is to be replayed."""
        names = (topic, topic.lstrip("/"))
        return any(re.fullmatch(pattern, name) for pattern in self.patterns for name in names)


#: The topic whose messages mark episodes (EpisodeEvent), in any namespace.
EPISODE_TOPICS = TopicSelection((r"(.*/)?cell/episode",))
#: The topics of the samples (Sample), one per modality, in any namespace.
SAMPLE_TOPICS = TopicSelection((r"(.*/)?cell/samples/[^/]+",))
#: The topics the cell latches (vamat_common.qos.CELL_STREAM), in any namespace: they replay latched.
CELL_LATCHED = TopicSelection((*EPISODE_TOPICS.patterns, *SAMPLE_TOPICS.patterns))
#: EpisodeEvent's values of ``event`` (vamat_msgs/EpisodeEvent) that end an episode: END, ABORT.
ENDING_EVENTS = (1, 2)


@dataclass(frozen=True)
class PlaybackTopic:
    """A replayed topic with the QoS its recorded publishers offered."""

    topic: str
    type_name: str  # e.g. vamat_msgs/msg/Sample
    reliable: bool  # every recorded publisher offered reliable
    latched: bool  # events and samples, or every recorded publisher offered transient local
    depth: int  # the largest recorded keep-last depth, 0 when unknown


@dataclass(frozen=True)
class PlaybackMessage:
    """One message to publish: its recorded bytes and when it was recorded."""

    topic: str
    data: bytes  # the recorded CDR, published unchanged
    log_time_ns: int
    episode_event: tuple[str, int] | None = None  # (episode_id, event) on the episode topic
    episode_id: str = ""  # the episode of an event or a sample; empty on other topics
    modality: str = ""  # a sample's modality; empty on other topics
    counts: tuple[tuple[str, int], ...] = ()  # an END or ABORT: the samples per modality it counts

    @property
    def ends_episode(self) -> bool:
        return self.episode_event is not None and self.episode_event[1] in ENDING_EVENTS


class EpisodeOrder:
    """Hold back an episode's END or ABORT until every sample it counts has been replayed.

    The recorder receives each topic on a subscription of its own, so a sample can be logged
    after the event that ended its episode (seen in the file order of a killed recorder's bag,
    and possible by log time). ``push`` returns what may be replayed now; messages of later
    episodes wait behind a held event. The wait ends without the missing samples when another
    episode ends first or at ``finish``: those samples are not in the bag.
    """

    def __init__(self) -> None:
        self._taken: Counter[tuple[str, str]] = Counter()
        self._held: PlaybackMessage | None = None
        self._behind: list[PlaybackMessage] = []

    def push(self, message: PlaybackMessage) -> list[PlaybackMessage]:
        """Take the next message in bag order; return those to replay now, in order."""
        held = self._held
        if held is None:
            self._taken[message.episode_id, message.modality] += 1
            if message.ends_episode and not self._complete(message):
                self._held = message
                return []
            return [message]
        if message.modality and message.episode_id == held.episode_id:
            self._taken[message.episode_id, message.modality] += 1
            return [message, *self._release()] if self._complete(held) else [message]
        self._behind.append(message)
        if message.ends_episode:
            logger.warning("%s ended without %s of the samples it counts: they are not in the bag",
                           held.episode_id, self._missing(held))
            return self._release()
        return []

    def finish(self) -> list[PlaybackMessage]:
        """Return what is still held, at the end of the bag."""
        if self._held is None:
            return []
        logger.warning("the bag ends before %s of %s's samples", self._missing(self._held),
                       self._held.episode_id)
        return self._release()

    def _complete(self, event: PlaybackMessage) -> bool:
        return not self._missing(event)

    def _missing(self, event: PlaybackMessage) -> int:
        taken = self._taken
        return sum(max(0, count - taken[event.episode_id, modality]) for modality, count in event.counts)

    def _release(self) -> list[PlaybackMessage]:
        assert self._held is not None
        released, behind = [self._held], self._behind
        self._held, self._behind = None, []
        for message in behind:
            released += self.push(message)
        return released


def in_episode_order(messages: Iterable[PlaybackMessage]) -> Iterator[PlaybackMessage]:
    """Yield ``messages`` with every episode's END or ABORT after the samples it counts."""
    order = EpisodeOrder()
    for message in messages:
        yield from order.push(message)
    yield from order.finish()


def topic_from_channel(channel: Channel, type_name: str) -> PlaybackTopic:
    """Describe a recorded channel; its QoS comes from the ``offered_qos_profiles`` metadata."""
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        offers = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        logger.warning("%s: unreadable offered_qos_profiles; replaying it reliable and volatile",
                       channel.topic)
        offers = []
    offers = [offer for offer in offers or [] if isinstance(offer, dict)]
    reliable = not offers or all(offer.get("reliability") == "reliable" for offer in offers)
    # Episode events and samples are latched by the cell's contract, also in bags recorded before.
    latched = CELL_LATCHED.accepts(channel.topic) or (
        bool(offers) and all(offer.get("durability") == "transient_local" for offer in offers))
    depth = max((int(offer.get("depth") or 0) for offer in offers), default=0)
    return PlaybackTopic(channel.topic, type_name, reliable, latched, depth)


class PlaybackReader(BagReader):
    """A bag opened for replay: the selected topics and their raw messages in episode order.

    Messages come in log-time order (file order in a bag that was not closed: its recorder was
    killed), except that an episode's end waits for the samples it counts (``EpisodeOrder``).
    """

    def __init__(self, path: Path, selection: TopicSelection | None = None) -> None:
        super().__init__(path)
        self.selection = selection or TopicSelection()
        self._topics = self._selected_topics()

    @property
    def playback_topics(self) -> tuple[PlaybackTopic, ...]:
        """The replayed topics, sorted by name."""
        return self._topics

    def _selected_topics(self) -> tuple[PlaybackTopic, ...]:
        found: dict[str, PlaybackTopic] = {}
        for schema, channel in self.channels():
            if channel.topic not in found and self.selection.accepts(channel.topic):
                if schema is None:
                    raise BagReadError(f"{self.path}: topic {channel.topic} has no schema")
                found[channel.topic] = topic_from_channel(channel, schema.name)
        if not found:
            raise PlaybackError(f"{self.path} holds no topic matching {list(self.selection.patterns)} "
                                f"(it has {sorted(self.topics)})")
        try:
            check_channels(self.channels(), found)
        except ForeignChannelError as error:
            raise PlaybackError(f"{self.path}: {error}") from None
        return tuple(found[topic] for topic in sorted(found))

    def playback_messages(self) -> Iterator[PlaybackMessage]:
        """Yield every message of the replayed topics in episode order, events and samples tagged."""
        return in_episode_order(self._tagged_messages())

    def _tagged_messages(self) -> Iterator[PlaybackMessage]:
        topics = [topic.topic for topic in self._topics]
        for schema, channel, record in self.raw_messages(topics):
            message = PlaybackMessage(channel.topic, bytes(record.data), record.log_time)
            if EPISODE_TOPICS.accepts(channel.topic):
                event = self.decode(schema, channel, record.data)
                counts = (("vision", event.n_vision), ("touch", event.n_touch), ("audio", event.n_audio))
                message = replace(message, episode_event=(event.episode_id, int(event.event)),
                                  episode_id=event.episode_id, counts=counts)
            elif SAMPLE_TOPICS.accepts(channel.topic):
                sample = self.decode(schema, channel, record.data)
                message = replace(message, episode_id=sample.episode_id, modality=sample.modality)
            yield message


#: What a damaged MCAP file raises while it is read, besides the reader's own errors.
DAMAGED_FILE_ERRORS = (McapError, EOFError, struct.error, ValueError, zlib.error)


def check_replayable(path: Path, selection: TopicSelection | None = None) -> int:
    """Read every message a replay of ``path`` would publish, once; return how many there are.

    Raise PlaybackError, one line, for a bag that cannot be replayed (none there, no replayed
    topic, damaged records, nothing to replay), so that a replay is refused before its cell starts.
    """
    try:
        with PlaybackReader(path, selection) as reader:
            count = sum(1 for _ in reader.playback_messages())
    except (BagReadError, PlaybackError) as error:
        raise PlaybackError(str(error).splitlines()[0]) from None
    except DAMAGED_FILE_ERRORS as error:
        detail = f"{type(error).__name__}: {error}".splitlines()[0]
        raise PlaybackError(f"{path}: damaged bag ({detail})") from None
    if count == 0:
        raise PlaybackError(f"{path}: no message to replay")
    return count


class Pacer:
    """Turn recorded log times into waits: ``rate`` times the recorded speed, 0 as fast as possible.

    The first message after a start or ``restart()`` goes out at once and sets the reference;
    later ones keep their recorded distance to it, divided by ``rate``. Restart after pausing
    (waiting for a decision), so that the pause is not made up by rushing the next messages.
    """

    def __init__(self, rate: float) -> None:
        if not rate >= 0:
            raise PlaybackError(f"rate must be >= 0 (0: as fast as possible), got {rate}")
        self.rate = rate
        self._reference: tuple[int, float] | None = None

    def delay_s(self, log_time_ns: int, now_s: float) -> float:
        """Return how long to wait, from ``now_s``, before publishing a message logged at ``log_time_ns``."""
        if self.rate == 0:
            return 0.0
        if self._reference is None:
            self._reference = (log_time_ns, now_s)
            return 0.0
        reference_ns, reference_s = self._reference
        due_s = reference_s + (log_time_ns - reference_ns) / _NS_PER_S / self.rate
        return max(0.0, due_s - now_s)

    def restart(self) -> None:
        self._reference = None

