"""Start-up and spin helpers every vamat node uses: parameters declared from one table, one main loop."""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
from collections.abc import Callable, Mapping
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.service_introspection import ServiceIntrospectionState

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
        value = node.get_parameter(name).value
        values[name] = [] if empty and value is None else value
    return values


def spin_node(
    node_factory: Callable[[], Node],
    args: list[str] | None = None,
    *,
    refusals: Mapping[type[Exception], int] | None = None,
    logger_name: str = "",
) -> int:
    """Run a node until Ctrl-C or shutdown (the Jazzy ``main`` pattern); return the exit code.

    ``refusals`` maps the errors a node raises when it refuses to start (a bad parameter, a
    missing model) to exit codes: the error is logged as one line under ``logger_name``, with no
    traceback, and the launcher reports the code.
    """
    refusals = dict(refusals or {})
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_factory()
        except tuple(refusals) as error:  # only while starting: a running node's errors are not refusals
            rclpy.logging.get_logger(logger_name or "vamat").fatal(f"refusing to start: {error}")
            return next(code for kind, code in refusals.items() if isinstance(error, kind))
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
