"""The topic contract in each library's terms: rclpy and rosbags profiles of one TopicQos, the
Float64 wire format against rclpy's own serializer, and the message type of each topic."""

import struct

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from std_msgs.msg import Float64

from hysteresis_control import topics


@pytest.mark.parametrize("qos,durable", [(topics.LOOP_QOS, False), (topics.LATCHED_QOS, True)])
def test_one_profile_in_both_libraries(qos, durable):
    ros, bag = qos.to_rclpy(), qos.to_rosbags()
    assert (ros.depth, bag.depth) == (qos.depth, qos.depth)
    assert ros.history == HistoryPolicy.KEEP_LAST and bag.history == QosHistory.KEEP_LAST
    assert ros.reliability == ReliabilityPolicy.RELIABLE
    assert bag.reliability == QosReliability.RELIABLE
    assert (ros.durability == DurabilityPolicy.TRANSIENT_LOCAL) is durable
    assert (bag.durability == QosDurability.TRANSIENT_LOCAL) is durable


@pytest.mark.parametrize("x", [0.0, -1.5, 1e-300, 123456.789])
def test_float64_wire_format_is_rclpys(x):
    data = topics.encode(x)
    assert data == serialize_message(Float64(data=x))
    assert topics.decode(data) == x
    assert topics.decode(b"\x00\x00\x00\x00" + struct.pack(">d", x)) == x   # big-endian CDR


def test_topic_types():
    assert topics.topic_type("/clock") == topics.CLOCK
    assert topics.topic_type("/ns/loop_stats") == topics.topic_type("/run_info") == topics.STRING
    assert topics.topic_type("/diagnostics") == topics.DIAGNOSTICS
    assert {topics.topic_type(t) for t in topics.LOOP_TOPICS} == {topics.FLOAT64}


def test_message_class_is_the_ros_package_class_of_each_topic_type():
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    classes = {topics.FLOAT64: Float64, topics.CLOCK: Clock, topics.STRING: String,
               topics.DIAGNOSTICS: DiagnosticArray}
    assert {name: topics.message_class(name) for name in classes} == classes


def test_run_descriptions_are_latched_and_everything_else_is_a_loop_topic():
    assert topics.qos_of(topics.STRING) == topics.LATCHED_QOS
    assert {topics.qos_of(t) for t in (topics.FLOAT64, topics.CLOCK)} == {topics.LOOP_QOS}
