"""The numpy CDR codec against rclpy's own serializer."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from hysteresis_control.bag.cdr import decode_clock, decode_float64, encode_clock, encode_float64

VALUES = np.array([0.0, -0.0, 1.5, -3.25e300, np.inf, 5e-324, np.nan])


def test_float64_encoding_matches_rclpy():
    assert encode_float64(VALUES) == [serialize_message(Float64(data=float(v))) for v in VALUES]


def test_float64_bulk_decode_of_rclpy_bytes_is_bit_exact():
    decoded = decode_float64([serialize_message(Float64(data=float(v))) for v in VALUES])
    assert decoded.view(np.uint64).tolist() == VALUES.view(np.uint64).tolist()


@pytest.mark.parametrize("stamp_ns", [0, 999_999_999, 1_000_000_000, 123 * 10**9 + 456])
def test_clock_round_trip_through_rclpy(stamp_ns):
    data = encode_clock(stamp_ns)
    msg = deserialize_message(data, Clock)
    assert msg.clock.sec * 10**9 + msg.clock.nanosec == stamp_ns
    assert data == serialize_message(msg)
    assert decode_clock([data]).tolist() == [stamp_ns]


def test_wrong_size_or_header_is_refused():
    big_endian = b"\x00\x00\x00\x00" + bytes(8)
    with pytest.raises(ValueError, match="little-endian"):
        decode_float64([big_endian])
    with pytest.raises(ValueError, match="12-byte"):
        decode_float64([encode_float64(VALUES)[0], big_endian[:8]])
