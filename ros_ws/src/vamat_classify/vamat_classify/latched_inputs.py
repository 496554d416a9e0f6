"""How the classify nodes tell live messages of ``cell/episode`` and ``cell/samples/*`` from history.

Those topics are latched (``vamat_common.qos.CELL_STREAM``), so a node also gets what was sent
before it started when it is respawned. The fusion node skips that history: the votes sent while
it was down are lost, and the orchestrator aborts the episode. A classifier still classifies the
history samples of the episode started last (``OpenEpisode``): the fusion node waits for their
votes, and the episode is decided with every vote although its classifier crashed during it.
"""

from __future__ import annotations

import time
from typing import Any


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


class OpenEpisode:
    """Which history samples a respawned classifier classifies: those of the last episode started.

    The orchestrator runs one episode at a time, so only the episode it started last can still
    wait for votes. History samples and START events come on two topics in no set order: a
    sample of an episode whose START has not come yet is held until it comes.
    """

    def __init__(self) -> None:
        self.latest: str | None = None
        self._started: set[str] = set()
        self._held: dict[str, list[Any]] = {}

    def started(self, episode_id: str, live: bool) -> list[Any]:
        """An episode's START: return the samples held for it. A live START (a new episode) drops
        the rest, which belong to episodes whose START was never in the history."""
        self.latest = episode_id
        self._started.add(episode_id)
        held = self._held.pop(episode_id, [])
        if live:
            self._held.clear()
        return held

    def admit(self, episode_id: str, sample: Any) -> bool:
        """A history sample: whether to classify it now; a sample of an episode not started yet is held."""
        if episode_id == self.latest:
            return True
        if episode_id not in self._started:
            self._held.setdefault(episode_id, []).append(sample)
        return False
