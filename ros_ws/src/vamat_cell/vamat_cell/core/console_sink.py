"""The console of a cell: every node's output lines, ``[name]``-prefixed, one whole line at a time."""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import TextIO

from tqdm import tqdm

#: ANSI colours for the ``[name]`` prefixes on a terminal, cycled over the nodes.
COLOURS = ("\033[36m", "\033[32m", "\033[33m", "\033[35m", "\033[34m", "\033[96m", "\033[92m", "\033[93m")
RESET = "\033[0m"
#: What the console shows of the nodes' output: every line, warnings and errors only, or nothing.
ECHO_LEVELS = ("all", "warnings", "none")
#: How rcutils starts a log line below warning severity (RCUTILS_CONSOLE_OUTPUT_FORMAT's default).
QUIET_SEVERITIES = ("[INFO]", "[DEBUG]")


def is_notable(line: str) -> bool:
    """Whether a node's output line is a warning, an error or not a log line (a traceback, a crash)."""
    return not line.startswith(QUIET_SEVERITIES)


class ConsoleSink:
    """Write node output lines to one stream, ``[name]``-prefixed, one whole line at a time.

    ``echo`` says which lines the stream gets (``ECHO_LEVELS``); every line goes to the
    ``watchers`` (a progress display reads the orchestrator's) whatever it shows. Lines are
    written with ``tqdm.write``, so that they do not break a progress bar on the same console.
    """

    def __init__(self, stream: TextIO | None, colour: bool = False, echo: str = "all",
                 watchers: Sequence[Callable[[str, str], None]] = ()) -> None:
        if echo not in ECHO_LEVELS:
            raise ValueError(f"echo must be one of {ECHO_LEVELS}, not {echo!r}")
        self._stream: TextIO | None = stream
        self._colour = colour
        self._echo = echo
        self._watchers = tuple(watchers)
        self._lock = threading.Lock()
        self._colours: dict[str, str] = {}

    def write(self, name: str, line: str) -> None:
        prefix = f"[{name}]"
        if self._colour:
            colour = self._colours.setdefault(name, COLOURS[len(self._colours) % len(COLOURS)])
            prefix = f"{colour}{prefix}{RESET}"
        with self._lock:
            for watcher in self._watchers:
                watcher(name, line)
            shown = self._echo == "all" or (self._echo == "warnings" and is_notable(line))
            if self._stream is None or not shown:
                return
            try:
                tqdm.write(f"{prefix} {line}", file=self._stream)
                self._stream.flush()
            except (OSError, ValueError):  # the console went away: keep draining into the logs
                self._stream = None
