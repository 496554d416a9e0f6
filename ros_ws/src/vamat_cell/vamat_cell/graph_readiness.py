"""Waiting, bounded, until the nodes that must hear a cell's first episode listen and are matched.

Nodes discover new topics after a while; an episode started before the recorder listens would
be missing from the bag (its ground truth, its service calls), one whose events the fusion node
or whose samples a classifier missed is decided without them. The recorder is awaited on the
orchestrator's own topics and on every topic with a publisher that its parameters say it
records; when decisions are awaited, the fusion node on ``cell/episode`` and, for each modality it
fuses, a classifier (a subscriber other than the recorder) on its samples. The orchestrator's
writers must also have matched every subscriber it sees: a message written before its writer
matched a reader reaches that reader only through DDS's late-joiner path, which Fast DDS does
not always take (eProsima/Fast-DDS#3822); once matched, latched topics reach a reader whose side
of the match lags through the reliable protocol.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.publisher import Publisher

from vamat_cell.core.topic_selection import TopicFilter
from vamat_common.spinning import SpinningThread


@dataclass(frozen=True)
class Listeners:
    """Who must listen before the first episode (an empty node name: nobody of that role)."""

    recorder_node: str
    fusion_node: str  # awaited (with the classifiers of what it fuses) only when decisions are awaited
    timeout_s: float


def wait_for_listeners(
    node: Node,
    spinning: SpinningThread,
    own: Sequence[Publisher],
    samples: Mapping[str, Publisher],
    listeners: Listeners,
) -> None:
    """Return once every listener of ``listeners`` hears ``own`` topics, or warn after the time-out.

    ``samples``: the publisher of each modality's samples, which a classifier must hear.
    """
    recorded = recorder_topics(node, spinning, listeners) if listeners.recorder_node else None
    fused = fused_modalities(node, spinning, listeners, samples) if listeners.fusion_node else ()
    own_topics = {publisher.topic_name: publisher for publisher in own}
    episode_topic = next(iter(own_topics))
    deadline = time.monotonic() + listeners.timeout_s
    while True:
        wanted = []
        if recorded is not None:
            graph_topics = [
                topic
                for topic, types in node.get_topic_names_and_types()
                if len(types) == 1 and recorded.accepts(topic) and node.count_publishers(topic)
            ]
            wanted += [(topic, listeners.recorder_node) for topic in {*own_topics, *graph_topics}]
        if listeners.fusion_node:
            wanted.append((episode_topic, listeners.fusion_node))
        unheard = [(topic, name) for topic, name in wanted if not heard_by(node, topic, name)]
        unheard += [
            (samples[m].topic_name, "a classifier")
            for m in fused
            if not heard_by_other_than(node, samples[m].topic_name, listeners.recorder_node)
        ]
        unmatched = [topic for topic, publisher in own_topics.items() if not matched_all(node, publisher)]
        if not unheard and not unmatched:
            return
        if time.monotonic() > deadline:
            node.get_logger().warning(
                f"not subscribed yet (topic, node): {sorted(unheard)}; not matched "
                f"yet: {sorted(unmatched)}; starting anyway"
            )
            return
        time.sleep(0.05)


def recorder_topics(node: Node, spinning: SpinningThread, listeners: Listeners) -> TopicFilter:
    """Which topics the recorder records, from its parameters (every topic when they cannot be read)."""
    values = remote_parameters(
        node, spinning, listeners.recorder_node, ("exclude_topics", "include_hidden"), listeners.timeout_s
    )
    if values is None:
        return TopicFilter()
    exclude, include_hidden = values
    return TopicFilter(tuple(exclude or ()), bool(include_hidden))


def fused_modalities(
    node: Node, spinning: SpinningThread, listeners: Listeners, samples: Mapping[str, Publisher]
) -> tuple[str, ...]:
    """The modalities the fusion node fuses, from its parameters (every one when they cannot be read)."""
    values = remote_parameters(node, spinning, listeners.fusion_node, ("modalities",), listeners.timeout_s)
    fused = tuple(values[0] or ()) if values is not None else tuple(samples)
    return tuple(m for m in fused if m in samples)


def remote_parameters(
    node: Node, spinning: SpinningThread, node_name: str, names: tuple[str, ...], timeout_s: float
) -> list[Any] | None:
    """Return a remote node's parameters, or None (with a warning) when they cannot be read."""
    client = AsyncParameterClient(node, node_name)
    try:
        if not client.wait_for_services(timeout_sec=timeout_s):
            raise TimeoutError("its parameter services did not appear")
        return [remote_parameter(client, spinning, name, timeout_s) for name in names]
    except TimeoutError as error:
        node.get_logger().warning(
            f"cannot read the parameters of '{node_name}' ({error}); waiting as if they were the defaults"
        )
        return None


def remote_parameter(
    client: AsyncParameterClient, spinning: SpinningThread, name: str, timeout_s: float
) -> Any:
    """Return a remote node's parameter; None when it is declared without a value (or not at all).

    One name per request: a parameter without a value empties the answer for every name asked.
    """
    future = client.get_parameters([name])
    if not spinning.wait_for(future, timeout_s):
        raise TimeoutError(f"no answer for '{name}' within {timeout_s} s")
    values = future.result().values
    return parameter_value_to_python(values[0]) if values else None


def endpoints(infos: Sequence[Any], node_name: str = "") -> frozenset[bytes]:
    """The endpoint ids of a topic's publishers or subscriptions (``node.get_*_info_by_topic``),
    only those of ``node_name`` when given: a respawned node's endpoints are new ones."""
    return frozenset(bytes(i.endpoint_gid) for i in infos if not node_name or i.node_name == node_name)


def heard_by(node: Node, topic: str, node_name: str) -> bool:
    return any(info.node_name == node_name for info in node.get_subscriptions_info_by_topic(topic))


def heard_by_other_than(node: Node, topic: str, node_name: str) -> bool:
    return any(info.node_name != node_name for info in node.get_subscriptions_info_by_topic(topic))


def matched_all(node: Node, publisher: Publisher) -> bool:
    """Whether a writer has matched every subscriber of its topic that the graph shows."""
    return publisher.get_subscription_count() >= len(
        node.get_subscriptions_info_by_topic(publisher.topic_name)
    )
