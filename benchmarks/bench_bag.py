"""Bag tooling figures: recorder CPU at 9 topics × 1 kHz, replay timing and throughput, inspect time.

Run: ``.venv/bin/python benchmarks/bench_bag.py [--seconds 5]``. Everything stays on this
machine (localhost discovery, pid-derived ROS domain). Prints one JSON object.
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

import numpy as np

from hysteresis_control.bag.inspect import inspect_bag
from hysteresis_control.bag.msgtypes import LOOP_TOPICS
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import write_trajectory

ENV = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(150 + os.getpid() % 80))
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def start_recorder(out: Path, name: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "hysteresis_control.nodes.bag_recorder", "--ros-args", "-p", f"output_dir:={out}",
         "-p", f"run_name:={name}",
         "-p", f"topics:=[{','.join(repr(t) for t in LOOP_TOPICS)}]"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )


def stop(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def bench_recorder(out: Path, seconds: float) -> dict:
    """Recorder CPU while this process publishes 9 Float64 topics at 1 kHz."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64

    recorder = start_recorder(out, "rec")
    context = Context()
    rclpy.init(context=context, domain_id=int(ENV["ROS_DOMAIN_ID"]))
    node = Node("bench_publisher", context=context)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(Float64, t, qos) for t in LOOP_TOPICS]
    try:
        deadline = time.monotonic() + 30
        while any(p.get_subscription_count() < 1 for p in pubs) and time.monotonic() < deadline:
            time.sleep(0.05)
        msg, sent = Float64(), 0
        cpu0, t0 = cpu_seconds(recorder.pid), time.perf_counter()
        steps = int(seconds * 1000)
        for k in range(steps):
            due = t0 + k * 1e-3
            while time.perf_counter() < due:
                pass
            msg.data = float(k)
            for p in pubs:
                p.publish(msg)
            sent += len(pubs)
        wall = time.perf_counter() - t0
        for p in pubs:
            p.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        time.sleep(0.5)  # let the recorder finish taking the tail before reading its CPU
        cpu = cpu_seconds(recorder.pid) - cpu0
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        stop(recorder)
    recorded = read_bag(out / "rec").message_count - 1  # minus /run_info
    return {"sent": sent, "recorded": recorded, "msgs_per_s": sent / wall,
            "cpu_percent_of_one_core": 100 * cpu / (wall + 0.5)}


def bench_replay(bag: Path, out: Path, rate: float, priority: int = 0) -> dict:
    """Player figures (its own lateness stats) with a recorder subscribed as the sink."""
    name = f"sink_{rate:g}_{priority}"
    recorder = start_recorder(out, name)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "hysteresis_control.nodes.bag_player", "--ros-args", "-p", f"bag:={bag}",
             "-p", f"rate:={rate}", "-p", "wait_for_subscribers:=20.0", "-p", f"realtime_priority:={priority}",
             "-p", f"topics:=[{','.join(repr(t) for t in LOOP_TOPICS)}]"],
            env=ENV, capture_output=True, text=True, timeout=600,
        )
    finally:
        time.sleep(1.0)
        stop(recorder)
    stats = json.loads(done.stdout.strip().splitlines()[-1])
    stats["rate"], stats["realtime_priority"] = rate, priority
    stats["received_by_recorder"] = read_bag(out / name).message_count - 1
    return stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=5.0, help="length of the recorder and replay runs")
    args = parser.parse_args()
    results: dict = {"load_average_at_start": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        steps = 60_000
        t = np.arange(steps) * 1e-3
        trajectory = {name: np.sin(2 * np.pi * 0.5 * t + i) for i, name in enumerate(LOOP_TOPICS)}
        start = time.perf_counter()
        big = write_trajectory(out / "sim60", trajectory, 1e-3, {"mode": "lock-step"})
        results["write_trajectory_60s_s"] = time.perf_counter() - start
        start = time.perf_counter()
        inspect_bag(big)
        results["inspect_60s_s"] = time.perf_counter() - start
        results["recorder"] = bench_recorder(out, args.seconds)
        short_steps = int(args.seconds * 1000)
        short = write_trajectory(out / "sim_short", {k: v[:short_steps] for k, v in trajectory.items()}, 1e-3, {})
        # ×1 at normal scheduling and with the publishing thread at SCHED_FIFO 10, then as fast as possible.
        results["replay"] = [bench_replay(short, out, rate, priority)
                             for rate, priority in ((1.0, 0), (1.0, 10), (0.0, 0))]
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
