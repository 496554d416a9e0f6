#!/usr/bin/env python3
"""Collect both strategies' episodes on an object set or pool through the cell, sharded and resumable.

    python3 scripts/collect.py --object-set pool1k                  # every chunk, one cell at a time
    python3 scripts/collect.py --object-set pool1k --shard 0/4      # one shard: a Slurm array task
    python3 scripts/collect.py --object-set pool1k --engine dask --workers 2   # all shards on Dask
    python3 scripts/collect.py --object-set pool1k --merge          # one bag of the finished chunks

The objects (in id order) are cut into chunks of --chunk-size; each chunk is one run of the
collection cell (simulators, attention, orchestrator, recorder, each its own process, in a ROS
domain of its own) recorded to bags/<name>-<digest>-e0-c<j>/. Shard K/N records chunks K, K+N,
K+2N, ...; chunks already recorded with the same world and settings are kept, so an interrupted
collection resumes with any number of shards. Shards share the modal analysis cache
($VAMAT_CACHE_DIR or ~/.cache/vamat). --engine dask starts a Dask cluster on this machine that
runs each shard's command as a task, then merges the chunks into bags/<name>-<digest>/, a
rosbag2 bag of several MCAP files that rosbags and ros2 bag read as one. Node output goes to
each run's logs (runs/<run-id>/logs/); the terminal shows the progress.
"""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys
import time
from pathlib import Path

import bootstrap

SCRIPT = Path(__file__).resolve()


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--object-set", default="pool1k", help="packaged object set name or manifest path")
    parser.add_argument(
        "--config", type=Path, default=None, help="cell config YAML (default: vamat_cell's cell.yaml)"
    )
    parser.add_argument("--name", default=None, help="bag name prefix (default: the object set's name)")
    parser.add_argument(
        "--objects", type=int, default=0, help="only the first N objects in id order (0: all)"
    )
    parser.add_argument(
        "--chunk-size", type=int, default=None, help="objects per cell run and bag (default: 50)"
    )
    parser.add_argument("--strategies", default="attention,random", help="comma-separated strategies")
    parser.add_argument("--seed", type=int, default=0, help="the run seed of every episode")
    parser.add_argument("--shard", default="0/1", help="K/N: collect every N-th chunk from chunk K")
    parser.add_argument(
        "--engine",
        choices=["none", "dask"],
        default="none",
        help="dask: run all --workers shards as tasks of a local Dask cluster, then merge",
    )
    parser.add_argument("--workers", type=int, default=2, help="--engine dask: shards (and Dask workers)")
    parser.add_argument("--merge", action="store_true", help="merge every chunk's bag into one bag")
    parser.add_argument("--verbose", action="store_true", help="also print debug messages")
    return parser


def main(args: argparse.Namespace) -> int:
    from vamat_cell import launcher
    from vamat_lab import pools
    from vamat_lab.shards import Shard
    from vamat_lab.study.collection import CollectionError, study_bags

    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="[collect] %(message)s",
        stream=sys.stderr,
    )
    logging.getLogger("distributed").setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    args.chunk_size = pools.POOL_CHUNK_SIZE if args.chunk_size is None else args.chunk_size
    try:
        shard = Shard.parse(args.shard)
        collection, materials = pools.pool_collection(
            args.object_set,
            args.objects,
            args.chunk_size,
            tuple(s for s in args.strategies.split(",") if s),
            args.seed,
            args.name,
        )
        config = (args.config or launcher.default_config_path()).absolute()
        base = launcher.LaunchOptions(config_path=config, echo="none")
        root = pools.bag_root(base)
    except (ValueError, FileNotFoundError, launcher.CellConfigError) as error:
        print(f"collect.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_BAD_INPUT
    started = time.perf_counter()
    if args.engine == "dask":
        code = run_shards_on_dask(args)
        if code != launcher.EXIT_OK:
            return code
    try:
        bags = study_bags(
            collection,
            materials,
            base,
            shard if args.engine == "none" else Shard(),
            progress=args.engine == "none",
        )
    except CollectionError as error:
        print(f"collect.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_FAILED
    seconds = time.perf_counter() - started
    print(
        f"{len(bags)} bag(s) of shard {shard if args.engine == 'none' else '0/1'}, "
        f"{len(collection.objects)} objects in the collection; {seconds:.0f} s in this run"
    )
    if args.merge or args.engine == "dask":
        return merge_pool(collection, materials, root)
    return launcher.EXIT_OK


def merge_pool(collection, materials: dict[str, str], root: Path) -> int:
    """Merge the collection's bags into the pool's one bag; return the exit code."""
    from vamat_bag.merge import BagMergeError, merge_bags
    from vamat_cell import launcher
    from vamat_lab import pools
    from vamat_lab.study.collection import planned_bags

    try:
        merged = merge_bags(
            [root / planned.run_id for planned in planned_bags(collection, materials)],
            pools.merged_bag(collection, materials, root),
        )
    except BagMergeError as error:
        print(f"collect.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_FAILED
    print(f"merged: {merged}")
    return launcher.EXIT_OK


def shard_command(args: argparse.Namespace, shard: str) -> list[str]:
    """Return the plain command that collects one shard (what a Dask task or a Slurm task runs)."""
    return [
        sys.executable,
        str(SCRIPT),
        "--object-set",
        args.object_set,
        "--objects",
        str(args.objects),
        "--chunk-size",
        str(args.chunk_size),
        "--strategies",
        args.strategies,
        "--seed",
        str(args.seed),
        "--shard",
        shard,
        *(["--name", args.name] if args.name else []),
        *(["--config", str(args.config.absolute())] if args.config else []),
    ]


def run_shards_on_dask(args: argparse.Namespace) -> int:
    """Run every shard's command as a task of a Dask cluster on this machine; return 0 if all succeeded."""
    from distributed import Client, LocalCluster

    def run(command: list[str]) -> int:
        return subprocess.run(command, check=False).returncode

    commands = [shard_command(args, f"{k}/{args.workers}") for k in range(args.workers)]
    with (
        LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        print(f"Dask cluster {cluster.scheduler_address}: {args.workers} shard task(s)", flush=True)
        codes = client.gather(client.map(run, commands, pure=False))
    for command, code in zip(commands, codes, strict=True):
        if code:
            print(f"collect.py: error: shard {command[-1]} failed (exit {code})", file=sys.stderr)
    return max(codes)


if __name__ == "__main__":
    bootstrap.enter()
    raise SystemExit(main(get_args_parser().parse_args()))
