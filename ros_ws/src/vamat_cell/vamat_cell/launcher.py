"""Run a vamat cell: check its config, start every node as its own process, wait, supervise, stop.

``launch(options)`` is what ``scripts/run_cell.py`` calls. Bad input (``CellConfigError``)
surfaces before anything starts; then the launcher claims a private ROS domain, starts the
nodes, waits with a small rclpy node until every awaited service and topic exists, and
supervises the nodes until Ctrl-C/SIGTERM, a failure, or the exit of the node that ends the run
(``exit_stops_cell``, the orchestrator). Before it starts, the bags that crashed recorders left
unfinished in the cell's bag folder are repaired (``vamat_bag.repair``). The only rclpy code of
the launcher is in this module.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from vamat_bag.reader import BagReadError
from vamat_bag.repair import DAMAGED_RECORD_ERRORS, BagRepairError, repair_bag, unfinished_bags
from vamat_cell.core.cell_config import CellConfigError, apply_settings, load_cell_config, select_nodes
from vamat_cell.core.cell_plan import CellPlan, plan_cell
from vamat_cell.core.console_sink import ConsoleSink
from vamat_cell.core.domain import claim_domain, isolated_environment
from vamat_cell.core.node_exits import EXIT_FAILED, EXIT_OK
from vamat_cell.core.process_supervisor import ProcessSupervisor

logger = logging.getLogger("vamat_cell.launcher")

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT: a job's run stopped by Ctrl-C or SIGTERM (interrupted_code)


@dataclass(frozen=True)
class LaunchOptions:
    """What the user asked for on the command line."""

    config_path: Path  # the cell config
    only: tuple[str, ...] = ()  # start just these nodes (all when empty)
    serve: bool = False  # leave out the nodes marked serve: false (no episodes)
    domain_id: int | None = None  # None: claim a free private domain
    run_id: str | None = None  # None: a time stamp
    settings: tuple[str, ...] = ()  # node.param=value overrides
    echo: str = "all"  # which node output lines the console shows: all, warnings (and errors), none
    watchers: tuple[Callable[[str, str], None], ...] = ()  # see every node output line: (node, line)
    interrupted_code: int = 0  # exit code of a run stopped by SIGINT/SIGTERM (130: a job cut short)


def default_config_path() -> Path:
    """Return vamat_cell's installed default cell config."""
    return installed_config("cell.yaml")


def installed_config(name: str) -> Path:
    """Return a file of vamat_cell's installed ``config/``."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("vamat_cell")) / "config" / name


def prepare(options: LaunchOptions) -> CellPlan:
    """Load, narrow, override and resolve the cell config; raise CellConfigError on bad input."""
    config = load_cell_config(options.config_path)
    config = select_nodes(apply_settings(config, options.settings), options.only, options.serve)
    return plan_cell(config, options.run_id, options.config_path.parent)


def launch(options: LaunchOptions) -> int:
    """Run the cell until it ends or is stopped; return the process exit code."""
    plan = prepare(options)
    repair_unfinished_bags(plan.bag_path.parent)
    stop = threading.Event()
    with stop_on_signals(stop), claim_domain(options.domain_id) as claim:
        held = () if claim.fileno() is None else (claim.fileno(),)
        return run(plan, claim.domain_id, stop, serve=options.serve, echo=options.echo,
                   watchers=options.watchers, held_fds=held, interrupted_code=options.interrupted_code)


def repair_unfinished_bags(bag_root: Path) -> None:
    """Finish the bags that crashed recorders left in ``bag_root``, so that every tool reads them."""
    for bag in unfinished_bags(bag_root):
        try:
            logger.warning("%s", repair_bag(bag).describe())
        except BagRepairError as error:  # another cell is recording it
            logger.info("not repairing %s: %s", bag, error)
        except (BagReadError, OSError, *DAMAGED_RECORD_ERRORS) as error:
            logger.warning("cannot repair %s: %s", bag, error)


def run(
    plan: CellPlan,
    domain_id: int,
    stop: threading.Event,
    serve: bool = False,
    echo: str = "all",
    watchers: Sequence[Callable[[str, str], None]] = (),
    held_fds: tuple[int, ...] = (),
    interrupted_code: int = EXIT_OK,
) -> int:
    """Start the plan's nodes in ``domain_id``, wait until they are up, supervise until ``stop``.

    ``held_fds`` (the domain's lock) stay open in every node, so the domain stays claimed while
    any of them lives. A run that ``stop`` ended exits with ``interrupted_code``.
    """
    logs = plan.run_path / "logs"
    logs.mkdir(parents=True)
    handler = logging.FileHandler(logs / "launcher.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logging.getLogger("vamat_cell").addHandler(handler)
    (plan.run_path / "cell.yaml").write_text(yaml.safe_dump({**plan.as_dict(), "domain_id": domain_id},
                                                             sort_keys=False))
    env = isolated_environment(domain_id, dds_profile=installed_config("fastdds.xml"))
    env.update(ROS_LOG_DIR=str(logs / "ros"), RCUTILS_COLORIZED_OUTPUT="0")
    console = ConsoleSink(sys.stdout, colour=sys.stdout.isatty(), echo=echo, watchers=watchers)
    supervisor = ProcessSupervisor(env, logs, console, inherited_fds=held_fds)
    logger.info("run %s in ROS domain %d; logs in %s", plan.run_id, domain_id, logs)
    code: int | None = None
    try:
        code = supervisor.run(plan, functools.partial(graph_probe, domain_id), stop, domain_id=domain_id,
                              serve=serve)
        if code == EXIT_OK and stop.is_set():  # stopped while starting or running
            code = interrupted_code
    finally:
        logger.info("cell stopped (exit code %d)", code if code is not None else EXIT_FAILED)
        logging.getLogger("vamat_cell").removeHandler(handler)
        handler.close()
    return code if code is not None else EXIT_FAILED


class GraphProbe:
    """A launcher-side rclpy node that answers whether a service or topic exists in the graph."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self._context = rclpy.Context()
        # The launcher handles SIGINT/SIGTERM itself: rclpy must not take them over.
        rclpy.init(context=self._context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self._node = rclpy.create_node("vamat_launcher", context=self._context,
                                       start_parameter_services=False)

    def has(self, what: str) -> bool:
        """Tell whether ``"service /name"`` has a server, or ``"topic /name"`` a publisher."""
        kind, name = what.split(" ", 1)
        if kind == "service":
            return any(found == name for found, _ in self._node.get_service_names_and_types())
        return self._node.count_publishers(name) > 0

    def close(self) -> None:
        self._node.destroy_node()
        self._rclpy.try_shutdown(context=self._context)


@contextlib.contextmanager
def graph_probe(domain_id: int) -> Iterator[GraphProbe]:
    probe = GraphProbe(domain_id)
    try:
        yield probe
    finally:
        probe.close()


@contextlib.contextmanager
def stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """Turn SIGINT and SIGTERM into ``stop`` for the duration (a second signal changes nothing)."""
    def request_stop(signum: int, _frame: object) -> None:
        if not stop.is_set():
            logger.info("%s received: stopping the cell", signal.Signals(signum).name)
        stop.set()

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OK", "CellConfigError", "LaunchOptions",
           "default_config_path", "launch", "prepare", "run"]
