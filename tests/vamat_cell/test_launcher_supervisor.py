"""The process supervisor with plain shell processes (no ROS): output, exits, respawns, escalation."""

from __future__ import annotations

import dataclasses
import io
import os
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from vamat_cell.core.cell_plan import NodeLaunch
from vamat_cell.core.process_supervisor import (
    ConsoleSink,
    ExitAction,
    NodeExit,
    NodeStartError,
    ProcessSupervisor,
    group_members,
)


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
