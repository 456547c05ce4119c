"""``hysteresis-control repair BAG``: a complete bag from one whose recorder was killed.

The command line of :func:`hysteresis_control.bag.repair.repair_bag`, which then checks the
repaired bag with two outside readers (:mod:`hysteresis_control.bag.verify`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hysteresis_control.bag.repair import BACKUP_SUFFIX, REPAIRED_SUFFIX, repair_bag
from hysteresis_control.bag.verify import anyreader_counts, indexed_mcap_counts

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``repair``'s options (the subcommand protocol of :mod:`hysteresis_control.cli`)."""
    parser.add_argument("bag", type=Path, help="damaged bag directory or .mcap file")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("-o", "--output", type=Path, metavar="DIR",
                       help=f"repaired bag to create (default: <bag>{REPAIRED_SUFFIX})")
    where.add_argument("--in-place", action="store_true",
                       help="replace the bag by the repaired one, keeping it as "
                            f"<bag>{BACKUP_SUFFIX}")


def run(args: argparse.Namespace) -> int:
    """Repair ``args.bag``: exit status 0, or 1 when an outside reader reads other counts
    from the repaired bag (a bag that cannot be repaired raises ``BagError``: status 2)."""
    result = repair_bag(args.bag, args.output, in_place=args.in_place)
    for problem in result.problems:
        print(f"was: {problem}")
    print(f"repaired: {sum(result.counts.values())} messages on {len(result.counts)} topics "
          f"written to {result.output}")
    if args.in_place:
        print(f"the damaged bag is kept as {result.source}")
    outside = {"rosbags' AnyReader": anyreader_counts(result.output),
               "mcap's indexed reader": indexed_mcap_counts(result.output)}
    for reader, counts in outside.items():
        verdict = "reads the same counts" if counts == result.counts else f"reads {counts}"
        print(f"checked: {reader} {verdict}")
    return 0 if all(counts == result.counts for counts in outside.values()) else 1
