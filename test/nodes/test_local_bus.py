"""The composed loop's local bus: in-order delivery, DDS for outside listeners only, and the
executor keeps serving timers while the loop never stops publishing."""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

from bag_ros_helpers import start_context
from hysteresis_control import topics
from hysteresis_control.nodes.executor import EXECUTOR_KINDS, make_executor
from hysteresis_control.nodes.local_bus import LocalBus, LoopPublisher

TICKS = 5
HANG_GUARD_S = 30.0   # only ends a hung test; nothing is timed


@pytest.mark.parametrize("kind", EXECUTOR_KINDS)
def test_ping_pong_in_order_with_timers_served_and_dds_only_for_listeners(kind):
    context = start_context()
    qos = topics.LOOP_QOS.to_rclpy()
    try:
        bus = LocalBus(budget_s=1e-3)
        a, b = Node("bus_a", context=context), Node("bus_b", context=context)
        bus.attach(a)
        ping, pong = a.resolve_topic_name("ping"), b.resolve_topic_name("pong")
        to_b = LoopPublisher(a.create_publisher(Float64, "ping", qos), bus, ping)
        to_a = LoopPublisher(b.create_publisher(Float64, "pong", qos), bus, pong)
        got_b: list[float] = []
        got_a: list[float] = []
        hops_at_tick: list[int] = []
        # An endless exchange, as in a lock-step loop: every sample answers the previous one.
        bus.subscribe(
            b.resolve_topic_name("ping"),
            "bus_b",
            lambda d: (got_b.append(topics.decode(d)), to_a.publish(topics.encode(got_b[-1] + 1))),
        )
        bus.subscribe(
            a.resolve_topic_name("pong"),
            "bus_a",
            lambda d: (got_a.append(topics.decode(d)), to_b.publish(topics.encode(got_a[-1] + 1))),
        )
        a.create_timer(0.01, lambda: hops_at_tick.append(len(got_b)))
        heard: list[float] = []
        listener = b.create_subscription(Float64, "ping", lambda m: heard.append(m.data), qos)
        executor = make_executor(kind, context=context)
        executor.add_node(a)
        executor.add_node(b)
        assert to_b.get_subscription_count() == 2  # bus_b's bus subscription + the DDS listener
        assert to_a.get_subscription_count() == 1  # bus_a only
        to_b.publish(topics.encode(0.0))
        deadline = time.monotonic() + HANG_GUARD_S
        while (len(hops_at_tick) < TICKS or not heard) and time.monotonic() < deadline:
            executor.spin_once(0.01)
        assert got_b == [2.0 * i for i in range(len(got_b))]
        assert got_a == [2.0 * i + 1 for i in range(len(got_a))]
        # The timer was served while the exchange went on: more hops between every two ticks.
        assert len(hops_at_tick) >= TICKS
        assert all(later > earlier for earlier, later in zip(hops_at_tick, hops_at_tick[1:]))
        assert heard == got_b[: len(heard)]  # DDS carried ping to the outside listener
        executor.shutdown()
        b.destroy_subscription(listener)
        for node in (a, b):
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("kind", EXECUTOR_KINDS)
def test_an_exception_in_a_bus_callback_reaches_spin_once(kind):
    context = start_context()
    try:
        bus = LocalBus()
        node = Node("bus_raiser", context=context)
        bus.attach(node)
        bus.subscribe("/boom", "bus_raiser", lambda data: 1 / 0)
        executor = make_executor(kind, context=context)
        executor.add_node(node)
        bus.post("/boom", topics.encode(1.0))
        deadline = time.monotonic() + HANG_GUARD_S
        with pytest.raises(ZeroDivisionError):
            while time.monotonic() < deadline:
                executor.spin_once(0.01)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
