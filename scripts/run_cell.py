#!/usr/bin/env python3
"""Run the vamat cell: every node of a cell config as its own process, in a private ROS domain.

    python3 scripts/run_cell.py                          # the default cell (vamat_cell config/cell.yaml)
    python3 scripts/run_cell.py --serve                  # nodes only, no episodes (Foxglove, manual calls)
    python3 scripts/run_cell.py --only scene,camera --domain-id 42
    python3 scripts/run_cell.py --set camera.width=320 --run-id trial-1
    python3 scripts/run_cell.py --replay bags/<run>          # re-decide a recorded run, no simulators

Node output is printed prefixed with the node's name and kept in <run_dir>/<run-id>/logs/.
Ctrl-C (or SIGTERM) stops every node: SIGINT, then SIGTERM, then SIGKILL after timeouts.
Exit codes: 0 stopped or finished cleanly, 1 a node failed or the cell did not come up,
2 bad input (nothing was started), otherwise the exit code of the node that ends the run.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import bootstrap

if TYPE_CHECKING:
    from vamat_cell.launcher import LaunchOptions

REPLAY_CONFIG = "cell_replay.yaml"


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--config", type=Path, default=None,
                        help="the cell config YAML (default: vamat_cell's installed config/cell.yaml)")
    parser.add_argument("--serve", action="store_true",
                        help="start the nodes and keep them running without episodes "
                             "(leaves out nodes marked 'serve: false', i.e. the orchestrator)")
    parser.add_argument("--only", type=lambda text: [name for name in text.split(",") if name], default=[],
                        metavar="A,B", help="start only these nodes of the config (comma-separated names)")
    parser.add_argument("--domain-id", type=int, default=None, metavar="N",
                        help="use ROS_DOMAIN_ID N (0-232) instead of claiming a free private one")
    parser.add_argument("--run-id", default=None,
                        help="name of the run: logs go to <run_dir>/<run-id>/, the bag to "
                             "<bag_dir>/<run-id>/ (default: a time stamp; a run is never overwritten)")
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="override a node's parameter, the value in YAML (repeatable), "
                             "e.g. --set scene.seed=3")
    parser.add_argument("--replay", type=Path, default=None, metavar="BAG_DIR",
                        help="replay a recorded run through the classifiers and fusion (vamat_cell's "
                             "config/cell_replay.yaml unless --config), then print its decisions and "
                             "accuracy against the bag's ground truth")
    parser.add_argument("--verbose", action="store_true", help="also print the launcher's debug messages")
    return parser


def main(args: argparse.Namespace) -> int:
    from vamat_cell import launcher
    from vamat_cell.core.domain import DomainUnavailableError

    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="[launcher] %(message)s", stream=sys.stderr)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        print(f"run_cell.py: error: --domain-id {args.domain_id} is not a ROS domain id (0-232)",
              file=sys.stderr)
        return launcher.EXIT_BAD_INPUT
    config_path = args.config or launcher.default_config_path()
    if args.replay and not args.config:
        config_path = config_path.with_name(REPLAY_CONFIG)  # installed beside the default cell
    settings = [f"bag_player.bag={args.replay.absolute()}"] if args.replay else []
    options = launcher.LaunchOptions(
        config_path=config_path.absolute(), only=tuple(args.only), serve=args.serve,
        domain_id=args.domain_id, run_id=args.run_id, settings=(*settings, *args.settings),
    )
    try:
        if args.replay is None:
            return launcher.launch(options)
        return replay(options, args.replay)
    except launcher.CellConfigError as error:
        print(f"run_cell.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_BAD_INPUT
    except DomainUnavailableError as error:
        print(f"run_cell.py: error: {error}", file=sys.stderr)
        return launcher.EXIT_FAILED


def replay(options: LaunchOptions, replayed_bag: Path) -> int:
    """Run the replay cell, then report its decisions against the replayed bag's ground truth."""
    import dataclasses

    from vamat_cell import launcher
    from vamat_cell.core.bag_reader import BagReadError
    from vamat_cell.core.run_report import episode_results, format_table

    if not replayed_bag.exists():
        raise launcher.CellConfigError(f"--replay {replayed_bag}: no such bag")
    plan = launcher.prepare(options)  # fixes the run id, so that the replay's own bag is known
    code = launcher.launch(dataclasses.replace(options, run_id=plan.run_id))
    try:
        results = episode_results([plan.bag_path], ground_truth_bags=[replayed_bag])
    except BagReadError as error:
        print(f"run_cell.py: no report: {error}", file=sys.stderr)
        return code or launcher.EXIT_FAILED
    print(f"\nreplay of {replayed_bag}:\n{format_table(results)}\nbag: {plan.bag_path}")
    return code


if __name__ == "__main__":
    bootstrap.enter()
    raise SystemExit(main(get_args_parser().parse_args()))
