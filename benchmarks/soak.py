"""Soak: the recorded loop for minutes through ``hysteresis-control bringup``; prints per-process
RSS growth and CPU, steps, missed steps, messages per topic in the bag and the tracking error.

    python benchmarks/soak.py [--minutes 10] [--mode realtime|lockstep]

RSS growth is measured from 15 s or the first 10 % of the run, whichever is later (imports,
numba's first compile of the kernels, which adds ~60 MB, and DDS discovery are done by then), to the end; the issue allows 10 MB per process.
"""

from __future__ import annotations

import argparse
import json
import os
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
    name = next((a.decode().rsplit(".", 1)[-1] for a in args if a.startswith(b"hysteresis_control.nodes.")), str(pid))
    return name, rss, (int(stat[11]) + int(stat[12])) / TICK


def soak(minutes: float, mode: str, bag_dir: Path, composed: bool = False) -> dict:
    """Run bringup for ``minutes`` of loop time, then stop it with SIGINT (Ctrl-C); return the figures."""
    duration = minutes * 60.0
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    cmd = [sys.executable, "-m", "hysteresis_control", "bringup", "--config", str(ROOT / "config" / "example_7_1.yaml"),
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
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < duration + 5.0 and bringup.poll() is None:
            time.sleep(1.0)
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
    return {"mode": mode, "minutes": minutes, "crashed": crashed, "bringup_status": bringup.returncode,
            "processes": procs, "steps": stats.get("steps"), "stale_commands": stats.get("stale_commands"),
            "missed_steps": _missed(mode, stats, bag),
            "loop_metrics": loop_metrics(bag, 1e-3),
            "loop_stats": stats, "bag_damage": bag.damage,
            "bag_counts": {t: len(s.log_time_ns) for t, s in bag.topics.items()}, "output_tail": output[-2000:]}


def _missed(mode: str, stats: dict, bag) -> int | None:
    """Real time: 1 kHz periods the plant did not tick; lock-step: plant steps missing from the bag."""
    if not stats:
        return None
    if mode == "realtime":
        return max(0, round(stats["wall_time_s"] / 1e-3) - stats["steps"])
    return sum(max(0, stats["steps"] - len(bag.topics[f"/{t}"].log_time_ns)) for t in ("y", "v", "u", "w"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    parser.add_argument("--composed", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="soak_") as tmp:
        figures = soak(args.minutes, args.mode, Path(tmp), args.composed)
    tail = figures.pop("output_tail")
    print(json.dumps(figures, indent=2, default=str))
    if figures["crashed"]:
        print(tail)
    return 1 if figures["crashed"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
