"""``hysteresis-control inspect``: see :mod:`hysteresis_control.bag.inspect`; ``--html DIR``
also writes the report as one self-contained page (:mod:`hysteresis_control.bag.html_report`)."""

import argparse
import sys
from pathlib import Path

from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.inspect import add_inspect_arguments, run_inspect

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_inspect_arguments(parser)
    parser.add_argument("--html", type=Path, metavar="DIR",
                        help="also write DIR/report.html: the summary and figures in one page")


def run(args: argparse.Namespace) -> int:
    if args.html:
        from hysteresis_control.bag.html_report import write_html_report

        try:
            print(f"page: {write_html_report(args.bag, args.html, args.settle)}", file=sys.stderr)
        except BagError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    return run_inspect(args)
