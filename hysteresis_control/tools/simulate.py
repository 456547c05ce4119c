"""``hysteresis-control simulate``: the whole loop in-process, from the nodes' YAML file.

Deterministic and fast; a lock-step ROS run of the same file gives the same numbers.
Prints a progress bar on long runs and the loop metrics at the end; ``--bag`` writes
the run in the recorder's bag format so ``inspect``/``--plot`` work on it too.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from hysteresis_control.params import DEFAULT_CONFIG, config_dir

__all__ = ["add_arguments", "run", "progress_bar"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, default=config_dir() / DEFAULT_CONFIG,
                        help="parameter YAML file, as for the ROS nodes (default: %(default)s)")
    parser.add_argument(
        "--duration", type=float, default=20.0, help="simulated seconds (default: %(default)s)"
    )
    parser.add_argument(
        "--bag",
        type=Path,
        default=None,
        help="write the run as a rosbag2/MCAP bag into this new folder",
    )
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def progress_bar(label: str):
    """A callback ``(done, total)`` drawing a one-line bar on stderr."""
    start = time.perf_counter()

    def show(done: int, total: int) -> None:
        frac = done / total if total else 1.0
        elapsed = time.perf_counter() - start
        print(
            f"\r{label} [{'#' * int(30 * frac):<30}] {100 * frac:5.1f} %  {elapsed:5.1f} s",
            end="\n" if done >= total else "",
            file=sys.stderr,
            flush=True,
        )

    return show


def run(args: argparse.Namespace) -> int:
    from hysteresis_control import __version__, build
    from hysteresis_control.core.metrics import tracking_summary
    from hysteresis_control.core.simulator import DivergenceError
    from hysteresis_control.params import ParameterError, node_parameters

    try:
        params = node_parameters(args.config)
        loop = build.build_loop(params)
    except (ParameterError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        traj = loop.run(
            duration=args.duration, progress=None if args.quiet else progress_bar(args.config.stem)
        )
        status = 0
    except DivergenceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        traj, status = exc.trajectory, 1
    wall = time.perf_counter() - start
    period = loop.reference.period or 2.0 * math.pi
    summary = {
        "config": str(args.config),
        "steps": traj.steps,
        "wall_time_s": wall,
        "x_real_time": traj.steps * loop.ts / wall if wall > 0 else float("inf"),
        **tracking_summary(traj, settle_time=period, residual_window=period),
    }
    if args.bag:
        from hysteresis_control.bag.writer import write_trajectory

        write_trajectory(
            args.bag,
            traj,
            loop.ts,
            {
                "mode": "simulate",
                "config_file": str(args.config),
                "package_version": __version__,
                "parameters": params,
            },
        )
        summary["bag"] = str(args.bag)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}")
    return status
