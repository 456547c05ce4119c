"""What ``hysteresis-control inspect BAG`` reports: summary, loop metrics, damage, plots.

:func:`inspect_bag` gathers the report, :func:`format_report` writes it for a reader; the
command line is :mod:`hysteresis_control.tools.inspect_cmd`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..topics import CLOCK_TOPIC, LOOP_TOPICS
from .loop_metrics import loop_metrics
from .reader import BagContents, read_bag
from .summary import bag_summary

DEFAULT_TS = 1e-3


def sample_time(bag: BagContents) -> float:
    """The run's sample time: from its description, else the median step of a recorded
    ``/clock`` (a lock-step plant's sim time: the loop may have run faster or slower than
    real time), else the loop topics' median period.

    Parameters
    ----------
    bag : BagContents
        The bag.

    Returns
    -------
    float
        Seconds; 1 ms when nothing tells.
    """
    if "ts" in bag.run_info:
        return float(bag.run_info["ts"])
    clock = bag.topics.get(CLOCK_TOPIC)
    if clock is not None and clock.values is not None and clock.count > 2:
        step = float(np.median(np.diff(clock.values))) * 1e-9
        if step > 0:
            return step
    periods = [
        np.median(np.diff(t.log_time_ns)) * 1e-9
        for t in bag.topics.values()
        if t.base_name in LOOP_TOPICS and t.count > 2
    ]
    positive = [p for p in periods if p > 0]
    return float(np.median(positive)) if positive else DEFAULT_TS


def inspect_bag(path: str | Path, settle: float | None = None,
                plot_dir: Path | None = None, processes: int = 1) -> dict[str, Any]:
    """Everything ``inspect`` reports, as a JSON-able dict.

    Parameters
    ----------
    path : str or Path
        Bag directory or ``.mcap`` file.
    settle : float, optional
        Seconds skipped before the error metrics (default: one reference period).
    plot_dir : Path, optional
        Write PNG figures there.
    processes : int
        Read a large bag by up to this many processes
        (:func:`~hysteresis_control.bag.reader.read_bag`).

    Returns
    -------
    dict
        ``summary``, ``run_info``, ``ts``, ``metrics``, ``damage`` (None if intact) and,
        with ``plot_dir``, ``plots``.

    Raises
    ------
    BagError
        Not a bag, or nothing readable.
    """
    bag = read_bag(path, keep_raw=False, processes=processes)
    ts = sample_time(bag)
    report: dict[str, Any] = {
        "summary": bag_summary(bag),
        "run_info": bag.run_info,
        "ts": ts,
        "metrics": loop_metrics(bag, ts, settle),
        "damage": None,
    }
    damage = bag.damage
    if damage is not None:
        from .repair import repair_command  # the writer only for a bag that needs it

        report["damage"] = {
            "problems": list(damage.problems),
            "lost_bytes": damage.lost_bytes,
            "readable_until_s": None if damage.readable_until_ns is None
            else damage.readable_until_ns * 1e-9,
            "repair": repair_command(bag.path),
        }
    if plot_dir is not None:
        from .plots import write_plots  # matplotlib only when figures are asked for

        report["plots"] = write_plots(bag, Path(plot_dir), ts)
    return report


def _fmt(value: Any, spec: str = ".6g") -> str:
    return "-" if value is None else format(value, spec)


def format_report(report: dict[str, Any]) -> str:
    """Human-readable text of :func:`inspect_bag`'s report.

    Parameters
    ----------
    report : dict
        From :func:`inspect_bag`.

    Returns
    -------
    str
        Multi-line text.
    """
    summary, metrics = report["summary"], report["metrics"]
    lines = [
        f"bag:      {summary['path']}",
        f"duration: {summary['duration_s']:.3f} s   messages: {summary['message_count']}   "
        f"ts: {report['ts']:g} s",
    ]
    for key in ("mode", "config_file", "package_version"):
        if key in report["run_info"]:
            lines.append(f"{key}: {report['run_info'][key]}")
    lines.append(f"{'topic':<28}{'type':<26}{'count':>8}{'rate Hz':>10}{'gaps':>6}"
                 f"{'max gap s':>11}")
    for name, t in summary["topics"].items():
        lines.append(
            f"{name:<28}{t['type']:<26}{t['count']:>8}{_fmt(t.get('rate_hz'), '.1f'):>10}"
            f"{_fmt(t.get('gaps'), 'd'):>6}{_fmt(t.get('max_gap_s'), '.4f'):>11}"
        )
    lines.append(f"loop metrics after {metrics['settle_s']:.3f} s settling "
                 f"({metrics['steps']} steps):")
    for key in ("tracking_error", "compensation_error"):
        stats = metrics[key]
        text = ("not recorded" if stats is None
                else f"rms {stats['rms']:.6g}  max |e| {stats['max_abs']:.6g}")
        lines.append(f"  {key:<20}{text}")
    missed = {k: v for k, v in metrics["missed_steps"].items() if v}
    lines.append(f"  missed steps: {missed or 'none'}")
    if report["damage"]:
        lines.append(f"DAMAGED: {report['damage']['lost_bytes']} bytes lost; "
                     f"readable until t = {_fmt(report['damage']['readable_until_s'], '.3f')} s")
        lines += [f"  - {problem}" for problem in report["damage"]["problems"]]
        lines.append(f"  repair it with: {report['damage']['repair']}  (writes a complete copy; "
                     "--in-place replaces it and keeps a backup)")
    for name, where in report.get("plots", {}).items():
        lines.append(f"plot {name}: {where}")
    return "\n".join(lines)
