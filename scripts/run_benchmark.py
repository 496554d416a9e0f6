#!/usr/bin/env python3
"""The vamat-1k benchmark: material classification on pool1k, split by object 800 / 100 / 100.

    python3 scripts/run_benchmark.py                       # vamat-1k: pool1k -> results/vamat-1k/
    python3 scripts/run_benchmark.py --epochs 6 --name vamat-1k-e6
    python3 scripts/run_benchmark.py --bags bags/mypool-0123456789ab --name mypool

One ResNet-18 per modality (the paper's recipes) and the fusion MLP train on 80 % of the pool's
objects, stop on 10 % and are tested on the other 10 %, in the form of the ObjectFolder
Benchmark's material table, which the report sets beside it. The pool's merged bag comes from
``scripts/collect.py --object-set pool1k --merge``. The trained models are kept in
models/benchmarks/<name>-<key>/ (reused when the bag and settings are the same); the report,
metrics.json and the confusion matrices go to results/<name>/.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import bootstrap


def get_args_parser() -> argparse.ArgumentParser:
    from vamat_classify import model_store

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--pool", default="pool1k", help="object pool whose merged bag to use (default: pool1k)"
    )
    parser.add_argument("--bags", type=Path, nargs="+", default=None, help="use these bags instead")
    parser.add_argument("--name", default="vamat-1k", help="results/<name>/ (default: vamat-1k)")
    parser.add_argument("--epochs", type=int, default=2, help="maximum epochs per network (default: 2)")
    parser.add_argument(
        "--fusion-epochs", type=int, default=60, help="epochs of the fusion MLP (default: 60)"
    )
    parser.add_argument("--input-size", choices=["cpu", "224", "64"], default="cpu", help="network input")
    parser.add_argument(
        "--init-weights",
        type=Path,
        default=None,
        help="start from a prior folder or weights file (default: scratch)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seeds the split and every training")
    parser.add_argument(
        "--models-dir",
        type=Path,
        default=model_store.MODELS_DIR,
        help=f"models root (default: {model_store.MODELS_DIR}/)",
    )
    parser.add_argument("--output", type=Path, default=None, help="report folder (default: results/<name>/)")
    return parser


def main(args: argparse.Namespace) -> int:
    from vamat_bag.reader import BagReadError
    from vamat_classify import model_store
    from vamat_classify.core.dataset import DatasetError
    from vamat_classify.core.priors import PriorError
    from vamat_lab.benchmark import BenchmarkSettings, run_benchmark
    from vamat_lab.pools import pool_source

    logging.basicConfig(level=logging.INFO, format="[benchmark] %(message)s", stream=sys.stderr)
    settings = BenchmarkSettings(
        epochs=args.epochs,
        fusion_epochs=args.fusion_epochs,
        input_size=args.input_size,
        seed=args.seed,
        init_weights=args.init_weights,
    )
    try:
        bags, source = pool_source(args.pool, args.bags)
        identity = {"bags": [b.name for b in bags], "settings": settings.as_dict()}
        run = model_store.benchmark_run(model_store.keyed_name(args.name, identity), args.models_dir)
        report = run_benchmark(
            args.name,
            bags,
            settings,
            run,
            args.output or Path("results") / args.name,
            source,
            Path("runs/cache"),
        )
    except (DatasetError, PriorError, FileNotFoundError, BagReadError) as error:
        print(f"run_benchmark.py: error: {error}", file=sys.stderr)
        return 2
    print(f"\n{report.read_text()}\nreport: {report}\nmodels: {run}")
    return 0


if __name__ == "__main__":
    bootstrap.enter(pinned_numerics=True)  # numbers that two machines can compare
    raise SystemExit(main(get_args_parser().parse_args()))
