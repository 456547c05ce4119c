"""Bag tooling figures: recorder CPU at 9 topics × 1 kHz and beside the real-time loop, replay
timing and throughput, inspect time.

Run: ``.venv/bin/python benchmarks/bench_bag.py [--seconds 5]``. Everything stays on this
machine (localhost discovery, pid-derived ROS domain). Prints one JSON object.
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

import numpy as np

from hysteresis_control.bag.inspect import inspect_bag
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.topics import LOOP_TOPICS

# A domain of its own: ROS_DOMAIN_ID if set (a pid-derived one may be a test's, whose messages
# the recorder would then record too), else derived from the pid.
ENV = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
           ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(150 + os.getpid() % 80)))
CLK_TCK = os.sysconf("SC_CLK_TCK")


def _stat_cpu_seconds(stat: str) -> float:
    """User + system CPU seconds from a /proc ``stat`` line (of a process or a thread)."""
    fields = stat.rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far."""
    return _stat_cpu_seconds(Path(f"/proc/{pid}/stat").read_text())


def start_recorder(out: Path, name: str, tree: Path | None = None) -> subprocess.Popen:
    """A bag_recorder of this package, or of the package copy in ``tree``
    (see ``--compare-with``)."""
    env = ENV if tree is None else dict(ENV, PYTHONPATH=str(tree))
    return subprocess.Popen(
        [sys.executable, "-m", "hysteresis_control.nodes.bag_recorder", "--ros-args",
         "-p", f"output_dir:={out}",
         "-p", f"run_name:={name}",
         "-p", f"topics:=[{','.join(repr(t) for t in LOOP_TOPICS)}]"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tree or None,
    )


def stop(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def bench_recorder(out: Path, seconds: float, tree: Path | None = None) -> dict:
    """Recorder CPU while this process publishes 9 Float64 topics at 1 kHz (the recorder of
    the package copy in ``tree``, if given)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64

    recorder = start_recorder(out, "rec", tree)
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


def _thread_stats(pid: int) -> dict[str, tuple[float, int]]:
    """(CPU seconds, voluntary context switches, i.e. wake-ups after a wait) of each thread of
    a process, by thread name (main thread: "main"); threads of one name are summed."""
    threads: dict[str, tuple[float, int]] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            stat, status = (task / "stat").read_text(), (task / "status").read_text()
        except FileNotFoundError:
            continue
        name = "main" if task.name == str(pid) else stat[stat.index("(") + 1:stat.rindex(")")]
        woken = re.search(r"^voluntary_ctxt_switches:\s*(\d+)", status, re.MULTILINE)
        switches = int(woken.group(1))
        cpu, woke = threads.get(name, (0.0, 0))
        threads[name] = (cpu + _stat_cpu_seconds(stat), woke + switches)
    return threads


def _find_process(*needles: str, timeout: float = 30.0) -> int:
    """Pid of the process whose command line contains every needle."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for entry in Path("/proc").iterdir():
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (FileNotFoundError, PermissionError, ProcessLookupError, NotADirectoryError):
                continue
            if all(n in cmdline for n in needles):
                return int(entry.name)
        time.sleep(0.1)
    raise RuntimeError(f"no process with {needles} within {timeout} s")


def bench_recorder_beside_loop(out: Path, seconds: float, composed: bool, batch: bool = True,
                               tree: Path | None = None) -> dict:
    """Recorder CPU (per thread) while ``bringup --mode realtime`` runs the real 1 kHz loop
    of the default configuration: the issue's condition, which the synthetic publisher of
    :func:`bench_recorder` understates (there 9 messages arrive together each ms).
    ``batch=False`` puts the recorder's threads back to SCHED_OTHER once it runs, as its
    ``batch_scheduling:=false`` would (bringup passes no recorder parameters). With ``tree``,
    bringup and every node run from the package copy there (see ``--compare-with``). The
    tracking bound is lifted, as in the node tests: a start-up stall of this VM would send the
    loop into its safe state, the plant would halt, and nothing would be left to record."""
    name = ("beside_" + ("composed" if composed else "three_processes")
            + ("" if batch else "_normal"))
    command = [sys.executable, "-m", "hysteresis_control", "bringup", "--mode", "realtime",
               "--duration", str(seconds), "--bag-dir", str(out), "--run-name", name,
               *(["--composed"] if composed else []),
               "--ros-args", "-p", "safety.tracking_bound:=1e6"]
    env = ENV if tree is None else dict(ENV, PYTHONPATH=str(tree))
    bringup = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        pid = _find_process("bag_recorder", f"run_name:={name}")
        time.sleep(5.0)      # discovery and the loop's start-up
        if not batch:
            for tid in os.listdir(f"/proc/{pid}/task"):
                os.sched_setscheduler(int(tid), os.SCHED_OTHER, os.sched_param(0))
        before, t0 = _thread_stats(pid), time.perf_counter()
        time.sleep(max(seconds - 8.0, 1.0))
        after, wall = _thread_stats(pid), time.perf_counter() - t0
    finally:
        try:
            bringup.wait(timeout=120 + seconds)
        except subprocess.TimeoutExpired:   # a loop that did not finish: stop it, keep the figures
            stop(bringup)
    percent = {k: 100 * (cpu - before.get(k, (0.0, 0))[0]) / wall for k, (cpu, _) in after.items()}
    switches = {k: woke - before.get(k, (0.0, 0))[1] for k, (_, woke) in after.items()}
    return {"loop": "composed" if composed else "three processes",
            "recorder_scheduling": "SCHED_BATCH" if batch else "SCHED_OTHER",
            "voluntary_switches_per_s": {k: round(v / wall) for k, v in switches.items()
                                         if v > 0.01 * wall},
            "cpu_percent_of_one_core": sum(percent.values()),
            "cpu_percent_by_thread": {k: round(v, 2) for k, v in percent.items() if v > 0.05},
            "recorded": read_bag(out / name).message_count}


def bench_replay(bag: Path, out: Path, rate: float, priority: int = 0) -> dict:
    """Player figures (its own lateness stats) with a recorder subscribed as the sink."""
    name = f"sink_{rate:g}_{priority}"
    recorder = start_recorder(out, name)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "hysteresis_control.nodes.bag_player", "--ros-args",
             "-p", f"bag:={bag}", "-p", f"rate:={rate}", "-p", "wait_for_subscribers:=20.0",
             "-p", f"realtime_priority:={priority}",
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


def compare(out: Path, tree: Path, pairs: int, seconds: float, loop_seconds: float) -> dict:
    """Recorder CPU of this package and of the copy in ``tree``, in interleaved pairs (which
    goes first alternates, so a machine getting busier or quieter moves both alike): from the
    synthetic publisher, and beside the three-process real-time loop as shipped."""
    cases = {"synthetic": lambda where, t: bench_recorder(where, seconds, t)}
    if loop_seconds:
        cases["beside_three_processes"] = lambda where, t: bench_recorder_beside_loop(
            where, loop_seconds, composed=False, tree=t)
    results: dict = {}
    for case, bench in cases.items():
        runs: dict[str, list[dict]] = {"this": [], "compared": []}
        for i in range(pairs):
            for which in ("this", "compared") if i % 2 == 0 else ("compared", "this"):
                where = out / f"{case}_{i}_{which}"
                where.mkdir()
                run = bench(where, tree if which == "compared" else None)
                runs[which].append({"load": os.getloadavg()[0], **run})
                print(json.dumps({"case": case, "pair": i, "which": which, **runs[which][-1]}),
                      file=sys.stderr)
        results[f"pairs_{case}"] = runs
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=5.0,
                        help="length of the recorder and replay runs")
    parser.add_argument("--compare-with", type=Path, metavar="TREE",
                        help="also run the recorder benchmarks (synthetic, and beside the "
                             "three-process loop unless --loop-seconds 0) in interleaved pairs "
                             "against the package copy in TREE "
                             "(git archive REV hysteresis_control | tar -x -C TREE)")
    parser.add_argument("--pairs", type=int, default=3, help="pairs with --compare-with")
    parser.add_argument("--only-pairs", action="store_true",
                        help="with --compare-with: only the pairs (no inspect, replay, or single "
                             "runs beside the loop)")
    parser.add_argument("--loop-seconds", type=float, default=30.0,
                        help="length of the real-time loop runs the recorder is measured "
                             "beside (0: skip)")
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
        if args.compare_with:
            results.update(compare(out, args.compare_with.resolve(), args.pairs, args.seconds,
                                   args.loop_seconds))
            if args.only_pairs:
                print(json.dumps(results, indent=2))
                return
        results["recorder"] = bench_recorder(out, args.seconds)
        if args.loop_seconds:
            # Three processes with the recorder as shipped and at normal scheduling, then composed.
            results["recorder_beside_loop"] = [
                bench_recorder_beside_loop(out, args.loop_seconds, composed, batch)
                for composed, batch in ((False, True), (False, False), (True, True))]
        short_steps = int(args.seconds * 1000)
        short = write_trajectory(out / "sim_short",
                                 {k: v[:short_steps] for k, v in trajectory.items()}, 1e-3, {})
        # ×1 at normal scheduling and with the publishing thread at SCHED_FIFO 10, then as fast
        # as possible.
        results["replay"] = [bench_replay(short, out, rate, priority)
                             for rate, priority in ((1.0, 0), (1.0, 10), (0.0, 0))]
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
