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
Each round runs the in-process work, the graph, and the in-process work again (both in-process
runs count); a round's ratio is the graph's median episode over the in-process median. Target
(issue 7): the median round's ratio under 1.3 for each strategy, for the cell as shipped. For
comparison the graph also runs with one request at a time (concurrent_sensing false), with
lz4-compressed chunks, and without recording the raw sensor topics ("lean").
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from service_msgs.msg import ServiceEventInfo

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_cell"))
from cell_runs import END, START, collection_config, episode_settings, read_bag, run_cell  # noqa: E402

from vamat_cell.core.episodes import EpisodeSpec, SampleCounts, plan_episodes  # noqa: E402

OBJECTS = [f"study63_{index:03d}" for index in range(6)]
STRATEGIES = ["attention", "random"]
COUNTS = {"attention": SampleCounts(4, 4), "random": SampleCounts(6, 6)}  # config/orchestrator.yaml
TOUCH_FORCE_N, STRIKE_FORCE_N = 10.0, 5.0  # config/orchestrator.yaml
RUN_SEED = 0
PROBE_LIMITS = {"max_force_n": 100.0, "tolerance_m": 0.001}  # config/tactile.yaml, config/impact_audio.yaml
TARGET_RATIO = 1.3
ROUNDS = 3  # the machine's speed drifts from minute to minute; the median round counts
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
        self.planner = AttentionPlanner(PlannerConfig())  # = config/attention.yaml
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


def run_in_process() -> dict[str, dict[str, float]]:
    """Run the episodes in this process; return seconds per phase and in total, per episode."""
    cell = InProcessCell()
    try:
        local = {}
        for spec in plan_episodes(OBJECTS, STRATEGIES, COUNTS, RUN_SEED):
            start = time.perf_counter()
            local[spec.episode_id] = cell.episode(spec)
            local[spec.episode_id]["total"] = time.perf_counter() - start
            local[spec.episode_id]["other"] = local[spec.episode_id]["total"] - sum(
                local[spec.episode_id][phase] for phase in PHASES)
    finally:
        cell.close()
    return local


def measure_round(variant: str, work_dir: Path) -> tuple[dict, dict, float]:
    """Run in-process, the graph, in-process again; return both sides' episodes and the graph's wall time.

    Both in-process runs count, so the machine's drift during the graph run weighs on both sides alike.
    """
    before = run_in_process()
    work_dir.mkdir()
    config = collection_config(work_dir / "cell.yaml")
    settings = episode_settings(OBJECTS, STRATEGIES, seed=RUN_SEED,
                                counts={s: (c.n_views, c.n_points) for s, c in COUNTS.items()})
    settings += [flag for name, value in VARIANTS[variant].items()
                 for flag in ("--set", f"{name}={json.dumps(value)}")]
    started = time.perf_counter()
    run_cell(work_dir, ["--config", str(config), "--run-id", "bench", *settings], 900.0)
    wall_s = time.perf_counter() - started
    graph = graph_breakdown(work_dir / "bags" / "bench")
    assert sorted(graph) == sorted(before)
    in_process = {**before, **{f"{key}#after": row for key, row in run_in_process().items()}}
    return graph, in_process, wall_s


@pytest.mark.benchmark
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_episode_time_through_the_graph_against_one_process(variant: str, tmp_path: Path) -> None:
    header = f"{'median episode, s':<22}" + "".join(f"{p:>9}" for p in COLUMNS)
    lines = [f"\nepisode benchmark, {variant} cell: {len(OBJECTS)} objects x {STRATEGIES}, "
             f"counts {COUNTS}, {ROUNDS} rounds"]
    ratios: dict[str, list[float]] = {strategy: [] for strategy in STRATEGIES}
    for index in range(1, ROUNDS + 1):
        graph, in_process, wall_s = measure_round(variant, tmp_path / f"round{index}")
        lines += [f"round {index}:", header]
        for strategy in STRATEGIES:
            through_graph, local = summary(graph, strategy), summary(in_process, strategy)
            ratios[strategy].append(through_graph["total"] / local["total"])
            lines += [format_row(f"{strategy} graph", through_graph),
                      format_row(f"{strategy} in-process", local),
                      f"{strategy}: graph / in-process = {ratios[strategy][-1]:.2f}"]
        total_ratio = (sum(row["total"] for row in graph.values())
                       / (sum(row["total"] for row in in_process.values()) / 2))
        lines.append(f"all episodes: graph / in-process = {total_ratio:.2f}; whole graph run "
                     f"{wall_s:.1f} s wall (start-up and shutdown included)")
    medians = {strategy: statistics.median(values) for strategy, values in ratios.items()}
    lines += [f"{strategy}: median over rounds graph / in-process = {medians[strategy]:.2f} "
              f"(rounds {', '.join(f'{r:.2f}' for r in ratios[strategy])}; target < {TARGET_RATIO})"
              for strategy in STRATEGIES]
    print("\n".join(lines))
    if variant == "shipped":
        assert max(medians.values()) < TARGET_RATIO, "\n".join(lines)
