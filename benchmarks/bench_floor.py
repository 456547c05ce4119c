"""Machine floor: what this machine allows any three-process 1 kHz ring, with and without ROS.

The loop's targets for three processes (``hysteresis-control bench``: lock-step ≥ 3× real
time; real time ≤ 0.1 % of ticks without a fresh command) depend on the machine as much as
on the nodes. This benchmark measures the same ring with nothing of the loop in it:

udp-lockstep
    Three Python processes pass one 8-byte datagram around a loopback UDP ring as fast as
    they can: steps/s, the ceiling of a three-process lock-step loop in Python here.
rclpy-lockstep
    The same ring with one rclpy node per process (``--executor``, raw ``Float64``, the
    loop's QoS, one topic per hop, no loop work, no diagnostics): the cost of a DDS hop.
udp-realtime
    Process 0 ticks at 1 kHz (an absolute schedule) and sends each tick around the UDP ring;
    a tick is stale when the previous tick's datagram has not come back, as the plant
    counts stale commands. Also the round trip, the tick's lateness and the longest stall.

Run: ``.venv/bin/python benchmarks/bench_floor.py [--repeat 3] [--fifo 50]``. Localhost
only (UDP on 127.0.0.1, ROS discovery on localhost in a domain of its own).
"""

from __future__ import annotations

import argparse
import json
import os
import select
import socket
import struct
import subprocess
import sys
import time

import numpy as np

SCENARIOS = ("udp-lockstep", "rclpy-lockstep", "udp-realtime")
WARMUP = 200
TS = 1e-3
STOP = b"stop"


def _udp_socket(port_base: int, role: int) -> tuple[socket.socket, tuple[str, int]]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port_base + role))
    return sock, ("127.0.0.1", port_base + (role + 1) % 3)


def udp_relay(port_base: int, role: int) -> None:
    """Roles 1 and 2: forward every datagram to the next role until told to stop."""
    sock, nxt = _udp_socket(port_base, role)
    while True:
        data = sock.recv(64)
        sock.sendto(data, nxt)
        if data == STOP:
            return


def udp_lockstep(port_base: int, steps: int) -> dict:
    """Role 0: send step k+1 as soon as step k is back."""
    sock, nxt = _udp_socket(port_base, 0)
    time.sleep(0.5)   # the relays bind their ports
    for k in range(WARMUP + steps):
        if k == WARMUP:
            t0 = time.perf_counter()
        sock.sendto(struct.pack("<q", k), nxt)
        sock.recv(64)
    rate = steps / (time.perf_counter() - t0)
    sock.sendto(STOP, nxt)
    return {"steps_per_s": rate, "x_real_time": rate * TS}


def udp_realtime(port_base: int, steps: int) -> dict:
    """Role 0: tick at 1 kHz, send the tick, count ticks whose previous datagram is not back."""
    sock, nxt = _udp_socket(port_base, 0)
    time.sleep(0.5)
    rtt, late, stale, fresh, sent = [], [], 0, True, 0.0
    t0 = time.perf_counter() + 0.01
    for k in range(WARMUP + steps):
        due = t0 + k * TS
        while (now := time.perf_counter()) < due:
            if select.select([sock], [], [], due - now)[0]:
                sock.recv(64)
                fresh = True
                rtt.append(time.perf_counter() - sent)
        if k > WARMUP:
            late.append(now - due)
            stale += not fresh
        fresh, sent = False, time.perf_counter()
        sock.sendto(struct.pack("<q", k), nxt)
    sock.sendto(STOP, nxt)
    rtt_us, late_us = np.array(rtt[WARMUP:]) * 1e6, np.array(late) * 1e6
    return {"stale_fraction": stale / len(late),
            "round_trip_p50_us": float(np.percentile(rtt_us, 50)),
            "round_trip_p99_us": float(np.percentile(rtt_us, 99)),
            "tick_late_p99_us": float(np.percentile(late_us, 99)),
            "longest_stall_us": float(late_us.max())}


def rclpy_ring(role: int, steps: int, executor: str) -> dict | None:
    """One rclpy node of the ring, spun by :func:`~hysteresis_control.nodes.executor.spin_node`;
    role 0 counts steps/s."""
    import threading

    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Float64

    from hysteresis_control import topics
    from hysteresis_control.nodes.executor import spin_node

    rclpy.init()
    node = Node(f"floor_{role}")
    qos = topics.LOOP_QOS.to_rclpy()
    pub = node.create_publisher(Float64, f"floor_{(role + 1) % 3}", qos)
    state: dict = {"result": None, "matched_ticks": 0}
    done = threading.Event()

    def forward(raw: bytes) -> None:
        k = topics.decode(raw)
        if role == 0:
            k += 1
            if k == WARMUP:
                state["t0"] = time.perf_counter()
            if k == WARMUP + steps:
                rate = steps / (time.perf_counter() - state["t0"])
                state["result"] = {"steps_per_s": rate, "x_real_time": rate * TS}
                k = -1.0
        if k >= 0 or role != 2:
            pub.publish(topics.encode(k))
        if k < 0:
            done.set()

    def start() -> None:
        """Role 0: send step 0 once, a second after both its hops matched (the third one too)."""
        if sub.get_publisher_count() and pub.get_subscription_count():
            state["matched_ticks"] += 1
        if state["matched_ticks"] == 3:
            starter.cancel()
            pub.publish(topics.encode(0.0))

    sub = node.create_subscription(Float64, f"floor_{role}", forward, qos, raw=True)
    if role == 0:
        starter = node.create_timer(0.5, start)
    spin_node(node, executor, stop=done)
    node.destroy_node()
    rclpy.shutdown()
    return state["result"]


def run_ring(scenario: str, steps: int, fifo: int, index: int, executor: str) -> dict:
    """Start the two relays, run role 0 in a child too (same scheduling), return its figures."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(150 + (os.getpid() + index) % 80))
    port_base = 40000 + (os.getpid() * 7 + index * 3) % 20000
    prefix = ["chrt", "-f", str(fifo)] if fifo else []
    cmd = [*prefix, sys.executable, __file__, "--scenario", scenario, "--steps", str(steps),
           "--port-base", str(port_base), "--executor", executor, "--role"]
    relays = [subprocess.Popen([*cmd, str(r)], env=env) for r in (1, 2)]
    try:
        out = subprocess.run([*cmd, "0"], env=env, capture_output=True, text=True, timeout=300,
                             check=True)
    finally:
        for relay in relays:
            try:
                relay.wait(timeout=10)
            except subprocess.TimeoutExpired:
                relay.kill()
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS),
                        help=f"comma-separated subset of {SCENARIOS}")
    parser.add_argument("--steps", type=int, default=20000, help="measured steps (ticks) per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs per scenario")
    parser.add_argument("--fifo", type=int, default=0,
                        help="SCHED_FIFO priority of the ring's processes (0: normal)")
    parser.add_argument("--executor", default="auto", help="executor kind of the rclpy ring "
                        "(hysteresis_control.nodes.executor.EXECUTOR_KINDS)")
    parser.add_argument("--scenario", help=argparse.SUPPRESS)
    parser.add_argument("--role", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--port-base", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role is not None:
        if args.scenario == "rclpy-lockstep":
            result = rclpy_ring(args.role, args.steps, args.executor)
        elif args.role:
            result = udp_relay(args.port_base, args.role)
        else:
            udp = udp_lockstep if args.scenario == "udp-lockstep" else udp_realtime
            result = udp(args.port_base, args.steps)
        if result is not None:
            print(json.dumps(result))
        return
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, "
          f"scheduling {'SCHED_FIFO ' + str(args.fifo) if args.fifo else 'normal'}")
    for scenario in args.scenarios.split(","):
        for i in range(args.repeat):
            figures = run_ring(scenario, args.steps, args.fifo, i, args.executor)
            text = "  ".join(f"{k}={v:.4g}" for k, v in figures.items())
            print(f"{scenario:15} {text}", flush=True)


if __name__ == "__main__":
    main()
