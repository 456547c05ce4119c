"""Soak: the recorded loop for minutes through ``hysteresis-control bringup``; prints per-process
RSS growth and CPU, steps, missed steps, messages per topic in the bag, the tracking error
(after settling and over the whole run), whether the loop entered its safe state, the machine's
load, and in real time what the stalls did: stale ticks, stalls of the plant and the periods
they skipped, the largest burst of commands between two ticks, the samples the controller and
the compensator passed over behind their own stalls, command timeouts.

    python benchmarks/soak.py [--minutes 10] [--mode realtime|lockstep] [--config example_7_3.yaml]

RSS growth is measured from 15 s or the first 10 % of the run, whichever is later (imports,
numba's first compile of the kernels, which adds ~60 MB, and DDS discovery are done by then),
to the end; the issue allows 10 MB per process.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = os.sysconf("SC_PAGE_SIZE")
TICK = os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _sample(pid: int) -> tuple[str, float, float] | None:
    """(node module, RSS in MB, CPU seconds) of one process, None once it is gone."""
    try:
        args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        rss = int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE / 2**20
    except OSError:
        return None
    name = next((a.decode().rsplit(".", 1)[-1] for a in args
                 if a.startswith(b"hysteresis_control.nodes.")), str(pid))
    return name, rss, (int(stat[11]) + int(stat[12])) / TICK


def _load() -> float:
    """The machine's 1-minute load average."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def _log_total(output: str, node: str, kind: str) -> int:
    """The last total a node logged for a :class:`~hysteresis_control.nodes.health.Health` kind
    (0: none)."""
    totals = re.findall(rf"\[{node}\]: {kind}: .*\(total (\d+)\)", output)
    return int(totals[-1]) if totals else 0


def _stall_figures(stats: dict, output: str) -> dict:
    """What the stalls did in a real-time run (the plant's final stats and the nodes' logs)."""
    keys = ("stale_commands", "stale_fraction", "stalls", "stall_missed_steps", "longest_stall_ms",
            "largest_burst", "jitter_p99_us", "round_trip_p99_us")
    return {**{k: stats.get(k) for k in keys},
            "command_timeouts": _log_total(output, "actuator_plant", "command_timeout"),
            "controller_backlog_passed": _log_total(output, "gnnc_controller", "backlog_passed"),
            "compensator_backlog_passed": _log_total(output, "drnn_compensator", "backlog_passed"),
            "compensator_fallbacks": _log_total(output, "drnn_compensator", "fallback")}


def soak(minutes: float, mode: str, bag_dir: Path, composed: bool = False,
         config: str = "example_7_1.yaml", settle: float | None = None) -> dict:
    """Run bringup for ``minutes`` of loop time, then stop it with SIGINT (Ctrl-C); return the
    figures.

    ``config``: a file in ``config/`` or a path; ``settle``: seconds left out of the tracking
    error after settling (default: one reference period, as :func:`loop_metrics` does).
    """
    duration = minutes * 60.0
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    config_path = Path(config) if Path(config).exists() else ROOT / "config" / config
    cmd = [sys.executable, "-m", "hysteresis_control", "bringup", "--config", str(config_path),
           "--mode", mode, "--duration", "0", "--bag-dir", str(bag_dir), "--run-name", "soak",
           *(["--composed"] if composed else [])]
    # The output goes to a file, not a pipe read at the end: once a pipe's 64 KiB buffer is
    # full every node blocks in its next log write. That froze the plant for the rest of each
    # earlier 10-minute soak (one "stall" of 340-455 s per run, whatever the executor).
    log = (bag_dir / "bringup.log").open("w+")
    bringup = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    first: dict[str, tuple[float, float, float]] = {}
    last: dict[str, tuple[float, float, float]] = {}
    loads = [_load()]
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < duration + 5.0 and bringup.poll() is None:
            time.sleep(1.0)
            loads.append(_load())
            now = time.monotonic()
            for pid in _children(bringup.pid):
                s = _sample(pid)
                if s:
                    name, rss, cpu = s
                    if now - t0 >= max(15.0, 0.1 * duration) and name not in first:
                        first[name] = (now, rss, cpu)
                    last[name] = (now, rss, cpu)
        crashed = bringup.poll() is not None
        bringup.send_signal(signal.SIGINT)  # Ctrl-C: bringup stops the loop, then the recorder
        bringup.wait(timeout=60)
    finally:
        if bringup.poll() is None:
            os.killpg(bringup.pid, signal.SIGKILL)
            bringup.wait()
        log.seek(0)
        output = log.read()
        log.close()
    from hysteresis_control.bag.loop_metrics import loop_metrics
    from hysteresis_control.bag.reader import read_bag
    bag = read_bag(bag_dir / "soak")
    stats = {}
    for line in output.splitlines():
        if "loop stopped: " in line:
            stats = json.loads(line.split("loop stopped: ", 1)[1])
    procs = {}
    for name, (t1, rss1, cpu1) in last.items():
        t_a, rss_a, cpu_a = first.get(name, (t1, rss1, cpu1))
        procs[name] = {"rss_mb": round(rss1, 1), "rss_growth_mb": round(rss1 - rss_a, 2),
                       "cpu_percent": round(100 * (cpu1 - cpu_a) / max(t1 - t_a, 1e-9), 1)}
    whole_run = loop_metrics(bag, 1e-3, settle=0.0)["tracking_error"]
    return {"mode": mode, "config": config_path.name, "minutes": minutes, "crashed": crashed,
            "bringup_status": bringup.returncode,
            "load_1min": {"start": loads[0], "mean": round(sum(loads) / len(loads), 2),
                          "max": max(loads)},
            "processes": procs, "steps": stats.get("steps"),
            "stale_commands": stats.get("stale_commands"),
            "missed_steps": _missed(mode, stats, bag),
            "stalls": _stall_figures(stats, output) if mode == "realtime" else None,
            "max_abs_tracking_error_whole_run": None if whole_run is None else whole_run["max_abs"],
            "safe_state_logged": "safe state at step" in output,
            "halted_on_safe_state": stats.get("halted_on_safe_state"),
            "loop_metrics": loop_metrics(bag, 1e-3, settle=settle),
            "loop_stats": stats, "bag_damage": bag.damage,
            "bag_counts": {t: len(s.log_time_ns) for t, s in bag.topics.items()},
            "output_tail": output[-2000:]}


def _missed(mode: str, stats: dict, bag) -> int | None:
    """Real time: 1 kHz periods the plant did not tick; lock-step: plant steps missing from the
    bag."""
    if not stats:
        return None
    if mode == "realtime":
        return max(0, round(stats["wall_time_s"] / 1e-3) - stats["steps"])
    return sum(max(0, stats["steps"] - len(bag.topics[f"/{t}"].log_time_ns))
               for t in ("y", "v", "u", "w"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    parser.add_argument("--composed", action="store_true")
    parser.add_argument("--config", default="example_7_1.yaml", help="a file in config/ or a path")
    parser.add_argument("--settle", type=float, default=None,
                        help="seconds left out of the tracking error after settling (default: "
                             "one reference period)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="soak_") as tmp:
        figures = soak(args.minutes, args.mode, Path(tmp), args.composed, args.config, args.settle)
    tail = figures.pop("output_tail")
    print(json.dumps(figures, indent=2, default=str))
    if figures["crashed"]:
        print(tail)
    return 1 if figures["crashed"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
