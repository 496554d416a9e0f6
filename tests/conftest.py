"""Shared pytest fixtures: isolated ROS domains, node processes and an in-test ROS client.

Graph tests start every node as its own process (``start_node``) in a private domain
(``ros_domain``) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, and talk to them through
``ros_client``, a node spun by a background executor in the test process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from vamat_cell.core.domain import claim_domain, isolated_environment
from vamat_cell.launcher import default_config_path, installed_config

REPO = Path(__file__).resolve().parent.parent
TEST_NODES = Path(__file__).resolve().parent / "nodes"


@pytest.fixture
def cell_config_under() -> Callable[[Path], Path]:
    """Return a writer of the default cell config with its bags and runs under a folder (its path)."""

    def write(root: Path) -> Path:
        config = root / "cell.yaml"
        config.write_text(
            default_config_path()
            .read_text()
            .replace("bag_dir: bags", f"bag_dir: {root}/bags")
            .replace("run_dir: runs", f"run_dir: {root}/runs")
        )
        return config

    return write


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """Claim a private ROS domain id and point this process's ROS environment at it (as the launcher)."""
    with claim_domain() as claim:
        for key, value in isolated_environment(claim.domain_id, {}, installed_config("fastdds.xml")).items():
            monkeypatch.setenv(key, value)
        yield claim.domain_id


@dataclass
class NodeProcess:
    """A node running as a separate process, its output captured in ``log_path``."""

    name: str
    process: subprocess.Popen
    log_path: Path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.process.poll() is None

    def wait_for_log(self, text: str, timeout_s: float) -> None:
        """Wait until ``text`` is in the node's output; fail when the node exits or time runs out."""
        deadline = time.monotonic() + timeout_s
        while text not in self.log():
            assert self.alive() and time.monotonic() < deadline, f"no {text!r} in:\n{self.log()}"
            time.sleep(0.02)

    def stop(self, timeout_s: float = 10.0) -> int:
        """Stop like Ctrl-C does, escalating to SIGKILL; return the exit code."""
        if self.alive():
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode


def executable_path(package: str, executable: str) -> Path:
    """Resolve a ROS package's executable through the ament index, as a launcher would."""
    from ament_index_python.packages import get_package_prefix

    return Path(get_package_prefix(package)) / "lib" / package / executable


@pytest.fixture
def start_node(ros_domain: int, tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """Return a factory that starts a node process; every started node is stopped afterwards.

    ``start_node("vamat_cell", "recorder", params={"output_dir": "..."})`` runs an installed
    executable; ``start_node(script=TEST_NODES / "x.py")`` runs a test-only node.
    """
    started: list[NodeProcess] = []

    def start(package: str | None = None, executable: str | None = None, *,
              script: Path | None = None, name: str | None = None,
              params: dict[str, Any] | None = None, params_file: Path | None = None,
              ros_args: list[str] | None = None, args: list[str] | None = None,
              env: dict[str, str] | None = None) -> NodeProcess:
        if script is not None:
            command = [sys.executable, str(script)]
            label = name or script.stem
        else:
            assert package and executable, "give package and executable, or script"
            command = [str(executable_path(package, executable))]
            label = name or executable
        command += list(args or [])
        command += ["--ros-args", "--log-level", "info"]
        if name:
            command += ["-r", f"__node:={name}"]
        if params_file:
            command += ["--params-file", str(params_file)]
        for key, value in (params or {}).items():
            command += ["-p", f"{key}:={format_param(value)}"]
        command += list(ros_args or [])
        log_path = tmp_path / f"{label}-{len(started)}.log"
        process_env = dict(os.environ)
        process_env.update(env or {})
        with log_path.open("w") as out:
            process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=process_env,
                                       cwd=tmp_path)
        node = NodeProcess(label, process, log_path)
        started.append(node)
        return node

    yield start
    for node in reversed(started):
        node.stop()


def format_param(value: Any) -> str:
    """Format a Python value as a ``-p name:=value`` YAML literal."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(format_param(item) for item in value) + "]"
    if isinstance(value, str):
        return f"'{value}'"
    return str(value)


@dataclass
class RosClient:
    """A node in the test process, spun in a background thread, with blocking helpers."""

    node: Any
    executor: Any
    received: dict[str, list[Any]] = field(default_factory=dict)

    def call(self, srv_type: Any, name: str, request: Any, timeout_s: float = 30.0) -> Any:
        """Call a service once it is available; fail the test on time-out."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                pytest.fail(f"service {name} did not appear within {timeout_s} s")
            return self.answer(client.call_async(request), name, timeout_s)
        finally:
            self.node.destroy_client(client)

    def answer(self, future: Any, name: str, timeout_s: float = 30.0) -> Any:
        """Wait for a service call's future; fail the test on time-out."""
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                pytest.fail(f"service {name} did not answer within {timeout_s} s")
            time.sleep(0.01)
        return future.result()

    def subscribe(self, msg_type: Any, topic: str, qos: Any = 10) -> list[Any]:
        """Collect every message of a topic into the returned list."""
        messages: list[Any] = self.received.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, messages.append, qos)
        return messages

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float = 30.0,
                 what: str = "condition") -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                pytest.fail(f"timed out after {timeout_s} s waiting for {what}")
            time.sleep(0.02)


@pytest.fixture
def ros_client(ros_domain: int) -> Iterator[RosClient]:
    """Return a RosClient in the test's private domain."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node("test_client", context=context)
    executor = MultiThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield RosClient(node, executor)
    finally:
        executor.shutdown()
        thread.join(timeout=5)  # before the context goes: a spin still under way would raise
        node.destroy_node()
        rclpy.try_shutdown(context=context)
