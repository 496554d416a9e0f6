"""A progress bar over a cell run's episodes, read from the orchestrator's and the fusion node's output.

The launcher hands every node output line to its watchers; this one follows the lines the
orchestrator logs when an episode starts (``episode 3/12: study63_004:random``) or is aborted,
and the fusion node's decisions (``study63_004:random: wood (feature_mlp)``), and shows them as
one bar with the current episode and the last decision. It reads text, so that the launcher
needs no ROS node of its own; ``test_episode_progress`` pins the formats.
"""

from __future__ import annotations

import re
import threading

from tqdm import tqdm

STARTED = re.compile(r"\]: episode (\d+)/(\d+): (\S+)$")
ABORTED = re.compile(r"\]: (\S+) aborted: ")
DECIDED = re.compile(r"\]: (\S+): (\w+) \((\w+)\)$")


class EpisodeProgress:
    """Watches node output lines (``watch``) and draws one tqdm bar over the run's episodes."""

    def __init__(self, description: str, orchestrator: str = "orchestrator", fusion: str = "fusion") -> None:
        self.description = description
        self._nodes = (orchestrator, fusion)
        self._bar: tqdm | None = None
        self._lock = threading.Lock()
        self.current = ""
        self.last_decision = ""
        self.aborted = 0

    def watch(self, node: str, line: str) -> None:
        if node not in self._nodes:
            return
        with self._lock:
            if node == self._nodes[0] and (started := STARTED.search(line)):
                number, total, episode = int(started[1]), int(started[2]), started[3]
                self._advance(number - 1, total)
                self.current = episode
            elif node == self._nodes[0] and ABORTED.search(line):
                self.aborted += 1
            elif node == self._nodes[1] and (decided := DECIDED.search(line)):
                self.last_decision = f"{decided[1]} -> {decided[2]}"
            else:
                return
            self._show()

    def _advance(self, done: int, total: int) -> None:
        if self._bar is None:
            self._bar = tqdm(total=total, desc=self.description, unit="episode")
        self._bar.n = done
        self._bar.refresh()

    def _show(self) -> None:
        if self._bar is None:
            return
        postfix = {"now": self.current}
        if self.last_decision:
            postfix["last"] = self.last_decision
        if self.aborted:
            postfix["aborted"] = str(self.aborted)
        self._bar.set_postfix(postfix, refresh=True)

    def close(self, finished: bool = True) -> None:
        """Close the bar once the run is over: complete when it ``finished``, else as far as it got."""
        with self._lock:
            if self._bar is not None:
                if finished:
                    self._bar.n = self._bar.total
                self._bar.refresh()
                self._bar.close()
                self._bar = None
