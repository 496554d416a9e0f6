"""Finish a bag whose recorder died: reindex its files, write their footers and ``metadata.yaml``.

A killed recorder leaves an MCAP file that ends after its last flushed chunk (perhaps inside a
record), with no summary, index or footer, and no ``metadata.yaml``: rosbags and mcap's
indexed reader read nothing of it. A repair rewrites each unfinished file from what a linear
read recovers (every complete chunk, in file order) into a finished MCAP file with summary,
indexes and rosbag2's metadata record, and writes ``metadata.yaml`` for all the bag's files,
as rosbag2 describes a split bag. Each rewrite goes to a temporary file that replaces the
original only once finished, so an interrupted repair leaves the bag as it was; a file whose
recorder still holds its lock (``BagWriter`` locks the file it writes) is never touched.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import struct
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.writer import CompressionType, Writer

from vamat_bag.merge import INFO, merged_metadata
from vamat_bag.metadata import ROS_DISTRO, BagInfo, QosProfile, TopicRecord, metadata_document
from vamat_bag.reader import PROFILE, McapFile, find_mcaps

logger = logging.getLogger(__name__)

METADATA_FILE = "metadata.yaml"
#: What a damaged record raises while a file is read linearly (the rest of the file is lost).
DAMAGED_RECORD_ERRORS = (McapError, EOFError, struct.error, ValueError, zlib.error)


class BagRepairError(RuntimeError):
    """A bag cannot be repaired: not a bag, or still being recorded."""


@dataclass(frozen=True)
class RepairReport:
    """What a repair did to one bag."""

    bag_dir: Path
    repaired: tuple[str, ...]  # the files rewritten
    messages: int  # messages in the bag after the repair

    def describe(self) -> str:
        files = ", ".join(self.repaired) or "no file"
        return f"repaired {self.bag_dir}: reindexed {files}; {self.messages} messages readable"


def is_finished(path: Path) -> bool:
    """Whether an MCAP file has its summary and footer (it was closed)."""
    with path.open("rb") as stream:
        try:
            return SeekingReader(stream).get_summary() is not None
        except DAMAGED_RECORD_ERRORS:
            return False


@contextlib.contextmanager
def exclusive(path: Path) -> Iterator[None]:
    """Hold ``path``'s lock for a repair; refuse a file whose recorder holds it."""
    with path.open("rb") as stream:
        try:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BagRepairError(f"{path} is being recorded (its recorder holds the lock)") from None
        yield


def rewrite(path: Path) -> int:
    """Rewrite an unfinished MCAP file as a finished one; return the messages it keeps."""
    partial = path.with_name(f".{path.name}.repairing")
    channels: dict[int, int] = {}
    schemas: dict[int, int] = {}
    counts: dict[int, int] = {}
    source = McapFile(path)
    try:
        with partial.open("wb") as stream:
            writer = Writer(stream, compression=CompressionType.NONE)
            writer.start(profile=PROFILE, library="vamat_cell bag_repair")
            try:
                for schema, channel, message in source.raw_messages(None):
                    if channel.id not in channels:
                        if schema is not None and schema.id not in schemas:
                            schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                                        schema.data)
                        schema_id = schemas[schema.id] if schema is not None else 0
                        channels[channel.id] = writer.register_channel(
                            channel.topic, channel.message_encoding, schema_id, dict(channel.metadata))
                    writer.add_message(channels[channel.id], message.log_time, message.data,
                                       message.publish_time, message.sequence)
                    counts[channel.id] = counts.get(channel.id, 0) + 1
            except DAMAGED_RECORD_ERRORS as error:
                logger.warning("%s: the rest of the file after a damaged record is lost (%s)", path, error)
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
    finally:
        source.stream.close()
    os.replace(partial, path)
    return sum(counts.values())


def file_info(path: Path) -> BagInfo:
    """Describe a finished MCAP file as ``metadata.yaml`` lists one file."""
    with path.open("rb") as stream:
        summary = SeekingReader(stream).get_summary()
    if summary is None or summary.statistics is None:
        raise BagRepairError(f"{path} has no summary statistics")
    statistics = summary.statistics
    topics = []
    for channel_id, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        offers = yaml.safe_load(channel.metadata.get("offered_qos_profiles") or "[]") or []
        topics.append(TopicRecord(
            name=channel.topic, type_name=schema.name if schema else "",
            type_hash=channel.metadata.get("topic_type_hash", ""),
            qos_profiles=tuple(QosProfile.from_dict(offer) for offer in offers),
            message_count=statistics.channel_message_counts.get(channel_id, 0)))
    empty = statistics.message_count == 0
    return BagInfo(file_name=path.name, topics=tuple(topics),
                   starting_time_ns=0 if empty else statistics.message_start_time,
                   duration_ns=0 if empty else statistics.message_end_time - statistics.message_start_time)


def split_metadata_yaml(infos: Sequence[BagInfo], custom_data: dict[str, str] | None = None) -> str:
    """Return ``metadata.yaml`` of a bag of several files (one ``BagInfo`` each, in order)."""
    documents = [metadata_document(info)[INFO] for info in infos]
    merged = merged_metadata(documents, [[info.file_name] for info in infos])
    merged["custom_data"] = {**merged.get("custom_data", {}), **(custom_data or {})}
    merged["ros_distro"] = ROS_DISTRO
    return yaml.safe_dump({INFO: merged}, sort_keys=False, default_flow_style=False)


def finish_files(files: Sequence[Path]) -> tuple[list[BagInfo], list[str]]:
    """Rewrite the unfinished ones of ``files``; return every file's info and the names rewritten."""
    repaired = []
    for path in files:
        with exclusive(path):
            if not is_finished(path):
                kept = rewrite(path)
                repaired.append(path.name)
                logger.info("reindexed %s: %d messages", path, kept)
    return [file_info(path) for path in files], repaired


def repair_bag(bag_dir: Path) -> RepairReport:
    """Finish every unfinished file of a bag folder and write its ``metadata.yaml``."""
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagRepairError(f"{bag_dir} is not a bag folder")
    infos, repaired = finish_files(find_mcaps(bag_dir))
    custom_data = {"repaired": "true"} if repaired else {}
    text = split_metadata_yaml(infos, custom_data)
    partial = bag_dir / f".{METADATA_FILE}.partial"
    partial.write_text(text)
    os.replace(partial, bag_dir / METADATA_FILE)
    return RepairReport(bag_dir, tuple(repaired), sum(info.message_count for info in infos))


def unfinished_bags(bag_root: Path) -> list[Path]:
    """Return the bag folders under ``bag_root`` that hold MCAP files but no ``metadata.yaml``."""
    if not Path(bag_root).is_dir():
        return []
    return sorted(folder for folder in Path(bag_root).iterdir()
                  if folder.is_dir() and not (folder / METADATA_FILE).exists() and any(folder.glob("*.mcap")))
