"""Calling a sensing service until it succeeds: one retry policy, one way to sort an answer.

A call succeeds when the service answers in time with ``success`` true. Otherwise it is tried
again, with an exponential back-off, up to ``max_attempts`` times: an object not yet announced
to a node takes milliseconds to arrive, a respawning node is awaited by ``wait_for_service``.
``answers`` keeps up to ``depth`` requests waiting at the server, so that it never idles while
the caller handles an answer; a queued request that failed is called again under the same
policy. The client is anything with rclpy's client methods (``ServiceClient``), so the policy is
tested without ROS.

A request whose server dies is lost (DDS does not hand it to the respawned server). Given
``servers`` (how many servers the graph shows), a wait looks every ``SERVER_CHECK_S``: when the
count falls to 0 (the dead server's lease ended) or rises above the count at sending (the new
server came up first), the request is sent again at once instead of after the full time-out.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

#: How often a wait for an answer looks whether the server it was sent to is still there, s.
SERVER_CHECK_S = 0.25
#: The reason of a request whose server went away while it waited.
LOST = "lost: its server went away (a crash?)"

class EpisodeAbortedError(RuntimeError):
    """A service kept failing, or another modality gave up; the message says which and why."""


class ServiceFuture(Protocol):
    def done(self) -> bool: ...
    def result(self) -> Any: ...
    def exception(self) -> BaseException | None: ...


class ServiceClient(Protocol):
    """The part of an rclpy client that calling with retries needs."""

    def wait_for_service(self, timeout_sec: float) -> bool: ...
    def service_is_ready(self) -> bool: ...
    def call_async(self, request: Any) -> ServiceFuture: ...
    def remove_pending_request(self, future: ServiceFuture) -> None: ...


@dataclass(frozen=True)
class RetryPolicy:
    timeout_s: float  # longest wait for the service to appear, and for one answer
    max_attempts: int
    retry_delay_s: float  # the first back-off; it doubles with every attempt

    def __post_init__(self) -> None:
        if self.timeout_s <= 0 or self.max_attempts < 1 or self.retry_delay_s < 0:
            raise ValueError("timeout_s > 0, max_attempts >= 1 and retry_delay_s >= 0 are needed")


def failure(future: ServiceFuture | None, answered: bool, timeout_s: float) -> str | None:
    """Say why a call failed (None: it succeeded); ``answered``: whether the future completed in time."""
    if future is None:
        return "not available"
    if not answered:
        return f"did not answer within {timeout_s} s"
    if future.result() is None:
        return f"call failed: {future.exception()}"
    if not getattr(future.result(), "success", True):
        return str(future.result().message)
    return None


@dataclass(frozen=True)
class Pending:
    """A request sent: its future and how many servers there were when it went out."""

    future: ServiceFuture
    servers: int


class RetryingCaller:
    """Calls one service under a retry policy; gives up at once when ``aborting`` is set."""

    def __init__(
        self,
        service: str,
        client: ServiceClient,
        policy: RetryPolicy,
        wait_for: Callable[[ServiceFuture, float], bool],
        aborting: threading.Event,
        warn: Callable[[str], None],
        servers: Callable[[], int] | None = None,
    ) -> None:
        """``wait_for(future, timeout_s)`` blocks until the future is done (False on time-out).

        ``servers()`` counts the service's servers in the graph (None: a lost request is only
        noticed at its time-out).
        """
        self.service = service
        self._client = client
        self._policy = policy
        self._wait_for = wait_for
        self._aborting = aborting
        self._warn = warn
        self._servers = servers

    def call(self, request: Any) -> Any:
        """Return the successful response to ``request``; raise EpisodeAbortedError when it keeps failing."""
        reason = ""
        for attempt in range(1, self._policy.max_attempts + 1):
            self._check_abort()
            pending = None
            if self._client.wait_for_service(timeout_sec=self._policy.timeout_s):
                pending = self._send(request)
            answer, reason = self._settle(pending)
            if reason is None:
                return answer
            self._warn(f"attempt {attempt}/{self._policy.max_attempts}: {self.service}: {reason}")
            if attempt < self._policy.max_attempts and reason != LOST:  # lost: wait_for_service waits
                time.sleep(self._policy.retry_delay_s * 2 ** (attempt - 1))
        raise EpisodeAbortedError(f"{self.service}: {reason}")

    def answers(self, requests: Sequence[Any], depth: int) -> Iterator[Any]:
        """Yield each request's successful response, in order, with up to ``depth`` requests queued."""
        if depth <= 1:
            yield from (self.call(request) for request in requests)
            return
        waiting = iter(requests)
        queued: deque[tuple[Any, Pending | None]] = deque()  # (request, pending; None: call again)

        def top_up() -> None:
            while len(queued) < depth and (request := next(waiting, None)) is not None:
                ready = self._client.service_is_ready()
                queued.append((request, self._send(request) if ready else None))

        top_up()
        while queued:
            request, pending = queued.popleft()
            self._check_abort()
            answer, reason = self._settle(pending) if pending is not None else (None, "")
            if reason and pending is not None and not pending.future.done():  # the server is gone
                for index, (other, other_pending) in enumerate(queued):
                    if other_pending is not None:
                        self._client.remove_pending_request(other_pending.future)
                    queued[index] = (other, None)
            if reason:
                self._warn(f"queued {self.service} request: {reason}; calling it again")
            top_up()
            yield answer if reason is None else self.call(request)

    def _send(self, request: Any) -> Pending:
        servers = self._servers() if self._servers is not None else 0
        return Pending(self._client.call_async(request), servers)

    def _settle(self, pending: Pending | None) -> tuple[Any, str | None]:
        """Wait for a call's answer; return (response, None) on success, else (None, the reason)."""
        if pending is None:
            return None, failure(None, False, self._policy.timeout_s)
        answered, lost = self._wait(pending)
        if not answered:
            self._client.remove_pending_request(pending.future)
        reason = LOST if lost else failure(pending.future, answered, self._policy.timeout_s)
        return (pending.future.result(), None) if reason is None else (None, reason)

    def _wait(self, pending: Pending) -> tuple[bool, bool]:
        """Wait until the answer comes, the time-out passes or the server goes away: (answered, lost)."""
        if self._servers is None:
            return self._wait_for(pending.future, self._policy.timeout_s), False
        deadline = time.monotonic() + self._policy.timeout_s
        while not self._wait_for(pending.future, min(SERVER_CHECK_S, self._policy.timeout_s)):
            servers = self._servers()
            if servers == 0 or servers > pending.servers:
                return False, True
            if time.monotonic() >= deadline:
                return False, False
        return True, False

    def _check_abort(self) -> None:
        if self._aborting.is_set():
            raise EpisodeAbortedError(f"{self.service} not called: another modality aborted the episode")
