"""Helpers for tests that start ROS: an isolated environment and a counting publisher."""

from __future__ import annotations

import os
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64


def ros_env() -> dict[str, str]:
    """Environment for a ROS child process: this machine only, this test's domain."""
    return dict(
        os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id())
    )


def thread_policies(pid: int) -> dict[str, int]:
    """Scheduling policy of every thread of a process, by thread name and id, read from
    /proc (field 41 of ``stat``: 0 SCHED_OTHER, 1 SCHED_FIFO, 3 SCHED_BATCH, 5 SCHED_IDLE)."""
    policies = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        stat = (task / "stat").read_text()
        name, fields = stat[stat.index("(") + 1 : stat.rindex(")")], stat.rsplit(")", 1)[1].split()
        policies[f"{name}/{task.name}"] = int(fields[38])
    return policies


def domain_id() -> int:
    """A per-process domain (pid-derived) so parallel test runs do not see each other."""
    return 100 + os.getpid() % 100


def start_context() -> Context:
    """An rclpy context of its own for this test, on this test's domain, localhost only."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = Context()
    rclpy.init(context=context, domain_id=domain_id())
    return context


class CountingPublisher:
    """Publishes distinct Float64 values on some topics and remembers what it sent."""

    def __init__(self, context: Context, topics: list[str]) -> None:
        self.node = Node("test_publisher", context=context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.publishers = {t: self.node.create_publisher(Float64, t, qos) for t in topics}
        self.sent: dict[str, list[float]] = {t: [] for t in topics}

    def wait_for_subscribers(self, timeout: float = 30.0) -> None:
        """Block until every topic has a subscriber (discovery), or fail.

        Matched here does not yet mean matched on the subscriber's side: samples sent in
        between arrive only when DDS repairs them, ~0.1 s later and all at once.
        """
        deadline = time.monotonic() + timeout
        while any(p.get_subscription_count() < 1 for p in self.publishers.values()):
            if time.monotonic() > deadline:
                raise TimeoutError("recorder subscriptions not discovered")
            time.sleep(0.05)
        time.sleep(0.5)

    def publish(self, steps: int, period: float = 0.0) -> None:
        """Publish ``steps`` samples on every topic."""
        msg = Float64()
        for _ in range(steps):
            for i, (topic, publisher) in enumerate(self.publishers.items()):
                msg.data = len(self.sent[topic]) + 0.25 * i
                publisher.publish(msg)
                self.sent[topic].append(msg.data)
            if period:
                time.sleep(period)

    def wait_for_acks(self, timeout: float = 20.0) -> None:
        """Reliable delivery: block until the subscriber has acknowledged everything."""
        for publisher in self.publishers.values():
            assert publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=timeout))

    def close(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()
