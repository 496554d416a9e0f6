"""How the classify nodes tell live messages of ``cell/episode`` and ``cell/samples/*`` from history.

Those topics are latched (``vamat_common.qos.CELL_STREAM``), so a node also gets what was sent
before it started when it is respawned: that history belongs to episodes it cannot serve any
more, and is skipped.
"""

from __future__ import annotations

import time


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
