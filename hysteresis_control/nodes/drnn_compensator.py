"""``drnn_compensator``: the on-line DRNN inverse of the actuator (DRNNC, chapter 5).

Subscribes ``w`` and ``v``; publishes ``u`` and ``compensation_error`` (w − v).
Float64 carries no sequence number and DDS does not order samples across topics, so
samples are paired by count: w(k) is turned into u(k) only after v(k−1) has been
learned, exactly the order of the in-process loop.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from std_msgs.msg import Float64

from hysteresis_control import build
from hysteresis_control.nodes import topics
from hysteresis_control.nodes.base import LoopNode, finite, run_nodes

__all__ = ["DRNNCompensatorNode", "main"]


class DRNNCompensatorNode(LoopNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("drnn_compensator", **kwargs)
        p = self.values
        self.lockstep = p["mode"] == "lockstep"
        self.compensator = build.build_compensator(p)
        self.pending_w: deque[float] = deque()
        self.stepped = 0   # u(k) sent for k < stepped
        self.learned = 0   # v(k) learned for k < learned
        self.w_last = 0.0
        self.late_v = 0
        self._last_v = 0.0
        qos = topics.loop()
        self.pub_u = self.create_publisher(Float64, "u", qos)
        self.pub_e = self.create_publisher(Float64, "compensation_error", qos)
        self.create_subscription(Float64, "w", self._on_w, qos)
        self.create_subscription(Float64, "v", self._on_v, qos)
        self._msg = Float64()

    def apply_parameter(self, name: str, value: Any) -> None:
        build.set_live(self.compensator, name, value)

    def _on_w(self, msg: Float64) -> None:
        self.pending_w.append(msg.data)
        if not self.lockstep and self.learned < self.stepped:
            # Real time: v(k-1) is late; the network must not skip a learning step.
            self.late_v += 1
            self._learn(self._last_v)
        self._drain()

    def _on_v(self, msg: Float64) -> None:
        if self.learned < self.stepped:
            self._learn(msg.data)
            self._drain()
        # A v without a pending step (real time: the plant repeated a held command) is not new data.

    def _learn(self, v: float) -> None:
        self._last_v = v
        self.compensator.learn(v)
        self.learned += 1
        self._msg.data = self.w_last - v
        self.pub_e.publish(self._msg)

    def _drain(self) -> None:
        while self.pending_w and self.learned == self.stepped:
            w = self.pending_w.popleft()
            if not finite(w):
                self.get_logger().warn(f"rejected w = {w!r}; holding the last command",
                                       throttle_duration_sec=1.0)
            self.w_last = w if finite(w) else self.w_last
            self._msg.data = self.compensator.step(w)
            self.stepped += 1
            self.pub_u.publish(self._msg)


def main(args: list[str] | None = None) -> int:
    return run_nodes([DRNNCompensatorNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
