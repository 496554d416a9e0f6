"""Write pre-serialized CDR messages into a rosbag2-compatible MCAP bag directory.

Why ``mcap.writer.Writer`` and not rosbags' ``Writer``: the recorder receives raw CDR bytes
and needs, per message, both a receive (``log_time``) and a send time (``publish_time``);
rosbags writes one timestamp only and cannot close a chunk on demand. mcap's writer takes raw
bytes, both times, channel metadata, and ``flush()`` ends the chunk in progress, so a crash
loses at most what arrived since the last flush (``flush_interval_s``, and ``chunk_size``
bounds it by size). Schemas, channel metadata (``offered_qos_profiles``, ``topic_type_hash``)
and ``metadata.yaml`` are written the way rosbag2 Jazzy writes them, so the bag reads in
rosbags, mcap's readers, Foxglove and ``ros2 bag``.

A bag directory ``<dir>/`` holds ``<dir>_0.mcap`` and, once closed, ``metadata.yaml``. The file
being written is locked (``flock``), so that a repair never touches it. With ``resume`` a writer
continues the unfinished bag of a crashed one: its files are reindexed (``bag_repair``) and
recording goes on in the next file, ``<dir>_1.mcap``, as rosbag2 splits a bag; ``metadata.yaml``
then lists every file (a folder without MCAP files, or a finished bag, is never written into).
A latched topic's publishers hand their history to the new recorder
again; ``recorded_before`` tells which of those messages the earlier files hold already.
"""

from __future__ import annotations

import fcntl
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from vamat_bag.message_definitions import MessageDefinitionSource
from vamat_bag.metadata import (
    ROS_DISTRO,
    BagInfo,
    QosProfile,
    TopicRecord,
    metadata_yaml,
    qos_profiles_yaml,
)
from vamat_bag.reader import McapFile
from vamat_bag.repair import finish_files, split_metadata_yaml

logger = logging.getLogger(__name__)

PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
METADATA_FILE = "metadata.yaml"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class BagError(RuntimeError):
    """A bag cannot be created or written."""


class BagExistsError(BagError, FileExistsError):
    """The bag directory exists already; a recording is never overwritten."""


@dataclass(frozen=True)
class BagWriterConfig:
    """How the MCAP file is chunked, compressed and flushed."""

    chunk_size: int = 256 * 1024  # bytes of messages per chunk before it is written out
    compression: str = "none"  # chunk compression: one of COMPRESSIONS
    flush_interval_s: float = 1.0  # end the chunk in progress at least this often while writing

    def __post_init__(self) -> None:
        if self.chunk_size <= 0:
            raise ValueError(f"chunk_size must be positive, got {self.chunk_size}")
        if self.compression not in COMPRESSIONS:
            raise ValueError(f"compression {self.compression!r} is not one of {sorted(COMPRESSIONS)}")
        if self.flush_interval_s <= 0:
            raise ValueError(f"flush_interval_s must be positive, got {self.flush_interval_s}")


def mcap_path(bag_dir: Path, index: int = 0) -> Path:
    """Return the ``index``-th MCAP file of a bag directory, named like rosbag2 names it."""
    return bag_dir / f"{bag_dir.name}_{index}.mcap"


def latched_messages(files: Sequence[Path]) -> set[tuple[str, int]]:
    """Return (topic, publish time) of every message on a transient-local topic of ``files``."""
    found = set()
    for path in files:
        file = McapFile(path)
        try:
            latched = [channel.topic for _, channel in file.channels()
                       if "durability: transient_local" in channel.metadata.get("offered_qos_profiles", "")]
            found.update((channel.topic, message.publish_time)
                         for _, channel, message in file.raw_messages(set(latched)) if latched)
        finally:
            file.stream.close()
    return found


class BagWriter:
    """A bag being recorded: topics are added as they appear, messages as they arrive.

    Use as a context manager, or call ``close()``: it finishes the MCAP summary (statistics,
    indexes) and writes ``metadata.yaml``. Not thread-safe; call it from one thread.
    """

    def __init__(self, bag_dir: Path, config: BagWriterConfig | None = None, *,
                 definitions: MessageDefinitionSource | None = None,
                 custom_data: Mapping[str, str] | None = None,
                 clock: Callable[[], float] = time.monotonic, resume: bool = False) -> None:
        self.bag_dir = Path(bag_dir)
        self.config = config or BagWriterConfig()
        self._definitions = definitions or MessageDefinitionSource()
        self._custom_data = dict(custom_data or {})
        self._clock = clock
        self._earlier: list[BagInfo] = []  # the files of the crashed writers this one continues
        self._latched_before: set[tuple[str, int]] = set()  # their latched (topic, publish time)
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            earlier_files = sorted(self.bag_dir.glob("*.mcap"))
            if not (resume and earlier_files) or (self.bag_dir / METADATA_FILE).exists():
                raise BagExistsError(f"bag directory {self.bag_dir} exists already; "
                                     "choose another run id, a recording is never overwritten") from None
            self._earlier, repaired = finish_files(earlier_files)
            self._latched_before = latched_messages(earlier_files)
            logger.warning("continuing the unfinished bag %s (%d files, %s reindexed)", self.bag_dir,
                           len(self._earlier), ", ".join(repaired) or "none")
        self.path = mcap_path(self.bag_dir, len(self._earlier))
        # Locked before it gets its name, so that a repair can never find it unlocked.
        creating = self.path.with_name(f".{self.path.name}.creating")
        self._stream: BinaryIO = creating.open("xb")
        fcntl.flock(self._stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        creating.rename(self.path)
        self._writer = Writer(self._stream, chunk_size=self.config.chunk_size,
                              compression=COMPRESSIONS[self.config.compression])
        self._writer.start(profile=PROFILE, library="vamat_cell bag_writer")
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, int] = {}
        self._records: dict[int, TopicRecord] = {}
        self._counts: dict[int, int] = {}
        self._first_ns: int | None = None
        self._last_ns = 0
        self._last_flush = self._clock()
        self._closed = False
        logger.info("recording to %s", self.path)

    @property
    def topics(self) -> dict[str, int]:
        """The channel id of every topic added so far."""
        return dict(self._topics)

    @property
    def records(self) -> tuple[TopicRecord, ...]:
        """Every topic with its message count so far, in the order added."""
        return tuple(replace(record, message_count=self._counts[channel_id])
                     for channel_id, record in self._records.items())

    def add_topic(self, topic: str, type_name: str, qos_profiles: Sequence[QosProfile] = ()) -> int:
        """Register a topic and return its channel id; raise MessageDefinitionError for unknown types.

        Adding a topic again with the same type returns its channel; another type is refused,
        because one topic of a bag has one type.
        """
        self._check_open()
        if topic in self._topics:
            known = self._records[self._topics[topic]].type_name
            if known != type_name:
                raise BagError(f"topic {topic} is recorded as {known}, cannot add it as {type_name}")
            return self._topics[topic]
        definition = self._definitions.get(type_name)
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=definition.encoding, data=definition.data)
        channel_id = self._writer.register_channel(
            topic=topic,
            message_encoding=MESSAGE_ENCODING,
            schema_id=self._schemas[type_name],
            metadata={
                "offered_qos_profiles": qos_profiles_yaml(qos_profiles),
                "topic_type_hash": definition.type_hash,
            },
        )
        self._topics[topic] = channel_id
        self._records[channel_id] = TopicRecord(topic, type_name, definition.type_hash, tuple(qos_profiles))
        self._counts[channel_id] = 0
        logger.info("recording %s (%s)", topic, type_name)
        return channel_id

    def recorded_before(self, topic: str, publish_time_ns: int) -> bool:
        """Whether a latched message is in the files of the writers this one continues."""
        return (topic, publish_time_ns) in self._latched_before

    def write(self, channel_id: int, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message; ``log_time_ns`` is when it was received.

        ``publish_time_ns`` is when it was sent (the receive time when unknown). Flushes when
        ``flush_interval_s`` has passed since the last flush.
        """
        self._check_open()
        count = self._counts.get(channel_id)
        if count is None:
            raise BagError(f"no channel {channel_id} in {self.path}; add_topic() first")
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=count)
        self._counts[channel_id] = count + 1
        self._first_ns = log_time_ns if self._first_ns is None else min(self._first_ns, log_time_ns)
        self._last_ns = max(self._last_ns, log_time_ns)
        if self._clock() - self._last_flush >= self.config.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Write the chunk in progress to disk, so that a crash cannot lose it."""
        if self._closed:
            return
        self._writer.flush()
        self._last_flush = self._clock()

    def info(self) -> BagInfo:
        """Describe the bag as written so far."""
        first = self._first_ns or 0
        return BagInfo(file_name=self.path.name, topics=self.records, starting_time_ns=first,
                       duration_ns=self._last_ns - first if self._first_ns is not None else 0,
                       custom_data=self._custom_data)

    def close(self) -> BagInfo:
        """Finish the MCAP file and write ``metadata.yaml``; closing twice does nothing more."""
        info = self.info()
        if self._closed:
            return info
        self._closed = True
        text = split_metadata_yaml([*self._earlier, info], self._custom_data) if self._earlier \
            else metadata_yaml(info)
        try:
            # rosbag2 keeps a copy of metadata.yaml inside the MCAP file, for bags moved without it.
            self._writer.add_metadata("rosbag2", {"serialized_metadata": text, "ROS_DISTRO": ROS_DISTRO})
            self._writer.finish()
        finally:
            self._stream.close()
        (self.bag_dir / METADATA_FILE).write_text(text)
        logger.info("closed %s: %d messages on %d topics", self.bag_dir, info.message_count, len(info.topics))
        return info

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"{self.path} is closed")
