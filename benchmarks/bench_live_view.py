"""The loop's figures with live_view connected and subscribed, against the same run without it.

Run: ``.venv/bin/python benchmarks/bench_live_view.py [--pairs 5] [--duration 20]``. Each
pair runs the three-process loop twice, once beside a live_view whose every channel a
Foxglove protocol client (:mod:`hysteresis_control.view.client`) has subscribed, once
without; which goes first alternates, so a machine that gets busier or quieter moves both
alike. Per pair: lock-step speed (steps/s) and real-time jitter p99 and stale-tick fraction
(``hysteresis-control bench``'s figures), the viewer's messages per second, and the
viewer's and the client's CPU, and the loop processes' CPU per step. Prints one JSON
object; the medians and ratios go to docs/benchmarks.md.
Everything stays on this machine (localhost discovery, :data:`DOMAIN`, the server on
127.0.0.1).

The viewer takes the loop nodes' view feeds (``--source feed``, live_view's default) or every
sample of the topics (``--source raw``). The client runs in this process at normal priority,
as a Foxglove on this machine would; ``--client-idle`` runs it under SCHED_IDLE instead, a
stand-in for a Foxglove on another machine.

With ``--sink`` the viewer is replaced by a process that only subscribes (raw, best effort,
as live_view does) and never takes a sample, under SCHED_IDLE: what one more DDS participant
on the loop topics costs the loop, without any of the viewer's own work.

With ``--beside-recorder`` both runs of a pair have a ``bag_recorder`` listening, and the
viewer is the recorder's own (``view:=true``: one DDS participant for recorder and viewer)
against a recorder alone: the cost of watching a recorded run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from hysteresis_control.params import DEFAULT_CONFIG, config_dir
from hysteresis_control.tools.bench import bench_ros
from hysteresis_control.view.client import FoxgloveClient, MessageData

DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or 150 + os.getpid() % 80)
"""ROS_DOMAIN_ID if set (a pid-derived domain can be another run's), else one of its own."""
PORT = 18000 + os.getpid() % 1000
CLK_TCK = os.sysconf("SC_CLK_TCK")


ENV = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))


def start_recorder(bag_dir: str, view: bool) -> subprocess.Popen:
    """A bag_recorder of the loop topics into ``bag_dir``, serving the viewer with ``view``."""
    return subprocess.Popen(
        [sys.executable, "-m", "hysteresis_control.nodes.bag_recorder", "--ros-args",
         "-p", f"output_dir:={bag_dir}", "-p", f"view:={str(view).lower()}", "-p", f"port:={PORT}"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


SINK = """
import os, signal, threading, rclpy
from rclpy.node import Node
from std_msgs.msg import Float64
from hysteresis_control.nodes.executor import set_idle_scheduling
from hysteresis_control.nodes.live_view import VIEWER_QOS
from hysteresis_control.topics import LOOP_TOPICS
rclpy.init()
node = Node("sink")
subscriptions = [node.create_subscription(Float64, t, print, VIEWER_QOS, raw=True)
                 for t in LOOP_TOPICS]
set_idle_scheduling()
stop = threading.Event()
signal.signal(signal.SIGINT, lambda *_: stop.set())
print("ready", flush=True)
stop.wait()
"""
"""The ``--sink`` process: subscriptions nobody takes from."""


class Sink:
    """The ``--sink`` process, started and stopped as a :class:`Viewer` is."""

    def __init__(self) -> None:
        self.process = subprocess.Popen([sys.executable, "-c", SINK], env=ENV,
                                        stdout=subprocess.PIPE, text=True)
        self.process.stdout.readline()   # its readers exist before the loop's writers appear

    def close(self, loop_wall_s: float) -> dict:
        self.process.send_signal(2)
        self.process.wait(timeout=30)
        return {}


class Viewer:
    """live_view (or a recorder serving it) plus a client subscribed to all its channels,
    counting what arrives."""

    def __init__(self, process: subprocess.Popen | None = None, source: str = "feed",
                 client_idle: bool = False) -> None:
        self.process = process or subprocess.Popen(
            [sys.executable, "-m", "hysteresis_control.nodes.live_view", "--ros-args",
             "-p", f"port:={PORT}", "-p", f"source:={source}"],
            env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.client = FoxgloveClient.when_up("127.0.0.1", PORT)
        self.client.subscribe_all(10)
        self.received = 0
        self._client_idle = client_idle
        self._stop = False
        self._thread = threading.Thread(target=self._count)
        self._thread.start()
        self.started, self.cpu0 = time.monotonic(), self.cpu_seconds()
        self.topics = len(self.client.channels)

    def _count(self) -> None:
        if self._client_idle:   # this thread only: a remote viewer costs this machine nothing
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        self.client_cpu_s = 0.0
        start = time.thread_time()
        try:
            self._receive()
        finally:
            self.client_cpu_s = time.thread_time() - start

    def _receive(self) -> None:
        while not self._stop:
            try:
                self.received += isinstance(self.client.receive(), MessageData)
            except TimeoutError:
                continue
            except OSError:
                return

    def cpu_seconds(self) -> float:
        fields = Path(f"/proc/{self.process.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLK_TCK

    def close(self, loop_wall_s: float) -> dict:
        """Stop; the viewer's figures over its life (CPU) and over the loop's run (messages)."""
        wall, cpu = time.monotonic() - self.started, self.cpu_seconds() - self.cpu0
        self._stop = True
        self.client.close()
        self._thread.join()
        self.process.send_signal(2)
        self.process.wait(timeout=30)
        return {"viewer_messages": self.received,
                "viewer_hz_per_topic": self.received / self.topics / loop_wall_s,
                "viewer_cpu_percent": 100 * cpu / wall,
                "client_cpu_percent": 100 * self.client_cpu_s / wall}


def run_case(config: Path, mode: str, duration: float, viewed: bool, bag_dir: str | None,
             sink: bool = False, source: str = "feed", client_idle: bool = False) -> dict:
    """One run of the loop, viewed or not; beside a recorder writing into ``bag_dir`` if given;
    with ``sink``, "viewed" by a :class:`Sink`; a live_view of its own takes ``source``."""
    recorder = start_recorder(bag_dir, viewed) if bag_dir else None
    viewer = (Sink() if sink else Viewer(recorder, source, client_idle)) if viewed else None
    if recorder and not viewed:
        time.sleep(3.0)   # as a viewer's start: the recorder's readers exist before the loop's
    row: dict = {}
    try:
        row = bench_ros(config, mode, False, duration, domain_id=DOMAIN)
    finally:
        extra = viewer.close(row.get("wall_time_s") or duration) if viewer else {}
        if recorder and not viewed:
            recorder.send_signal(2)
            recorder.wait(timeout=30)
    return {"mode": mode, "viewer": viewed, "status": row.get("status"),
            "x_real_time": row.get("x_real_time"),
            "steps_per_s": 1000 * row.get("x_real_time", 0.0),
            "jitter_p99_us": row.get("jitter_p99_us"),
            "stale_fraction": row.get("stale_fraction"),
            # start-up (imports, discovery) included, alike in both runs of a pair
            "loop_cpu_us_per_step": 1e6 * sum(row.get("cpu_seconds", {}).values())
            / max(1, row.get("steps", 0)), **extra}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--config", type=Path, default=config_dir() / DEFAULT_CONFIG)
    parser.add_argument("--modes", default="lockstep,realtime", help="comma-separated loop modes")
    parser.add_argument("--beside-recorder", action="store_true",
                        help="a recorder in both runs; the viewer is the recorder's (view:=true)")
    parser.add_argument("--sink", action="store_true",
                        help="a process that subscribes and never takes instead of the viewer")
    parser.add_argument("--source", choices=("feed", "raw"), default="feed",
                        help="what a live_view of its own takes: the loop nodes' view feeds "
                             "(its default) or every sample of the topics")
    parser.add_argument("--client-idle", action="store_true",
                        help="run the protocol client's thread under SCHED_IDLE, as a stand-in "
                             "for a Foxglove on another machine (without it, the client is a "
                             "Foxglove on this one, at normal priority)")
    parser.add_argument("--no-tracking-bound", action="store_true",
                        help="run a copy of --config with safety.tracking_bound 1e6, as the node "
                             "tests do: a start-up stall of a small VM would otherwise send a "
                             "real-time loop into its safe state and halt the plant")
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_live_view_") as bags:
        if args.no_tracking_bound:
            config = yaml.safe_load(args.config.read_text())
            config["/**/gnnc_controller"]["ros__parameters"]["safety.tracking_bound"] = 1.0e6
            args.config = Path(bags) / "unbounded.yaml"
            args.config.write_text(yaml.safe_dump(config))
        for pair in range(args.pairs):
            for mode in args.modes.split(","):
                for viewed in ((True, False) if pair % 2 == 0 else (False, True)):
                    row = run_case(args.config, mode, args.duration, viewed,
                                   bags if args.beside_recorder else None, args.sink,
                                   args.source, args.client_idle)
                    runs.append({"pair": pair, "load": os.getloadavg()[0], **row})
                    print(json.dumps(runs[-1]), file=sys.stderr)
    summary = {}
    for mode, figure in (("lockstep", "steps_per_s"), ("realtime", "jitter_p99_us"),
                         ("realtime", "stale_fraction")):
        done = [r for r in runs if r["mode"] == mode and r[figure] is not None and r["status"] == 0]
        with_view = [r[figure] for r in done if r["viewer"]]
        without = [r[figure] for r in done if not r["viewer"]]
        summary[f"{mode} {figure}"] = {
            "with_viewer_median": statistics.median(with_view) if with_view else None,
            "without_median": statistics.median(without) if without else None,
            "with_viewer": with_view, "without": without}
    print(json.dumps({"pairs": args.pairs, "duration_s": args.duration,
                      "beside_recorder": args.beside_recorder, "sink": args.sink,
                      "source": args.source, "client_idle": args.client_idle,
                      "summary": summary,
                      "runs": runs}, indent=2))


if __name__ == "__main__":
    main()
