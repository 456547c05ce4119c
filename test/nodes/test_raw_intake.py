"""RawIntake, the recorder's and the live view's way in: every sample, raw, with the times DDS
gave it, taken in batches through rclpy's public API."""

import time

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

from hysteresis_control.nodes.raw_intake import RawIntake, _Inbox
from hysteresis_control.topics import FLOAT64, LOOP_QOS, decode, encode


@pytest.fixture
def context():
    context = rclpy.Context()   # of its own: another test of the session may hold the default one
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)


def test_every_sample_arrives_in_order_stamped_when_dds_received_it(context):
    listener, talker = Node("intake", context=context), Node("talker", context=context)
    intake = RawIntake(listener)
    qos = LOOP_QOS.to_rclpy()
    topics = ("a", "b")
    for topic in topics:
        intake.subscribe(topic, FLOAT64, qos)
    publishers = [talker.create_publisher(Float64, topic, qos) for topic in topics]
    try:
        deadline = time.monotonic() + 30
        while (any(p.get_subscription_count() < 1 for p in publishers)
               and time.monotonic() < deadline):
            intake.take()
            time.sleep(0.05)
        published_from = time.time_ns()
        for k in range(200):
            for sign, publisher in zip((1, -1), publishers):
                publisher.publish(encode(sign * k))
        taken: list[list] = [[] for _ in topics]
        while sum(map(len, taken)) < 400 and time.monotonic() < deadline + 30:
            time.sleep(0.05)   # the samples wait in the intake until taken
            took_at = time.time_ns()
            for mine, batch in zip(taken, intake.take()):
                assert all(info["received_timestamp"] <= took_at for _, info in batch)
                mine += batch
        for sign, samples in zip((1, -1), taken):
            assert [decode(data) for data, _ in samples] == [sign * k for k in range(200)]
            published = [info["source_timestamp"] for _, info in samples]
            received = [info["received_timestamp"] for _, info in samples]
            assert published == sorted(published) and published[0] >= published_from
            assert all(p <= r for p, r in zip(published, received))
    finally:
        intake.close()
        intake.close()   # idempotent, as a node's close() after a failed start needs
        talker.destroy_node()
        listener.destroy_node()


def test_inbox_takes_the_message_info_in_either_calling_convention():
    """rclpy 7.1's EventsExecutor passes (message, info) as one argument, its other executors
    as two; rclpy picks the convention from the callback's signature, which must take two."""
    import inspect

    inbox = _Inbox()
    inspect.signature(inbox).bind(object(), object())
    with pytest.raises(TypeError):
        inspect.signature(inbox).bind(object())
    inbox((b"one", {"received_timestamp": 1}))
    inbox(b"two", {"received_timestamp": 2})
    assert inbox.samples == [(b"one", {"received_timestamp": 1}),
                             (b"two", {"received_timestamp": 2})]
