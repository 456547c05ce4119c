"""``hysteresis-control``: one command line for the loop, its bags and its figures.

Each subcommand lives in its own module (:data:`SUBCOMMANDS`) and registers itself through
a pair of functions:

* ``add_arguments(parser: argparse.ArgumentParser) -> None`` adds its options to the
  subcommand's parser;
* ``run(args: argparse.Namespace) -> int`` runs it with the parsed options and returns its
  exit status (0 for success).

A path or parameter file the command cannot use (:class:`~hysteresis_control.bag.errors.BagError`,
:class:`~hysteresis_control.params.ParameterError`) is the user's to fix, not a crash:
:func:`main` prints its reason to stderr and exits with status 2, for every subcommand.
Imports happen only for the subcommand that runs, so ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main"]

#: subcommand -> (module, one-line help)
SUBCOMMANDS = {
    "simulate": ("hysteresis_control.tools.simulate",
                 "run the whole loop in-process from a parameter YAML file (deterministic, fast)"),
    "bringup": ("hysteresis_control.tools.bringup",
                "start the loop as ROS 2 nodes (separate processes or composed), record it, "
                "summarise"),
    "reproduce": ("hysteresis_control.tools.reproduce.report",
                  "regenerate the thesis's tables and figures (chapters 4, 5, 7) side by side"),
    "inspect": ("hysteresis_control.tools.inspect_cmd",
                "summarise a bag: topics, counts, rates, gaps, loop metrics; --json, --plot"),
    "repair": ("hysteresis_control.tools.repair_cmd",
               "write a complete bag (MCAP summary, metadata.yaml) from one whose recorder was "
               "killed"),
    "play": ("hysteresis_control.tools.play_cmd",
             "republish a bag's topics with /clock at a chosen rate"),
    "excite": ("hysteresis_control.tools.excite",
               "write an excitation bag (u = A sin t, as Table 4.1) to replay into the actuator "
               "for identify"),
    "identify": ("hysteresis_control.tools.identify",
                 "train the DRNN identifier and inverse from a bag's u and v; save warm-start "
                 "weights"),
    "params": ("hysteresis_control.tools.params_cmd",
               "list every node parameter (default, range, unit, live/read-only) or check a YAML "
               "file"),
    "bench": ("hysteresis_control.tools.bench",
              "measure simulator and ROS loop speed and timing; prints the figures"),
    "view": ("hysteresis_control.tools.view_cmd",
             "serve the running loop to Foxglove (WebSocket, localhost:8765); --layout: the "
             "shipped layout"),
    "evaluate": ("hysteresis_control.tools.evaluate",
                 "generalisation benchmark: compensators on unseen actuators, signals and plants; "
                 "report (markdown, JSON) and heat maps"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hysteresis-control",
        description="DRNN hysteresis compensation + GNNC tracking control for ROS 2 (thesis: "
                    "'On-line Adaptive Control of Dynamic Systems Preceded by Hysteresis via "
                    "Neural Networks').",
        epilog="Run 'hysteresis-control <command> --help' for a command's options.")
    sub = parser.add_subparsers(dest="command", metavar="<command>", required=True)
    for name, (_, help_text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_text, description=help_text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in SUBCOMMANDS:
        parser.parse_args(argv)  # prints help or the error, exits
        return 2
    name, rest = argv[0], argv[1:]
    module_name, help_text = SUBCOMMANDS[name]
    module = importlib.import_module(module_name)
    sub = argparse.ArgumentParser(prog=f"hysteresis-control {name}", description=help_text)
    module.add_arguments(sub)
    args = sub.parse_args(rest)
    from hysteresis_control.bag.errors import BagError
    from hysteresis_control.params import ParameterError

    try:
        return int(module.run(args) or 0)
    except (BagError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
