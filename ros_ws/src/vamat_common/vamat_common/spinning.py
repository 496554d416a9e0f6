"""An executor spinning in a thread of its own, for nodes whose main thread runs a long job.

The orchestrator runs its episodes and the bag player its replay in the main thread, while the
executor serves service answers, decisions and parameter calls.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy.executors import Executor, ExternalShutdownException, ShutdownException
from rclpy.node import Node
from rclpy.task import Future


class SpinningThread:
    """Spins an executor in a thread of its own; other threads wait here for its futures.

    A waiting thread is woken after every callback the executor ran and looks at its future.
    A done callback on the future would cost more: rclpy runs each as one more task, one more
    executor wake (about 1 ms of CPU), for every service answer.
    """

    def __init__(self, executor: Executor) -> None:
        self._executor = executor
        self._progress = threading.Condition()
        self._stopping = threading.Event()  # spin_once returns at once after executor.shutdown()
        self._thread = threading.Thread(target=self._spin, name="executor", daemon=True)
        self._on_stop: list[Callable[[], None]] = []

    def on_stop(self, callback: Callable[[], None]) -> None:
        """Call ``callback`` once the executor has stopped (a signal's shutdown included)."""
        self._on_stop.append(callback)

    def start(self, node: Node) -> None:
        self._executor.add_node(node)
        self._thread.start()

    def _running(self) -> bool:
        return self._executor.context.ok() and not self._stopping.is_set()

    def _spin(self) -> None:
        try:
            while self._running():
                self._executor.spin_once(timeout_sec=0.1)
                with self._progress:
                    self._progress.notify_all()
        except (ShutdownException, ExternalShutdownException):
            pass
        except Exception:
            # A context shut down while the executor built its wait set raises an rcl error.
            if self._executor.context.ok():
                raise
        finally:
            with self._progress:
                self._progress.notify_all()  # waiters learn that nothing will be answered any more
            for callback in self._on_stop:
                callback()

    def wait_for(self, future: Future, timeout_s: float) -> bool:
        """Block this (non-executor) thread until ``future`` is done; False on time-out.

        Raise ExternalShutdownException as soon as the executor stops (SIGINT, SIGTERM, the
        launcher's death) rather than waiting out the time-out for an answer that cannot come.
        """
        with self._progress:
            done = self._progress.wait_for(lambda: future.done() or not self._running(), timeout_s)
        if not future.done() and not self._running():
            raise ExternalShutdownException()
        return bool(done)

    def join(self) -> None:
        """Block until the executor stops (shutdown)."""
        self._thread.join()

    def stop(self) -> None:
        """Stop the executor and its thread; a node may be destroyed only after this."""
        self._stopping.set()
        self._executor.shutdown()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
