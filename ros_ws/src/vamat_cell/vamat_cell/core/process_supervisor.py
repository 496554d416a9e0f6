"""Run a cell's nodes as processes: output prefixed and logged, exits reported, respawns, clean stop.

Each node runs in its own session (``start_new_session``), so its process group holds the
node and every child it starts; signals go to the whole group and a node counts as stopped
only when no live process of its group is left (checked in ``/proc``, because an orphaned
child's zombie may never be reaped in a container whose init does not reap). Stopping
escalates SIGINT -> SIGTERM -> SIGKILL with timeouts, so no process outlives the cell; and every
node starts through ``parent_death``, so that the kernel stops it when the launcher itself dies.
The ``inherited_fds`` (the domain's lock) stay open in every node: the domain stays claimed
while any process of the cell lives.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Protocol, TextIO

from vamat_cell.core import parent_death
from vamat_cell.core.cell_plan import CellPlan, NodeLaunch
from vamat_cell.core.console_sink import ConsoleSink
from vamat_cell.core.node_exits import EXIT_FAILED, EXIT_OK, ExitAction, NodeExit, handle_exit

logger = logging.getLogger(__name__)

#: How long SIGKILL may take before a stop gives up waiting (the kernel is never slower).
KILL_TIMEOUT_S = 5.0
POLL_INTERVAL_S = 0.05
#: How often a running cell is looked at: exits, respawned nodes coming back, a stop request.
WATCH_INTERVAL_S = 0.1
#: The file every node starts through (see ``parent_death``).
PARENT_DEATH = parent_death.__file__


class GraphProbe(Protocol):
    """What the supervisor asks of the graph: whether ``"service /name"`` or ``"topic /name"`` exists."""

    def has(self, what: str) -> bool: ...


#: Opens a probe of the cell's graph for as long as the supervisor waits for nodes to come up.
ProbeFactory = Callable[[], AbstractContextManager[GraphProbe]]


class NodeStartError(RuntimeError):
    """A node's program could not be executed (removed or made unexecutable since planning)."""


def awaited_names(node: NodeLaunch) -> list[str]:
    """What a node must serve to be up: ``"service /name"`` and ``"topic /name"`` (``GraphProbe.has``)."""
    return [*(f"service {name}" for name in node.services), *(f"topic {name}" for name in node.topics)]


def group_members(pgid: int) -> list[int]:
    """Return the pids of the live (not zombie) processes in process group ``pgid``."""
    members = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat", "rb") as stat:
                fields = stat.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        state, group = fields[0], int(fields[2])
        if group == pgid and state != b"Z":
            members.append(int(entry.name))
    return members


class NodeProcess:
    """One node's process group; its output goes to its log file, the console and a tail buffer."""

    def __init__(self, launch: NodeLaunch, env: Mapping[str, str], log_path: Path, sink: ConsoleSink,
                 tail_lines: int = 20, inherited_fds: tuple[int, ...] = ()) -> None:
        self.launch = launch
        self._env = dict(env)
        self._inherited_fds = inherited_fds
        self._log_path = log_path
        self._sink = sink
        self._tail: deque[str] = deque(maxlen=tail_lines)
        self._process: subprocess.Popen[bytes] | None = None
        self._pump: threading.Thread | None = None
        self.starts = 0

    @property
    def pid(self) -> int:
        assert self._process is not None, "not started"
        return self._process.pid

    def start(self) -> None:
        """Start (or restart) the node; its log file is appended to, with a marker line."""
        self._tail.clear()
        self._log_path.parent.mkdir(parents=True, exist_ok=True)
        log_file = self._log_path.open("a", buffering=1, errors="replace")
        log_file.write(f"--- start {self.starts + 1}: {' '.join(self.launch.command)}\n")
        program = self.launch.command[0]
        if shutil.which(program, path=self._env.get("PATH")) is None:
            log_file.close()
            raise NodeStartError(f"cannot start node '{self.launch.name}': {program} is not an executable")
        command = [sys.executable, "-I", PARENT_DEATH, str(os.getpid()), *self.launch.command]
        try:
            self._process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                             stderr=subprocess.STDOUT, env=self._env, start_new_session=True,
                                             pass_fds=self._inherited_fds)
        except OSError as error:
            log_file.close()
            raise NodeStartError(f"cannot start node '{self.launch.name}': {error}") from None
        self.starts += 1
        self._pump = threading.Thread(target=self._pump_output, args=(self._process, log_file),
                                      name=f"output-{self.launch.name}", daemon=True)
        self._pump.start()
        logger.info("started %s (pid %d)", self.launch.name, self._process.pid)

    def _pump_output(self, process: subprocess.Popen[bytes], log_file: TextIO) -> None:
        assert process.stdout is not None
        with log_file, process.stdout:
            for raw in iter(process.stdout.readline, b""):
                line = raw.decode(errors="replace").rstrip("\r\n")
                log_file.write(line + "\n")
                self._tail.append(line)
                self._sink.write(self.launch.name, line)

    def poll(self) -> int | None:
        """Return the exit code once the node's main process has exited (reaping it), else None."""
        return None if self._process is None else self._process.poll()

    def last_lines(self, wait_s: float = 1.0) -> tuple[str, ...]:
        """Return the last output lines, first letting the output thread drain the pipe."""
        if self._pump is not None:
            self._pump.join(timeout=wait_s)
        return tuple(self._tail)

    def alive(self) -> bool:
        """Tell whether any live process of the node's group remains (the node or a child)."""
        if self._process is None:
            return False
        self.poll()
        return bool(group_members(self._process.pid))

    def signal(self, sig: signal.Signals) -> None:
        """Send ``sig`` to the node's whole process group."""
        if self._process is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self._process.pid, sig)


class ProcessSupervisor:
    """Start a cell's nodes, watch them, respawn or report the ones that exit, stop them all."""

    def __init__(self, env: Mapping[str, str], log_dir: Path, sink: ConsoleSink, tail_lines: int = 20,
                 clock: Callable[[], float] = time.monotonic, inherited_fds: tuple[int, ...] = ()) -> None:
        self._env = env
        self._inherited_fds = inherited_fds
        self._log_dir = log_dir
        self._sink = sink
        self._tail_lines = tail_lines
        self._clock = clock
        self._nodes: dict[str, NodeProcess] = {}
        self._running: set[str] = set()
        self._up: set[str] = set()
        self._respawn_due: dict[str, float] = {}

    def start(self, launch: NodeLaunch) -> NodeProcess:
        log_path = self._log_dir / f"{launch.name}.log"
        node = NodeProcess(launch, self._env, log_path, self._sink, self._tail_lines, self._inherited_fds)
        node.start()
        self._nodes[launch.name] = node
        self._running.add(launch.name)
        return node

    def mark_up(self, names: Iterable[str]) -> None:
        """Record that these nodes came up (their services and topics exist): they stop on SIGINT."""
        self._up.update(name for name in names if name in self._running)

    def coming_back(self) -> list[str]:
        """The respawned nodes running again that are not up yet (once the cell was up, only they)."""
        return sorted(name for name in self._running if name not in self._up)

    def pids(self) -> dict[str, int]:
        """Return the current pid of every started node."""
        return {name: node.pid for name, node in self._nodes.items()}

    def poll(self) -> list[NodeExit]:
        """Reap the nodes that exited since the last call, decide what happens, start due respawns."""
        exits = []
        for name in sorted(self._running):
            node = self._nodes[name]
            returncode = node.poll()
            if returncode is None:
                continue
            self._running.discard(name)
            self._up.discard(name)
            launch = node.launch
            if launch.exit_stops_cell:
                action = ExitAction.END_CELL
            elif launch.respawn and node.starts <= launch.max_respawns:
                action = ExitAction.RESPAWN
                self._respawn_due[name] = self._clock() + launch.respawn_delay_s
            else:
                action = ExitAction.STOP_CELL
            exits.append(NodeExit(name, returncode, node.last_lines(), action, node.starts - 1))
        for name, due in list(self._respawn_due.items()):
            if self._clock() >= due:
                del self._respawn_due[name]
                node = self._nodes[name]
                node.signal(signal.SIGKILL)  # children the crashed node left behind
                logger.info("respawning %s (restart %d of at most %d)", name, node.starts,
                            node.launch.max_respawns)
                node.start()
                self._running.add(name)
        return exits

    def stop(self, sigint_timeout_s: float, sigterm_timeout_s: float) -> dict[str, int | None]:
        """Stop every node: SIGINT, SIGTERM, then SIGKILL to the groups still alive; return exit codes.

        A node that is not up yet gets SIGTERM first: while it imports, a KeyboardInterrupt can be
        swallowed (trimesh guards its optional imports with ``except BaseException``), whereas
        SIGTERM ends it at once before ``rclpy.init`` and is a clean shutdown after it.
        """
        self._respawn_due.clear()
        steps = ((signal.SIGINT, sigint_timeout_s), (signal.SIGTERM, sigterm_timeout_s),
                 (signal.SIGKILL, KILL_TIMEOUT_S))
        for index, (sig, timeout_s) in enumerate(steps):
            alive = [node for node in self._nodes.values() if node.alive()]
            if not alive:
                break
            names = ", ".join(node.launch.name for node in alive)
            if index == 0:
                starting = [node.launch.name for node in alive if node.launch.name not in self._up]
                logger.info("stopping %s (SIGINT%s)", names,
                            f"; SIGTERM to {', '.join(starting)}, not up yet" if starting else "")
            else:
                previous = steps[index - 1][0].name
                logger.warning("%s still running after %s: sending %s", names, previous, sig.name)
            for node in alive:
                starting = index == 0 and node.launch.name not in self._up
                node.signal(signal.SIGTERM if starting else sig)
            deadline = self._clock() + timeout_s
            while any(node.alive() for node in alive) and self._clock() < deadline:
                time.sleep(POLL_INTERVAL_S)
        leftovers = [node.launch.name for node in self._nodes.values() if node.alive()]
        if leftovers:
            logger.error("processes of %s survived SIGKILL (uninterruptible?)", ", ".join(leftovers))
        self._running.clear()
        return {name: node.poll() for name, node in self._nodes.items()}

    def run(self, plan: CellPlan, probe: ProbeFactory, stop: threading.Event, *, domain_id: int,
            serve: bool = False) -> int:
        """Start the plan's nodes, wait until they are up, watch them until ``stop`` or an exit
        ends the cell, stop them all; return the cell's exit code.

        The node that ends the run (the orchestrator) starts once every other node is up, so that
        its first episode finds the services, the classifiers' models and the recorder.
        """
        code: int | None = EXIT_FAILED
        try:
            workers = [node for node in plan.nodes if not node.exit_stops_cell]
            drivers = [node for node in plan.nodes if node.exit_stops_cell]
            code = self._start_and_wait(plan, workers, probe, stop)
            if code is None and drivers:
                code = self._start_and_wait(plan, drivers, probe, stop)
            if code is None:
                what = ("serving until Ctrl-C (no episodes)" if serve
                        else "running until its work ends or Ctrl-C")
                logger.info("cell up: %d nodes in ROS domain %d, %s", len(plan.nodes), domain_id, what)
                code = self._watch(plan, probe, stop)
        except NodeStartError as error:
            logger.error("%s", error)
            code = EXIT_FAILED
        finally:
            self.stop(plan.sigint_timeout_s, plan.sigterm_timeout_s)
        return code

    def _start_and_wait(self, plan: CellPlan, nodes: list[NodeLaunch], probe: ProbeFactory,
                        stop: threading.Event) -> int | None:
        """Start ``nodes`` (not the external ones) and wait until they serve what they must."""
        for node in nodes:
            if not node.external:
                self.start(node)
        code = self._wait_until_up(plan, nodes, probe, stop)
        if code is None:
            self.mark_up(node.name for node in nodes)
        return code

    def _wait_until_up(self, plan: CellPlan, nodes: list[NodeLaunch], probe: ProbeFactory,
                       stop: threading.Event) -> int | None:
        """Wait for the services and topics of ``nodes``; return None when up, else the cell's exit code."""
        owners = {node.name: f"node '{node.name}'" + (" (external)" if node.external else "")
                  for node in nodes}
        awaited = [(what, owners[node.name]) for node in nodes for what in awaited_names(node)]
        if not awaited:
            return None
        exited: list[str] = []
        deadline = time.monotonic() + plan.startup_timeout_s
        with probe() as graph:
            while True:
                missing = [(what, owner) for what, owner in awaited if not graph.has(what)]
                if not missing:
                    return None
                for node_exit in self.poll():
                    exited.append(node_exit.name)
                    code = handle_exit(node_exit)
                    if code is not None:
                        logger.error("the cell did not come up: node '%s' exited while starting",
                                     node_exit.name)
                        return code
                if stop.is_set():
                    logger.info("stop requested while starting")
                    return EXIT_OK
                if time.monotonic() > deadline:
                    names = "; ".join(f"{what} (of {owner})" for what, owner in missing)
                    died = (f"; nodes that exited meanwhile: {', '.join(sorted(set(exited)))}"
                            if exited else "")
                    logger.error("the cell did not come up within %.0f s: missing %s%s",
                                 plan.startup_timeout_s, names, died)
                    return EXIT_FAILED
                stop.wait(WATCH_INTERVAL_S)

    def _watch(self, plan: CellPlan, probe: ProbeFactory, stop: threading.Event) -> int:
        """Watch the nodes until ``stop`` is set (exit 0) or an exit ends the cell.

        A respawned node is up again once the services and topics it must serve are back in the
        graph (a probe is open only while one is coming back), so that the stop line tells which
        nodes were up.
        """
        awaited = {node.name: awaited_names(node) for node in plan.nodes}
        with contextlib.ExitStack() as probes:
            graph: GraphProbe | None = None
            while not stop.is_set():
                for node_exit in self.poll():
                    code = handle_exit(node_exit)
                    if code is not None:
                        return code
                if coming_back := self.coming_back():
                    graph = graph or probes.enter_context(probe())
                    self.mark_up(name for name in coming_back if all(map(graph.has, awaited[name])))
                stop.wait(WATCH_INTERVAL_S)
        logger.info("stop requested")
        return EXIT_OK
