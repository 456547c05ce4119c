"""The executor kinds and spin_node against real rclpy entities (Fast DDS, localhost only)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from bag_ros_helpers import thread_policies  # noqa: E402
from hysteresis_control.nodes.executor import EXECUTOR_KINDS, make_executor, spin_node  # noqa: E402
from hysteresis_control.topics import LOOP_QOS  # noqa: E402

ROUND_TRIPS = 300


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _relay(context: Context, prefix: str, on_u):
    """plant → controller → compensator → plant, forwarding the step index k."""
    qos = LOOP_QOS.to_rclpy()
    plant = Node(f"{prefix}_plant", context=context)
    controller = Node(f"{prefix}_controller", context=context)
    compensator = Node(f"{prefix}_compensator", context=context)
    y = plant.create_publisher(Float64, f"{prefix}/y", qos)
    w = controller.create_publisher(Float64, f"{prefix}/w", qos)
    u = compensator.create_publisher(Float64, f"{prefix}/u", qos)
    controller.create_subscription(Float64, f"{prefix}/y", w.publish, qos)
    compensator.create_subscription(Float64, f"{prefix}/w", u.publish, qos)
    plant.create_subscription(Float64, f"{prefix}/u", on_u, qos)
    return [plant, controller, compensator], y


@pytest.mark.parametrize("kind", EXECUTOR_KINDS)
def test_composed_relay_completes_round_trips_in_order(context, kind):
    received: list[float] = []

    def on_u(msg: Float64) -> None:
        received.append(msg.data)
        if len(received) == ROUND_TRIPS:
            context.shutdown()  # makes spin_node return
        elif msg.data == len(received) - 1:
            y.publish(Float64(data=float(len(received))))

    nodes, y = _relay(context, f"relay_{kind}", on_u)
    # y(0) is repeated until the chain is discovered; duplicates of u(0) are
    # then visible in `received`, so count only from the first u(0).
    primer = nodes[0].create_timer(0.05, lambda: not received and y.publish(Float64(data=0.0)))
    done = threading.Timer(120.0, context.shutdown)  # a hung executor fails, not hangs
    done.start()
    spin_node(nodes, kind)
    done.cancel()
    primer.cancel()
    assert received == [float(k) for k in range(ROUND_TRIPS)]


@pytest.mark.parametrize("kind", EXECUTOR_KINDS)
def test_parameter_set_from_another_participant_is_served(context, kind):
    """set_parameters from a second context (its own DDS participant) reaches a spinning node."""
    target = Node(f"param_target_{kind}", context=context)
    target.declare_parameter("gain", 1.0)
    # The loop keeps the executor busy, as in a run: the service must still be served.
    target.create_timer(0.001, lambda: None)
    spinner = threading.Thread(target=spin_node, args=(target, kind), daemon=True)
    spinner.start()

    other = Context()
    rclpy.init(context=other)
    try:
        caller = Node("param_caller", context=other)
        client = caller.create_client(SetParameters, f"/param_target_{kind}/set_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        request = SetParameters.Request(
            parameters=[Parameter("gain", value=2.5).to_parameter_msg()])
        future = client.call_async(request)
        caller_executor = SingleThreadedExecutor(context=other)
        caller_executor.add_node(caller)
        caller_executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done() and future.result().results[0].successful
        assert target.get_parameter("gain").value == 2.5
    finally:
        rclpy.try_shutdown(context=other)
        context.shutdown()  # makes spin_node return
        spinner.join(5.0)
    assert not spinner.is_alive()


@pytest.mark.parametrize("kind", [
    "lean", "default",
    # Measured with rclpy 7.1.5: sim-time periods like [10, 4, 20, 4] ms. Strict,
    # so a fixed EventsExecutor shows up here.
    pytest.param("events", marks=pytest.mark.xfail(
        strict=True, reason="EventsExecutor mis-times use_sim_time timers")),
])
def test_sim_time_timer_follows_clock(context, kind):
    """A timer on a use_sim_time node fires as /clock advances, not on the wall clock."""
    sim = Node(f"sim_timer_{kind}", context=context,
               parameter_overrides=[Parameter("use_sim_time", value=True)])
    clock_node = Node(f"sim_clock_{kind}", context=context)
    clock_pub = clock_node.create_publisher(Clock, "/clock", 10)
    fired: list[int] = []
    sim.create_timer(0.010, lambda: fired.append(sim.get_clock().now().nanoseconds))
    executor = make_executor(kind, context=context)
    executor.add_node(sim)
    executor.add_node(clock_node)
    sim_ns = 1_000_000_000
    deadline = time.monotonic() + 10.0
    while len(fired) < 5 and time.monotonic() < deadline:
        sim_ns += 2_000_000  # 2 ms of sim time per pass, several times faster than wall time
        clock_pub.publish(Clock(clock=Time(sec=sim_ns // 10**9, nanosec=sim_ns % 10**9)))
        executor.spin_once(timeout_sec=0.0002)
    executor.shutdown()
    assert len(fired) >= 5
    # Consecutive firings are one 10 ms period apart in sim time (a wall-clock
    # timer would be tens of sim-ms apart); 2 ms is the sim-time resolution here.
    periods = [b - a for a, b in zip(fired, fired[1:])]
    assert all(abs(p - 10_000_000) <= 2_000_000 for p in periods), periods


def test_unknown_kind_is_refused(context):
    with pytest.raises(ValueError, match="fast"):
        make_executor("fast", context=context)


BATCH_CHILD = """
import sys, threading
from hysteresis_control.nodes.executor import set_batch_scheduling
release = threading.Event()
def start():
    thread = threading.Thread(target=release.wait)
    thread.start()
    return thread.native_id
before = start()
set_batch_scheduling()
after = start()
print(before, after, flush=True)
sys.stdin.readline()
release.set()
"""


def test_batch_scheduling_moves_every_thread_and_new_ones_inherit_it():
    child = subprocess.Popen([sys.executable, "-c", BATCH_CHILD], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        before, after = child.stdout.readline().split()
        policies = {name.rsplit("/", 1)[1]: policy
                    for name, policy in thread_policies(child.pid).items()}
    finally:
        child.communicate("go\n", timeout=10)
    assert {before, after, str(child.pid)} <= set(policies), policies
    assert set(policies.values()) == {3}, policies  # SCHED_BATCH, the thread started after it too


def test_lean_executor_serves_a_service_of_an_idle_node(context):
    """With nothing else to do, the wake-up timer still brings the services into a wait."""
    target = Node("idle_param_target", context=context)
    target.declare_parameter("gain", 1.0)
    spinner = threading.Thread(target=spin_node, args=(target, "lean"), daemon=True)
    spinner.start()
    caller = Node("idle_param_caller", context=context)
    client = caller.create_client(SetParameters, "/idle_param_target/set_parameters")
    caller_executor = SingleThreadedExecutor(context=context)
    caller_executor.add_node(caller)
    try:
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter("gain", value=3.0).to_parameter_msg()]))
        caller_executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done() and future.result().results[0].successful
        assert target.get_parameter("gain").value == 3.0
    finally:
        context.shutdown()  # makes spin_node return
        spinner.join(5.0)
    assert not spinner.is_alive()
