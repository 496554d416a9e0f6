"""Every node of the cell but the orchestrator SIGKILLed while an episode senses: what survives.

The whole cell runs with tiny models (``tiny_cell``, cell_fixtures.py), classifiers and fusion
included. Then, for each victim, the installed cell.yaml explores two
objects with both strategies (four episodes, 2 views and 2 points each) and the victim is
killed while the second episode senses. Recorded per fault: the run's exit code, whether the
victim respawned, how many lost requests were sent again, each episode's outcome, the affected
episode's time (START to its decision or ABORT) against the others', whether its decision had
every vote, and whether rosbags (which needs ``metadata.yaml`` and indexed files) reads the
bag, with how many files and messages.

    python3 scripts/run_tests.py --benchmarks -k cell_faults
    VAMAT_FAULT_NODES=tactile,recorder python3 scripts/run_tests.py --benchmarks -k cell_faults

The table goes to the console and runs/benchmarks/cell_faults.json.
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import pytest
import yaml
from rosbags.rosbag2 import Reader

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_cell"))
sys.path.insert(0, str(REPO / "tests" / "vamat_lab"))
from cell_fixtures import tiny_cell  # noqa: E402, F401 (the fixture the test takes)
from cell_runs import CellRun, episode_settings, read_bag  # noqa: E402
from test_cell_end_to_end import RUN_TIMEOUT_S  # noqa: E402

from vamat_cell.launcher import default_config_path  # noqa: E402
from vamat_lab.run_results import episode_results  # noqa: E402

pytestmark = [pytest.mark.benchmark, pytest.mark.timeout(7200)]

OBJECTS = ["study63_000", "study63_001"]
STRATEGIES = ["attention", "random"]
AFFECTED = 2  # the episode (1-based) the kill aims at: study63_000:random, whose plan takes milliseconds
KILL_DELAY_S = 0.3  # after the episode's start: its probes are under way
LOST = "lost: its server went away"


def victims() -> list[str]:
    """The nodes to kill: VAMAT_FAULT_NODES (comma-separated), else every node but the orchestrator."""
    chosen = os.environ.get("VAMAT_FAULT_NODES")
    if chosen:
        return chosen.split(",")
    nodes = yaml.safe_load(default_config_path().read_text())["cell"]["nodes"]
    return [node["name"] for node in nodes if not node.get("exit_stops_cell")]


@dataclass(frozen=True)
class FaultResult:
    victim: str
    exit_code: int
    respawned: bool
    resent: int  # requests sent again because their server went away
    outcomes: dict[str, str]  # episode id -> decided / aborted (reason) / ...
    affected: str  # the episode running when the victim died (or the next one)
    affected_s: float  # the affected episode, START to its decision or ABORT
    others_s: float  # median of the other episodes
    bag_files: int
    rosbags_messages: int  # -1: rosbags cannot read the bag
    samples_missing: int  # counted by END events but not in the bag
    votes_short: int  # counted by END events but not used by the decision (a classifier was down)
    leftovers: int  # processes left after the run

    def row(self) -> str:
        decided = sum(1 for outcome in self.outcomes.values() if outcome == "decided")
        aborted = [f"{e}: {o}" for e, o in self.outcomes.items() if o.startswith("aborted")]
        bag = f"{self.rosbags_messages} msgs in {self.bag_files} files" if self.rosbags_messages >= 0 \
            else "unreadable by rosbags"
        return (f"{self.victim:18s} exit {self.exit_code}  respawned {str(self.respawned):5s}  "
                f"resent {self.resent}  decided {decided}/{len(self.outcomes)}  "
                f"{self.affected} {self.affected_s:5.1f} s (others {self.others_s:4.1f} s)  {bag}  "
                f"samples missing {self.samples_missing}  decided without {self.votes_short} votes  "
                f"leftovers {self.leftovers}"
                + "".join(f"\n{'':20s}{line}" for line in aborted))


def stamp_s(message) -> float:
    return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9


def rosbags_count(bag: Path) -> int:
    try:
        with Reader(bag) as reader:
            return reader.message_count
    except Exception:  # noqa: BLE001 - what rosbags raises for an unfinished bag varies
        return -1


def run_fault(cwd: Path, config: Path, settings: list[str], victim: str) -> FaultResult:
    run_id = f"kill_{victim}"
    run = CellRun(cwd, ["--config", str(config), "--run-id", run_id,
                        *episode_settings(OBJECTS, STRATEGIES), *settings])
    try:
        run.wait_for_line(rf"\]: episode {AFFECTED}/", RUN_TIMEOUT_S)
        time.sleep(KILL_DELAY_S)
        killed_s = time.time()
        os.kill(run.pids()[victim][-1], signal.SIGKILL)
        code = run.finish(RUN_TIMEOUT_S)
    finally:
        run.kill()
    output = run.output()
    bag = cwd / "bags" / run_id
    contents = read_bag(bag)
    decisions = {decision.episode_id: decision for decision in contents.decisions}
    spans = {}  # episode id -> (START, decision or last event), s of the system clock
    for episode_id in contents.episode_ids():
        last = decisions.get(episode_id, contents.events_of(episode_id)[-1])
        spans[episode_id] = (stamp_s(contents.events_of(episode_id)[0]), stamp_s(last))
    ids = list(spans)
    durations = {episode_id: end - start for episode_id, (start, end) in spans.items()}
    affected = next((e for e, (start, end) in spans.items() if killed_s < end), "")
    outcomes = {result.episode_id: result.outcome + (f" ({result.message})" if result.message else "")
                for result in episode_results([bag])}
    missing = short = 0
    for episode_id in ids:
        last = contents.events_of(episode_id)[-1]
        counted = {"vision": int(last.n_vision), "touch": int(last.n_touch), "audio": int(last.n_audio)}
        for modality, expected in counted.items():
            got = sum(1 for s in contents.samples.get(modality, []) if s.episode_id == episode_id)
            missing += max(0, expected - got)
        if (decision := decisions.get(episode_id)) is not None:
            used = dict(zip(decision.modalities, map(int, decision.samples_used), strict=True))
            short += sum(max(0, counted[m] - used.get(m, 0)) for m in counted)
    others = [durations[e] for e in ids if e != affected]
    return FaultResult(
        victim=victim, exit_code=code, respawned=f"respawning {victim} (restart 1" in output,
        resent=output.count(LOST), outcomes=outcomes, affected=affected,
        affected_s=durations.get(affected, float("nan")),
        others_s=statistics.median(others) if others else float("nan"),
        bag_files=len(list(bag.glob("*.mcap"))), rosbags_messages=rosbags_count(bag),
        samples_missing=missing, votes_short=short,
        leftovers=sum(len(pids) for pids in run.leftover_processes().values()))


def test_the_cell_survives_the_crash_of_any_node_but_the_orchestrator(tiny_cell) -> None:  # noqa: F811
    cwd, config, settings = tiny_cell
    results = []
    for victim in victims():
        result = run_fault(cwd, config, settings, victim)
        print(result.row(), flush=True)
        results.append(result)
    path = REPO / "runs" / "benchmarks" / "cell_faults.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([asdict(result) for result in results], indent=2))
    print(f"written {path}")
    for result in results:
        assert result.exit_code == 0 and result.respawned, result
        assert len(result.outcomes) == len(OBJECTS) * len(STRATEGIES), result
        assert all(o == "decided" or o.startswith("aborted") for o in result.outcomes.values()), result
        assert result.rosbags_messages > 0 and result.leftovers == 0, result
