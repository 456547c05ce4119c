"""The recorder as a real process: every published message in the bag after SIGINT/SIGTERM;
after SIGKILL at most the last chunk_duration (0.5 s) is lost, and repair makes the bag whole."""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from builtin_interfaces.msg import Time
from mcap.reader import make_reader
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters
from rclpy.executors import SingleThreadedExecutor
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from bag_ros_helpers import CountingPublisher, ros_env, start_context, thread_policies
from hysteresis_control.bag.inspect import format_report, inspect_bag
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.repair import repair_bag
from hysteresis_control.bag.verify import anyreader_counts, indexed_mcap_counts
from hysteresis_control.nodes.bag_recorder import ClockHistory
from hysteresis_control.topics import LOOP_QOS

TOPICS = ["y", "u", "tracking_error"]


@pytest.fixture
def ros_context():
    context = start_context()
    yield context
    rclpy.shutdown(context=context)


def start_recorder(tmp_path, run_name, env, *ros_args):
    command = [
        sys.executable, "-m", "hysteresis_control.nodes.bag_recorder", "--ros-args",
        "-p", f"output_dir:={tmp_path}", "-p", f"run_name:={run_name}",
        # quoted: YAML reads a bare y as true
        "-p", f"topics:=[{','.join(repr(t) for t in TOPICS)}]",
        "-p", "metadata_json:='{\"mode\": \"real-time\"}'",  # quoted: a JSON object is YAML too
        *ros_args,
    ]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def stop(process, signum, timeout=20.0):
    process.send_signal(signum)
    try:
        output, _ = process.communicate(timeout=timeout)
    finally:
        process.kill()
    return process.returncode, output


def record(tmp_path, ros_context, signum, steps, env):
    process = start_recorder(tmp_path, "run", env)
    publisher = CountingPublisher(ros_context, TOPICS)
    try:
        publisher.wait_for_subscribers()
        publisher.publish(steps, period=0.0005)
        publisher.wait_for_acks()
        if signum == signal.SIGKILL:
            time.sleep(1.5)  # let the recorder write what it has taken, then kill it mid-chunk
        rc, output = stop(process, signum)
    finally:
        publisher.close()
        if process.poll() is None:
            process.kill()
    return publisher.sent, rc, output


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_clean_stop_keeps_every_message(tmp_path, ros_context, signum):
    sent, rc, output = record(tmp_path, ros_context, signum, 400, ros_env())
    assert rc == 0, output
    bag = read_bag(tmp_path / "run")
    assert bag.damage is None
    for topic in TOPICS:
        assert bag.topics["/" + topic].values.tolist() == sent[topic]
    assert bag.run_info["mode"] == "real-time"
    with Reader(tmp_path / "run") as reader:  # independent reader: metadata.yaml counts
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert {t: counts["/" + t] for t in TOPICS} == {t: 400 for t in TOPICS}
    # Stamped when DDS received them (test_receipt_stamps_...), written in that order:
    with open(next((tmp_path / "run").glob("*.mcap")), "rb") as f:   # written in order of receipt
        in_file = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert in_file == sorted(in_file)


def test_receipt_stamps_are_the_log_times_and_set_the_order_in_the_file(tmp_path, ros_context):
    """Taken in batches, each sample is logged at the time DDS received it (rclpy's message
    info), not when the batch was taken; the file holds them in that order across topics."""
    from hysteresis_control.nodes.bag_recorder import BagRecorder
    from hysteresis_control.topics import encode

    node = BagRecorder(context=ros_context, parameter_overrides=[
        rclpy.parameter.Parameter("output_dir", value=str(tmp_path)),
        rclpy.parameter.Parameter("run_name", value="stamps"),
        rclpy.parameter.Parameter("topics", value=["y", "u"])])
    # Long past (any take time is now) and interleaved: u 0.35 ms after each y.
    received = {"y": [10_000_000 + 700_000 * k for k in range(5)],
                "u": [10_350_000 + 700_000 * k for k in range(5)]}
    batch = [[(encode(float(k)), {"received_timestamp": t, "source_timestamp": 0})
              for k, t in enumerate(received[topic])] for topic in ("y", "u")]
    try:
        node.intake.take = lambda: batch    # one batch for both topics, as a poll takes them
        node.record(final=True)
    finally:
        node.close()
        node.destroy_node()
    bag = read_bag(tmp_path / "stamps")
    assert {t: bag.topics["/" + t].log_time_ns.tolist() for t in received} == received
    with open(next((tmp_path / "stamps").glob("*.mcap")), "rb") as f:
        in_file = [(c.topic, m.log_time) for _, c, m in make_reader(f).iter_messages(
            log_time_order=False) if c.topic != "/run_info"]
    assert in_file == sorted(((f"/{t}", s) for t in received for s in received[t]),
                             key=lambda m: m[1])


@pytest.mark.parametrize("batch", [True, False], ids=["default", "batch_scheduling:=false"])
def test_every_recorder_thread_is_batch_scheduled_unless_told_not_to(tmp_path, batch):
    process = start_recorder(tmp_path, "sched", ros_env(),
                             *([] if batch else ["-p", "batch_scheduling:=false"]))
    for line in process.stdout:   # logged once the node, and so every DDS thread, exists
        if "recording 3 topics" in line:
            break
    time.sleep(0.5)
    policies = thread_policies(process.pid)
    rc, output = stop(process, signal.SIGINT)
    assert rc == 0, output
    # Fast DDS's receive thread among them, every one SCHED_BATCH (3) or SCHED_OTHER (0)
    assert any(name.startswith("dds.shm") for name in policies), policies
    assert set(policies.values()) == ({3} if batch else {0}), policies


def test_parameters_describe_themselves_as_ros2_param_describe_shows_them(tmp_path, ros_context):
    process = start_recorder(tmp_path, "described", ros_env())
    node = rclpy.create_node("describer", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        client = node.create_client(DescribeParameters, "/bag_recorder/describe_parameters")
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(DescribeParameters.Request(names=["batch_scheduling", "topics"]))
        executor.spin_until_future_complete(future, timeout_sec=10)
        batch, topics = future.result().descriptors
    finally:
        executor.shutdown()
        node.destroy_node()
        rc, output = stop(process, signal.SIGINT)
    assert rc == 0, output
    assert "SCHED_BATCH" in batch.description and batch.read_only
    assert batch.type == ParameterType.PARAMETER_BOOL
    assert "any list of strings" in topics.description
    assert topics.type == ParameterType.PARAMETER_STRING_ARRAY


def test_wrongly_typed_parameter_exits_2_naming_it(tmp_path):
    process = start_recorder(tmp_path, "typed", ros_env(), "-p", "batch_scheduling:=3")
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    assert "bag_recorder: error:" in output and "'batch_scheduling'" in output
    assert "Traceback" not in output


def test_sim_time_stamps_each_message_with_the_last_clock_before_it(tmp_path, ros_context):
    process = subprocess.Popen([
        sys.executable, "-m", "hysteresis_control.nodes.bag_recorder", "--ros-args",
        "-p", f"output_dir:={tmp_path}", "-p", "run_name:=sim", "-p", "use_sim_time:=true",
        "-p", "topics:=['/clock','y']"], env=ros_env(), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node("sim_publisher", context=ros_context)
    clock = node.create_publisher(Clock, "/clock", LOOP_QOS.to_rclpy())
    y = node.create_publisher(Float64, "y", LOOP_QOS.to_rclpy())
    try:
        deadline = time.monotonic() + 30
        while (min(clock.get_subscription_count(), y.get_subscription_count()) < 1
               and time.monotonic() < deadline):
            time.sleep(0.05)
        time.sleep(0.5)   # as CountingPublisher.wait_for_subscribers
        for k in range(1, 301):
            clock.publish(Clock(clock=Time(sec=k // 1000, nanosec=(k % 1000) * 1_000_000)))
            time.sleep(0.0003)
            y.publish(Float64(data=float(k)))
            time.sleep(0.0007)
        for publisher in (clock, y):
            assert publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        rc, output = stop(process, signal.SIGINT)
    finally:
        node.destroy_node()
        if process.poll() is None:
            process.kill()
    assert rc == 0, output
    bag = read_bag(tmp_path / "sim")
    assert bag.topics["/y"].values.tolist() == [float(k) for k in range(1, 301)]
    assert bag.topics["/y"].log_time_ns.tolist() == [k * 1_000_000 for k in range(1, 301)]
    assert bag.topics["/clock"].log_time_ns.tolist() == [k * 1_000_000 for k in range(1, 301)]


def test_clock_history_stamps_by_publication_time_whatever_the_arrival_order():
    clocks = ClockHistory(keep=3)
    assert clocks.at(5) == 0                      # before any /clock: a sim-time node reads 0
    for published, sim in ((10, 1000), (20, 2000), (30, 3000)):
        clocks.add(published, sim)
    # A message published at 15 and delivered after the clock of 30 still belongs to 1000.
    assert [clocks.at(t) for t in (9, 10, 15, 20, 29, 31)] == [0, 1000, 1000, 2000, 2000, 3000]
    clocks.add(25, 2500)   # a clock delivered late goes where it was published
    assert [clocks.at(24), clocks.at(26), clocks.at(30)] == [2000, 2500, 3000]
    for published in range(40, 80, 10):           # past 2 * keep samples the oldest are dropped
        clocks.add(published, published * 100)
    assert clocks.at(100) == 7000 and clocks.at(50) == 5000
    assert clocks.at(1) == clocks.at(45) == 4000  # before the oldest kept: the oldest, not 0


def test_sigkill_loses_at_most_half_a_second_and_repair_makes_the_bag_whole(tmp_path, ros_context):
    # A second subscriber hears what the recorder hears; the recorder is killed mid-run.
    process = start_recorder(tmp_path, "run", ros_env())
    publisher = CountingPublisher(ros_context, TOPICS)
    listener = rclpy.create_node("second_subscriber", context=ros_context)
    heard: list[tuple[float, int]] = []
    listener.create_subscription(Float64, "y", lambda m: heard.append((m.data, time.time_ns())),
                                 LOOP_QOS.to_rclpy())
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)
    sender = threading.Thread(target=publisher.publish, args=(4000,), kwargs={"period": 0.001})
    try:
        publisher.wait_for_subscribers()
        sender.start()
        killed_at = None
        while sender.is_alive():
            executor.spin_once(timeout_sec=0.01)
            if killed_at is None and len(heard) > 2500:
                process.send_signal(signal.SIGKILL)
                killed_at = time.time_ns()
        sender.join()
        process.wait(timeout=20)
    finally:
        executor.shutdown()
        listener.destroy_node()
        publisher.close()
        if process.poll() is None:
            process.kill()
    assert process.returncode == -signal.SIGKILL and killed_at is not None
    bag_dir = tmp_path / "run"
    assert not (bag_dir / "metadata.yaml").exists()
    report = inspect_bag(bag_dir)
    assert "hysteresis-control repair" in format_report(report)
    recovered = read_bag(bag_dir).topics["/y"].values.tolist()
    assert recovered == publisher.sent["y"][: len(recovered)]
    lost = [at for value, at in heard if at <= killed_at and value not in set(recovered)]
    assert lost, "the kill came after every message was on disk: nothing measured"
    lost_s = (killed_at - min(lost)) * 1e-9
    assert lost_s <= 0.5, f"lost the last {lost_s:.3f} s"
    repaired = repair_bag(bag_dir).output
    counts = {name: topic["count"] for name, topic in report["summary"]["topics"].items()}
    assert anyreader_counts(repaired) == indexed_mcap_counts(repaired) == counts


def test_view_serves_what_it_records_to_foxglove_from_the_recorders_own_process(
        tmp_path, ros_context):
    """``view:=true``: a Foxglove client of the recorder process gets the recorded topics'
    samples (at the viewer rate) while the bag gets every one."""
    from hysteresis_control.topics import decode
    from hysteresis_control.view.client import FoxgloveClient, MessageData

    port = 18000 + (os.getpid() * 7) % 1000
    process = start_recorder(tmp_path, "viewed", ros_env(), "-p", "view:=true",
                             "-p", f"port:={port}", "-p", "rate:=1000.0")   # topics: both nodes
    client = FoxgloveClient.when_up("127.0.0.1", port)
    publisher = CountingPublisher(ros_context, TOPICS)
    try:
        subscriptions = client.subscribe_all(len(TOPICS))
        assert set(subscriptions) == {f"/{t}" for t in TOPICS}
        publisher.wait_for_subscribers()
        publisher.publish(200, period=0.002)
        publisher.wait_for_acks()
        seen: dict[int, list[float]] = {sub: [] for sub in subscriptions.values()}
        deadline = time.monotonic() + 20
        while min(map(len, seen.values())) < 20 and time.monotonic() < deadline:
            message = client.receive()
            if isinstance(message, MessageData):
                seen[message.subscription].append(decode(message.payload))
        rc, output = stop(process, signal.SIGINT)
    finally:
        client.close()
        publisher.close()
        if process.poll() is None:
            process.kill()
    assert rc == 0, output
    for topic, sub in subscriptions.items():
        sent = publisher.sent[topic.lstrip("/")]
        assert len(seen[sub]) >= 20 and set(seen[sub]) <= set(sent), topic
    bag = read_bag(tmp_path / "viewed")
    assert {t: len(bag.topics[f"/{t}"].values) for t in TOPICS} == {t: 200 for t in TOPICS}
