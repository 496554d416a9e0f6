"""A long run in one cell: each node's memory, open files and threads, the latency, nothing dropped.

The whole cell (tiny models trained as the end-to-end tests train them) explores a generated
object set of VAMAT_SOAK_OBJECTS objects (default 100) with both strategies: 200 episodes of
2 views and 2 points, in one run. Every 10 episodes each node's resident memory (its whole
process group), open file descriptors and threads are read from /proc. Afterwards the bag gives
each episode's duration (START to END) and each service's time per request (its service events),
and the counts: every sample an END counted must be recorded, with one vote per modality, and
every capture and probe answered with success (answers less the refusals each server logs; the
events carry no content) must have its sensor message recorded.

Pass: after the warm-up (the first SOAK_WARMUP episodes: models, caches, first visits) no
node's memory, file or thread count grows by more than 10 %, episode time does not grow
(per strategy, whose episodes take about 1 s and 0.2 s: the median of the last fifth of its
episodes within 10 % of the first fifth's after the warm-up) and nothing is dropped. Curves:
runs/benchmarks/cell_soak.png; numbers: runs/benchmarks/cell_soak.json.

    python3 scripts/run_tests.py --benchmarks -k cell_soak
    VAMAT_SOAK_OBJECTS=10 python3 scripts/run_tests.py --benchmarks -k cell_soak   # 20 episodes
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import statistics
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import matplotlib
import pytest
import yaml
from service_msgs.msg import ServiceEventInfo

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_cell"))
from cell_fixtures import tiny_cell  # noqa: E402, F401 (the fixture the test takes)
from cell_runs import CellRun, episode_settings, read_bag  # noqa: E402

from vamat_bag.reader import BagReader  # noqa: E402
from vamat_cell.core.process_supervisor import group_members  # noqa: E402
from vamat_lab.collection import SIMULATORS  # noqa: E402
from vamat_sensors.core.object_library import load_object_set  # noqa: E402

pytestmark = [pytest.mark.benchmark, pytest.mark.timeout(14400)]

OBJECTS = int(os.environ.get("VAMAT_SOAK_OBJECTS", "100"))
SAMPLE_EVERY = 10  # episodes
SOAK_WARMUP = 20  # episodes before the growth limits apply
GROWTH_LIMIT = 0.10
EPISODE = re.compile(r"\]: episode (\d+)/(\d+): ")
#: Each sensing service and the topic its node publishes one message on per answer.
SENSOR_TOPICS = {"camera/capture": "/camera/color/image_raw", "tactile/probe": "/tactile/image_raw",
                 "impact_audio/probe": "/impact_audio/audio"}


def soak_manifest(path: Path) -> Path:
    """A generated set beside study63 (its own seed), in study63's material shares."""
    generated = {"prefix": "soak", "size": OBJECTS, "shares_of": "study63"}
    manifest = {"name": "soak", "seed": 2026, "texture_size": 128, "generated": generated}
    path.write_text(yaml.safe_dump(manifest))
    return path


def read_proc(pid: int) -> dict[str, float]:
    """Resident memory of the pid's process group (MB), and the pid's open files and threads."""
    rss_kb = 0
    for member in group_members(pid):
        try:
            status = Path(f"/proc/{member}/status").read_text()
        except OSError:
            continue
        rss_kb += int(re.search(r"VmRSS:\s+(\d+)", status).group(1))
    status = Path(f"/proc/{pid}/status").read_text()
    return {"rss_mb": rss_kb / 1024, "files": len(os.listdir(f"/proc/{pid}/fd")),
            "threads": int(re.search(r"Threads:\s+(\d+)", status).group(1))}


def sample_nodes(run: CellRun, samples: list[dict], stop: threading.Event) -> None:
    """Read every node's /proc figures when episode 1, 1 + SAMPLE_EVERY, ... starts."""
    taken = set()
    while not stop.is_set():
        for line in list(run.lines):
            match = EPISODE.search(line)
            if match and (number := int(match.group(1))) not in taken and (number - 1) % SAMPLE_EVERY == 0:
                taken.add(number)
                for node, pids in run.pids().items():
                    with contextlib.suppress(OSError, AttributeError):  # the node is gone
                        samples.append({"episode": number, "node": node, **read_proc(pids[-1])})
        time.sleep(0.2)


def growth(values: list[float]) -> float:
    """Relative growth from the first value after the warm-up to the largest later one."""
    return max(values) / values[0] - 1 if values and values[0] else 0.0


def server_times(events: list) -> list[float]:
    """Per request of a service, the server's time from receiving it to sending the answer, s."""
    received, times = {}, []
    for _, event in events:
        key = (bytes(event.info.client_gid), event.info.sequence_number)
        stamp = event.info.stamp.sec + event.info.stamp.nanosec * 1e-9
        if event.info.event_type == ServiceEventInfo.REQUEST_RECEIVED:
            received[key] = stamp
        elif event.info.event_type == ServiceEventInfo.RESPONSE_SENT and key in received:
            times.append(stamp - received.pop(key))
    return times


def fifths(durations: list[float]) -> tuple[float, float]:
    """The median episode time of the first and of the last fifth of ``durations``."""
    fifth = max(1, len(durations) // 5)
    return statistics.median(durations[:fifth]), statistics.median(durations[-fifth:])


def plot(samples: list[dict], durations: dict[str, list[float]], path: Path) -> None:
    figure, axes = plt.subplots(2, 2, figsize=(13, 8))
    by_node: dict[str, list[dict]] = defaultdict(list)
    for sample in samples:
        by_node[sample["node"]].append(sample)
    for axis, key, label in ((axes[0, 0], "rss_mb", "resident memory, MB"),
                             (axes[0, 1], "files", "open file descriptors"),
                             (axes[1, 0], "threads", "threads")):
        for node, rows in sorted(by_node.items()):
            axis.plot([row["episode"] for row in rows], [row[key] for row in rows], marker=".", label=node)
        axis.axvline(SOAK_WARMUP, color="grey", linestyle=":")
        axis.set(xlabel="episode", ylabel=label)
    axes[0, 0].legend(fontsize=7, ncol=2)
    for strategy, (numbers, times) in sorted(durations.items()):
        window = [statistics.median(times[max(0, i - 9):i + 1]) for i in range(len(times))]
        line, = axes[1, 1].plot(numbers, times, ".", markersize=3, label=f"{strategy} episode")
        axes[1, 1].plot(numbers, window, color=line.get_color(), label=f"{strategy}: median of its last 10")
    axes[1, 1].set(xlabel="episode", ylabel="episode time, s")
    axes[1, 1].legend(fontsize=8)
    figure.suptitle(f"{sum(len(times) for _, times in durations.values())} episodes in one cell")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=80)
    plt.close(figure)


def test_a_long_run_holds_memory_files_threads_and_latency_and_drops_nothing(tiny_cell) -> None:  # noqa: F811
    cwd, config, settings = tiny_cell
    manifest = soak_manifest(cwd / "soak.yaml")
    objects = sorted(load_object_set(manifest))  # generated into the mesh cache before the nodes load it
    object_set = [flag for node in SIMULATORS for flag in ("--set", f"{node}.object_set={manifest}")]
    run = CellRun(cwd, ["--config", str(config), "--run-id", "soak", *object_set,
                        *episode_settings(objects, ["attention", "random"]), *settings])
    samples: list[dict] = []
    stop = threading.Event()
    sampler = threading.Thread(target=sample_nodes, args=(run, samples, stop), daemon=True)
    sampler.start()
    try:
        code = run.finish(14000)
    finally:
        stop.set()
        run.kill()
    assert code == 0, run.output()[-3000:]

    contents = read_bag(cwd / "bags" / "soak")
    ids = contents.episode_ids()
    durations: dict[str, tuple[list[int], list[float]]] = defaultdict(lambda: ([], []))  # by strategy
    missing = 0
    for number, episode_id in enumerate(ids, start=1):
        events = contents.events_of(episode_id)
        stamps = [e.header.stamp.sec + e.header.stamp.nanosec * 1e-9 for e in events]
        numbers, times = durations[episode_id.rsplit(":", 1)[1]]
        numbers.append(number)
        times.append(stamps[-1] - stamps[0])
        counted = {m: int(getattr(events[-1], f"n_{m}")) for m in ("vision", "touch", "audio")}
        for modality, expected in counted.items():
            recorded = sum(1 for s in contents.samples.get(modality, []) if s.episode_id == episode_id)
            votes = sum(1 for v in contents.votes.get(modality, []) if v.episode_id == episode_id)
            missing += abs(expected - recorded) + abs(expected - votes)
    answered = {service: sum(1 for _, e in contents.services.get(service, [])
                             if e.info.event_type == ServiceEventInfo.RESPONSE_SENT)
                for service in SENSOR_TOPICS}
    with BagReader(cwd / "bags" / "soak") as reader:
        recorded = {topic: sum(1 for _ in reader.raw_messages([topic])) for topic in SENSOR_TOPICS.values()}
    output = run.output()
    refusal = r"\]: (request refused|.* failed unexpectedly)"  # as each server logs them
    refused = {service: len(re.findall(re.escape(f"[{service.split('/')[0]}") + refusal, output))
               for service in SENSOR_TOPICS}
    dropped = {service: answered[service] - refused[service] - recorded[topic]
               for service, topic in SENSOR_TOPICS.items()}

    path = REPO / "runs" / "benchmarks" / "cell_soak.png"
    plot(samples, durations, path)
    latency = {strategy: fifths([t for n, t in zip(numbers, times, strict=True) if n > SOAK_WARMUP])
               for strategy, (numbers, times) in sorted(durations.items())}
    by_node: dict[str, list[dict]] = defaultdict(list)
    for sample in samples:
        if sample["episode"] > SOAK_WARMUP:
            by_node[sample["node"]].append(sample)
    growths = {node: {key: growth([row[key] for row in rows]) for key in ("rss_mb", "files", "threads")}
               for node, rows in sorted(by_node.items())}
    services = {service: server_times(contents.services.get(service, [])) for service in SENSOR_TOPICS}
    print(f"\n{len(ids)} episodes; after the warm-up, median episode time of the first and the last fifth:")
    for strategy, (early, late) in latency.items():
        print(f"  {strategy:10s} {early:.3f} s, {late:.3f} s (ratio {late / early:.2f})")
    for node, grown in growths.items():
        first = by_node[node][0]
        print(f"  {node:18s} {first['rss_mb']:7.0f} MB {first['files']:4d} files {first['threads']:3d} "
              f"threads at episode {first['episode']}; growth after: memory {grown['rss_mb']:+.1%}, "
              f"files {grown['files']:+.1%}, threads {grown['threads']:+.1%}")
    for service, times in services.items():
        first, second = (statistics.median(part) * 1e3 for part in (times[:len(times) // 2],
                                                                     times[len(times) // 2:]))
        print(f"  {service:20s} {len(times)} requests; server time median first half {first:.1f} ms, "
              f"second half {second:.1f} ms; answered {answered[service]} ({refused[service]} refused), "
              f"recorded {recorded[SENSOR_TOPICS[service]]}")
    print(f"  samples or votes missing: {missing}; sensor messages dropped: {dropped}; curves: {path}")
    (path.with_suffix(".json")).write_text(json.dumps(
        {"episodes": len(ids), "durations_s": durations, "latency_s": latency, "samples": samples,
         "growth": growths, "dropped": dropped, "missing": missing}, indent=1))
    assert len(ids) == 2 * OBJECTS
    assert missing == 0 and not any(dropped.values()), (missing, dropped)
    for strategy, (early, late) in latency.items():
        assert late <= early * (1 + GROWTH_LIMIT), (strategy, early, late)
    for node, grown in growths.items():
        assert max(grown.values()) <= GROWTH_LIMIT, (node, grown)
