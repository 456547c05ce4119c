"""``hysteresis-control evaluate``: the generalisation benchmark of issue 12.

Open loop (compensator alone in front of the actuator) on actuators × signals, closed loop
on the shipped examples 7.1–7.4 with one change each, for every compensator of the registry;
writes ``evaluation.json``, ``evaluation.md`` and heat maps (``open_loop.png``,
``closed_loop.png``) into ``--out`` and prints the summary. Deterministic (fixed seeds);
see docs/evaluation.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from hysteresis_control.core.evaluation.cases import SUBSETS
    from hysteresis_control.core.evaluation.compensators import COMPENSATORS

    parser.add_argument("--subset", choices=sorted(SUBSETS), default="full",
                        help="the whole grid, the handful of cells CI runs, or the cases "
                             "held out of all tuning (default: %(default)s)")
    parser.add_argument("--only", choices=("open", "closed"), default=None,
                        help="only the open-loop or only the closed-loop cells")
    parser.add_argument("--compensators", default=",".join(COMPENSATORS),
                        help="comma-separated labels to compare (default: %(default)s)")
    parser.add_argument("--jobs", type=int, default=2,
                        help="worker processes (1: in this process; default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("evaluation"),
                        help="folder for the report files (default: %(default)s)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _command(args: argparse.Namespace) -> str:
    """The command line that reproduces this run."""
    words = ["hysteresis-control", "evaluate", "--subset", args.subset, "--compensators",
             args.compensators, "--jobs", str(args.jobs), "--out", str(args.out)]
    return shlex.join(words + (["--only", args.only] if args.only else []))


def run(args: argparse.Namespace) -> int:
    from hysteresis_control.core.evaluation import evaluate, write_report
    from hysteresis_control.core.evaluation.report import summary_markdown
    from hysteresis_control.tools.simulate import progress_bar

    if args.jobs < 1:
        print("error: --jobs must be >= 1", file=sys.stderr)
        return 2
    labels = [k.strip() for k in args.compensators.split(",") if k.strip()]
    try:
        report = evaluate(args.subset, args.only, labels, args.jobs,
                          None if args.quiet else progress_bar("evaluate"))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    report.meta["command"] = _command(args)
    paths = write_report(report, args.out)
    print(summary_markdown(report))
    print(f"runtime {report.meta['runtime_s']:.1f} s; wrote " + ", ".join(map(str, paths)))
    failed = [r for c in report.cells for r in c.runs.values() if r.status == "error"]
    for r in failed:
        print(f"error: {r.case_id} {r.compensator}: {r.note}", file=sys.stderr)
    return 1 if failed else 0
