"""Bulk CDR codec for the two fixed-size messages we record at 1 kHz (one Float64 at a time:
:func:`hysteresis_control.topics.encode` and :func:`~hysteresis_control.topics.decode`, whose
encapsulation header :data:`~hysteresis_control.topics.CDR_LE_HEADER` this module shares).

Measured (rclpy ``serialize_message`` and rosbags agree byte for byte): a Float64 is 12
bytes, the 4-byte encapsulation header ``00 01 00 00`` (CDR, little endian) followed
directly by the IEEE-754 double. There is no padding: CDR aligns relative to the end of
the encapsulation header, where offset 0 is already 8-aligned. A Clock is the header plus
``int32 sec`` and ``uint32 nanosec`` (12 bytes).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from ..topics import CDR_LE_HEADER

HEADER_SIZE = len(CDR_LE_HEADER)
FLOAT64_SIZE = HEADER_SIZE + 8
CLOCK_SIZE = HEADER_SIZE + 8

_HEADER_WORD = np.frombuffer(CDR_LE_HEADER, dtype="<u4")[0]
_CLOCK_FIELDS = struct.Struct("<iI")   # builtin_interfaces/Time: sec, nanosec


def encode_float64(values: np.ndarray) -> list[bytes]:
    """Serialize each value as one ``std_msgs/msg/Float64`` CDR message.

    Parameters
    ----------
    values : numpy.ndarray
        1-D array of floats.

    Returns
    -------
    list of bytes
        One 12-byte message per value.
    """
    rows = np.empty((len(values), FLOAT64_SIZE), dtype=np.uint8)
    rows[:, :HEADER_SIZE] = np.frombuffer(CDR_LE_HEADER, dtype=np.uint8)
    rows[:, HEADER_SIZE:] = np.ascontiguousarray(values, dtype="<f8").view(np.uint8).reshape(-1, 8)
    blob = rows.tobytes()
    return [blob[i : i + FLOAT64_SIZE] for i in range(0, len(blob), FLOAT64_SIZE)]


def encode_clock(stamp_ns: int) -> bytes:
    """Serialize a ``rosgraph_msgs/msg/Clock`` message.

    Parameters
    ----------
    stamp_ns : int
        Non-negative time in nanoseconds.

    Returns
    -------
    bytes
        12-byte CDR message.
    """
    return CDR_LE_HEADER + _CLOCK_FIELDS.pack(*divmod(stamp_ns, 1_000_000_000))


def clock_ns(data: bytes) -> int:
    """Time in a serialized ``rosgraph_msgs/msg/Clock`` (the inverse of :func:`encode_clock`)."""
    sec, nanosec = _CLOCK_FIELDS.unpack_from(data, HEADER_SIZE)
    return sec * 1_000_000_000 + nanosec


def _rows(messages: Sequence[bytes], size: int) -> np.ndarray:
    """The messages as rows of ``size`` bytes, after checking their size and CDR header."""
    sizes = set(map(len, messages))
    if sizes - {size}:
        raise ValueError(f"expected {size}-byte messages, found sizes {sorted(sizes)[:5]}")
    rows = np.frombuffer(b"".join(messages), dtype=np.uint8).reshape(len(messages), size)
    if np.any(rows[:, :HEADER_SIZE].copy().view("<u4")[:, 0] != _HEADER_WORD):
        raise ValueError("message without a little-endian CDR encapsulation header")
    return rows


def decode_float64(messages: Sequence[bytes]) -> np.ndarray:
    """Decode many serialized ``std_msgs/msg/Float64`` messages at once.

    Parameters
    ----------
    messages : sequence of bytes
        CDR messages, as an MCAP reader yields their data.

    Returns
    -------
    numpy.ndarray
        float64 values, one per message.

    Raises
    ------
    ValueError
        A message is not a 12-byte little-endian CDR Float64.
    """
    return _rows(messages, FLOAT64_SIZE)[:, HEADER_SIZE:].copy().view("<f8")[:, 0]


def decode_clock(messages: Sequence[bytes]) -> np.ndarray:
    """Decode many serialized ``rosgraph_msgs/msg/Clock`` messages at once.

    Parameters
    ----------
    messages : sequence of bytes
        CDR messages.

    Returns
    -------
    numpy.ndarray
        int64 clock times in nanoseconds.

    Raises
    ------
    ValueError
        A message is not a 12-byte little-endian CDR Clock.
    """
    rows = _rows(messages, CLOCK_SIZE)
    sec = rows[:, HEADER_SIZE : HEADER_SIZE + 4].copy().view("<i4")[:, 0].astype(np.int64)
    nanosec = rows[:, HEADER_SIZE + 4 :].copy().view("<u4")[:, 0].astype(np.int64)
    return sec * 1_000_000_000 + nanosec
