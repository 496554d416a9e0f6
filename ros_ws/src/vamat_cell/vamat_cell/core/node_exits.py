"""What a node's exit means for the cell: respawn it, stop the cell as failed, or end the run."""

from __future__ import annotations

import enum
import logging
import signal
from dataclasses import dataclass

logger = logging.getLogger(__name__)

EXIT_OK = 0
EXIT_FAILED = 1


class ExitAction(enum.Enum):
    """What the cell does about a node that exited on its own."""

    RESPAWN = "respawn"  # restart it after its delay
    STOP_CELL = "stop cell"  # a failure: stop everything, the run fails
    END_CELL = "end cell"  # an exit_stops_cell node finished: stop everything with its code


@dataclass(frozen=True)
class NodeExit:
    """A node exited without being asked to: who, how, its last output and what happens next."""

    name: str
    returncode: int
    last_lines: tuple[str, ...]
    action: ExitAction
    respawns: int = 0  # how often the node was restarted before this exit

    def describe(self) -> str:
        """Return the multi-line report the launcher prints: who, how, what next, its last output."""
        how = describe_returncode(self.returncode)
        if self.action is ExitAction.END_CELL:
            head = f"node '{self.name}' finished with {how}: stopping the cell"
            if self.returncode == 0:
                return head
        elif self.action is ExitAction.RESPAWN:
            head = f"node '{self.name}' exited unexpectedly with {how}: respawning it"
        else:
            gave_up = f" after {self.respawns} respawns" if self.respawns else ""
            head = f"node '{self.name}' exited unexpectedly with {how}{gave_up}: stopping the cell"
        tail = "".join(f"\n    | {line}" for line in self.last_lines) or "\n    (no output)"
        return f"{head}; its last output:{tail}"


def describe_returncode(returncode: int) -> str:
    if returncode < 0:
        try:
            return f"signal {signal.Signals(-returncode).name}"
        except ValueError:
            return f"signal {-returncode}"
    return f"exit code {returncode}"


def handle_exit(node_exit: NodeExit) -> int | None:
    """Report a node's exit; return the cell's exit code when it ends the cell, else None."""
    if node_exit.action is ExitAction.END_CELL:
        (logger.info if node_exit.returncode == 0 else logger.warning)("%s", node_exit.describe())
        return node_exit.returncode if node_exit.returncode >= 0 else 128 - node_exit.returncode
    if node_exit.action is ExitAction.RESPAWN:
        logger.warning("%s", node_exit.describe())
        return None
    logger.error("%s", node_exit.describe())
    return EXIT_FAILED
