"""rosbag2's bag description: offered QoS profiles and ``metadata.yaml`` (bagfile version 9).

Both are YAML written the way Jazzy's rosbag2 writes them, so that ``ros2 bag info``/``play``
on a real install and rosbags read a vamat bag like one of their own. Version 9 stores QoS
enums as lower-case names (``keep_last``, ``reliable``, ``transient_local``, ``automatic``) and
durations as ``{sec, nsec}``; ``type_description_hash`` per topic exists since version 7.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import yaml

#: The bagfile information version Jazzy writes.
BAG_VERSION = 9
ROS_DISTRO = "jazzy"
#: rmw's "infinite" duration (RMW_DURATION_INFINITE), in nanoseconds.
INFINITE_NS = 9_223_372_036_854_775_807
_NS_PER_S = 1_000_000_000

HISTORY_KINDS = ("system_default", "keep_last", "keep_all", "unknown", "best_available")
RELIABILITY_KINDS = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY_KINDS = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS_KINDS = ("system_default", "automatic", "manual_by_topic", "unknown", "best_available")


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, as rosbag2 records it (graph discovery knows no history depth)."""

    history: str = "unknown"  # one of HISTORY_KINDS
    depth: int = 0
    reliability: str = "reliable"  # one of RELIABILITY_KINDS
    durability: str = "volatile"  # one of DURABILITY_KINDS
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"  # one of LIVELINESS_KINDS
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, kinds in (("history", HISTORY_KINDS), ("reliability", RELIABILITY_KINDS),
                            ("durability", DURABILITY_KINDS), ("liveliness", LIVELINESS_KINDS)):
            if getattr(self, name) not in kinds:
                raise ValueError(f"QoS {name} {getattr(self, name)!r} is not one of {kinds}")

    @classmethod
    def from_dict(cls, entry: Mapping[str, object]) -> QosProfile:
        """Read a profile back from rosbag2's version 9 layout (what ``to_dict`` writes)."""
        def nanoseconds(key: str) -> int:
            value = entry.get(key)
            if not isinstance(value, Mapping):
                return INFINITE_NS
            return int(value.get("sec", 0)) * _NS_PER_S + int(value.get("nsec", 0))

        return cls(history=str(entry.get("history", "unknown")), depth=int(entry.get("depth", 0)),
                   reliability=str(entry.get("reliability", "reliable")),
                   durability=str(entry.get("durability", "volatile")),
                   deadline_ns=nanoseconds("deadline"), lifespan_ns=nanoseconds("lifespan"),
                   liveliness=str(entry.get("liveliness", "automatic")),
                   liveliness_lease_duration_ns=nanoseconds("liveliness_lease_duration"),
                   avoid_ros_namespace_conventions=bool(entry.get("avoid_ros_namespace_conventions", False)))

    def to_dict(self) -> dict[str, object]:
        """Return the profile in rosbag2's version 9 layout (key order included)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }


def qos_profiles_yaml(profiles: Sequence[QosProfile]) -> str:
    """Return the ``offered_qos_profiles`` string of an MCAP channel (empty when none are known)."""
    if not profiles:
        return ""
    return _dump([profile.to_dict() for profile in profiles]).rstrip("\n")


@dataclass(frozen=True)
class TopicRecord:
    """One recorded topic and what the bag holds of it."""

    name: str
    type_name: str
    type_hash: str  # RIHS01_<hex>
    qos_profiles: tuple[QosProfile, ...] = ()
    message_count: int = 0


@dataclass(frozen=True)
class BagInfo:
    """What ``metadata.yaml`` describes: one MCAP file and its topics."""

    file_name: str  # relative to the bag directory
    topics: tuple[TopicRecord, ...]
    starting_time_ns: int  # log time of the first message, 0 when there is none
    duration_ns: int  # last minus first log time
    custom_data: Mapping[str, str] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(topic.message_count for topic in self.topics)


def metadata_document(info: BagInfo) -> dict[str, object]:
    """Return ``metadata.yaml``'s content as rosbag2 Jazzy lays it out."""
    def starting_time() -> dict[str, int]:  # a fresh dict each time, so YAML writes no aliases
        return {"nanoseconds_since_epoch": info.starting_time_ns}

    def duration() -> dict[str, int]:
        return {"nanoseconds": info.duration_ns}

    return {
        "rosbag2_bagfile_information": {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": duration(),
            "starting_time": starting_time(),
            "message_count": info.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": topic.name,
                        "type": topic.type_name,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [profile.to_dict() for profile in topic.qos_profiles],
                        "type_description_hash": topic.type_hash,
                    },
                    "message_count": topic.message_count,
                }
                for topic in info.topics
            ],
            # MCAP compresses chunks itself; rosbag2's file/message compression stays off.
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [info.file_name],
            "files": [{
                "path": info.file_name,
                "starting_time": starting_time(),
                "duration": duration(),
                "message_count": info.message_count,
            }],
            "custom_data": dict(info.custom_data),
            "ros_distro": ROS_DISTRO,
        }
    }


def metadata_yaml(info: BagInfo) -> str:
    """Return the text of ``metadata.yaml``."""
    return _dump(metadata_document(info))


def _duration(nanoseconds: int) -> dict[str, int]:
    return {"sec": nanoseconds // _NS_PER_S, "nsec": nanoseconds % _NS_PER_S}


def _dump(document: object) -> str:
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False)
