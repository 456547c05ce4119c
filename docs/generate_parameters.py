"""Write docs/parameters.md from the nodes' parameter tables.

    python docs/generate_parameters.py

The tables in :mod:`hysteresis_control.params` (and the bag tools' beside their code) are
the only source; ``test/test_docs.py`` fails when the file is not the current output.
"""

from __future__ import annotations

from pathlib import Path

from hysteresis_control.nodes.parameter_tables import markdown_table

PATH = Path(__file__).with_name("parameters.md")

HEADER = """\
# Parameters

Generated from the parameter tables by `python docs/generate_parameters.py`; do not edit by
hand. `hysteresis-control params` prints the same tables, `hysteresis-control params --check
FILE` validates a parameter file against them, and every executable's `--help` prints its own.

Every parameter is declared with this description, range and read-only flag, so
`ros2 param describe` shows them too. **live** parameters may change while the loop runs
(`ros2 param set`); a value outside its range is refused with the reason. **read-only** ones
are fixed at start. Parameter files are ordinary ROS 2 YAML (`/**/<node>: ros__parameters:`);
see `config/` for the shipped examples and what each value was tuned for.

"""


def render() -> str:
    """The whole of docs/parameters.md."""
    return HEADER + markdown_table()


if __name__ == "__main__":
    PATH.write_text(render())
    print(f"wrote {PATH}")
