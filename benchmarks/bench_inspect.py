"""Time ``hysteresis-control inspect`` on the bag of a default run, as a user runs it.

The bag is what ``hysteresis-control simulate --bag`` writes for the default configuration
(example 7.1, 20 s: 11 Float64 topics and ``/clock`` at 1 kHz and ``/run_info``, 240 001 messages;
``--duration 60``: 720 001). Each run is a new process, so the figure holds the interpreter's
start, the imports and the read, as on the command line; CPU is user + system time of that
process and of the process it forks to read half of a large bag, the figure a loaded machine
changes least; wall is what a user waits, which the second process shortens when a second
core is free. With ``--compare-with TREE`` the same runs alternate with the package copy in
TREE (``git archive REV hysteresis_control | tar -x -C TREE``), so that both see the same load.

Run: ``.venv/bin/python benchmarks/bench_inspect.py [--duration 20] [--runs 5]
[--compare-with TREE]``. Prints one JSON object: per tree the median and range of wall and
CPU seconds, whether the median CPU and wall times meet the target, and the load average at
start.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 2.0
"""``inspect`` of a run's bag within 2 s (the bag tools' issue)."""


def inspect_once(bag: Path, tree: Path | None) -> tuple[float, float]:
    """Wall and CPU seconds of one ``inspect`` process (the package from ``tree`` if given)."""
    env = os.environ if tree is None else dict(os.environ, PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hysteresis_control", "inspect", str(bag)], env=env,
                   cwd=tree, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def spread(values: list[float]) -> dict[str, float]:
    """Median, least and most of a series of seconds."""
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0,
                        help="simulated seconds of the bag (default 20, the default run)")
    parser.add_argument("--runs", type=int, default=5, help="runs per tree (default 5)")
    parser.add_argument("--compare-with", type=Path, metavar="TREE",
                        help="alternate each run with one of the package copy in TREE")
    args = parser.parse_args()
    trees = {"now": None}
    if args.compare_with:
        trees["compared"] = args.compare_with.resolve()
    results: dict = {"load_average_at_start": os.getloadavg(), "target_s": TARGET_S}
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "run"
        subprocess.run([sys.executable, "-m", "hysteresis_control", "simulate", "--quiet",
                        "--duration", str(args.duration), "--bag", str(bag)], check=True,
                       stdout=subprocess.DEVNULL)
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        for _ in range(args.runs):
            for name, tree in trees.items():
                times[name].append(inspect_once(bag, tree))
    results["bag_duration_s"] = args.duration
    for name, runs in times.items():
        cpu = spread([cpu for _, cpu in runs])
        wall = spread([wall for wall, _ in runs])
        results[name] = {"wall_s": wall, "cpu_s": cpu, "cpu_target_met": cpu["median"] <= TARGET_S,
                         "wall_target_met": wall["median"] <= TARGET_S}
        if trees[name] is not None:
            results[name]["tree"] = str(trees[name])
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
