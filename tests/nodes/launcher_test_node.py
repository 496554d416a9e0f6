"""A test-only node for the launcher's graph tests: serves a Trigger service and misbehaves on request.

    launcher_test_node.py [--service NAME] [--exit-after S] [--exit-code N]
                          [--ignore-signals] [--spawn-child] --ros-args ...

``--exit-after`` makes it exit on its own (a crash, or a finished orchestrator),
``--ignore-signals`` makes it ignore SIGINT and SIGTERM (only SIGKILL stops it), and
``--spawn-child`` starts a ``sleep`` child in its process group, to check that the launcher
stops a node's children too.
"""

import argparse
import signal
import subprocess
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.utilities import remove_ros_args
from std_srvs.srv import Trigger


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--service", default="~/trigger", help="name of the Trigger service to serve")
    parser.add_argument("--exit-after", type=float, default=None,
                        help="exit on its own after this many seconds")
    parser.add_argument("--exit-code", type=int, default=3, help="the exit code of --exit-after")
    parser.add_argument("--ignore-signals", action="store_true", help="ignore SIGINT and SIGTERM")
    parser.add_argument("--spawn-child", action="store_true", help="start a long sleep child process")
    return parser


class LauncherTestNode(Node):
    """Serve ``--service`` and, with ``--exit-after``, leave the spin loop after a delay."""

    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__("launcher_test_node")
        self.exit_code: int | None = None
        self._args = args
        self._service = self.create_service(Trigger, args.service, self._on_trigger)
        if args.exit_after is not None:
            self._timer = self.create_timer(args.exit_after, self._on_exit_timer)
        self.get_logger().info(f"serving {self._service.service_name}")

    def _on_trigger(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        response.message = self.get_name()
        return response

    def _on_exit_timer(self) -> None:
        self.get_logger().error(f"about to exit with code {self._args.exit_code}")
        self.exit_code = self._args.exit_code


def main() -> None:
    args = get_args_parser().parse_args(remove_ros_args(sys.argv)[1:])
    rclpy.init(args=sys.argv)
    if args.ignore_signals:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    child = None
    if args.spawn_child:
        child = subprocess.Popen(["sleep", "1000"])
        print(f"child pid {child.pid}", flush=True)
    node = None
    try:
        node = LauncherTestNode(args)
        while rclpy.ok() and node.exit_code is None:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        exit_code = node.exit_code if node is not None else None
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    # A clean stop leaves the child running: the launcher must stop the whole process group.
    raise SystemExit(exit_code or 0)


if __name__ == "__main__":
    main()
