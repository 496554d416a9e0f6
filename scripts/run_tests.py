#!/usr/bin/env python3
"""Run vamat's tests inside its environment (set up first when missing or stale).

    python3 scripts/run_tests.py                 # unit and graph tests (what CI runs)
    python3 scripts/run_tests.py -k recorder     # any pytest arguments pass through
    python3 scripts/run_tests.py --benchmarks    # the benchmarks under tests/benchmarks/

Benchmarks and slow studies are not part of the default run.
"""

import argparse
import sys

import bootstrap

DEFAULT_SELECTION = "not benchmark and not slow"


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--benchmarks", action="store_true",
                        help="run the benchmarks under tests/benchmarks/ instead of the tests")
    return parser


def main(args: argparse.Namespace, pytest_args: list[str]) -> int:
    import pytest

    if args.benchmarks:
        selection = ["tests/benchmarks", "-m", "benchmark", "-s"]
    elif any(arg == "-m" or arg.startswith("-m") for arg in pytest_args):
        selection = []
    else:
        selection = ["-m", DEFAULT_SELECTION]
    code = pytest.main([*selection, *pytest_args])
    if code == pytest.ExitCode.NO_TESTS_COLLECTED:
        print("run_tests.py: no tests were collected", file=sys.stderr)
    return int(code)


if __name__ == "__main__":
    bootstrap.enter()
    known, rest = get_args_parser().parse_known_args()
    raise SystemExit(main(known, rest))
