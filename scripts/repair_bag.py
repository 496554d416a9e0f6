#!/usr/bin/env python3
"""Repair bags whose recorder died: reindex their MCAP files, write footers and metadata.yaml.

    python3 scripts/repair_bag.py bags/20261221-101500     # one bag
    python3 scripts/repair_bag.py --all bags               # every unfinished bag under bags/

A killed recorder leaves a file without summary or footer and no metadata.yaml, which rosbags,
mcap's indexed reader and ``ros2 bag`` cannot open. The repair rewrites each unfinished file
from every complete chunk it holds (a temporary file replaces it only once finished) and lists
the bag's files in metadata.yaml; a file still being recorded is left alone. ``run_cell.py``
does the same for every unfinished bag under the cell's bag folder when it starts.

Exit status: 0 repaired (or nothing to repair), 2 when a bag cannot be repaired.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import bootstrap

EXIT_BAD_INPUT = 2


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bags", nargs="+", type=Path, help="bag folders (with --all: folders of bags)")
    parser.add_argument("--all", action="store_true",
                        help="repair every unfinished bag (no metadata.yaml) in the given folders")
    return parser


def main(args: argparse.Namespace) -> int:
    from vamat_bag.reader import BagReadError
    from vamat_bag.repair import BagRepairError, repair_bag, unfinished_bags

    bags = [bag for root in args.bags for bag in unfinished_bags(root)] if args.all else args.bags
    if not bags:
        print("no unfinished bag found")
    code = 0
    for bag in bags:
        try:
            print(repair_bag(bag).describe())
        except (BagRepairError, BagReadError, OSError) as error:
            print(f"cannot repair {bag}: {error}", file=sys.stderr)
            code = EXIT_BAD_INPUT
    return code


if __name__ == "__main__":
    bootstrap.enter()
    sys.exit(main(get_args_parser().parse_args()))
