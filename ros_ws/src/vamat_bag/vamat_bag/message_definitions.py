"""Look up the full ``ros2msg`` definition and RIHS01 hash of a ROS 2 type, as rosbag2 does.

A bag stores, per channel, the type's ``.msg`` text followed by the text of every type it
depends on, so that a reader without the interface packages (rosbags, Foxglove, mcap-ros2)
can decode it. The layout is rosbag2's (``LocalMessageDefinitionSource``): the top-level
text, then for every dependency, depth first and each once, a newline, a line of 80 ``=``,
``MSG: pkg/Type`` and that type's original text (comments kept).

Service event types (``pkg/srv/X_Event``) have no file of their own: rosbag2 stores the
``.srv`` text for them, which most readers cannot decode. They are written here as the message
rosidl generates (``service_msgs/ServiceEventInfo info``, ``pkg/X_Request[<=1] request``,
``pkg/X_Response[<=1] response``) with the request and response halves of the ``.srv`` as
dependencies ``MSG: pkg/X_Request`` and ``MSG: pkg/X_Response``.

Files are found through the ament index (``AMENT_PREFIX_PATH``): ``share/<pkg>/msg/T.msg``,
``share/<pkg>/srv/S.srv`` and the ``.json`` type descriptions Jazzy's rosidl installs beside
them, which hold the RIHS01 hashes.

A type name in a bag is data, never a module path: ``check_recorded_type`` refuses a name that
is not a well-formed interface name of an installed interface package, or whose recorded
definition is not the installed one, and ``resolve_message_class`` imports only the Python module
of an installed interface package that defines the type.
"""

from __future__ import annotations

import importlib
import json
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rosbags.typesys import get_types_from_msg

#: The line between two definitions, exactly as rosbag2 writes it.
SEPARATOR = "=" * 80
#: MCAP schema encoding of a ``.msg``-style definition.
SCHEMA_ENCODING = "ros2msg"
#: Suffixes of the message types rosidl derives from a service ``S``.
SERVICE_PARTS = ("_Request", "_Response", "_Event")

_PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# The field type at the start of a definition line: "pkg/Type" or "Type", before any array
# or bound suffix; comment, constant and blank lines yield nothing or a primitive.
_FIELD_TYPE = re.compile(r"^\s*(?:([A-Za-z0-9_]+)/)?([A-Za-z0-9_]+)")
_NAME_PARTS = 3
#: REP 144 package names: lower case letters, digits and single underscores, a letter first.
PACKAGE_NAME = re.compile(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)*")
#: rosidl type names: CamelCase letters and digits, a capital first.
TYPE_NAME = re.compile(r"[A-Z][A-Za-z0-9]*")


class MessageDefinitionError(LookupError):
    """A type name is malformed, or its interface files are not installed."""


@dataclass(frozen=True)
class InterfaceType:
    """A ROS 2 interface type name split into its parts: ``package/kind/name``."""

    package: str
    kind: str  # "msg" or "srv" (service request, response and event types live under srv)
    name: str

    @classmethod
    def parse(cls, type_name: str) -> InterfaceType:
        """Split ``pkg/msg/T`` or ``pkg/srv/S_Event``; reject anything else."""
        parts = type_name.split("/")
        if len(parts) != _NAME_PARTS or parts[1] not in ("msg", "srv") or not all(parts):
            raise MessageDefinitionError(
                f"not a ROS 2 message type name (want pkg/msg/Type or pkg/srv/Service_Event): {type_name!r}"
            )
        kind_ok = parts[1] == "msg" or parts[2].endswith(SERVICE_PARTS)
        if not kind_ok:
            raise MessageDefinitionError(
                f"{type_name!r} names a service, not one of its messages ({', '.join(SERVICE_PARTS)})"
            )
        stem = parts[2] if parts[1] == "msg" else cls(*parts).service_name
        if not PACKAGE_NAME.fullmatch(parts[0]) or not TYPE_NAME.fullmatch(stem):
            raise MessageDefinitionError(f"not a well-formed ROS 2 interface name: {type_name!r} "
                                         "(REP 144 package, CamelCase type)")
        return cls(*parts)

    def __str__(self) -> str:
        return f"{self.package}/{self.kind}/{self.name}"

    @property
    def short_name(self) -> str:
        """The name as dependencies are written in schemas and fields: ``pkg/Type``."""
        return f"{self.package}/{self.name}"

    @property
    def service_name(self) -> str:
        """For a service part ``S_Request``/``S_Response``/``S_Event``: ``S``."""
        return next(self.name[: -len(suffix)] for suffix in SERVICE_PARTS if self.name.endswith(suffix))


@dataclass(frozen=True)
class MessageDefinition:
    """What a bag stores to describe one channel's type."""

    type_name: str  # pkg/msg/T or pkg/srv/S_Event
    encoding: str  # the MCAP schema encoding, always "ros2msg"
    text: str  # the full definition: top-level text then every dependency once
    type_hash: str  # RIHS01_<hex> from the installed type description

    @property
    def data(self) -> bytes:
        """The schema data as MCAP stores it."""
        return self.text.encode()


def package_share(package: str) -> Path:
    """Return ``share/<package>`` of the prefix on ``AMENT_PREFIX_PATH`` that provides it."""
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError) as error:
        raise MessageDefinitionError(
            f"package {package!r} is not in the ament index (AMENT_PREFIX_PATH): {error}"
        ) from None


def parse_dependencies(text: str, package: str) -> list[str]:
    """Return the non-primitive field types of a ``.msg`` text as sorted ``pkg/Type`` names.

    A type without a package belongs to ``package``, as in rosidl. Sorted and deduplicated
    like rosbag2's ``std::set``, so the definitions come out in the same order.
    """
    dependencies = set()
    for line in text.splitlines():
        match = _FIELD_TYPE.match(line)
        if match is None or match.group(2) in _PRIMITIVE_TYPES:
            continue
        dependencies.add(f"{match.group(1) or package}/{match.group(2)}")
    return sorted(dependencies)


def split_service(text: str) -> tuple[str, str]:
    """Split a ``.srv`` text at its ``---`` line into request and response texts."""
    lines = text.splitlines(keepends=True)
    for index, line in enumerate(lines):
        if line.strip() == "---":
            return "".join(lines[:index]), "".join(lines[index + 1:])
    raise MessageDefinitionError("a .srv text has no '---' line between request and response")


def event_text(interface: InterfaceType) -> str:
    """Return the message text rosidl generates for ``pkg/srv/S_Event``.

    The parts are qualified (``pkg/S_Request``) although they share the package: rosbags
    resolves an unqualified name inside ``pkg/srv/...`` to ``pkg/srv/msg/...``, which would
    not match the ``MSG: pkg/S_Request`` definition that follows.
    """
    service = f"{interface.package}/{interface.service_name}"
    return (
        "service_msgs/ServiceEventInfo info\n"
        f"{service}_Request[<=1] request\n"
        f"{service}_Response[<=1] response\n"
    )


class MessageDefinitionSource:
    """Build and cache full message definitions from the installed interface files."""

    def __init__(self) -> None:
        self._cache: dict[str, MessageDefinition] = {}

    def get(self, type_name: str) -> MessageDefinition:
        """Return the definition of ``pkg/msg/T`` or ``pkg/srv/S_Event`` (``_Request``, ``_Response``)."""
        if type_name not in self._cache:
            interface = InterfaceType.parse(type_name)
            self._cache[type_name] = MessageDefinition(
                type_name=type_name,
                encoding=SCHEMA_ENCODING,
                text=self._full_text(interface),
                type_hash=type_hash(interface),
            )
        return self._cache[type_name]

    def _full_text(self, root: InterfaceType) -> str:
        seen: set[str] = set()

        def append_recursive(interface: InterfaceType) -> str:
            text = own_text(interface)
            for dependency in parse_dependencies(text, interface.package):
                if dependency in seen:
                    continue
                seen.add(dependency)
                text += f"\n{SEPARATOR}\nMSG: {dependency}\n" + append_recursive(_dependency_type(dependency))
            return text

        return append_recursive(root)


def _dependency_type(short_name: str) -> InterfaceType:
    """Resolve a dependency ``pkg/Type`` to a message, or to a service part when no .msg exists."""
    package, name = short_name.split("/")
    if name.endswith(SERVICE_PARTS[:2]) and not (package_share(package) / "msg" / f"{name}.msg").exists():
        return InterfaceType(package, "srv", name)
    return InterfaceType(package, "msg", name)


@cache
def own_text(interface: InterfaceType) -> str:
    """Return the original text of one type, without its dependencies."""
    share = package_share(interface.package)
    if interface.kind == "msg":
        return _read(share / "msg" / f"{interface.name}.msg")
    if interface.name.endswith("_Event"):
        return event_text(interface)
    request, response = split_service(_read(share / "srv" / f"{interface.service_name}.srv"))
    return request if interface.name.endswith("_Request") else response


@cache
def type_hash(interface: InterfaceType) -> str:
    """Return the ``RIHS01_<hex>`` hash of a type from its installed ``.json`` type description."""
    stem = interface.name if interface.kind == "msg" else interface.service_name
    path = package_share(interface.package) / interface.kind / f"{stem}.json"
    try:
        hashes = json.loads(_read(path))["type_hashes"]
        return next(entry["hash_string"] for entry in hashes if entry["type_name"] == str(interface))
    except (KeyError, TypeError, ValueError, StopIteration):
        raise MessageDefinitionError(f"{path} holds no type hash of {interface}") from None


def _read(path: Path) -> str:
    try:
        return path.read_text()
    except OSError as error:
        raise MessageDefinitionError(f"interface file missing: {path} ({error.strerror})") from None


def installed_interface_file(interface: InterfaceType) -> Path:
    """Return the ``.msg`` or ``.srv`` file that defines ``interface`` in its installed package.

    Raise MessageDefinitionError when the package is not in the ament index or does not define
    the type: then it is not an interface package of this machine, whatever Python module the
    name might also be.
    """
    stem = interface.name if interface.kind == "msg" else interface.service_name
    path = package_share(interface.package) / interface.kind / f"{stem}.{interface.kind}"
    if not path.is_file():
        raise MessageDefinitionError(f"{interface} is not an installed interface ({path} does not exist)")
    return path


def resolve_message_class(type_name: str) -> type:
    """Return the Python class of ``pkg/msg/T`` or ``pkg/srv/S_Event`` of an installed interface package.

    Nothing is imported for a name that is malformed or names no installed interface: the
    module imported is ``<pkg>.<msg|srv>`` of a package whose share defines the type.
    """
    interface = InterfaceType.parse(type_name)
    installed_interface_file(interface)
    try:
        return getattr(importlib.import_module(f"{interface.package}.{interface.kind}"), interface.name)
    except (ImportError, AttributeError) as error:
        raise MessageDefinitionError(f"{type_name}: the installed interface has no Python class ({error})") \
            from None


def structure(text: str, type_name: str) -> dict[str, object]:
    """The fields and constants a definition gives ``type_name`` and every type it depends on.

    Comments, layout, the order of the dependencies and whether names are qualified do not
    count: rosbag2, rosbags and this writer spell the same type differently.
    """
    try:
        return dict(get_types_from_msg(text, type_name))
    except Exception as error:  # rosbags raises several types for a text it cannot parse
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise MessageDefinitionError(f"{type_name}: unreadable definition ({detail})") from None


def check_recorded_type(type_name: str, recorded_text: str, source: MessageDefinitionSource, *,
                        exact: bool = True) -> None:
    """Refuse a type a bag names unless it is an installed interface and the bag holds its definition.

    The name must be well formed and its package an installed interface package that defines
    it; ``exact``, the recorded definition must give every type the installed fields and
    constants (``structure``), as a replay that republishes the bytes as the installed type
    needs; otherwise every installed field must be there with its type (a newer version of the
    interface that grew fields is read with its own schema). A MessageDefinitionError says what
    is wrong. Nothing is imported.
    """
    interface = InterfaceType.parse(type_name)
    installed_interface_file(interface)
    recorded = structure(recorded_text, type_name)
    installed = structure(source.get(type_name).text, type_name)
    if recorded == installed or (not exact and holds_fields(recorded, installed)):
        return
    raise MessageDefinitionError(f"{type_name}: the bag's definition is not the installed one "
                                 "(another version of the interface, or another type under its name)")


def holds_fields(recorded: dict[str, object], installed: dict[str, object]) -> bool:
    """Whether every installed type is recorded with at least the installed fields, of their types."""
    def fields(types: dict[str, object], name: str) -> set[tuple[str, object]]:
        _, declared = types[name]
        return {(field, repr(kind)) for field, kind in declared}

    return all(name in recorded and fields(installed, name) <= fields(recorded, name) for name in installed)
