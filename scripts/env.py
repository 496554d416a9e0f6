#!/usr/bin/env python3
"""Run a command inside vamat's environment (no command: an interactive shell).

    python3 scripts/env.py -- python -c "import rclpy, vamat_msgs.msg"
    python3 scripts/env.py -- python -m pytest tests/vamat_cell

The environment (venv, wheels, colcon build of ros_ws) is set up first when missing or stale.
"""

import argparse
import os
import sys

import bootstrap


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("command", nargs=argparse.REMAINDER,
                        help="the command and its arguments, after '--' (default: $SHELL)")
    return parser


def main(args: argparse.Namespace) -> None:
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        command = [os.environ.get("SHELL", "/bin/bash")]
    try:
        os.execvp(command[0], command)
    except FileNotFoundError:
        print(f"env.py: command not found: {command[0]}", file=sys.stderr)
        raise SystemExit(127) from None


if __name__ == "__main__":
    bootstrap.enter()
    main(get_args_parser().parse_args())
