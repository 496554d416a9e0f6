"""Waiting for ``fusion/decision``: one board that the subscription posts to and a run waits on.

The orchestrator waits for each episode's decision before the next episode, and the bag player
before it replays the next one, so that a run as fast as possible decides what a paced one would.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

#: How often a wait for a decision looks whether the node that would send it is still there, s.
DECIDER_CHECK_S = 0.25


class DecisionBoard:
    """Decisions by episode id, posted by a subscription callback and awaited by another thread."""

    def __init__(self) -> None:
        self._decisions: dict[str, Any] = {}
        self._arrived = threading.Condition()
        self._closed = False

    def post(self, episode_id: str, decision: Any) -> None:
        with self._arrived:
            self._decisions[episode_id] = decision
            self._arrived.notify_all()

    def close(self) -> None:
        """No decision will come any more (the node shuts down): wake every waiter now."""
        with self._arrived:
            self._closed = True
            self._arrived.notify_all()

    @property
    def closed(self) -> bool:
        return self._closed

    def wait(self, episode_id: str, timeout_s: float, gone: Callable[[], bool] | None = None) -> Any | None:
        """Return the episode's decision once posted, or None after ``timeout_s``, once closed, or
        once ``gone()`` says the node that would decide went away (looked at every ``DECIDER_CHECK_S``)."""
        deadline = time.monotonic() + timeout_s
        with self._arrived:
            while episode_id not in self._decisions and not self._closed:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (gone is not None and gone()):
                    return None
                self._arrived.wait(min(remaining, DECIDER_CHECK_S) if gone is not None else remaining)
            return self._decisions.get(episode_id)
