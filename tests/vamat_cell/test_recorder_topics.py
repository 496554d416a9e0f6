"""Which topics the recorder records and the QoS it asks for (plain rules, no ROS)."""

from __future__ import annotations

import pytest

from vamat_bag.metadata import QosProfile
from vamat_cell.core.topic_selection import SubscriptionQos, TopicFilter, adapted_qos


@pytest.mark.parametrize(("topic", "topic_filter", "recorded"), [
    ("/camera/color/image_raw", TopicFilter(), True),
    ("/scene/load_object/_service_event", TopicFilter(), True),
    ("/_hidden/topic", TopicFilter(), False),
    ("/node/_private", TopicFilter(include_hidden=True), True),
    ("/rosout", TopicFilter(exclude_patterns=("^/rosout$",)), False),
    ("/scene/load_object/_service_event", TopicFilter(exclude_patterns=("_service_event$",)), False),
    ("/camera/depth/image_rect_raw", TopicFilter(exclude_patterns=("^/rosout$", "depth")), False),
])
def test_topic_filter(topic: str, topic_filter: TopicFilter, recorded: bool) -> None:
    assert topic_filter.accepts(topic) == recorded


def test_a_bad_exclude_pattern_is_refused() -> None:
    with pytest.raises(ValueError, match="not a regular expression"):
        TopicFilter(exclude_patterns=("([",))


@pytest.mark.parametrize(("offers", "expected"), [
    ([QosProfile()], SubscriptionQos("reliable", "volatile")),
    ([QosProfile(durability="transient_local")] * 2, SubscriptionQos("reliable", "transient_local")),
    ([QosProfile(durability="transient_local"), QosProfile()], SubscriptionQos("reliable", "volatile")),
    ([QosProfile(), QosProfile(reliability="best_effort")], SubscriptionQos("best_effort", "volatile")),
    ([], SubscriptionQos("best_effort", "volatile")),
])
def test_adapted_qos_matches_every_publisher(offers: list[QosProfile], expected: SubscriptionQos) -> None:
    assert adapted_qos(offers) == expected
