"""Decide which discovered topics the recorder records, and with which QoS it subscribes.

Kept apart from the node so the rules are plain functions: every topic by default, hidden
ones (a name part starting with ``_``) only when asked, service event topics
(``<service>/_service_event``) always, and nothing that an exclude pattern matches.
The QoS follows rosbag2's adaptation to the publishers' offers: reliable and transient local
only when every publisher offers it, so that no publisher is left unmatched.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from vamat_bag.metadata import QosProfile

SERVICE_EVENT_SUFFIX = "/_service_event"


def is_service_event_topic(topic: str) -> bool:
    """Whether ``topic`` carries service introspection events."""
    return topic.endswith(SERVICE_EVENT_SUFFIX)


def is_hidden(topic: str) -> bool:
    """Whether any part of ``topic`` starts with ``_`` (ROS 2's hidden-name convention)."""
    return any(part.startswith("_") for part in topic.split("/") if part)


@dataclass(frozen=True)
class TopicFilter:
    """Which topic names to record."""

    exclude_patterns: tuple[str, ...] = ()  # regular expressions, searched in the full topic name
    include_hidden: bool = False  # record hidden topics other than service events too

    def __post_init__(self) -> None:
        for pattern in self.exclude_patterns:
            try:
                re.compile(pattern)
            except re.error as error:
                raise ValueError(f"exclude pattern {pattern!r} is not a regular expression: {error}") \
                    from None

    def accepts(self, topic: str) -> bool:
        """Whether ``topic`` is to be recorded."""
        if any(re.search(pattern, topic) for pattern in self.exclude_patterns):
            return False
        return self.include_hidden or is_service_event_topic(topic) or not is_hidden(topic)


@dataclass(frozen=True)
class SubscriptionQos:
    """What the recorder requests of a topic (history is always keep-last of the configured depth)."""

    reliability: str  # "reliable" or "best_effort"
    durability: str  # "transient_local" or "volatile"


def adapted_qos(offers: Sequence[QosProfile]) -> SubscriptionQos:
    """Return the QoS that matches every offer and keeps the most each one gives.

    A reliable request does not match a best-effort publisher, and a transient-local request
    does not match a volatile one; asking for the stronger policy only when all publishers
    offer it records every publisher and still receives latched data.
    """
    reliable = bool(offers) and all(offer.reliability == "reliable" for offer in offers)
    latched = bool(offers) and all(offer.durability == "transient_local" for offer in offers)
    return SubscriptionQos("reliable" if reliable else "best_effort",
                           "transient_local" if latched else "volatile")
