"""The parameter table of every executable's node, as data and as Markdown.

``--help`` of every node executable (:mod:`hysteresis_control.nodes.usage`),
``hysteresis-control params`` and ``docs/parameters.md`` print these tables.
"""

from __future__ import annotations

from collections.abc import Sequence

from hysteresis_control.params import (
    LIVE_VIEW_PARAMETERS,
    NODE_NAMES,
    NODE_PARAMETERS,
    ParameterSpec,
)

__all__ = ["TABLE_NAMES", "markdown_table", "parameter_tables"]

TABLE_NAMES = (*NODE_NAMES, "bag_recorder", "bag_player", "live_view")
"""Every executable's node with a parameter table: the loop nodes, the bag tools, the viewer."""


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


def markdown_table(nodes: Sequence[str] | None = None) -> str:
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
