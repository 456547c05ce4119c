"""``hysteresis-control params``: the parameter table, or a check of a YAML file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hysteresis_control.params import (
    LIVE_VIEW_PARAMETERS,
    NODE_NAMES,
    NODE_PARAMETERS,
    ParameterError,
    ParameterSpec,
    node_parameters,
)

__all__ = ["add_arguments", "run", "markdown_table", "parameter_tables", "TABLE_NAMES"]

TABLE_NAMES = (*NODE_NAMES, "bag_recorder", "bag_player", "live_view")
"""Every executable's node with a parameter table: the loop nodes, the bag tools, the viewer."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--check", type=Path, metavar="YAML",
                        help="validate a parameter file against every node's table and exit")
    parser.add_argument("--node", choices=sorted(TABLE_NAMES), help="only this node")
    parser.add_argument("--readme", type=Path, metavar="FILE",
                        help="rewrite the table between the params:begin/end markers of FILE")


def _cell(text: str) -> str:
    """Text for a Markdown table cell: a bare | would end the cell (|w − v| in a description)."""
    return text.replace("|", "\\|")


def parameter_tables() -> dict[str, tuple[ParameterSpec, ...]]:
    """The table of every node in :data:`TABLE_NAMES`.

    The bag tools keep theirs beside their code.
    """
    from hysteresis_control.nodes.bag_player import PLAYER_PARAMETERS  # rclpy: only when asked
    from hysteresis_control.nodes.bag_recorder import RECORDER_PARAMETERS

    return {**NODE_PARAMETERS, "bag_recorder": RECORDER_PARAMETERS, "bag_player": PLAYER_PARAMETERS,
            "live_view": LIVE_VIEW_PARAMETERS}


def markdown_table(nodes=None) -> str:
    """One Markdown table per node: name, default, range, unit, live or read-only, meaning."""
    tables = parameter_tables()
    out = []
    for node in nodes or TABLE_NAMES:
        out += [
            f"#### `{node}`",
            "",
            "| parameter | default | range | unit | live | meaning |",
            "|---|---|---|---|---|---|",
        ]
        for s in tables[node]:
            default = (
                ", ".join(s.default if s.item is str else (f"{x:g}" for x in s.default))
                if s.kind is tuple
                else s.default
            )
            out.append(
                f"| `{s.name}` | `{default}` | {s.range_text()} | {s.unit} | "
                f"{'live' if s.live else 'read-only'} | {_cell(s.description)} |"
            )
        out.append("")
    return "\n".join(out)


def run(args: argparse.Namespace) -> int:
    if args.check:
        try:
            values = node_parameters(args.check)
        except ParameterError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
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
