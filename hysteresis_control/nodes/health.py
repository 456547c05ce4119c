"""Fault reporting of a loop node on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray).

Each node counts what it refused or replaced — non-finite inputs, late or missing
samples, fallbacks — logs the first occurrence of each kind (then at most once a
second), and publishes its counters once a second, as ``rqt_robot_monitor`` and the
ROS diagnostic aggregator expect, together with its figures: whole numbers the node keeps
up to date, e.g. the plant's stale ticks, stalls and jitter (the loop's own health).
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

__all__ = ["Health"]


class Health:
    """Counters and figures plus a level (OK, WARN, ERROR) and a message, published periodically.

    Attributes
    ----------
    counts : dict
        Events of each kind, through :meth:`count`.
    figures : dict
        Whole-number measurements the node sets directly (published beside the counts).
    """

    OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

    def __init__(self, node: Node, period: float = 1.0) -> None:
        self.node = node
        self.counts: dict[str, int] = {}
        self.figures: dict[str, int] = {}
        self._logged: dict[str, float] = {}
        self.level = self.OK
        self.message = "running"
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        node.create_timer(period, self.publish)

    def count(self, kind: str, detail: str) -> None:
        """Record one event of ``kind``; warn in the log, at most once a second per kind.

        rclpy's ``throttle_duration_sec`` throttles per call site, and every kind is logged
        from this one: a frequent kind would hide the first occurrence of a rare one.
        """
        n = self.counts[kind] = self.counts.get(kind, 0) + 1
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) >= 1.0:
            self._logged[kind] = now
            self.node.get_logger().warn(f"{kind}: {detail} (total {n})")

    def set_state(self, level: bytes, message: str) -> None:
        if (level, message) != (self.level, self.message):
            # rclpy ties a severity to each logging call site, hence one call per level.
            log = self.node.get_logger()
            if level == self.OK:
                log.info(message)
            elif level == self.WARN:
                log.warn(message)
            else:
                log.error(message)
        self.level, self.message = level, message

    def publish(self) -> None:
        status = DiagnosticStatus(
            level=self.level,
            name=self.node.get_fully_qualified_name(),
            message=self.message,
            hardware_id="hysteresis_control",
            values=[
                KeyValue(key=k, value=str(v))
                for k, v in sorted({**self.figures, **self.counts}.items())
            ],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)
