"""Run a node so that the kernel sends it SIGTERM when its launcher dies: no node outlives its cell.

    python3 -I parent_death.py LAUNCHER_PID COMMAND [ARG ...]

The launcher starts every node through this file. It asks Linux for a parent-death signal
(``prctl(PR_SET_PDEATHSIG)``), which the kernel delivers even when the launcher is killed with
SIGKILL and which an ordinary program keeps across ``exec``, then becomes the node. SIGTERM lets
a node that is up stop cleanly (rclpy turns it into a shutdown; the recorder closes its bag). If
the launcher died before the request took effect the node is not started. The file imports only
the standard library, so it runs isolated (``-I``) and adds a few milliseconds to a start.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
EXIT_ORPHANED = 1
EXIT_CANNOT_EXECUTE = 127  # as a shell reports a command it cannot run


def request_parent_death_signal(sig: signal.Signals = signal.SIGTERM) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent ends (Linux only)."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        error = ctypes.get_errno()
        raise OSError(error, f"prctl(PR_SET_PDEATHSIG): {os.strerror(error)}")


def main(argv: list[str]) -> int:
    """Request the signal, check the launcher is still there, then exec the node's command."""
    if len(argv) < 2 or not argv[0].isdigit():
        print("usage: parent_death.py LAUNCHER_PID COMMAND [ARG ...]", file=sys.stderr)
        return 2
    launcher, command = int(argv[0]), argv[1:]
    if sys.platform.startswith("linux"):
        request_parent_death_signal()
    if os.getppid() != launcher:  # the launcher died between fork and prctl
        return EXIT_ORPHANED
    try:
        os.execvp(command[0], command)
    except OSError as error:
        print(f"cannot execute {command[0]}: {error.strerror}", file=sys.stderr)
    return EXIT_CANNOT_EXECUTE


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
