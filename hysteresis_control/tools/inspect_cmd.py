"""``hysteresis-control inspect BAG``: the report of :mod:`hysteresis_control.bag.inspect`
as text or JSON; ``--plot DIR`` adds the figures, ``--html DIR`` the report as one
self-contained page (:mod:`hysteresis_control.bag.html_report`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hysteresis_control.bag.inspect import format_report, inspect_bag

__all__ = ["add_arguments", "run"]

READ_PROCESSES = 2
"""Processes that read a large bag at once: the command runs in a process of its own, whose
only other thread is OpenBLAS's pool (which OpenBLAS stops for a fork), and on two free cores
two read a 60-s run in about half the wall time for a few per cent more CPU
(docs/benchmarks.md, Inspect)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``inspect``'s options (the subcommand protocol of :mod:`hysteresis_control.cli`)."""
    parser.add_argument("bag", type=Path, help="bag directory or .mcap file")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--plot", type=Path, metavar="DIR", help="write PNG figures to DIR")
    parser.add_argument("--settle", type=float, metavar="SECONDS",
                        help="skip this long before error metrics (default: one reference period)")
    parser.add_argument("--html", type=Path, metavar="DIR",
                        help="also write DIR/report.html: the summary and figures in one page")


def run(args: argparse.Namespace) -> int:
    """Print the report of ``args.bag``: exit status 0."""
    if args.html:
        from hysteresis_control.bag.html_report import write_html_report

        print(f"page: {write_html_report(args.bag, args.html, args.settle)}", file=sys.stderr)
    report = inspect_bag(args.bag, settle=args.settle, plot_dir=args.plot,
                         processes=READ_PROCESSES)
    print(json.dumps(report, indent=2, sort_keys=True) if args.json else format_report(report))
    return 0
