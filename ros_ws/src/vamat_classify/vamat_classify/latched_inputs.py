"""How the classify nodes take the cell's latched inputs, ``cell/episode`` and ``cell/samples/*``.

DDS matches each side of a publisher and a subscriber on its own. A message sent when only the
publisher's side had matched is lost to a volatile subscriber (under load the classifiers' side
can lag by seconds), so the orchestrator and the bag player offer these topics transient local
and the classify nodes request them so; the publishers wait until their side has matched before
the first episode. A node then also gets what was sent before it started, when it is respawned:
that history belongs to episodes it cannot serve any more, and is skipped.
"""

from __future__ import annotations

import time

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: What the classify nodes request: reliable, transient local, room for a few episodes.
LATCHED_INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)


class StartTime:
    """When a node started, to tell live messages from the publisher's history.

    DDS source timestamps are the publisher's system time: across hosts this needs their clocks
    synchronized (NTP, PTP), as a recorded bag's timeline does anyway.
    """

    def __init__(self) -> None:
        self.ns = time.time_ns()

    def predates(self, message_info: dict) -> bool:
        """Whether a message (its rclpy message info) was sent before the node started."""
        return message_info["source_timestamp"] < self.ns
