"""The cell's topics in a bag: which role each plays, which type it must carry, and the check of both.

A bag from a stranger may carry anything under any name. Before the messages of a cell topic
are decoded (a replay, a dataset) or its type's Python class is imported (the bag player), its
channel is checked: a known cell topic must carry the cell's type, and every type must be an
installed interface whose definition the bag holds unchanged (``check_recorded_type``). A
channel that fails is refused with one line naming the topic and the type.
"""

from __future__ import annotations

from collections.abc import Iterable

from mcap.records import Channel, Schema

from vamat_bag.message_definitions import MessageDefinitionError, MessageDefinitionSource, check_recorded_type
from vamat_bag.reader import BagReadError
from vamat_common.vocabulary import Modality

#: The type each role's topic carries (vamat_msgs), the modalities' samples included.
ROLE_TYPES: dict[str, str] = {
    "episode": "vamat_msgs/msg/EpisodeEvent",
    "label": "vamat_msgs/msg/MaterialLabel",
    "object": "vamat_msgs/msg/ObjectInfo",
    **{modality.value: "vamat_msgs/msg/Sample" for modality in Modality},
}
#: Topic name endings of the roles, in any namespace.
ROLE_TOPICS: dict[str, str] = {
    "episode": "cell/episode",
    "label": "scene/ground_truth",
    "object": "scene/object",
    **{modality.value: modality.sample_topic for modality in Modality},
}


class ForeignChannelError(BagReadError):
    """A channel a cell reader would decode carries a type it must not trust (a bag it cannot read)."""


def topic_role(topic: str) -> str | None:
    """Return "episode", "label", "object" or the modality of a cell topic, in any namespace; else None."""
    name = "/" + topic.strip("/")
    return next((role for role, ending in ROLE_TOPICS.items() if name.endswith(f"/{ending}")), None)


def check_channel(schema: Schema | None, channel: Channel, source: MessageDefinitionSource, *,
                  exact: bool = True) -> None:
    """Refuse a channel whose type is not the cell's (for a cell topic) or not an installed interface.

    ``exact`` as in ``check_recorded_type``: a replay needs the installed definition, a reader
    that decodes with the bag's own schema only the installed fields.
    """
    if schema is None:
        raise ForeignChannelError(f"{channel.topic}: no schema (its type is unknown)")
    expected = ROLE_TYPES.get(topic_role(channel.topic) or "")
    if expected is not None and schema.name != expected:
        raise ForeignChannelError(f"{channel.topic} carries {schema.name!r}, not the cell's {expected}")
    try:
        check_recorded_type(schema.name, schema.data.decode(errors="replace"), source, exact=exact)
    except MessageDefinitionError as error:
        raise ForeignChannelError(f"{channel.topic} carries {schema.name!r}: {error}") from None


def check_channels(channels: Iterable[tuple[Schema | None, Channel]], topics: Iterable[str], *,
                   exact: bool = True) -> None:
    """Check the channel of each of ``topics`` once (a split bag repeats its channels per file)."""
    wanted, source, seen = set(topics), MessageDefinitionSource(), set()
    for schema, channel in channels:
        if channel.topic in wanted and (channel.topic, schema.name if schema else "") not in seen:
            seen.add((channel.topic, schema.name if schema else ""))
            check_channel(schema, channel, source, exact=exact)
