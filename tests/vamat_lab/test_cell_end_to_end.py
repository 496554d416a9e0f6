"""The whole cell through scripts/run_cell.py: live run, replay, a killed simulator, Ctrl-C at any moment.

A module fixture collects a few random episodes on training objects with the collection cell
(no classifiers) and trains tiny models from that bag (1 epoch, cpu input size): accuracy is
poor by design, what is tested is the plumbing. The live run then explores three other objects
with both strategies and adaptively through every node of the installed cell.yaml, and its bag
must tie every sample to its vote, every episode to one decision and every adaptive probe to a
recorded step; replaying that bag with the same models must decide the same and reproduce every
adaptive step. The robustness tests run the collection cell: a simulator SIGKILLed while
episodes run is reported and respawned and the run still ends, and SIGINT during start-up,
episodes or shutdown stops every node and leaves a readable bag. Ctrl-C during the main job's
evaluation (the live models put where the quick job looks for its own) exits 130 and reports
which episodes were decided and which not.
"""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import foxglove_readers
import numpy as np
import pytest
import run_cell as run_cell_script
import yaml
from cell_runs import (
    ABORT,
    END,
    START,
    CellRun,
    collection_config,
    episode_settings,
    read_bag,
    run_cell,
    write_cell_config,
)
from rosbags.rosbag2 import Reader
from service_msgs.msg import ServiceEventInfo

from vamat_bag.reader import BagReader
from vamat_classify.model_store import run_folder
from vamat_lab.adaptive_replay import STEP_TYPE, messages, recorded_action, redecide
from vamat_lab.main_job import model_settings, split_objects
from vamat_lab.run_results import episode_results

pytestmark = [pytest.mark.graph, pytest.mark.timeout(900)]

TRAIN_OBJECTS = ["study63_002", "study63_003", "study63_004", "study63_005"]  # steel, ceramic, plastic, wood
LIVE_OBJECTS = ["study63_000", "study63_001", "study63_009"]  # polycarbonate, plastic, polycarbonate
STRATEGIES = ["attention", "random"]
LIVE_STRATEGIES = [*STRATEGIES, "adaptive"]
MODALITIES = ("vision", "touch", "audio")
RUN_TIMEOUT_S = 420.0  # one run_cell.py run on a loaded 2-core machine, start-up included


@dataclass(frozen=True)
class LiveRun:
    cwd: Path
    models: Path
    collection_bag: Path
    bag: Path
    output: str


def train_tiny_models(bag: Path, folder: Path) -> Path:
    """Train every modality (1 epoch) and the fusion MLP from a collection bag into ``folder``."""
    from vamat_classify.training_run import TrainingOptions, train_models

    train_models(TrainingOptions(bags=(bag,), input_size="cpu", epochs=1, batch_size=8, n_splits=3,
                                 hold_out_test=False, fusion=True, fusion_epochs=3,
                                 cache_dir=folder.parent / "cache"), folder)
    return folder


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> LiveRun:
    """Collect on the training objects, train tiny models, then run the whole cell on LIVE_OBJECTS."""
    cwd = tmp_path_factory.mktemp("cell")
    collection = collection_config(cwd / "collect.yaml")
    run_cell(cwd, ["--config", str(collection), "--run-id", "collect",
                   *episode_settings(TRAIN_OBJECTS, ["random"])], RUN_TIMEOUT_S)
    models = train_tiny_models(cwd / "bags" / "collect", cwd / "models")
    cell = write_cell_config(cwd / "cell.yaml")
    settings = [flag for setting in model_settings(models) for flag in ("--set", setting)]
    run = run_cell(cwd, ["--config", str(cell), "--run-id", "live",
                         *episode_settings(LIVE_OBJECTS, LIVE_STRATEGIES), *settings], RUN_TIMEOUT_S)
    return LiveRun(cwd, models, cwd / "bags" / "collect", cwd / "bags" / "live", run.output())


@pytest.mark.parametrize("run", ["collect", "live"])
def test_the_bag_holds_every_episode_from_its_first_call(live: LiveRun, run: str) -> None:
    """The recorder records the graph's topics before the first episode starts: nothing early is lost."""
    bag, objects = (live.collection_bag, TRAIN_OBJECTS) if run == "collect" else (live.bag, LIVE_OBJECTS)
    strategies = ["random"] if run == "collect" else LIVE_STRATEGIES
    loads = read_bag(bag).services["scene/load_object"]
    for event_type in (ServiceEventInfo.REQUEST_RECEIVED, ServiceEventInfo.RESPONSE_SENT):
        calls = [event for _, event in loads if event.info.event_type == event_type]
        assert len(calls) == len(objects) * len(strategies), (run, event_type, len(calls))
    received = [event.request[0].object_id for _, event in loads
                if event.info.event_type == ServiceEventInfo.REQUEST_RECEIVED]
    assert received == [object_id for object_id in objects for _ in strategies]
    results = episode_results([bag])
    assert len(results) == len(objects) * len(strategies)
    assert all(result.truth is not None for result in results), [(r.episode_id, r.truth) for r in results]


def test_a_cell_run_decides_every_object_and_its_bag_is_consistent(live: LiveRun) -> None:
    contents = read_bag(live.bag)
    expected = [f"{object_id}:{strategy}" for object_id in LIVE_OBJECTS for strategy in LIVE_STRATEGIES]
    assert contents.episode_ids() == expected, live.output
    decisions = {decision.episode_id: decision for decision in contents.decisions}
    assert len(contents.decisions) == len(expected) and sorted(decisions) == sorted(expected)

    for episode_id in expected:
        events = contents.events_of(episode_id)
        assert [event.event for event in events] == [START, END], (episode_id, events)
        end = events[-1]
        counts = {"vision": end.n_vision, "touch": end.n_touch, "audio": end.n_audio}
        adaptive = episode_id.endswith(":adaptive")
        assert (sum if adaptive else min)(counts.values()) >= 1, (episode_id, counts)
        for modality in MODALITIES:
            samples = [s for s in contents.samples[modality] if s.episode_id == episode_id]
            assert sorted(s.index for s in samples) == list(range(counts[modality])), (episode_id, modality)
            assert all(s.strategy == episode_id.split(":")[1] for s in samples)
            votes = [v for v in contents.votes[modality] if v.episode_id == episode_id]
            indices = sorted(v.sample_index for v in votes)
            assert indices == list(range(counts[modality])), (episode_id, modality)
            assert all(v.predicted == v.labels[int(np.argmax(v.probabilities))] for v in votes)
        decision = decisions[episode_id]
        assert dict(zip(decision.modalities, decision.samples_used, strict=True)) == {
            m: n for m, n in counts.items() if n}
        assert (decision.stop_reason, decision.cost_s) == (end.stop_reason, end.cost_s)
        assert decision.stop_reason in (("confident", "budget", "exhausted") if adaptive else ("plan",))
        assert decision.method == "calibrated_product" if adaptive else decision.method == "feature_mlp"
        assert decision.predicted in decision.labels
        assert sum(decision.probabilities) == pytest.approx(1.0, abs=1e-4)

    known = set(expected)
    assert all(s.episode_id in known for samples in contents.samples.values() for s in samples)
    assert all(v.episode_id in known for votes in contents.votes.values() for v in votes)
    results = episode_results([live.bag])
    assert [(r.episode_id, r.outcome) for r in results] == [(e, "decided") for e in expected]
    assert all(r.truth is not None and set(r.modality_predictions) == set(MODALITIES) for r in results)
    assert all(f"{m}_classifier" in live.output for m in MODALITIES)


def test_every_adaptive_probe_follows_a_recorded_step_of_the_policy(live: LiveRun) -> None:
    contents = read_bag(live.bag)
    steps = messages(live.bag, STEP_TYPE)
    for object_id in LIVE_OBJECTS:
        episode_id = f"{object_id}:adaptive"
        own = [s for s in steps if s.episode_id == episode_id]
        end = contents.events_of(episode_id)[-1]
        probes = end.n_vision + end.n_touch + end.n_audio
        assert [s.step for s in own] == list(range(probes + 1))
        assert [s.action for s in own] == ["probe"] * probes + ["stop"]
        assert own[-1].stop_reason == end.stop_reason
        assert own[-1].spent_cost_s == pytest.approx(end.cost_s)
        for step in own[:-1]:  # each probe is the sample of its modality's next index and plan rank
            taken = {"vision": step.n_vision, "touch": step.n_touch, "audio": step.n_audio}[step.modality]
            assert step.candidate == taken
        assert all(redecide(step) == recorded_action(step) for step in own)
        assert own[0].probabilities == pytest.approx([1 / len(own[0].labels)] * len(own[0].labels))
        assert max(own[0].expected_gain_bits) > 0  # the tiny models' validation confusion tells something


def test_the_live_bag_decodes_with_foxglove_readers(live: LiveRun) -> None:
    code, report = foxglove_readers.decode_bag(next(live.bag.glob("*.mcap")))
    assert code == 0 and report["failures"] == {}, report["failures"]
    topics = report["topics"]
    assert report["profile"] == "ros2"
    assert report["statistics"] == sum(topic["messages"] for topic in topics.values())
    for topic in ("/camera/color/image_raw", "/attention/saliency", "/tactile/image_raw"):
        assert topics[topic]["sample"].startswith("rgb8 "), (topic, topics[topic])
    assert topics["/camera/depth/image_rect_raw"]["sample"].startswith("32FC1 ")
    assert topics["/attention/markers"]["sample"].endswith(" markers")
    assert topics["/fusion/decision"]["messages"] == len(read_bag(live.bag).decisions)


def test_replaying_the_live_bag_decides_what_the_live_run_decided(live: LiveRun) -> None:
    run = run_cell(live.cwd, ["--replay", str(live.bag), "--models", str(live.models), "--run-id", "replay"],
                   RUN_TIMEOUT_S)
    recorded = {d.episode_id: d for d in read_bag(live.bag).decisions}
    replayed = {d.episode_id: d for d in read_bag(live.cwd / "bags" / "replay").decisions}
    assert sorted(replayed) == sorted(recorded), run.output()
    for episode_id, decision in recorded.items():
        again = replayed[episode_id]
        assert again.predicted == decision.predicted, episode_id
        assert list(again.labels) == list(decision.labels), episode_id
        assert list(again.modality_predictions) == list(decision.modality_predictions), episode_id
        assert list(again.samples_used) == list(decision.samples_used), episode_id
        np.testing.assert_allclose(again.probabilities, decision.probabilities, atol=1e-5, err_msg=episode_id)
    output = run.output()
    assert f"replay of {live.bag}" in output
    assert all(episode_id in output for episode_id in recorded)
    assert all(f"accuracy {strategy}: fusion" in output for strategy in LIVE_STRATEGIES)
    steps = len(messages(live.bag, STEP_TYPE))
    assert (f"adaptive steps: {steps} of {steps} decisions of {len(LIVE_OBJECTS)} episodes reproduced by the "
            f"policy; {steps} of {steps} posteriors recomputed from the replay's votes") in output
    assert "; 0 episodes decided otherwise" in output


def test_a_killed_simulator_is_reported_and_respawned_and_the_run_goes_on(tmp_path: Path) -> None:
    # Episodes: A:attention, A:random, B:attention, B:random. The kill lands while B:attention
    # plans (seconds of exploration views), before its touch probes: they wait for the respawn.
    objects = LIVE_OBJECTS[:2]
    episodes = [f"{object_id}:{strategy}" for object_id in objects for strategy in STRATEGIES]
    config = collection_config(tmp_path / "cell.yaml", service_timeout_s=15.0)  # respawn: the default
    run = CellRun(tmp_path, ["--config", str(config), "--run-id", "killed",
                             *episode_settings(objects, STRATEGIES)])
    try:
        run.wait_for_line(rf"\]: episode 3/4: {episodes[2]}", RUN_TIMEOUT_S)
        victim = run.pids()["tactile"][0]
        os.kill(victim, signal.SIGKILL)
        code = run.finish(RUN_TIMEOUT_S)
    finally:
        run.kill()
    output = run.output()
    assert code == 0, output
    assert "node 'tactile' exited unexpectedly with signal SIGKILL: respawning it" in output
    assert "respawning tactile (restart 1" in output
    stopping = next(line for line in output.splitlines() if "[launcher] stopping " in line)
    assert "not up yet" not in stopping, stopping  # the respawned tactile node was up again
    assert len(run.pids()["tactile"]) == 2 and run.pids()["tactile"][0] == victim, run.pids()
    assert not run.leftover_processes()

    contents = read_bag(tmp_path / "bags" / "killed")
    assert contents.episode_ids() == episodes, output
    for episode_id in episodes:  # the affected episode too: its probes went to the respawned node
        assert [event.event for event in contents.events_of(episode_id)] == [START, END], output
    affected = contents.events_of(episodes[2])[-1]
    touch = [s for s in contents.samples["touch"] if s.episode_id == episodes[2]]
    assert len(touch) == affected.n_touch == 2


def test_a_killed_recorder_goes_on_in_a_new_file_of_a_bag_every_reader_reads(tmp_path: Path) -> None:
    objects = LIVE_OBJECTS[:2]
    episodes = [f"{object_id}:{strategy}" for object_id in objects for strategy in STRATEGIES]
    config = collection_config(tmp_path / "cell.yaml")
    run = CellRun(tmp_path, ["--config", str(config), "--run-id", "recorder",
                             *episode_settings(objects, STRATEGIES)])
    try:
        run.wait_for_line(rf"\]: episode 2/4: {episodes[1]}", RUN_TIMEOUT_S)
        time.sleep(1.0)  # its probes are under way
        os.kill(run.pids()["recorder"][0], signal.SIGKILL)
        code = run.finish(RUN_TIMEOUT_S)
    finally:
        run.kill()
    output = run.output()
    assert code == 0 and "respawning recorder (restart 1" in output, output
    bag = tmp_path / "bags" / "recorder"
    assert sorted(path.name for path in bag.glob("*.mcap")) == ["recorder_0.mcap", "recorder_1.mcap"]
    with Reader(bag) as reader:  # rosbags needs metadata.yaml and indexed files
        assert reader.message_count > 0
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == ["recorder_0.mcap", "recorder_1.mcap"]
    contents = read_bag(bag)
    assert contents.episode_ids() == episodes, output
    for episode_id in episodes:  # latched history refills what the recorder missed, once
        events = [event.event for event in contents.events_of(episode_id)]
        assert events == [START, END], (episode_id, events)
        last = contents.events_of(episode_id)[-1]
        for modality, count in (("vision", last.n_vision), ("touch", last.n_touch), ("audio", last.n_audio)):
            indices = sorted(s.index for s in contents.samples[modality] if s.episode_id == episode_id)
            assert indices == list(range(count)), (episode_id, modality, indices)


def test_a_modality_that_keeps_failing_aborts_its_episode_and_the_run_goes_on(tmp_path: Path) -> None:
    # Every touch is refused (force above the tactile node's maximum): while vision and audio are
    # sensed at once, each episode must abort with tactile's reason, and every episode must end.
    objects = LIVE_OBJECTS[:1]
    config = collection_config(tmp_path / "cell.yaml", touch_force_n=500.0)
    run = run_cell(tmp_path, ["--config", str(config), "--run-id", "refused",
                              *episode_settings(objects, STRATEGIES)], RUN_TIMEOUT_S)
    contents = read_bag(tmp_path / "bags" / "refused")
    assert contents.episode_ids() == [f"{objects[0]}:{strategy}" for strategy in STRATEGIES]
    for episode_id in contents.episode_ids():
        events = contents.events_of(episode_id)
        assert [event.event for event in events] == [START, ABORT], run.output()
        assert "tactile/probe" in events[-1].message and "force" in events[-1].message, events[-1]
        assert events[-1].n_touch == 0
    assert not contents.samples.get("touch"), "a refused probe published a sample"
    assert "2 aborted" in run.output()


PHASES = {
    "startup": r"^\[launcher\] started attention \(pid",  # the cell is not up yet
    "episodes": r"\]: episode 1/2",  # the orchestrator runs an attention episode (seconds long)
    "shutdown": r"^\[launcher\] stopping .* \(SIGINT\)",  # the run ended, the launcher stops the nodes
}


@pytest.mark.parametrize("phase", list(PHASES))
def test_sigint_at_any_moment_stops_the_cell_cleanly(phase: str, tmp_path: Path) -> None:
    config = collection_config(tmp_path / "cell.yaml")
    run = CellRun(tmp_path, ["--config", str(config), "--run-id", "stopped",
                             *episode_settings(LIVE_OBJECTS[:1], STRATEGIES)])
    try:
        run.wait_for_line(PHASES[phase], RUN_TIMEOUT_S)
        run.interrupt()
        code = run.finish(120.0)
    finally:
        run.kill()
    output = run.output()
    assert code == 0, output  # the launcher's exit code for a requested stop
    assert "cell stopped (exit code 0)" in output
    assert "SIGINT received: stopping the cell" in output
    assert not run.leftover_processes(), output

    bag = tmp_path / "bags" / "stopped"
    if phase == "startup" and not list(bag.glob("*.mcap")):
        return  # stopped before the recorder opened its bag
    with BagReader(bag) as reader:
        count = sum(1 for _ in reader.messages())
        complete = reader.complete
    assert count > 0
    if phase != "startup":
        assert complete, output
        events = read_bag(bag).events
        assert events and events[0].event == START
    if complete:
        from rosbags.rosbag2 import Reader

        with Reader(bag) as reader:
            assert sum(1 for _ in reader.messages()) == count


def test_sigint_during_the_main_job_exits_130_and_reports_what_was_not_decided(live: LiveRun,
                                                                                 tmp_path: Path) -> None:
    args = ["--quick", "--verbose", "--models-dir", str(tmp_path / "models")]
    job = run_cell_script.job_config(run_cell_script.get_args_parser().parse_args(args))
    train_objects, held_out = split_objects(job)
    shutil.copytree(live.models, run_folder(job.models_key(train_objects), job.models_dir))
    planned = len(held_out) * len(job.evaluated)
    stop_at = random.Random(35).randint(2, planned // 2)  # a moment among the first episodes, seeded
    run = CellRun(tmp_path, args)
    try:
        run.wait_for_line(rf"\]: episode {stop_at}/{planned}: ", RUN_TIMEOUT_S)
        run.interrupt()
        code = run.finish(120.0)
    finally:
        run.kill()
    output = run.output()
    assert code == 130, output
    assert "reusing the models" in output and not run.leftover_processes(), output
    (decided,) = [int(n) for n in re.findall(rf"interrupted: (\d+) of {planned} episodes decided", output)]
    assert decided < stop_at, output
    report = next((tmp_path / "runs").glob("*/report/report.md")).read_text()
    assert f"interrupted: {decided} of {planned} episodes decided" in report
    table = report.split("## Decisions", 1)[1]
    # the episode under way when the signal came is unfinished, or not started if its START was not out
    assert planned - stop_at <= table.count("not started") <= planned - stop_at + 1, table
    results = json.loads((next((tmp_path / "runs").glob("*/report/results.json"))).read_text())
    assert len(results) == planned and sum(r["outcome"] == "decided" for r in results) == decided
