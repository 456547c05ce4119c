"""``--help`` of the node executables (``ros2 run hysteresis_control <executable> --help``).

A ROS 2 node executable takes ROS arguments only, so without this ``--help`` would start
the node (the recorder would begin a bag). Ours print what the executable does and its
parameters, then exit. Only a ``-h``/``--help`` before ``--ros-args`` counts: after it the
arguments are ROS's.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Sequence
from pathlib import Path

from hysteresis_control.nodes.parameter_tables import markdown_table

__all__ = ["help_requested", "help_text"]

ROS_ARGUMENTS = "[--ros-args [--params-file FILE] [-p NAME:=VALUE]... [-r FROM:=TO]...]"


def help_requested(args: Sequence[str] | None) -> bool:
    """Whether the command line (``sys.argv`` by default) asks for help before ``--ros-args``."""
    argv = list(sys.argv if args is None else args)
    if "--ros-args" in argv:
        argv = argv[:argv.index("--ros-args")]
    return "-h" in argv or "--help" in argv


def help_text(doc: str, nodes: Sequence[str] = ()) -> str:
    """Usage line, the executable's module docstring, and its nodes' parameter tables.

    Parameters
    ----------
    doc
        What the executable does (its module docstring).
    nodes
        Node names whose parameter tables apply
        (:func:`~hysteresis_control.nodes.parameter_tables.parameter_tables`).
    """
    parts = [
        f"usage: ros2 run hysteresis_control {Path(sys.argv[0]).stem} {ROS_ARGUMENTS}",
        "",
        inspect.cleandoc(doc),
    ]
    if nodes:
        parts += [
            "",
            "Parameters (set with -p or a --params-file;"
            " `hysteresis-control params` prints them too):",
            "",
            markdown_table(nodes),
        ]
    return "\n".join(parts)
