"""Read a vamat bag back as decoded messages, without rclpy or the interface packages installed.

The one bag reader of vamat: the datasets of the classifiers, the bag player and the reports
read through it. A bag is a folder of one or more MCAP files (a merged pool bag is split into
several) or one .mcap file. mcap's reader walks each file (indexed when it was closed, linearly
up to the last complete chunk when the recorder was killed); the files' messages are merged in
log-time order. rosbags decodes the CDR with a typestore built from the bag's own schemas, so
vamat_msgs types decode anywhere.

rosbags' msg parser names every type ``pkg/msg/T``; the service parts a ``pkg/srv/S_Event``
schema defines are renamed back to ``pkg/srv/...``, so the registered types keep their ROS
names and their RIHS01 hashes match the recorded ``topic_type_hash``.
"""

from __future__ import annotations

import heapq
import logging
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Channel, Schema
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.msg import normalize_msgtype

from vamat_bag.message_definitions import SCHEMA_ENCODING, InterfaceType

logger = logging.getLogger(__name__)

#: The MCAP profile of rosbag2 bags, which vamat writes and reads.
PROFILE = "ros2"


class BagReadError(RuntimeError):
    """A path holds no readable vamat bag, or a message cannot be decoded."""


@dataclass(frozen=True)
class BagMessage:
    """One recorded message, decoded into a rosbags dataclass (fields named as in the .msg)."""

    topic: str
    type_name: str
    log_time_ns: int  # when the recorder received it
    publish_time_ns: int  # when the publisher sent it
    message: Any


def find_mcaps(path: Path) -> list[Path]:
    """Return the MCAP files of a bag folder, in name order (a split bag's order), or ``[path]``."""
    path = Path(path)
    if path.is_file():
        return [path]
    files = sorted(path.glob("*.mcap")) if path.is_dir() else []
    if not files:
        raise BagReadError(f"{path} is not a bag: it holds no .mcap file")
    return files


def service_type_names(type_name: str) -> dict[str, str]:
    """Map the names rosbags gives a service event's types to their ROS names."""
    interface = InterfaceType.parse(type_name)
    if interface.kind != "srv":
        return {}
    service = f"{interface.package}/msg/{interface.service_name}"
    return {
        normalize_msgtype(type_name): type_name,
        f"{service}_Request": f"{interface.package}/srv/{interface.service_name}_Request",
        f"{service}_Response": f"{interface.package}/srv/{interface.service_name}_Response",
    }


def schema_types(schema: Schema) -> dict[str, Any]:
    """Parse an MCAP ``ros2msg`` schema into rosbags type definitions under their ROS names."""
    if schema.encoding != SCHEMA_ENCODING:
        raise BagReadError(f"schema {schema.name} has encoding {schema.encoding!r}, want {SCHEMA_ENCODING!r}")
    types = get_types_from_msg(schema.data.decode(), schema.name)
    names = service_type_names(schema.name)
    return {names.get(name, name): _renamed(definition, names) for name, definition in types.items()}


def _renamed(value: Any, names: dict[str, str]) -> Any:
    """Rename type references inside rosbags' nested-tuple field definitions."""
    if isinstance(value, str):
        return names.get(value, value)
    if isinstance(value, tuple):
        return tuple(_renamed(item, names) for item in value)
    if isinstance(value, list):
        return [_renamed(item, names) for item in value]
    return value


def described(error: BaseException) -> str:
    """An error's message, or its type where it has none (mcap's EndOfFile has none)."""
    return str(error) or type(error).__name__


#: The damage already reported: (file, its size and modification time, the warning).
_WARNED: set[tuple[Path, int, int, str]] = set()


def warn_once(path: Path, message: str, *details: object) -> None:
    """Warn about a damaged file once per process, not at every pass of every reader over it.

    A file that changes (a recorder writes on, a repair finishes it) is warned about again.
    """
    stat = path.stat()
    key = (path.resolve(), stat.st_size, stat.st_mtime_ns, message)
    if key not in _WARNED:
        _WARNED.add(key)
        logger.warning(message, path, *details)


class McapFile:
    """One MCAP file of a bag, open: its summary when it was closed, else None."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.stream: BinaryIO = path.open("rb")
        try:
            self.reader = SeekingReader(self.stream)
            header = self.reader.get_header()
            try:
                self.summary = self.reader.get_summary()
            except (McapError, ValueError, EOFError) as error:
                warn_once(path, "%s was not closed (%s); reading up to its last complete chunk",
                          described(error))
                self.summary = None
        except BaseException:
            self.stream.close()
            raise
        if header.profile != PROFILE:
            self.stream.close()
            raise BagReadError(f"{path} has MCAP profile {header.profile!r}, want {PROFILE!r}")

    def channels(self) -> Iterator[tuple[Schema | None, Channel]]:
        """Every channel with its schema (from the summary, else from the messages, repeated)."""
        if self.summary is not None:
            for channel in self.summary.channels.values():
                yield self.summary.schemas.get(channel.schema_id), channel
            return
        for schema, channel, _ in self.raw_messages(None):
            yield schema, channel

    def raw_messages(self, topics: Collection[str] | None) -> Iterator[tuple[Schema | None, Channel, Any]]:
        if self.summary is not None:
            yield from self.reader.iter_messages(topics=topics)
            return
        self.stream.seek(0)
        try:
            yield from NonSeekingReader(self.stream).iter_messages(topics=topics, log_time_order=False)
        except (McapError, EOFError) as error:
            warn_once(self.path, "%s ends in an incomplete record (%s)", described(error))


class BagReader:
    """An open bag: ``topics`` and ``messages()``; use as a context manager or call ``close()``."""

    def __init__(self, path: Path) -> None:
        self.files: list[McapFile] = []
        try:
            for file in find_mcaps(path):
                self.files.append(McapFile(file))
        except BaseException:
            self.close()
            raise
        self.path = self.files[0].path if len(self.files) == 1 else Path(path)
        self.typestore = get_typestore(Stores.EMPTY)

    @property
    def complete(self) -> bool:
        """Whether every file was closed properly (has a summary)."""
        return all(file.summary is not None for file in self.files)

    @property
    def topics(self) -> dict[str, str]:
        """Map every topic of the bag to its type name."""
        return {channel.topic: schema.name for schema, channel in self.channels() if schema is not None}

    def channels(self) -> Iterator[tuple[Schema | None, Channel]]:
        for file in self.files:
            yield from file.channels()

    def raw_messages(
        self, topics: Collection[str] | None = None
    ) -> Iterator[tuple[Schema | None, Channel, Any]]:
        """Yield (schema, channel, record) of ``topics`` (all when None), the files merged by log time."""
        streams = [file.raw_messages(topics) for file in self.files]
        if len(streams) == 1:
            return streams[0]
        return heapq.merge(*streams, key=lambda item: item[2].log_time)

    def messages(self, topics: Collection[str] | None = None) -> Iterator[BagMessage]:
        """Yield the messages of ``topics`` (all when None), in log-time order when the files are indexed."""
        for schema, channel, record in self.raw_messages(topics):
            yield BagMessage(
                channel.topic,
                schema.name if schema else "",
                record.log_time,
                record.publish_time,
                self.decode(schema, channel, record.data),
            )

    def decode(self, schema: Schema | None, channel: Channel, data: bytes) -> Any:
        """Deserialize one record of ``channel``; refuse a topic without a schema or malformed CDR."""
        if schema is None:
            raise BagReadError(f"{self.path}: topic {channel.topic} has no schema")
        self._register(schema)
        try:
            return self.typestore.deserialize_cdr(data, schema.name)
        except Exception as error:  # rosbags raises several types for malformed CDR
            raise BagReadError(
                f"{self.path}: cannot decode a {schema.name} on {channel.topic}: {error}"
            ) from error

    def _register(self, schema: Schema) -> None:
        if schema.name in self.typestore.fielddefs:
            return
        self.typestore.register(schema_types(schema))

    def close(self) -> None:
        for file in self.files:
            file.stream.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
