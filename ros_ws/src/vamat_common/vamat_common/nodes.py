"""Start-up and spin helpers every vamat node uses: parameters declared from one table, one main loop."""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.service_introspection import ServiceIntrospectionState

from vamat_common.spinning import SpinningThread

#: How a service is introspected (``service_introspection`` parameters), by parameter value.
INTROSPECTION = {
    "metadata": ServiceIntrospectionState.METADATA,
    "contents": ServiceIntrospectionState.CONTENTS,
    "off": ServiceIntrospectionState.OFF,
}


def _malloc_trim() -> Callable[[int], int] | None:
    """glibc's ``malloc_trim``, or None where the C library has none."""
    library = ctypes.util.find_library("c")
    return getattr(ctypes.CDLL(library), "malloc_trim", None) if library else None


MALLOC_TRIM = _malloc_trim()


def release_memory() -> None:
    """Free what the previous object left behind, when a node moves on to the next.

    trimesh's caches hold a mesh in reference cycles that only a full collection frees (numpy's
    arrays never trigger one), and glibc keeps freed heap pages for reuse, so that a node's
    memory would stay at the peak of the largest object it has seen; ``malloc_trim`` gives
    them back.
    """
    gc.collect()
    if MALLOC_TRIM is not None:
        MALLOC_TRIM(0)


def declare_parameters(
    node: Node, parameters: Mapping[str, tuple[object, str]], *, read_only: bool = True
) -> dict[str, Any]:
    """Declare ``parameters`` (name -> (default, description)) on ``node``; return their values.

    An empty list default declares a string array without a value (ROS cannot type an empty
    list); its value is then ``[]`` unless one is given.
    """
    values = {}
    for name, (default, description) in parameters.items():
        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        empty = isinstance(default, list) and not default
        node.declare_parameter(name, Parameter.Type.STRING_ARRAY if empty else default, descriptor)
        try:
            value = node.get_parameter(name).value
        except ParameterUninitializedException:  # an empty list default that was not given
            value = None
        values[name] = [] if empty and value is None else value
    return values


@dataclass(frozen=True)
class NodeJob:
    """A long job a node's main thread runs (episodes, a replay) while an executor serves its callbacks.

    ``spin_node`` spins ``executor`` in a ``SpinningThread``, gives the thread to the node factory
    (the job waits for its futures on it), then calls ``run(node)``, whose return is the exit code.
    The errors of ``failures`` end the job (or its start) with their exit code and one line,
    ``"<failure>: <error>"``; a stop (Ctrl-C, SIGTERM, a shutdown) exits with ``interrupted``.
    """

    run: Callable[[Any], int]
    executor: Callable[[], Executor] = SingleThreadedExecutor
    failures: Mapping[type[Exception], int] = field(default_factory=dict)
    failure: str = "failed"
    interrupted: int = 130


def spin_node(
    node_factory: Callable[..., Node],
    args: list[str] | None = None,
    *,
    refusals: Mapping[type[Exception], int] | None = None,
    logger_name: str = "",
    job: NodeJob | None = None,
) -> int:
    """Run a node until Ctrl-C or shutdown (the Jazzy ``main`` pattern), or its ``job``; return the exit code.

    ``refusals`` maps the errors a node raises when it refuses to start (a bad parameter, a
    missing model) to exit codes: the error is logged as one line under ``logger_name``, with no
    traceback, and the launcher reports the code. Without a job the node is spun in this thread
    and ``node_factory`` takes no argument; with one it takes the ``SpinningThread``.
    """
    refusals = dict(refusals or {})
    failures = dict(job.failures) if job else {}
    logger = logger_name or "vamat"
    rclpy.init(args=args)
    node = None
    spinning = SpinningThread(job.executor()) if job else None
    try:
        try:
            node = node_factory(spinning) if spinning else node_factory()
        except tuple(refusals) as error:  # only while starting: a running node's errors are not refusals
            rclpy.logging.get_logger(logger).fatal(f"refusing to start: {error}")
            return exit_code(refusals, error)
        if spinning is None:
            rclpy.spin(node)
            return 0
        spinning.start(node)
        return job.run(node)
    except tuple(failures) as error:
        rclpy.logging.get_logger(logger).error(f"{job.failure}: {error}")
        return exit_code(failures, error)
    except (KeyboardInterrupt, ExternalShutdownException):
        return job.interrupted if job else 0
    except Exception:
        # A signal's shutdown makes a call, a publish or the executor's wait set fail with an rcl
        # error: after shutdown that is a stop, not a crash.
        if rclpy.ok():
            raise
        return job.interrupted if job else 0
    finally:
        if spinning is not None:
            spinning.stop()  # before the node goes: a node destroyed under a spinning executor aborts
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def exit_code(codes: Mapping[type[Exception], int], error: Exception) -> int:
    """The exit code of the first kind in ``codes`` that ``error`` is."""
    return next(code for kind, code in codes.items() if isinstance(error, kind))
