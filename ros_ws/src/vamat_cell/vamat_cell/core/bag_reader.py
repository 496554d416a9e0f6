"""Read a vamat bag back as decoded messages, without rclpy or the interface packages installed.

mcap's reader walks the file (indexed when it was closed, linearly up to the last complete
chunk when the recorder was killed); rosbags decodes the CDR with a typestore built from the
bag's own schemas, so vamat_msgs types decode anywhere. This is what the bag player and the
offline datasets use.

rosbags' msg parser names every type ``pkg/msg/T``; the service parts a ``pkg/srv/S_Event``
schema defines are renamed back to ``pkg/srv/...``, so the registered types keep their ROS
names and their RIHS01 hashes match the recorded ``topic_type_hash``.
"""

from __future__ import annotations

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

from vamat_cell.core.bag_writer import PROFILE
from vamat_cell.core.message_definitions import SCHEMA_ENCODING, InterfaceType

logger = logging.getLogger(__name__)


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


def find_mcap(path: Path) -> Path:
    """Return the MCAP file of a bag directory, or ``path`` itself when it is one."""
    path = Path(path)
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap")) if path.is_dir() else []
    if len(files) != 1:
        found = ", ".join(file.name for file in files) or "none"
        raise BagReadError(f"{path} is not a bag: want one .mcap file in it, found {found}")
    return files[0]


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


class BagReader:
    """An open bag: ``topics`` and ``messages()``; use as a context manager or call ``close()``."""

    def __init__(self, path: Path) -> None:
        self.path = find_mcap(path)
        self._stream: BinaryIO = self.path.open("rb")
        self.typestore = get_typestore(Stores.EMPTY)
        self._registered: set[int] = set()
        try:
            self._reader = SeekingReader(self._stream)
            header = self._reader.get_header()
            try:
                self.summary = self._reader.get_summary()
            except (McapError, ValueError, EOFError) as error:
                logger.warning("%s was not closed (%s); reading up to its last complete chunk",
                               self.path, error)
                self.summary = None
        except BaseException:
            self._stream.close()
            raise
        if header.profile != PROFILE:
            self._stream.close()
            raise BagReadError(f"{self.path} has MCAP profile {header.profile!r}, want {PROFILE!r}")

    @property
    def complete(self) -> bool:
        """Whether the file was closed properly (it has a summary)."""
        return self.summary is not None

    @property
    def topics(self) -> dict[str, str]:
        """Map every topic of the bag to its type name."""
        if self.summary is not None:
            schemas = self.summary.schemas
            return {channel.topic: schemas[channel.schema_id].name
                    for channel in self.summary.channels.values()}
        return {channel.topic: schema.name for schema, channel, _ in self._raw_messages(None)
                if schema is not None}

    def messages(self, topics: Collection[str] | None = None) -> Iterator[BagMessage]:
        """Yield the messages of ``topics`` (all when None) in log-time order when indexed."""
        for schema, channel, message in self._raw_messages(topics):
            if schema is None:
                raise BagReadError(f"{self.path}: topic {channel.topic} has no schema")
            self._register(schema)
            try:
                decoded = self.typestore.deserialize_cdr(message.data, schema.name)
            except Exception as error:  # rosbags raises several types for malformed CDR
                raise BagReadError(
                    f"{self.path}: cannot decode a {schema.name} on {channel.topic}: {error}") from error
            yield BagMessage(channel.topic, schema.name, message.log_time, message.publish_time, decoded)

    def _raw_messages(self, topics: Collection[str] | None) -> Iterator[tuple[Schema | None, Channel, Any]]:
        if self.summary is not None:
            yield from self._reader.iter_messages(topics=topics)
            return
        self._stream.seek(0)
        try:
            yield from NonSeekingReader(self._stream).iter_messages(topics=topics, log_time_order=False)
        except (McapError, EOFError) as error:
            logger.warning("%s ends in an incomplete record: %s", self.path, error)

    def _register(self, schema: Schema) -> None:
        if schema.id in self._registered:
            return
        self.typestore.register(schema_types(schema))
        self._registered.add(schema.id)

    def close(self) -> None:
        self._stream.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
