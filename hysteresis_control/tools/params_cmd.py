"""``hysteresis-control params``: the parameter table, or a check of a YAML file."""

from __future__ import annotations

import argparse
from pathlib import Path

from hysteresis_control.nodes.parameter_tables import TABLE_NAMES, markdown_table
from hysteresis_control.params import node_parameters

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``params``' options (the subcommand protocol of :mod:`hysteresis_control.cli`)."""
    parser.add_argument("--check", type=Path, metavar="YAML",
                        help="validate a parameter file against every node's table and exit")
    parser.add_argument("--node", choices=sorted(TABLE_NAMES), help="only this node")
    parser.add_argument("--readme", type=Path, metavar="FILE",
                        help="rewrite the table between the params:begin/end markers of FILE")


def run(args: argparse.Namespace) -> int:
    """Print the table, check ``--check``'s file (an invalid one raises ``ParameterError``:
    exit status 2) or rewrite ``--readme``'s table: exit status 0."""
    if args.check:
        values = node_parameters(args.check)
        print(f"{args.check}: OK ({sum(len(v) for v in values.values())} parameters checked)")
        return 0
    if args.readme:
        text = args.readme.read_text()
        begin, end = text.index("<!-- params:begin"), text.index("<!-- params:end -->")
        head = text[: text.index("\n", begin) + 1]
        args.readme.write_text(head + markdown_table() + "\n" + text[end:])
        return 0
    print(markdown_table([args.node] if args.node else None))
    return 0
