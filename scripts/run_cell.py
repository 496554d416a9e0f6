#!/usr/bin/env python3
"""Run the vamat cell: every node of a cell config as its own process, in a private ROS domain.

    python3 scripts/run_cell.py                  # the main job on study63: collect, train, evaluate
    python3 scripts/run_cell.py --quick          # the same on 3 objects per material, small models
    python3 scripts/run_cell.py --quick --adaptive           # and adaptive probing beside them
    python3 scripts/run_cell.py --replay bags/<run>          # replay a bag through the classifiers
    python3 scripts/run_cell.py --serve          # nodes only, no episodes (Foxglove, manual calls)
    python3 scripts/run_cell.py --config my_cell.yaml --set camera.width=320 --run-id trial-1
    python3 scripts/run_cell.py --only scene,camera --domain-id 42

The main job (no --config, --serve, --only or --replay) splits the object set into training and
held-out objects, collects training episodes and trains the models when none fit the split (they
are kept under --models-dir and reused), runs the whole cell on the held-out objects and prints
every decision against the truth, the accuracy per strategy, and where the bag and report are.
It shows its stages, progress bars over episodes and training epochs, and the nodes' warnings and
errors; every node's output is kept in <run_dir>/<run-id>/logs/ (--verbose prints it all). A cell
of your own (--config, --serve, --only) prints every node line, prefixed with the node's name.
Ctrl-C (or SIGTERM) stops every node: SIGINT, then SIGTERM, then SIGKILL after timeouts.
Exit codes: 0 stopped or finished cleanly, 1 a node failed or the cell did not come up,
2 bad input (nothing was started), 130 Ctrl-C (the main job and a replay report what was done
first; a cell of your own --config stops with 0), otherwise the exit code of the node that ends
the run.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import bootstrap

if TYPE_CHECKING:
    from vamat_lab.main_job import JobConfig

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it


def get_args_parser() -> argparse.ArgumentParser:
    from vamat_classify import model_store

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    cell = parser.add_argument_group("the cell")
    cell.add_argument("--config", type=Path, default=None,
                      help="launch this cell config YAML as it is, without the main job")
    cell.add_argument("--serve", action="store_true",
                      help="start the nodes and keep them running without episodes "
                           "(leaves out nodes marked 'serve: false', i.e. the orchestrator)")
    cell.add_argument("--only", type=lambda text: [name for name in text.split(",") if name], default=[],
                      metavar="A,B", help="start only these nodes of the config (comma-separated names)")
    cell.add_argument("--replay", type=Path, default=None, metavar="BAG_DIR",
                      help="replay a recorded run through the classifiers and fusion (vamat_cell's "
                           "config/cell_replay.yaml unless --config), then print its decisions and "
                           "accuracy against the bag's ground truth")
    cell.add_argument("--domain-id", type=int, default=None, metavar="N",
                      help="use ROS_DOMAIN_ID N (0-232) instead of claiming a free private one")
    cell.add_argument("--run-id", default=None,
                      help="name of the run: logs go to <run_dir>/<run-id>/, the bag to "
                           "<bag_dir>/<run-id>/ (default: a time stamp; a run is never overwritten)")
    cell.add_argument("--set", dest="settings", action="append", default=[], metavar="NODE.PARAM=VALUE",
                      help="override a node's parameter, the value in YAML (repeatable), "
                           "e.g. --set camera.width=320")
    job = parser.add_argument_group("the main job")
    job.add_argument("--quick", action="store_true",
                     help="3 objects per material, 3 training epochs: a smoke run of a few minutes")
    job.add_argument("--object-set", default="study63",
                     help="packaged object set name or manifest path (default: study63)")
    job.add_argument("--seed", type=int, default=0, help="seeds the split, every episode and the training")
    job.add_argument("--adaptive", action="store_true",
                     help="also explore each held-out object adaptively: probes chosen by expected "
                          "information per second until the fusion is sure (orchestrator.adaptive_*)")
    job.add_argument("--epochs", type=int, default=None,
                     help="training epochs per modality (default: 12, --quick: 3)")
    job.add_argument("--input-size", default="cpu", choices=["cpu", "224"],
                     help="classifier input: cpu (112 px, 64 mel bands) or the paper's 224")
    job.add_argument("--models-dir", type=Path, default=model_store.MODELS_DIR,
                     help=f"where trained models are kept and looked up (default: {model_store.MODELS_DIR}/)")
    job.add_argument("--retrain", action="store_true", help="train new models even if matching ones exist")
    job.add_argument("--prior", default="auto",
                     help="initial weights of the networks: a prior folder (scripts/pretrain.py), auto "
                          "(the default prior under --models-dir, built in any world) or none (scratch)")
    job.add_argument("--models", type=Path, default=None, metavar="DIR",
                     help="--replay: the models folder to classify with (default: the newest under "
                          "--models-dir)")
    parser.add_argument("--verbose", action="store_true",
                        help="also print every node's log lines and the launcher's debug messages "
                             "(the main job shows warnings and errors; all lines are in runs/<run>/logs/)")
    return parser


def leave_at_once(_signum: int, _frame: object) -> None:
    """Ctrl-C while no cell runs: nothing to stop cleanly, so exit now (a KeyboardInterrupt raised
    inside an import can be swallowed: trimesh guards its optional imports with ``except BaseException``)."""
    os._exit(EXIT_INTERRUPTED)


def main(args: argparse.Namespace) -> int:
    signal.signal(signal.SIGINT, leave_at_once)  # each cell replaces it with a clean stop while it runs
    from vamat_cell import launcher
    from vamat_cell.core.domain import DomainUnavailableError
    from vamat_classify import model_store
    from vamat_lab import main_job
    from vamat_lab.world_truth import WorldTruthError

    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="[launcher] %(message)s", stream=sys.stderr)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        print(f"run_cell.py: error: --domain-id {args.domain_id} is not a ROS domain id (0-232)",
              file=sys.stderr)
        return launcher.EXIT_BAD_INPUT
    config_path = args.config or launcher.default_config_path()
    if args.replay and not args.config:
        config_path = config_path.with_name(main_job.REPLAY_CONFIG)  # installed beside the default cell
    own_cell = bool(args.config or args.serve or args.only)  # the user runs a cell: every node line shows
    options = launcher.LaunchOptions(
        config_path=config_path.absolute(), only=tuple(args.only), serve=args.serve,
        domain_id=args.domain_id, run_id=args.run_id, settings=tuple(args.settings),
        echo="all" if own_cell or args.verbose else "warnings",
    )
    try:
        if args.replay is not None:
            models = args.models or model_store.newest_run(args.models_dir)
            return main_job.replay(options, args.replay, models)
        if own_cell:
            return launcher.launch(options)
        return main_job.run_main_job(job_config(args), options).exit_code
    except (launcher.CellConfigError, WorldTruthError) as error:
        print(f"run_cell.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_BAD_INPUT
    except DomainUnavailableError as error:
        print(f"run_cell.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_FAILED


def job_config(args: argparse.Namespace) -> JobConfig:
    """Return the main job that the options ask for."""
    from vamat_classify import model_store
    from vamat_lab.main_job import JobConfig

    return JobConfig(
        object_set=args.object_set, seed=args.seed, objects_per_material=3 if args.quick else 0,
        epochs=args.epochs or (3 if args.quick else model_store.DEFAULT_EPOCHS),
        input_size=args.input_size,
        models_dir=args.models_dir, retrain=args.retrain, prior=job_prior(args),
        evaluated=(*JobConfig.strategies, *(("adaptive",) if args.adaptive else ())),
    )


def job_prior(args: argparse.Namespace) -> Path | None:
    """Return the prior folder the main job's networks start from (None: scratch).

    A prior built in another world is used with a warning; one that lacks a modality or was
    pretrained on other inputs than ``--input-size`` ends the run here, before any episode.
    """
    from vamat_cell import launcher
    from vamat_classify.core.priors import PriorError
    from vamat_lab.pools import checked_prior, default_prior

    if args.prior == "none":
        return None
    try:
        if args.prior == "auto":
            return default_prior(args.models_dir, input_size=args.input_size)
        return checked_prior(Path(args.prior), args.input_size)
    except PriorError as error:
        print(f"run_cell.py: error: {error}", file=sys.stderr)
        raise SystemExit(launcher.EXIT_BAD_INPUT) from None


if __name__ == "__main__":
    bootstrap.enter()
    raise SystemExit(main(get_args_parser().parse_args()))
