"""Benchmark: collecting a pool (one shard against two at once) and pretraining (one process against two).

Collection: VAMAT_POOL_OBJECTS objects (default 8) of a generated pool in study63's shares are
collected through the cell twice in fresh folders with cold caches, once as one shard (chunks
one after another) and once as two shards running at once; printed are objects per minute of
each and their ratio, and where one shard's time goes (cell start-up, and the servers' busy
time per service, from the bag's service events). Pretraining: one epoch of each modality on a
synthetic pool at the CPU input size, in one process and in two DistributedDataParallel
processes (torchrun); printed are seconds per epoch and the ratio.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

from vamat_bag.reader import BagReader

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_classify"))
from classify_synth import write_synthetic_bag  # noqa: E402

REQUEST_RECEIVED, RESPONSE_SENT = 1, 2  # service_msgs/ServiceEventInfo


def collect(root: Path, config: Path, manifest: Path, *extra: str) -> subprocess.Popen:
    """Start one collect.py with its own cold caches (meshes, modes) under ``root``."""
    command = [
        sys.executable,
        str(REPO / "scripts" / "collect.py"),
        "--object-set",
        str(manifest),
        "--config",
        str(config),
        *extra,
    ]
    env = {**os.environ, "VAMAT_CACHE_DIR": str(root / "cache")}
    return subprocess.Popen(
        command, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def finish(processes: list[subprocess.Popen]) -> None:
    for process in processes:
        out, err = process.communicate(timeout=3600)
        assert process.returncode == 0, out[-2000:] + err[-3000:]


def where_it_goes(bag: Path) -> tuple[float, dict[str, float]]:
    """Return (start-up s: bag start to the first episode, busy s per service) of one chunk's bag."""
    received: dict[tuple[str, int, bytes], int] = {}
    busy: dict[str, float] = defaultdict(float)
    first_episode = None
    with BagReader(bag) as reader:
        start = None
        for message in reader.messages():
            start = message.log_time_ns if start is None else start
            if message.topic.endswith("/cell/episode") and first_episode is None:
                first_episode = message.log_time_ns
            if not message.topic.endswith("/_service_event"):
                continue
            info = message.message.info
            key = (message.topic, int(info.sequence_number), bytes(info.client_gid))
            stamp = info.stamp.sec * 10**9 + info.stamp.nanosec
            if info.event_type == REQUEST_RECEIVED:
                received[key] = stamp
            elif info.event_type == RESPONSE_SENT and key in received:
                busy[message.topic.removesuffix("/_service_event")] += (stamp - received.pop(key)) / 1e9
    return ((first_episode or start) - start) / 1e9, dict(busy)


@pytest.mark.benchmark
@pytest.mark.timeout(3 * 3600)
def test_collection_throughput_one_shard_against_two(tmp_path: Path, cell_config_under) -> None:
    count = int(os.environ.get("VAMAT_POOL_OBJECTS", "8"))
    manifest = tmp_path / "benchpool.yaml"
    manifest.write_text(f"seed: 11\ngenerated: {{prefix: benchpool, size: {count}, shares_of: study63}}\n")
    chunk = str(max(count // 2, 1))
    rates = {}
    for shards in (1, 2):
        root = tmp_path / f"shards{shards}"
        root.mkdir()
        config = cell_config_under(root)
        started = time.perf_counter()
        finish(
            [
                collect(root, config, manifest, "--chunk-size", chunk, "--shard", f"{k}/{shards}")
                for k in range(shards)
            ]
        )
        rates[shards] = count / ((time.perf_counter() - started) / 60)
        bags = sorted(p for p in (root / "bags").iterdir() if (p / "metadata.yaml").is_file())
        assert len(bags) == 2
    startup_s, busy = where_it_goes(bags[0])
    print(f"\ncollection of {count} objects (both strategies, {chunk} objects per cell run):")
    print(f"  one shard:  {rates[1]:6.1f} objects/min")
    print(f"  two shards: {rates[2]:6.1f} objects/min  ({rates[2] / rates[1]:.2f} x one shard)")
    print(
        f"  one cell run of {chunk} objects: start-up to the first episode {startup_s:.1f} s; servers busy:"
    )
    for service, seconds in sorted(busy.items(), key=lambda item: -item[1]):
        print(f"    {service:32s} {seconds:7.1f} s")
    assert rates[1] > 0 and rates[2] > 0


@pytest.mark.benchmark
@pytest.mark.timeout(3600)
def test_pretraining_epoch_one_process_against_two(tmp_path: Path) -> None:
    bag = tmp_path / "pool"
    write_synthetic_bag(
        bag, objects_per_material=4, samples_per_modality=4, categories=("cup", "board", "pan")
    )
    torchrun = Path(sys.executable).parent / "torchrun"
    seconds = {}
    for processes in (1, 2):
        output = tmp_path / f"prior{processes}"
        command = [
            str(REPO / "scripts" / "pretrain.py"),
            "--bags",
            str(bag),
            "--output",
            str(output),
            "--epochs",
            "1",
            "--samples-per-object",
            "0",
        ]
        launch = (
            [str(torchrun), "--standalone", f"--nproc_per_node={processes}", *command]
            if processes > 1
            else [sys.executable, *command]
        )
        env = {**os.environ, "OMP_NUM_THREADS": str(2 // processes)}
        result = subprocess.run(launch, cwd=tmp_path, env=env, capture_output=True, text=True, check=False)
        assert result.returncode == 0, result.stderr[-3000:]
        info = json.loads((output / "prior.json").read_text())
        seconds[processes] = {m: e["epoch_s"][0] for m, e in info["modalities"].items()}
    print("\npretraining, one epoch at the CPU input size (96 samples per modality, ResNet-18):")
    for modality in seconds[1]:
        one, two = seconds[1][modality], seconds[2][modality]
        print(f"  {modality:6s} one process {one:6.1f} s, two DDP processes {two:6.1f} s ({two / one:.2f} x)")
