"""Fault-injection tests' probe: a test node that publishes bad samples, records Float64
topics and follows what each loop node reports on ``/diagnostics``."""

from __future__ import annotations

import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64

from hysteresis_control.topics import LOOP_QOS
from loop_harness import Collector

#: ``actuator_plant`` arguments: example 7.1's plant with its unstable pole (z = 1.00257)
#: mirrored into the unit circle, at ten times the gain. A test that holds the plant on
#: ``safe_command`` for seconds (a rogue publisher, a dead peer) needs a plant that a constant
#: command holds: 7.1's own leaves for |y| ~ 5e3 in 3 s, where the ±10 command cannot bring it
#: back, and the loop's safe state then halts the plant whatever the test is about.
STABLE_PLANT = ("-p", "plant.denominator:=[1.0, -1.98966, 0.98968]", "-p", "plant.gain:=1.0e-6")
#: ``actuator_plant`` arguments: real time from the start, the actuator a backlash of width 0
#: (slope 1), so that v = clamp(u) shows exactly the command the actuator applied.
CLAMP_PLANT = ("-p", "mode:=realtime", "-p", "start_delay:=0.0",
               "-p", "actuator.model:=backlash", "-p", "actuator.backlash_width:=0.0")


class Probe(Collector):
    """A :class:`Collector` that also publishes and keeps every node's diagnostics.

    ``reports[node]`` lists the (level, message, counters) a node published, in order;
    ``node`` is the fully qualified name, e.g. ``/plant/actuator_plant``.
    """

    def __init__(self, names, namespace: str = "") -> None:
        super().__init__(names, namespace)
        self.reports: dict[str, list[tuple[int, str, dict[str, int]]]] = {}
        self._publishers = {}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 100)

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            level = s.level if isinstance(s.level, int) else ord(s.level)
            self.reports.setdefault(s.name, []).append(
                (level, s.message, {kv.key: int(kv.value) for kv in s.values}))

    def counters(self, node: str) -> dict[str, int]:
        """The latest counters ``node`` reported (empty before its first report)."""
        return self.reports[node][-1][2] if self.reports.get(node) else {}

    def publish(self, topic: str, values, period: float = 0.0, timeout: float = 30.0) -> None:
        """Publish Float64 ``values`` on ``topic`` once a subscriber has matched.

        A new publisher waits 0.5 s more after matching: matched here does not yet mean
        matched on the subscriber's side, and samples sent in between arrive only when DDS
        repairs them ~0.1 s later, possibly after samples sent later on another topic.
        """
        pub = self._publishers.get(topic)
        if pub is None:
            pub = self.node.create_publisher(Float64, topic, LOOP_QOS.to_rclpy())
            self._publishers[topic] = pub
            assert wait_until(lambda: pub.get_subscription_count() >= 1, timeout), (
                f"nobody subscribes {topic}"
            )
            time.sleep(0.5)
        for x in values:
            pub.publish(Float64(data=float(x)))
            if period:
                time.sleep(period)


def wait_until(condition: Callable[[], bool], timeout: float, poll: float = 0.05) -> bool:
    """Poll ``condition`` until it holds (True) or ``timeout`` seconds pass (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(poll)
    return condition()
