"""An executor spinning in a thread of its own, for nodes whose main thread runs a long job.

The orchestrator runs its episodes and the bag player its replay in the main thread, while the
executor serves service answers, decisions and parameter calls.
"""

from __future__ import annotations

import threading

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

    def start(self, node: Node) -> None:
        self._executor.add_node(node)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self._executor.context.ok() and not self._stopping.is_set():
                self._executor.spin_once(timeout_sec=0.1)
                with self._progress:
                    self._progress.notify_all()
        except (ShutdownException, ExternalShutdownException):
            pass
        except Exception:
            # A context shut down while the executor built its wait set raises an rcl error.
            if self._executor.context.ok():
                raise

    def wait_for(self, future: Future, timeout_s: float) -> bool:
        """Block this (non-executor) thread until ``future`` is done; False on time-out."""
        with self._progress:
            return self._progress.wait_for(future.done, timeout_s)

    def join(self) -> None:
        """Block until the executor stops (shutdown)."""
        self._thread.join()

    def stop(self) -> None:
        """Stop the executor and its thread; a node may be destroyed only after this."""
        self._stopping.set()
        self._executor.shutdown()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
