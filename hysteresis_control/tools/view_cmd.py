"""``hysteresis-control view``: watch a running loop in Foxglove (the ``live_view`` node).

Starts :mod:`hysteresis_control.nodes.live_view` in this process with the options below as
its parameters; ``--layout`` prints where the shipped Foxglove layout is instead.
docs/foxglove.md tells how to open both.
"""

from __future__ import annotations

import argparse

from hysteresis_control.params import LIVE_VIEW_PARAMETERS

__all__ = ["add_arguments", "run", "live_view_arguments"]

_DEFAULTS = {spec.name: spec.default for spec in LIVE_VIEW_PARAMETERS}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``view``'s options (the subcommand protocol of :mod:`hysteresis_control.cli`): the
    ``live_view`` parameters of the same names, with their defaults."""
    parser.add_argument("--host", default=_DEFAULTS["host"],
                        help="address to bind (default %(default)s: this machine only; "
                             "0.0.0.0: every interface)")
    parser.add_argument("--port", type=int, default=_DEFAULTS["port"],
                        help="TCP port (default %(default)s)")
    parser.add_argument("--source", choices=("feed", "raw"), default=_DEFAULTS["source"],
                        help="feed: the loop nodes' view feeds, decimated where they are "
                             "published (the loop's view_rate); raw: every sample of the topics, "
                             "decimated here to --rate, e.g. for a replayed bag "
                             "(default %(default)s)")
    parser.add_argument("--rate", type=float, default=_DEFAULTS["rate"],
                        help="viewer rate in Hz with --source raw: each topic's first sample "
                             "in every 1/rate period (default %(default)s)")
    parser.add_argument("--topics", nargs="+", default=list(_DEFAULTS["topics"]),
                        help="topics to serve (default: the loop topics and /diagnostics)")
    parser.add_argument("--layout", action="store_true",
                        help="print the path of the shipped Foxglove layout and exit")


def live_view_arguments(host: str, port: int, rate: float, topics: list[str],
                        source: str) -> list[str]:
    """The ROS arguments that give ``live_view`` these parameters.

    Parameters
    ----------
    host, port, rate, topics, source
        See :data:`~hysteresis_control.params.LIVE_VIEW_PARAMETERS`.

    Returns
    -------
    list of str
        ``-p name:=value`` pairs (topic names quoted: YAML reads a bare ``y`` as true).
    """
    quoted = ",".join(f"'{topic}'" for topic in topics)
    return ["-p", f"host:={host}", "-p", f"port:={port}", "-p", f"rate:={float(rate)}",
            "-p", f"topics:=[{quoted}]", "-p", f"source:={source}"]


def run(args: argparse.Namespace) -> int:
    """Serve the loop until Ctrl-C (exit status 0; 2 for an unusable option), or print the
    layout's path with ``--layout``."""
    if args.layout:
        from hysteresis_control.view.layout import layout_path

        print(layout_path().resolve())
        return 0
    from hysteresis_control.nodes import live_view

    ros_args = live_view_arguments(args.host, args.port, args.rate, args.topics, args.source)
    return live_view.main(["live_view", "--ros-args", *ros_args])
