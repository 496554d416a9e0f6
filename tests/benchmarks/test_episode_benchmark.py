"""Episode time per strategy through the ROS graph, its breakdown, and its ratio to one process without ROS.

The graph run is the collection cell (recorder, scene, camera, tactile, impact_audio, attention,
orchestrator; no classifiers) through scripts/run_cell.py with the orchestrator's study counts
(attention 4 views and points, random 6). An episode lasts from its START to its END event (the
orchestrator's stamps); the servers' own time per service comes from the recorded service
events (REQUEST_RECEIVED to RESPONSE_SENT), camera captures inside a plan counting as the plan's;
"sensing" is the span from the first capture or probe request to the last answer (the shipped
orchestrator senses the three modalities at once, so it is less than their sum).
The in-process run calls the same core classes with the same configs, seeds and counts and no
ROS, one call after another: the object library, the attention planner with a renderer-backed
capture, the renderer at the planned viewpoints, the tactile sensor and modal strike synthesis at
the planned points. Modal analysis is in both, from the same on-disk cache, warmed by the first
in-process run.
The two sides take turns episode by episode: each round starts the graph with the orchestrator's
``start_on_trigger``, starts each episode through ``orchestrator/start_episode``, and once it has
ended (and the graph is idle) runs the same episode in this process. This machine's speed changes
by a quarter within seconds, so a side that ran as a block of its own was measured in another
phase than the other side (ratios from 1.0 to 1.6 from one run to the next). A round's ratio is
the graph's median episode over the in-process median; each round starts a fresh graph and a
fresh in-process cell (first-visit costs of an object on both sides), after one warm-up pass in
this process. Target (issue 7): the median round's ratio under 1.3 for each strategy, for the
cell as shipped. For comparison the graph also runs with one request at a time
(concurrent_sensing false), with lz4-compressed chunks, and without recording the raw sensor
topics ("lean").
"""

from __future__ import annotations

import contextlib
import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from service_msgs.msg import ServiceEventInfo
from std_srvs.srv import Trigger

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_cell"))
from cell_runs import ABORT, END, EPISODE_TOPIC, START, CellRun, collection_config, episode_settings, read_bag  # noqa: E402

from vamat_cell.core.episodes import EpisodeSpec, plan_episodes  # noqa: E402
from vamat_cell.core.orchestrator_config import OrchestratorConfig  # noqa: E402
from vamat_common.qos import CELL_STREAM_INPUT  # noqa: E402
from vamat_msgs.msg import EpisodeEvent  # noqa: E402

OBJECTS = [f"study63_{index:03d}" for index in range(6)]
STRATEGIES = ["attention", "random"]
COUNTS = OrchestratorConfig().counts  # the cell's defaults
TOUCH_FORCE_N, STRIKE_FORCE_N = OrchestratorConfig().touch_force_n, OrchestratorConfig().strike_force_n
RUN_SEED = 0
PROBE_LIMITS = {"max_force_n": 100.0, "tolerance_m": 0.001}  # config/tactile.yaml, config/impact_audio.yaml
TARGET_RATIO = 1.3
ROUNDS = 3  # a fresh graph each; the median round counts
SETTLE_S = 0.2  # from a graph episode's END to the in-process one: the recorder writes its last messages
START_TIMEOUT_S = 120.0  # for the graph to come up and take the first trigger
EPISODE_TIMEOUT_S = 120.0
TRIGGER_ANSWER_S = 2.0  # then the call is made again (the orchestrator refuses it if its episode started)
PHASE_OF_SERVICE = {"scene/load_object": "load", "attention/plan": "plan", "camera/capture": "captures",
                    "tactile/probe": "touch", "impact_audio/probe": "strikes"}
PHASES = ("load", "plan", "captures", "touch", "strikes")
SENSING = ("captures", "touch", "strikes")
COLUMNS = (*PHASES, "sensing", "other", "total")


def stamp_s(stamp: object) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class InProcessCell:
    """The cell's episode work without ROS: every simulator and the planner in this process."""

    def __init__(self) -> None:
        from vamat_attention.core.planner import AttentionPlanner, PlannerConfig
        from vamat_sensors.core.impact_sound import StrikeConfig
        from vamat_sensors.core.modal_analysis import ModalCache
        from vamat_sensors.core.object_library import load_object_set
        from vamat_sensors.core.renderer import Renderer, RendererConfig
        from vamat_sensors.core.tactile import TactileConfig, TactileSensor

        self.objects = load_object_set("study63")
        self.planner = AttentionPlanner(PlannerConfig())  # the cell's defaults
        self.renderer = Renderer(RendererConfig())  # = config/camera.yaml
        self.sensor = TactileSensor(TactileConfig())  # = config/tactile.yaml
        self.modal_cache = ModalCache(None)  # the impact_audio node's default cache
        self.strike_config = StrikeConfig()  # = config/impact_audio.yaml

    def episode(self, spec: EpisodeSpec) -> dict[str, float]:
        """Run one episode; return seconds per phase."""
        from vamat_attention.core.planner import Capture
        from vamat_sensors.core.impact_sound import synthesize_strike
        from vamat_sensors.core.probe_request import validate_probe

        timings = dict.fromkeys(PHASES, 0.0)
        start = time.perf_counter()
        item = self.objects[spec.object_id]
        modes = self.modal_cache.modes(item.mesh, item.physical, 24, 40, max_dofs=12000)
        timings["load"] = time.perf_counter() - start

        def capture(pose: np.ndarray, seed: int) -> Capture:
            view = self.renderer.render(item, pose, seed)
            return Capture(view.color_rgb, view.depth_m, self.renderer.intrinsics.matrix, view.camera_pose)

        start = time.perf_counter()
        plan = self.planner.plan(spec.strategy, item.mesh, spec.counts.n_views, spec.counts.n_points,
                                 spec.seed, capture)
        timings["plan"] = time.perf_counter() - start
        start = time.perf_counter()
        for index, pose in enumerate(plan.viewpoint_poses):
            self.renderer.render(item, pose, spec.sample_seed("vision", index))
        timings["captures"] = time.perf_counter() - start
        points = zip(plan.interest.points, plan.interest.normals, strict=True)
        for index, (point, normal) in enumerate(points):
            start = time.perf_counter()  # the nodes validate every request the same way
            touch = validate_probe(item.mesh, point, -normal, TOUCH_FORCE_N, **PROBE_LIMITS)
            self.sensor.probe(item.mesh, item.surface, touch.point_m, touch.direction, touch.force_n,
                              spec.sample_seed("touch", index))
            timings["touch"] += time.perf_counter() - start
            start = time.perf_counter()
            strike = validate_probe(item.mesh, point, -normal, STRIKE_FORCE_N, **PROBE_LIMITS)
            synthesize_strike(modes, item.physical, strike.point_m, strike.direction, strike.force_n,
                              self.strike_config, np.random.default_rng(spec.sample_seed("audio", index)))
            timings["strikes"] += time.perf_counter() - start
        timings["sensing"] = sum(timings[phase] for phase in SENSING)
        return timings

    def close(self) -> None:
        self.renderer.close()


def graph_breakdown(bag: Path) -> dict[str, dict[str, float]]:
    """Return per episode its total time (START to END) and the servers' time per phase, from the bag."""
    contents = read_bag(bag)
    windows = {}
    for episode_id in contents.episode_ids():
        events = {event.event: stamp_s(event.header.stamp) for event in contents.events_of(episode_id)}
        assert START in events and END in events, f"{episode_id} did not end"
        windows[episode_id] = (events[START], events[END])
    calls: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for service, messages in contents.services.items():
        received: dict[tuple, float] = {}
        for _, event in messages:
            key = (bytes(event.info.client_gid), event.info.sequence_number)
            if event.info.event_type == ServiceEventInfo.REQUEST_RECEIVED:
                received[key] = stamp_s(event.info.stamp)
            elif event.info.event_type == ServiceEventInfo.RESPONSE_SENT and key in received:
                calls[service].append((received.pop(key), stamp_s(event.info.stamp)))
    result = {}
    for episode_id, (begin, end) in windows.items():
        phases = dict.fromkeys(PHASES, 0.0)
        plans = [(a, b) for a, b in calls["attention/plan"] if begin <= a <= end]
        sensing: list[tuple[float, float]] = []
        for service, phase in PHASE_OF_SERVICE.items():
            for a, b in calls[service]:
                inside_plan = service == "camera/capture" and any(p <= a <= q for p, q in plans)
                if begin <= a <= end and not inside_plan:
                    phases[phase] += b - a
                    if phase in SENSING:
                        sensing.append((a, b))
        phases["sensing"] = max(b for _, b in sensing) - min(a for a, _ in sensing)
        phases["total"] = end - begin
        phases["other"] = phases["total"] - phases["load"] - phases["plan"] - phases["sensing"]
        result[episode_id] = phases
    return result


def summary(rows: dict[str, dict[str, float]], strategy: str) -> dict[str, float]:
    """Median of every phase over the episodes of one strategy."""
    chosen = [row for episode_id, row in rows.items() if episode_id.split("#")[0].endswith(f":{strategy}")]
    return {phase: statistics.median(row[phase] for row in chosen) for phase in chosen[0]}


def format_row(name: str, row: dict[str, float]) -> str:
    return f"{name:<22}" + "".join(f"{row.get(p, 0.0):>9.3f}" for p in COLUMNS)


#: Graph variants as run_cell.py --set overrides: the cell as shipped (the target applies to it);
#: one request at a time; lz4-compressed chunks; and recording each large payload twice (in the
#: service events and samples, not again on the raw sensor topics), to show what recording costs.
VARIANTS = {
    "shipped": {},
    "sequential": {"orchestrator.concurrent_sensing": False},
    "lz4": {"recorder.compression": "lz4"},
    "lean": {"recorder.exclude_topics": ["^/camera/color/image_raw", "^/camera/depth/", "^/tactile/image_raw",
                                         "^/impact_audio/audio", "^/attention/saliency"]},
}


def timed_episode(cell: InProcessCell, spec: EpisodeSpec) -> dict[str, float]:
    """Run one episode in this process; return seconds per phase and in total."""
    start = time.perf_counter()
    row = cell.episode(spec)
    row["total"] = time.perf_counter() - start
    row["other"] = row["total"] - sum(row[phase] for phase in PHASES)
    return row


def warm_up() -> None:
    """Run every episode once in this process: imports, first calls and disk caches, uncounted."""
    cell = InProcessCell()
    try:
        for spec in plan_episodes(OBJECTS, STRATEGIES, COUNTS, RUN_SEED):
            cell.episode(spec)
    finally:
        cell.close()


class GraphCpu:
    """CPU seconds the graph's node processes have used so far, thread by thread.

    A thread that has exited counts with what it had used when last seen, so the total never falls.
    """

    def __init__(self, run: CellRun) -> None:
        self._run = run
        self._seen_ns: dict[tuple[int, str], int] = {}

    def seconds(self) -> float:
        for pid in (pids[-1] for pids in self._run.pids().values()):
            for task in Path(f"/proc/{pid}/task").glob("*"):
                with contextlib.suppress(OSError, ValueError):
                    self._seen_ns[(pid, task.name)] = int((task / "schedstat").read_text().split()[0])
        return sum(self._seen_ns.values()) * 1e-9


def has_event(events: list[EpisodeEvent], episode_id: str, kinds: tuple[int, ...]) -> bool:
    return any(event.episode_id == episode_id and event.event in kinds for event in events)


def start_graph_episode(client: object, spec: EpisodeSpec, run: CellRun, events: list[EpisodeEvent]) -> None:
    """Trigger the orchestrator's next episode, which must be ``spec``; wait for the graph to come up.

    Its START counts as well as the answer: an answer sent before the server has matched our
    reader is lost (rmw_fastrtps: "failed to send response (timeout)"), typically the first one.
    """
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline and run.process.poll() is None:
        if client.wait_for_service(timeout_sec=1.0):
            future = client.call_async(Trigger.Request())
            answer_by = time.monotonic() + TRIGGER_ANSWER_S
            while not future.done() and time.monotonic() < answer_by:
                if has_event(events, spec.episode_id, (START,)):
                    client.remove_pending_request(future)
                    return
                time.sleep(0.002)
            if future.done() and future.result().success:
                assert future.result().message == f"starting {spec.episode_id}"
                return
            if not future.done():
                client.remove_pending_request(future)
        time.sleep(0.01)  # its previous episode is still finishing
    run.kill()
    pytest.fail(f"the graph did not start {spec.episode_id}:\n{run.output()}")


def measure_round(variant: str, work_dir: Path, ros_client: object,
                  domain_id: int) -> tuple[dict, dict, tuple[float, float]]:
    """Run the graph's episodes and the same in this process in turn; return both sides' episodes.

    Also returns the CPU seconds the graph used after its episodes' ENDs: while it settled, and
    while the in-process episodes ran (which should be next to nothing).
    """
    work_dir.mkdir()
    config = collection_config(work_dir / "cell.yaml", start_on_trigger=True)
    settings = episode_settings(OBJECTS, STRATEGIES, seed=RUN_SEED,
                                counts={s: (c.n_views, c.n_points) for s, c in COUNTS.items()})
    settings += [flag for name, value in VARIANTS[variant].items()
                 for flag in ("--set", f"{name}={json.dumps(value)}")]
    events: list[EpisodeEvent] = []  # this round's graph only (the episode ids repeat from round to round)
    subscription = ros_client.node.create_subscription(EpisodeEvent, EPISODE_TOPIC, events.append,
                                                       CELL_STREAM_INPUT)
    client = ros_client.node.create_client(Trigger, "/orchestrator/start_episode")
    cell = InProcessCell()
    run = CellRun(work_dir, ["--config", str(config), "--run-id", "bench", "--domain-id", str(domain_id),
                             *settings])
    in_process = {}
    graph_cpu = GraphCpu(run)
    settling_s = idle_s = 0.0
    try:
        for spec in plan_episodes(OBJECTS, STRATEGIES, COUNTS, RUN_SEED):
            start_graph_episode(client, spec, run, events)
            ros_client.wait_for(lambda episode=spec.episode_id: has_event(events, episode, (END, ABORT)),
                                EPISODE_TIMEOUT_S, f"the end of {spec.episode_id}")
            ended_cpu_s = graph_cpu.seconds()
            time.sleep(SETTLE_S)
            settled_cpu_s = graph_cpu.seconds()
            in_process[spec.episode_id] = timed_episode(cell, spec)
            settling_s += settled_cpu_s - ended_cpu_s
            idle_s += graph_cpu.seconds() - settled_cpu_s
        assert run.finish(120.0) == 0, run.output()
    finally:
        run.kill()
        cell.close()
        ros_client.node.destroy_client(client)
        ros_client.node.destroy_subscription(subscription)
    graph = graph_breakdown(work_dir / "bags" / "bench")
    assert sorted(graph) == sorted(in_process)
    return graph, in_process, (settling_s, idle_s)


@pytest.mark.benchmark
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_episode_time_through_the_graph_against_one_process(variant: str, tmp_path: Path, ros_client,
                                                           ros_domain: int) -> None:
    header = f"{'median episode, s':<22}" + "".join(f"{p:>9}" for p in COLUMNS)
    lines = [f"\nepisode benchmark, {variant} cell: {len(OBJECTS)} objects x {STRATEGIES}, "
             f"counts {COUNTS}, {ROUNDS} rounds"]
    ratios: dict[str, list[float]] = {strategy: [] for strategy in STRATEGIES}
    warm_up()
    for index in range(1, ROUNDS + 1):
        graph, in_process, (settling_s, idle_s) = measure_round(variant, tmp_path / f"round{index}",
                                                                ros_client, ros_domain)
        lines += [f"round {index}:", header]
        for strategy in STRATEGIES:
            through_graph, local = summary(graph, strategy), summary(in_process, strategy)
            ratios[strategy].append(through_graph["total"] / local["total"])
            lines += [format_row(f"{strategy} graph", through_graph),
                      format_row(f"{strategy} in-process", local),
                      f"{strategy}: graph / in-process = {ratios[strategy][-1]:.2f}"]
        total_ratio = (sum(row["total"] for row in graph.values())
                       / sum(row["total"] for row in in_process.values()))
        lines.append(f"all episodes: graph / in-process = {total_ratio:.2f}; the graph's CPU after its "
                     f"episodes' ends: {settling_s:.3f} s settling ({SETTLE_S} s each), {idle_s:.3f} s while "
                     "the in-process episodes ran")
    medians = {strategy: statistics.median(values) for strategy, values in ratios.items()}
    lines += [f"{strategy}: median over rounds graph / in-process = {medians[strategy]:.2f} "
              f"(rounds {', '.join(f'{r:.2f}' for r in ratios[strategy])}; target < {TARGET_RATIO})"
              for strategy in STRATEGIES]
    print("\n".join(lines))
    if variant == "shipped":
        assert max(medians.values()) < TARGET_RATIO, "\n".join(lines)
