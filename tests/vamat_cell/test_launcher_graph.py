"""scripts/run_cell.py with real node processes: start/stop, crashes, respawns, escalation, --only, waits."""

from __future__ import annotations

import re
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from cell_runs import CellRun
from std_srvs.srv import Trigger

REPO = Path(__file__).resolve().parents[2]
TEST_NODE = REPO / "tests" / "nodes" / "launcher_test_node.py"
UP_TIMEOUT_S = 90.0

pytestmark = pytest.mark.graph


def cell_node(name: str, *flags: str, **fields: object) -> dict:
    return {"name": name, "command": [sys.executable, str(TEST_NODE), *flags], **fields}


def running(pid: int) -> bool:
    """Tell whether ``pid`` is a live process (a zombie that no one reaps does not count)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def launch(tmp_path: Path, nodes: list[dict], *args: str, **settings: object) -> CellRun:
    """Start run_cell.py on a cell of ``nodes`` (run id ``test``) with cell-wide ``settings``."""
    config = tmp_path / "cell.yaml"
    cell = {"sigint_timeout_s": 5, "sigterm_timeout_s": 5, **settings, "nodes": nodes}
    config.write_text(yaml.safe_dump({"cell": cell}))
    return CellRun(tmp_path, ["--config", str(config), "--run-id", "test", *args])


def run_path(run: CellRun) -> Path:
    return run.cwd / "runs" / "test"


@pytest.fixture
def cell_runs() -> Iterator[list[CellRun]]:
    """Collect started launchers; kill any still running after the test."""
    runs: list[CellRun] = []
    yield runs
    for run in runs:
        run.kill()


def test_start_and_stop_leave_no_process(tmp_path: Path, ros_domain: int, ros_client, cell_runs) -> None:
    nodes = [cell_node("alpha", "--spawn-child", wait_for_services=["~/trigger"]),
             cell_node("beta", wait_for_services=["~/trigger"])]
    run = launch(tmp_path, nodes, "--domain-id", str(ros_domain), namespace="/cell")
    cell_runs.append(run)
    run.wait_for_line("cell up: 2 nodes", UP_TIMEOUT_S)
    response = ros_client.call(Trigger, "/cell/alpha/trigger", Trigger.Request(), timeout_s=30)
    assert response.success and response.message == "alpha"
    child = int(re.search(r"\[alpha\] child pid (\d+)", run.output()).group(1))
    pids = [pid for started in run.pids().values() for pid in started] + [child]
    assert len(pids) == 3 and all(running(pid) for pid in pids)
    run.process.send_signal(signal.SIGINT)
    assert run.finish(UP_TIMEOUT_S) == 0, run.output()
    assert not [pid for pid in pids if running(pid)], f"left behind:\n{run.output()}"
    assert "[beta] [INFO]" in run.output() and "serving /cell/beta/trigger" in run.output()
    assert "serving /cell/alpha/trigger" in (run_path(run) / "logs" / "alpha.log").read_text()
    assert yaml.safe_load((run_path(run) / "cell.yaml").read_text())["domain_id"] == ros_domain


@pytest.mark.parametrize("respawn", [False, True])
def test_a_crashing_node_is_reported_and_respawned_when_configured(tmp_path: Path, cell_runs,
                                                                   respawn: bool) -> None:
    nodes = [cell_node("steady", wait_for_services=["~/trigger"]),
             cell_node("crasher", "--exit-after", "1", "--exit-code", "3", respawn=respawn, max_respawns=1,
                       respawn_delay_s=0.2)]
    run = launch(tmp_path, nodes)
    cell_runs.append(run)
    assert run.finish(UP_TIMEOUT_S) == 1, run.output()
    output = run.output()
    assert "node 'crasher' exited unexpectedly with exit code 3" in output
    assert re.search(r"\| .*\[crasher\]: about to exit with code 3", output), "the report shows the tail"
    assert len(run.pids()["crasher"]) == (2 if respawn else 1)
    assert ("respawning crasher (restart 1" in output) == respawn
    assert ("after 1 respawns: stopping the cell" in output) == respawn
    assert not [pid for started in run.pids().values() for pid in started if running(pid)]


def test_only_and_serve_start_a_subset_and_sigint_escalates_to_sigkill(tmp_path: Path, cell_runs) -> None:
    nodes = [cell_node("stubborn", "--ignore-signals", wait_for_services=["~/trigger"]),
             cell_node("other", "--exit-after", "0.1"),
             cell_node("episodes", "--exit-after", "0.1", exit_stops_cell=True, serve=False)]
    run = launch(tmp_path, nodes, "--only", "stubborn,episodes", "--serve", sigint_timeout_s=1,
                  sigterm_timeout_s=1)
    cell_runs.append(run)
    run.wait_for_line("cell up: 1 nodes", UP_TIMEOUT_S)
    run.process.send_signal(signal.SIGTERM)
    assert run.finish(UP_TIMEOUT_S) == 0, run.output()
    output = run.output()
    assert "stubborn still running after SIGINT: sending SIGTERM" in output
    assert "stubborn still running after SIGTERM: sending SIGKILL" in output
    assert list(run.pids()) == ["stubborn"] and not running(run.pids()["stubborn"][0])
    assert not (run_path(run) / "logs" / "other.log").exists()
    assert "serving until Ctrl-C (no episodes)" in output


def test_waiting_for_a_missing_service_times_out_naming_it(tmp_path: Path, cell_runs) -> None:
    nodes = [cell_node("alpha", wait_for_services=["~/trigger", "missing/service"]),
             {"name": "driver", "external": True, "wait_for_topics": ["camera/image_raw"]}]
    run = launch(tmp_path, nodes, startup_timeout_s=4)
    cell_runs.append(run)
    assert run.finish(UP_TIMEOUT_S) == 1, run.output()
    assert ("did not come up within 4 s: missing service /missing/service (of node 'alpha'); "
            "topic /camera/image_raw (of node 'driver' (external))") in run.output()
    assert "/alpha/trigger" not in run.output().split("missing service")[1]
    assert not running(run.pids()["alpha"][0])


def test_the_node_that_ends_the_run_sets_the_exit_code(tmp_path: Path, cell_runs) -> None:
    nodes = [cell_node("steady"), cell_node("orchestrator", "--exit-after", "1", "--exit-code", "5",
                                             exit_stops_cell=True)]
    run = launch(tmp_path, nodes)
    cell_runs.append(run)
    assert run.finish(UP_TIMEOUT_S) == 5, run.output()
    assert "node 'orchestrator' finished with exit code 5: stopping the cell" in run.output()
    assert not running(run.pids()["steady"][0])
