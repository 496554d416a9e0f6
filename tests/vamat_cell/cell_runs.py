"""Shared by the cell's end-to-end tests and the episode benchmark: cell configs, runs, bag contents.

A ``CellRun`` is ``scripts/run_cell.py`` as a subprocess in a working directory of its own (its
``runs/`` and ``bags/`` land there), its merged output collected line by line so a test can wait
for a line (an episode starting, the launcher stopping) and then act (a signal, a kill). Configs
are written from the installed ``cell.yaml``, so the tests run the cell users run.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

from vamat_bag.reader import BagReader
from vamat_cell.core.process_supervisor import group_members
from vamat_cell.launcher import default_config_path
from vamat_lab.collection import COLLECTION_NODES

REPO = Path(__file__).resolve().parents[2]
RUN_CELL = REPO / "scripts" / "run_cell.py"
STARTED = re.compile(r"started (\w+) \(pid (\d+)\)")
EPISODE_TOPIC = "/cell/episode"
SAMPLE_TOPICS = {m: f"/cell/samples/{m}" for m in ("vision", "touch", "audio")}
VOTE_TOPICS = {m: f"/classify/{m}/votes" for m in ("vision", "touch", "audio")}
DECISION_TOPIC = "/fusion/decision"
START, END, ABORT = 0, 1, 2


def write_cell_config(path: Path, nodes: tuple[str, ...] | None = None, respawn: tuple[str, ...] = (),
                      overrides: dict[str, dict] | None = None, **cell: object) -> Path:
    """Write the installed cell.yaml, narrowed to ``nodes``, with ``respawn`` nodes respawning."""
    config = yaml.safe_load(default_config_path().read_text())
    entries = [n for n in config["cell"]["nodes"] if nodes is None or n["name"] in nodes]
    for entry in entries:
        if entry["name"] in respawn:
            entry.update(respawn=True, respawn_delay_s=0.5)
        entry["overrides"] = {**entry.get("overrides", {}), **(overrides or {}).get(entry["name"], {})}
    config["cell"].update(cell, nodes=entries)
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def collection_config(path: Path, respawn: tuple[str, ...] = (), **orchestrator: object) -> Path:
    """Write the cell that collects episodes without classifiers (the main job's collection cell)."""
    return write_cell_config(path, COLLECTION_NODES, respawn,
                             {"orchestrator": {"wait_for_decision": False, **orchestrator}})


def episode_settings(objects: list[str], strategies: list[str], seed: int = 0,
                     counts: dict[str, tuple[int, int]] | None = None) -> list[str]:
    """Return run_cell.py ``--set`` flags for episodes over ``objects``; counts: strategy -> (views, points).

    Without ``counts`` every strategy takes 2 views and 2 points: small, CI-sized episodes.
    """
    values: dict[str, object] = {"object_ids": json.dumps(objects), "strategies": json.dumps(strategies),
                                 "run_seed": seed}
    for strategy in ("attention", "random"):
        values[f"{strategy}_views"], values[f"{strategy}_points"] = (counts or {}).get(strategy, (2, 2))
    return [flag for name, value in values.items() for flag in ("--set", f"orchestrator.{name}={value}")]


@dataclass
class CellRun:
    """run_cell.py running in ``cwd``; ``lines`` fills as it prints (launcher and nodes merged)."""

    cwd: Path
    args: list[str]
    lines: list[str] = field(default_factory=list)
    env: dict[str, str] | None = None  # the launcher's environment (default: this process's)

    def __post_init__(self) -> None:
        self.process = subprocess.Popen([sys.executable, str(RUN_CELL), *self.args], cwd=self.cwd,
                                        env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                        text=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line.rstrip("\n"))

    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for_line(self, pattern: str, timeout_s: float) -> re.Match:
        """Return the first output line matching ``pattern``; fail (stopping the run) on time-out or exit."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        seen = 0
        while True:
            for line in self.lines[seen:]:
                if match := regex.search(line):
                    return match
                seen += 1
            if self.process.poll() is not None and not self._reader.is_alive() and seen == len(self.lines):
                pytest.fail(f"run_cell.py exited ({self.process.returncode}) before printing "
                            f"{pattern!r}:\n{self.output()}")
            if time.monotonic() > deadline:
                self.kill()
                pytest.fail(f"no line matching {pattern!r} within {timeout_s} s:\n{self.output()}")
            time.sleep(0.05)

    def finish(self, timeout_s: float) -> int:
        """Wait for the run to end and return its exit code; stop it and fail the test on time-out."""
        try:
            self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"run_cell.py did not finish within {timeout_s} s:\n{self.output()}")
        self._reader.join(timeout=10)
        return self.process.returncode

    def interrupt(self) -> None:
        """Send SIGINT to the launcher alone, as Ctrl-C does (nodes run in sessions of their own)."""
        self.process.send_signal(signal.SIGINT)

    def kill(self) -> None:
        """Stop a run that hangs: interrupt it, then SIGKILL it and every node it started."""
        if self.process.poll() is None:
            self.interrupt()
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for pids in self.pids().values():
            for pid in pids:
                for member in group_members(pid):
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(member, signal.SIGKILL)

    def pids(self) -> dict[str, list[int]]:
        """Return every pid the launcher reported per node, in start order (respawns appended)."""
        started: dict[str, list[int]] = {}
        for line in list(self.lines):
            if (match := STARTED.search(line)) and line.startswith("[launcher]"):
                started.setdefault(match.group(1), []).append(int(match.group(2)))
        return started

    def leftover_processes(self) -> dict[str, list[int]]:
        """Return the live processes left in the process group of any node the launcher started."""
        left = {name: [m for pid in pids for m in group_members(pid)] for name, pids in self.pids().items()}
        return {name: members for name, members in left.items() if members}


def run_cell(cwd: Path, args: list[str], timeout_s: float) -> CellRun:
    """Run run_cell.py to its end; fail the test unless it exits 0."""
    run = CellRun(cwd, args)
    code = run.finish(timeout_s)
    assert code == 0, f"run_cell.py {' '.join(args)} exited {code}:\n{run.output()}"
    return run


@dataclass
class BagContents:
    """The episode-level messages of a cell bag, decoded."""

    events: list = field(default_factory=list)  # EpisodeEvent, in recorded order
    samples: dict[str, list] = field(default_factory=dict)  # modality -> Sample
    votes: dict[str, list] = field(default_factory=dict)  # modality -> MaterialVote
    decisions: list = field(default_factory=list)  # MaterialDecision
    services: dict[str, list] = field(default_factory=dict)  # service -> (log time ns, event message)

    def events_of(self, episode_id: str) -> list:
        return [event for event in self.events if event.episode_id == episode_id]

    def episode_ids(self) -> list[str]:
        return list(dict.fromkeys(event.episode_id for event in self.events))


def read_bag(bag: Path) -> BagContents:
    """Read the episode events, samples, votes, decisions and service events of a bag."""
    contents = BagContents()
    with BagReader(bag) as reader:
        topics = reader.topics
        for message in reader.messages():
            topic, msg = message.topic, message.message
            if topic == EPISODE_TOPIC:
                contents.events.append(msg)
            elif topic == DECISION_TOPIC:
                contents.decisions.append(msg)
            elif topic.startswith("/cell/samples/"):
                contents.samples.setdefault(msg.modality, []).append(msg)
            elif topic in VOTE_TOPICS.values():
                contents.votes.setdefault(msg.modality, []).append(msg)
            elif topics[topic].endswith("_Event") and "/srv/" in topics[topic]:
                service = topic.removesuffix("/_service_event").lstrip("/")
                contents.services.setdefault(service, []).append((message.log_time_ns, msg))
    return contents
