"""Transport benchmark: how fast can rclpy close the plant → controller → compensator loop?

Three relay nodes reproduce the real loop's topic fan-out with ``std_msgs/msg/Float64``
(actuator_plant: ``y``, ``v``, ``/clock`` in lock-step; gnnc_controller: ``w`` and four
diagnostics; drnn_compensator: ``u`` and ``compensation_error``). Each message carries
the step index k, so the plant checks that u(k) answers y(k) and counts stale steps.

Scenarios
---------
lockstep-3p
    Three processes; the plant publishes y(k+1) as soon as u(k) arrives (section 6.4
    causality). Reports the round trip y(k) → u(k) and steps/s.
lockstep-1p
    The same three nodes composed on one executor in one process.
realtime-3p
    Three processes; the plant steps on a 1 kHz wall-clock timer and holds the latest
    u. Reports period jitter (|period − ts|), round trip and the share of steps whose
    command u(k−1) had not arrived when step k fired.

CPU is read per process from ``/proc/<pid>/stat`` (utime + stime, all threads, DDS
included) over the measured window only, so start-up and discovery do not count.

Usage::

    python benchmarks/bench_transport.py                      # every variant, 60 s real-time
    python benchmarks/bench_transport.py --quick              # shorter runs
    python benchmarks/bench_transport.py --executors events --scenarios realtime-3p
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

TS = 1e-3  # thesis sample time, s
WARMUP_STEPS = 200
FIFO_PRIORITY = 50
ROLES = ("plant", "controller", "compensator")
SCENARIOS = ("lockstep-3p", "lockstep-1p", "realtime-3p")

# Topic fan-out of the real nodes: role -> (subscribed topics, published topics).
LOOP_EDGES = {
    "plant": (("u",), ("v", "y")),
    "controller": (("y",), ("w", "reference", "tracking_error", "sliding_surface", "modulation")),
    "compensator": (("w", "v"), ("u", "compensation_error")),
}
# Which subscription of a role forwards the step index, and on which topic.
FORWARD = {"controller": ("y", "w"), "compensator": ("w", "u")}

# --------------------------------------------------------------------------- child side


def _build_role(role: str, node_cls, args: argparse.Namespace, report: Callable[[dict], None]):
    """Create one relay node; returns it. ``report`` receives the plant's results."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    from hysteresis_control import topics

    qos = topics.LOOP_QOS.to_rclpy()
    raw = args.wire == "raw"
    sim_time = args.mode == "lockstep" and role != "plant"
    node = node_cls(
        f"bench_{role}",
        parameter_overrides=[Parameter("use_sim_time", value=sim_time)])
    subs, pubs = LOOP_EDGES[role]
    publishers = {t: node.create_publisher(Float64, t, qos) for t in pubs}

    if raw:
        def send(topic: str, value: float) -> None:
            publishers[topic].publish(topics.encode(value))
        read = topics.decode
    else:
        def send(topic: str, value: float) -> None:
            publishers[topic].publish(Float64(data=value))

        def read(msg) -> float:
            return msg.data

    if role in FORWARD:
        in_topic, out_topic = FORWARD[role]
        others = [t for t in pubs if t != out_topic]

        def forward(msg) -> None:
            k = read(msg)
            send(out_topic, k)  # loop edge first: it is on the critical path
            for topic in others:
                send(topic, k)

        node.create_subscription(Float64, in_topic, forward, qos, raw=raw)
        for topic in subs:
            if topic != in_topic:
                node.create_subscription(Float64, topic, lambda msg: None, qos, raw=raw)
        return node

    # Plant.
    clock_pub = node.create_publisher(Clock, "/clock", 10) if args.mode == "lockstep" else None
    perf = time.perf_counter_ns
    # t_pub[k]: when y(k) went out, so a late u(k) still yields its round trip.
    state = {"k": 0, "t_pub": [0] * (WARMUP_STEPS + args.steps + 2), "last_u": -1.0,
             "ticks": [], "rtt": [], "stale": 0, "t_start": 0, "primed": False}

    def publish_step(k: int) -> None:
        if clock_pub is not None:
            clock_pub.publish(Clock(clock=_time_msg(k)))
        send("v", float(k))
        state["t_pub"][k] = perf()
        send("y", float(k))

    def finish() -> None:
        t_end = perf()
        report({"t_start": state["t_start"], "t_end": t_end, "rtt_ns": state["rtt"],
                "ticks_ns": state["ticks"], "stale": state["stale"], "steps": args.steps})

    if args.mode == "lockstep":
        def on_u(msg) -> None:
            k = state["k"]
            if read(msg) != k:
                return  # a duplicate answer to a priming y(0)
            now = perf()
            if not state["primed"]:
                state["primed"] = True
                prime.cancel()
            if k == WARMUP_STEPS:
                state["t_start"] = now
                _mark("START")
            elif k > WARMUP_STEPS:
                state["rtt"].append(now - state["t_pub"][k])
            if k == WARMUP_STEPS + args.steps:
                _mark("END")
                finish()
                return
            state["k"] = k + 1
            publish_step(k + 1)

        # Until the chain is discovered, y(0) is repeated; the first u(0) starts the run.
        prime = node.create_timer(0.05, lambda: publish_step(0))
        node.create_subscription(Float64, "u", on_u, qos, raw=raw)
        return node

    total = WARMUP_STEPS + args.steps

    def on_u_rt(msg) -> None:
        k = read(msg)
        if k <= state["last_u"]:
            return  # a duplicate answer to a priming y(0)
        state["last_u"] = k
        if k > WARMUP_STEPS:
            state["rtt"].append(perf() - state["t_pub"][int(k)])

    def tick() -> None:
        now = perf()
        k = state["k"]
        if not state["primed"]:
            # Wait for the loop to be discovered end to end before counting steps.
            if state["last_u"] >= 0:
                state["primed"] = True
            else:
                publish_step(0)
                return
        if k == WARMUP_STEPS:
            state["t_start"] = now
            _mark("START")
        if k > WARMUP_STEPS:
            state["ticks"].append(now)
            # y(k) went out one tick ago; its answer u(k) should be here by now.
            if state["last_u"] != k:
                state["stale"] += 1
        if k == total:
            _mark("END")
            finish()
            timer.cancel()
            return
        state["k"] = k + 1
        publish_step(k + 1)

    timer = node.create_timer(TS, tick)
    node.create_subscription(Float64, "u", on_u_rt, qos, raw=raw)
    return node


def _time_msg(k: int):
    from builtin_interfaces.msg import Time

    nanos = k * 1_000_000
    return Time(sec=nanos // 1_000_000_000, nanosec=nanos % 1_000_000_000)


def _mark(word: str) -> None:
    print(word, flush=True)


def run_child(args: argparse.Namespace) -> None:
    """Run one process of a scenario: the roles in ``args.roles`` on one executor."""
    import rclpy
    from rclpy.node import Node

    from hysteresis_control.nodes.executor import set_realtime_priority, spin_node

    rclpy.init()
    result: dict = {}

    def report(data: dict) -> None:
        result.update(data)
        print("RESULT " + json.dumps(data), flush=True)
        rclpy.try_shutdown()

    nodes = [_build_role(role, Node, args, report) for role in args.roles.split(",")]
    if args.sched == "fifo":
        set_realtime_priority(FIFO_PRIORITY)
    spin_node(nodes, args.executor)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


# --------------------------------------------------------------------------- parent side


@dataclass(frozen=True)
class Variant:
    """One benchmark configuration."""

    scenario: str
    executor: str
    wire: str  # "msg": Float64 objects; "raw": CDR bytes
    sched: str  # "other": SCHED_OTHER; "fifo": every thread SCHED_FIFO

    @property
    def label(self) -> str:
        return f"{self.scenario:<12} {self.executor:<8} {self.wire:<4} {self.sched:<5}"


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    # fields[11], fields[12] are utime, stime (stat fields 14 and 15).
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def run_variant(v: Variant, steps: int, env: dict[str, str], timeout: float) -> dict:
    """Start the processes of one variant, wait for the plant, collect figures."""
    mode = "realtime" if v.scenario.startswith("realtime") else "lockstep"
    groups = [",".join(ROLES)] if v.scenario.endswith("1p") else list(ROLES)
    # Followers first so the plant finds them quickly.
    groups = sorted(groups, key=lambda g: g.startswith("plant"))
    procs = []
    for roles in groups:
        cmd = [sys.executable, os.path.abspath(__file__), "--child", "--roles", roles,
               "--executor", v.executor, "--wire", v.wire, "--mode", mode,
               "--sched", v.sched, "--steps", str(steps)]
        procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True))
    plant = procs[-1]
    cpu0: dict[int, float] = {}
    cpu1: dict[int, float] = {}
    t0 = t1 = 0.0
    result: dict = {}
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in plant.stdout], daemon=True).start()
    deadline = time.monotonic() + timeout
    try:
        while True:
            try:
                word = lines.get(timeout=max(0.0, deadline - time.monotonic())).strip()
            except queue.Empty:
                break
            if word == "START":
                t0 = time.monotonic()
                cpu0 = {p.pid: _cpu_seconds(p.pid) for p in procs}
            elif word == "END":
                t1 = time.monotonic()
                cpu1 = {p.pid: _cpu_seconds(p.pid) for p in procs}
            elif word.startswith("RESULT "):
                result = json.loads(word[len("RESULT "):])
                break
    finally:
        # The plant shuts itself down after reporting; the followers need SIGINT.
        try:
            plant.wait(5)
        except subprocess.TimeoutExpired:
            pass
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                # Leaves Fast DDS lock files in /dev/shm; only a hung child gets here.
                p.kill()
                p.wait()
    if not result or not cpu1:
        return {"variant": v.label, "failed": True}
    window = t1 - t0
    cpu = [100.0 * (cpu1[p.pid] - cpu0[p.pid]) / window for p in procs]
    rtt_us = [x / 1000 for x in result["rtt_ns"]]
    out = {
        "variant": v.label, "failed": False,
        "rtt_p50_us": _percentile(rtt_us, 0.5), "rtt_p99_us": _percentile(rtt_us, 0.99),
        "rtt_max_us": max(rtt_us) if rtt_us else float("nan"),
        "steps_per_s": result["steps"] / ((result["t_end"] - result["t_start"]) / 1e9),
        "cpu_percent": cpu,  # followers first, plant last (composed: one entry)
    }
    if mode == "realtime":
        ticks = result["ticks_ns"]
        jitter = [abs((b - a) / 1000 - TS * 1e6) for a, b in zip(ticks, ticks[1:])]
        out["jitter_p99_us"] = _percentile(jitter, 0.99)
        out["jitter_max_us"] = max(jitter)
        out["stale_percent"] = 100.0 * result["stale"] / result["steps"]
    return out


def _format(row: dict) -> str:
    if row["failed"]:
        return f"{row['variant']}  FAILED (no result)"
    cpu = "/".join(f"{c:.0f}" for c in row["cpu_percent"])
    text = (f"{row['variant']}  p50 {row['rtt_p50_us']:7.0f}  p99 {row['rtt_p99_us']:7.0f}  "
            f"max {row['rtt_max_us']:7.0f} us  {row['steps_per_s']:7.0f} steps/s  "
            f"cpu% {cpu} (sum {sum(row['cpu_percent']):.0f})")
    if "jitter_p99_us" in row:
        text += (f"  jitter p99 {row['jitter_p99_us']:.0f} max {row['jitter_max_us']:.0f} us"
                 f"  stale {row['stale_percent']:.2f}%")
    return text


def main(argv: list[str] | None = None) -> int:
    """Parse arguments; run a child role or the whole benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--roles", help=argparse.SUPPRESS)
    parser.add_argument("--mode", choices=("lockstep", "realtime"), help=argparse.SUPPRESS)
    parser.add_argument("--executor", default="events", help=argparse.SUPPRESS)
    parser.add_argument("--wire", default="msg", help=argparse.SUPPRESS)
    parser.add_argument("--sched", default="other", help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, default=None,
                        help="measured steps (default 5000 lock-step, 60000 real-time)")
    parser.add_argument("--quick", action="store_true", help="2000 lock-step / 10 s real-time")
    parser.add_argument("--executors", default="default,events")
    parser.add_argument("--wires", default="msg,raw")
    parser.add_argument("--scheds", default="other,fifo",
                        help="scheduling variants: other, fifo (needs CAP_SYS_NICE)")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--repeat", type=int, default=1,
                        help="passes over all variants; the table shows per-variant medians "
                             "(the machine is shared, single runs are noisy)")
    parser.add_argument("--json", help="also write the median rows to this file")
    args = parser.parse_args(argv)
    if args.child:
        run_child(args)
        return 0

    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 50)
    env.setdefault("PYTHONPATH", os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    runs: dict[str, list[dict]] = {}
    for _ in range(args.repeat):
        _run_all(args, env, runs)
    rows = [_median_row(label, results) for label, results in runs.items()]
    print(f"\nmedian of {args.repeat} run(s) per variant "
          "(cpu%: one figure per process, controller/compensator/plant):")
    for row in rows:
        print(_format(row))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


def _run_all(args: argparse.Namespace, env: dict[str, str], runs: dict[str, list[dict]]) -> None:
    """One pass over every variant; appends each result to ``runs[label]``."""
    for scenario in args.scenarios.split(","):
        realtime = scenario.startswith("realtime")
        steps = args.steps or ((10_000 if realtime else 2000) if args.quick
                               else (60_000 if realtime else 5000))
        for executor in args.executors.split(","):
            for wire in args.wires.split(","):
                for sched in args.scheds.split(","):
                    variant = Variant(scenario, executor, wire, sched)
                    timeout = 30 + (steps * TS * 2 if realtime else steps * 0.01)
                    row = run_variant(variant, steps, env, timeout)
                    print(_format(row), flush=True)
                    runs.setdefault(variant.label, []).append(row)


def _median_row(label: str, results: list[dict]) -> dict:
    """Median of every figure over the successful runs of one variant."""
    ok = [r for r in results if not r["failed"]]
    if not ok:
        return {"variant": label, "failed": True}
    row = {"variant": label, "failed": False, "runs": len(ok)}
    for key, value in ok[0].items():
        if key == "cpu_percent":
            row[key] = [statistics.median(r[key][i] for r in ok) for i in range(len(value))]
        elif isinstance(value, float):
            row[key] = statistics.median(r[key] for r in ok)
    return row


if __name__ == "__main__":
    sys.exit(main())
