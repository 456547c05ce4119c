"""Generalisation benchmark of issue 12 (``hysteresis-control evaluate``), ROS-free.

* :mod:`.cases` — the grids: actuators × signals in open loop, shipped plants × one change
  in closed loop; subsets ``full`` and ``ci``;
* :mod:`.compensators` — the registry of compensators compared (label -> factory);
* :mod:`.runner` — one run per (case, compensator), in worker processes;
* :mod:`.targets` — the issue's targets per cell, :func:`assert_targets` for acceptance;
* :mod:`.report` — JSON, markdown and heat maps.

The lead's acceptance check, e.g.::

    from hysteresis_control.core.evaluation import assert_targets, evaluate
    assert_targets(evaluate("ci").cells, "drnn")
"""

from __future__ import annotations

import datetime
import os
import platform
import time
from collections.abc import Callable, Iterable

from .cases import grid
from .compensators import COMPENSATORS, LEARNED
from .report import Report, write_report
from .runner import Settings, run_all, runs_for
from .targets import OPEN_PERCENT, assert_targets, cells_from, missed_targets

__all__ = ["evaluate", "assert_targets", "missed_targets", "write_report", "Report", "Settings",
           "machine"]


def machine() -> dict[str, object]:
    """Where the figures were taken: host, CPU model, cores, load, Python."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f
                        if line.startswith("model name")), cpu)
    except OSError:
        pass
    load = os.getloadavg()
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(),
            "load_average_at_start": load, "python": platform.python_version(),
            "description": f"{platform.node()}: {cpu}, {os.cpu_count()} cores, load "
                           f"{load[0]:.2f} at start, Python {platform.python_version()}"}


def evaluate(subset: str = "full", only: str | None = None,
             compensators: Iterable[str] | None = None, jobs: int = 2,
             progress: Callable[[int, int], None] | None = None,
             settings: Settings | None = None) -> Report:
    """Run the grid ``subset`` (optionally ``only`` "open" or "closed") for ``compensators``
    (default: all of the registry) and return the :class:`Report`."""
    settings = settings or Settings()
    labels = list(COMPENSATORS) if compensators is None else list(compensators)
    unknown = [k for k in labels if k not in COMPENSATORS]
    if unknown:
        raise ValueError(f"unknown compensator(s) {', '.join(unknown)}; choose from "
                         f"{', '.join(COMPENSATORS)}")
    cases = grid(subset, only)
    runs = runs_for(cases, labels)
    meta = {"subset": subset, "only": only, "jobs": jobs, "runs": len(runs),
            "started_utc": datetime.datetime.now(datetime.UTC).isoformat(
                timespec="seconds"),
            "machine": machine()}
    start = time.perf_counter()
    results = run_all(runs, settings, jobs, progress)
    meta["runtime_s"] = time.perf_counter() - start
    meta["cpu_s"] = sum(r.cpu_seconds for r in results)
    return Report(cells_from(cases, results), labels, [k for k in LEARNED if k in labels],
                  {**settings.as_dict(), "open_target_percent": OPEN_PERCENT}, meta)
