"""Print the ground truth of an object set as JSON: what only the simulated world knows of its objects.

    python -m vamat_sensors.object_set_info study63

The cell plans and reports a simulated study from this (materials, categories, surface finishes)
without importing the simulator; a cell with real drivers has its truth from elsewhere.
"""

from __future__ import annotations

import argparse
import json
import sys

from vamat_sensors.core.object_library import load_object_set


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("object_set", help="packaged object set name or manifest path")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = get_args_parser().parse_args(argv)
    try:
        objects = load_object_set(args.object_set)
    except (OSError, ValueError) as error:
        print(f"object_set_info: {error}", file=sys.stderr)
        return 1
    truth = {
        object_id: {"material": item.material, "category": item.category, "finish": item.surface.kind}
        for object_id, item in sorted(objects.items())
    }
    json.dump(truth, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
