"""The process supervisor with plain shell processes (no ROS): output, exits, respawns, escalation,
no node outliving a killed launcher."""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import io
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from vamat_cell.core.cell_plan import NodeLaunch
from vamat_cell.core.console_sink import ConsoleSink
from vamat_cell.core.node_exits import ExitAction, NodeExit
from vamat_cell.core.process_supervisor import NodeStartError, ProcessSupervisor, group_members


def shell_node(name: str, script: str, **fields: object) -> NodeLaunch:
    values: dict[str, object] = {"respawn": False, "max_respawns": 3, "respawn_delay_s": 0.0,
                                 "exit_stops_cell": False, **fields}
    return NodeLaunch(name=name, command=("sh", "-c", script), namespace="/", services=(), topics=(),
                      external=False, **values)  # type: ignore[arg-type]


def wait_for_exits(supervisor: ProcessSupervisor, count: int, timeout_s: float = 10.0) -> list[NodeExit]:
    exits: list[NodeExit] = []
    deadline = time.monotonic() + timeout_s
    while len(exits) < count:
        assert time.monotonic() < deadline, f"only {len(exits)} of {count} exits within {timeout_s} s"
        exits += supervisor.poll()
        time.sleep(0.02)
    return exits


@pytest.fixture
def console() -> io.StringIO:
    return io.StringIO()


@pytest.fixture
def supervisor(tmp_path: Path, console: io.StringIO) -> Iterator[ProcessSupervisor]:
    started = ProcessSupervisor(dict(os.environ), tmp_path / "logs", ConsoleSink(console), tail_lines=3)
    yield started
    started.stop(1.0, 1.0)


def test_output_is_prefixed_on_the_console_and_logged_per_node(supervisor: ProcessSupervisor,
                                                               console: io.StringIO, tmp_path: Path) -> None:
    supervisor.start(shell_node("talker", "echo one; echo two >&2; exit 4"))
    (node_exit,) = wait_for_exits(supervisor, 1)
    assert node_exit == NodeExit("talker", 4, ("one", "two"), ExitAction.STOP_CELL)
    assert sorted(console.getvalue().splitlines()) == ["[talker] one", "[talker] two"]
    log = (tmp_path / "logs" / "talker.log").read_text().splitlines()
    assert log[0].startswith("--- start 1: sh -c") and log[1:] == ["one", "two"]
    assert "exited unexpectedly with exit code 4: stopping the cell" in node_exit.describe()
    assert node_exit.describe().endswith("    | one\n    | two")


def test_a_closed_console_does_not_stop_the_logs(tmp_path: Path, console: io.StringIO) -> None:
    console.close()
    supervisor = ProcessSupervisor(dict(os.environ), tmp_path / "logs", ConsoleSink(console))
    supervisor.start(shell_node("talker", "seq 3"))
    (node_exit,) = wait_for_exits(supervisor, 1)
    assert node_exit.last_lines == ("1", "2", "3")
    assert (tmp_path / "logs" / "talker.log").read_text().splitlines()[1:] == ["1", "2", "3"]


def test_a_program_that_cannot_run_is_a_start_error(supervisor: ProcessSupervisor, tmp_path: Path) -> None:
    launch = shell_node("ghost", "")
    with pytest.raises(NodeStartError, match="cannot start node 'ghost'"):
        supervisor.start(dataclasses.replace(launch, command=(str(tmp_path / "missing"),)))


def test_a_respawning_node_restarts_until_its_limit(supervisor: ProcessSupervisor, tmp_path: Path) -> None:
    supervisor.start(shell_node("crasher", "seq 5; exit 7", respawn=True, max_respawns=2))
    exits = wait_for_exits(supervisor, 3)
    assert [(item.action, item.respawns) for item in exits] == [
        (ExitAction.RESPAWN, 0), (ExitAction.RESPAWN, 1), (ExitAction.STOP_CELL, 2)]
    assert exits[-1].last_lines == ("3", "4", "5"), "the tail keeps the last lines only"
    assert "after 2 respawns" in exits[-1].describe()
    assert (tmp_path / "logs" / "crasher.log").read_text().count("--- start") == 3


def test_a_respawned_node_is_coming_back_until_it_is_marked_up_again(supervisor: ProcessSupervisor) -> None:
    supervisor.start(shell_node("steady", "sleep 30"))
    supervisor.start(shell_node("flaky", "sleep 0.2; exit 3", respawn=True, max_respawns=1))
    supervisor.mark_up(["steady", "flaky"])
    assert supervisor.coming_back() == []
    (crash,) = wait_for_exits(supervisor, 1)
    assert crash.action is ExitAction.RESPAWN and supervisor.coming_back() == ["flaky"]
    supervisor.mark_up(supervisor.coming_back())  # what the launcher does once its services are back
    assert supervisor.coming_back() == []


@pytest.mark.parametrize("code", [0, 5])
def test_a_node_that_ends_the_cell_reports_its_code(supervisor: ProcessSupervisor, code: int) -> None:
    supervisor.start(shell_node("orchestrator", f"exit {code}", exit_stops_cell=True))
    (node_exit,) = wait_for_exits(supervisor, 1)
    assert (node_exit.action, node_exit.returncode) == (ExitAction.END_CELL, code)
    assert ("last output" in node_exit.describe()) == (code != 0)


def test_stop_escalates_to_sigkill_and_leaves_no_process(supervisor: ProcessSupervisor) -> None:
    polite = supervisor.start(shell_node("polite", "sleep 30 & wait"))
    stubborn = supervisor.start(shell_node("stubborn", "trap '' INT TERM; sleep 30 & wait; sleep 30"))
    time.sleep(0.3)
    groups = supervisor.pids()
    assert all(group_members(pid) for pid in groups.values()), "each group holds the shell and its sleep"
    started = time.monotonic()
    codes = supervisor.stop(sigint_timeout_s=0.5, sigterm_timeout_s=0.5)
    assert 1.0 <= time.monotonic() - started < 5.0, "stubborn needed SIGTERM and SIGKILL, polite nothing more"
    assert codes["stubborn"] == -9 and codes["polite"] is not None
    assert not polite.alive() and not stubborn.alive()
    assert not any(group_members(pid) for pid in groups.values()), "a child outlived the stop"


#: A launcher in miniature: claims a domain, starts two nodes with the lock, prints their pids, waits.
MINI_LAUNCHER = """
import io, os, sys, time
from pathlib import Path
from vamat_cell.core.cell_plan import NodeLaunch
from vamat_cell.core.domain import claim_domain
from vamat_cell.core.console_sink import ConsoleSink
from vamat_cell.core.process_supervisor import ProcessSupervisor
def node(name, script):
    return NodeLaunch(name=name, command=("sh", "-c", script), namespace="/", services=(), topics=(),
                      external=False, respawn=False, max_respawns=0, respawn_delay_s=0.0,
                      exit_stops_cell=False)
claim = claim_domain(77, Path(sys.argv[1]))
supervisor = ProcessSupervisor(dict(os.environ), Path(sys.argv[1]) / "logs", ConsoleSink(io.StringIO()),
                               inherited_fds=(claim.fileno(),))
polite = supervisor.start(node("polite", "exec sleep 60"))
stubborn = supervisor.start(node("stubborn", "trap '' TERM; sleep 60 & wait; sleep 60"))
print(polite.pid, stubborn.pid, flush=True)
time.sleep(60)
"""


def lock_is_free(path: Path) -> bool:
    with path.open("w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        return True


def test_nodes_die_with_a_killed_launcher_and_hold_the_domain_until_the_last_has(tmp_path: Path) -> None:
    launcher = subprocess.Popen([sys.executable, "-c", MINI_LAUNCHER, str(tmp_path)], stdout=subprocess.PIPE,
                                text=True)
    try:
        polite, stubborn = (int(pid) for pid in launcher.stdout.readline().split())
        time.sleep(0.3)  # both are past the parent-death request
        assert not lock_is_free(tmp_path / "77.lock")
        launcher.kill()
        launcher.wait(5)
        deadline = time.monotonic() + 5
        while group_members(polite) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not group_members(polite), "a node outlived its killed launcher"
        assert group_members(stubborn), "the node that ignores SIGTERM is still up"
        assert not lock_is_free(tmp_path / "77.lock"), "the domain was released while a node still runs"
    finally:
        for pid in (polite, stubborn):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
    deadline = time.monotonic() + 5
    while group_members(stubborn) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert lock_is_free(tmp_path / "77.lock"), "the domain stayed claimed after the cell's last process"


@pytest.mark.parametrize("up", [False, True])
def test_a_node_still_starting_is_stopped_at_once_although_it_swallows_sigint(
        supervisor: ProcessSupervisor, up: bool) -> None:
    """Like a node whose imports swallow KeyboardInterrupt: only a node that is up gets SIGINT first."""
    supervisor.start(shell_node("importing", "trap '' INT; sleep 30 & wait; sleep 30"))
    time.sleep(0.2)
    if up:
        supervisor.mark_up(["importing"])
    started = time.monotonic()
    codes = supervisor.stop(sigint_timeout_s=2.0, sigterm_timeout_s=2.0)
    took = time.monotonic() - started
    assert codes["importing"] == -15
    assert (took >= 2.0) if up else (took < 1.0), f"stopped in {took:.2f} s"
