"""``hysteresis-control bench``: how fast the loop runs, in-process and over ROS 2.

Prints, per case: steps, wall time, × real time, the plant's y→u round trip
(p50/p99), real-time period jitter and stale-command fraction, and the CPU of every
process (user + system time from the kernel's rusage, as % of one core). Targets of
the issues: simulator ≥ 100× real time; lock-step 3 processes ≥ 3×, composed ≥ 10×;
real time: jitter p99 ≤ 200 µs, round trip p99 ≤ 0.9 ms, ≤ 0.1 % stale, CPU ≤ 100 %.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

from hysteresis_control.params import DEFAULT_CONFIG, config_dir

__all__ = ["add_arguments", "run", "bench_simulator", "bench_ros"]

CASES = ("simulator", "lockstep", "composed", "realtime", "realtime-composed")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--cases", default=",".join(CASES), help=f"comma-separated subset of {', '.join(CASES)}"
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=config_dir() / DEFAULT_CONFIG,
        help="parameter YAML of the ROS cases (default: %(default)s)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=20.0,
        help="simulated seconds per ROS case (the issue's real-time figure uses 60)",
    )
    parser.add_argument(
        "--executor", default=None, help="executor kind passed to the nodes (see nodes/executor.py)"
    )
    parser.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority of the node processes (0, the default: normal scheduling, "
        "which gives three processes on two cores the better real-time figures; "
        "docs/benchmarks.md)",
    )
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS_DOMAIN_ID of the ROS cases (default: one of its own, 150-229)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")


def bench_simulator(
    configs: list[Path], duration: float = 20.0, repeats: int = 5
) -> list[dict[str, Any]]:
    """× real time of the in-process loop per config: the median of ``repeats`` runs of
    ``duration`` simulated seconds (after one warm-up run for numba), and the range.

    One 20-s run takes ~0.2 s of wall time, short enough for one hiccup of this VM to move it
    by a third (83× and 122× in consecutive runs of example 7.3): hence several, and the median.
    """
    from hysteresis_control import build
    from hysteresis_control.params import node_parameters

    rows = []
    for path in configs:
        params = node_parameters(path)
        build.build_loop(params).run(duration=1.0)  # compile the numba kernels
        walls = []
        for _ in range(repeats):
            loop = build.build_loop(params)
            start = time.perf_counter()
            steps = loop.run(duration=duration).steps
            walls.append(time.perf_counter() - start)
        walls.sort()
        wall, simulated = walls[len(walls) // 2], steps * loop.ts
        rows.append(
            {
                "case": f"simulator {path.stem}",
                "steps": steps,
                "wall_time_s": wall,
                "x_real_time": simulated / wall,
                "x_real_time_min": simulated / walls[-1],
                "x_real_time_max": simulated / walls[0],
                "us_per_step": wall / steps * 1e6,
            }
        )
    return rows


def _wait_rusage(proc: subprocess.Popen, timeout: float) -> tuple[int, float]:
    """Wait for ``proc`` and return (status, user + system CPU seconds) from the kernel."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return proc.returncode, usage.ru_utime + usage.ru_stime
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_utime + usage.ru_stime


def bench_ros(
    config: Path,
    mode: str,
    composed: bool,
    duration: float,
    executor: str | None = None,
    rt_priority: int = 0,
    domain_id: int | None = None,
) -> dict[str, Any]:
    """One loop run over DDS, on this host only, in ROS domain ``domain_id`` (default: one of
    its own, so a benchmark never joins or disturbs a live system); the plant's final
    ``loop_stats`` plus per-process CPU."""
    from hysteresis_control.tools.bringup import LOOP_EXECUTABLES, node_command

    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(150 + os.getpid() % 80 if domain_id is None else domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    common = [
        "--params-file",
        str(config),
        "-p",
        f"mode:={mode}",
        "-p",
        f"realtime_priority:={rt_priority}",
    ]
    if executor:
        common += ["-p", f"executor:={executor}"]
    plant = [*common, "-p", f"duration:={duration}"]
    names = ["composed_loop"] if composed else list(LOOP_EXECUTABLES)
    procs = {
        n: subprocess.Popen(
            node_command(n, plant if n in ("actuator_plant", "composed_loop") else common),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        for n in names
    }
    started = time.monotonic()
    main = procs["composed_loop" if composed else "actuator_plant"]
    status, cpu_main = _wait_rusage(main, timeout=60 + 30 * duration)
    elapsed = time.monotonic() - started
    stats = _last_stats(main.stderr.read())
    cpu = {("composed_loop" if composed else "actuator_plant"): cpu_main}
    for name, proc in procs.items():
        if proc is not main:
            proc.send_signal(signal.SIGINT)
            cpu[name] = _wait_rusage(proc, timeout=10)[1]
    wall = stats.get("wall_time_s") or elapsed
    return {
        "case": f"{mode} {'composed' if composed else '3 processes'}",
        "status": status,
        **stats,
        "x_real_time": stats.get("steps", 0) * 1e-3 / wall if wall else 0.0,
        # start-up (imports, discovery) is in the CPU seconds too; over the process lifetime
        "cpu_percent": {n: 100.0 * c / elapsed for n, c in cpu.items()},
        "cpu_percent_total": 100.0 * sum(cpu.values()) / elapsed,
        "cpu_seconds": cpu,
    }


def _last_stats(log: str) -> dict[str, Any]:
    marker = "loop finished: "
    for line in reversed(log.splitlines()):
        if marker in line:
            return json.loads(line.split(marker, 1)[1])
    return {}


def run(args: argparse.Namespace) -> int:
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    rows: list[dict[str, Any]] = []
    if "simulator" in cases:
        configs = sorted(config_dir().glob("example_7_*.yaml"))
        rows += bench_simulator(configs)
    for case, mode, composed in (
        ("lockstep", "lockstep", False),
        ("composed", "lockstep", True),
        ("realtime", "realtime", False),
        ("realtime-composed", "realtime", True),
    ):
        if case in cases:
            rows.append(
                bench_ros(
                    args.config, mode, composed, args.duration, args.executor, args.rt_priority,
                    args.domain_id,
                )
            )
    if args.json:
        print(json.dumps({"machine": _machine(), "rows": rows}, indent=2))
        return 0
    print(f"machine: {_machine()}")
    for r in rows:
        keys = (
            "x_real_time",
            "x_real_time_min",
            "x_real_time_max",
            "steady_x_real_time",
            "us_per_step",
            "round_trip_p50_us",
            "round_trip_p99_us",
            "jitter_p99_us",
            "stale_fraction",
            "cpu_percent_total",
        )
        figures = "  ".join(f"{k}={r[k]:.4g}" for k in keys if isinstance(r.get(k), (int, float)))
        print(f"{r['case']:<34} {figures}")
        if "cpu_percent" in r:
            print(
                " " * 35
                + "cpu % per process: "
                + ", ".join(f"{n} {c:.0f}" for n, c in r["cpu_percent"].items())
            )
    return 0


def _machine() -> str:
    import platform

    model = ""
    try:
        model = next(
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    cpu = model or platform.processor()
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"
