"""``gnnc_controller``: the Gaussian-network + sliding-mode controller (chapter 6).

Subscribes ``y`` (and ``reference`` when ``reference.source`` is ``topic``);
publishes ``w``, ``reference``, ``tracking_error`` (y − x_d), ``sliding_surface`` (s)
and ``modulation`` (m). Step k is the k-th sample of ``y``: x_d(k) = x_d(k·ts), so
a lock-step run is the in-process simulation, sample for sample.
"""

from __future__ import annotations

from typing import Any

from std_msgs.msg import Float64

from hysteresis_control import build
from hysteresis_control.nodes import topics
from hysteresis_control.nodes.base import LoopNode, finite, run_nodes

__all__ = ["GNNCController", "main"]


class GNNCController(LoopNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("gnnc_controller", **kwargs)
        p = self.values
        self.ts = p["ts"]
        self.controller = build.build_controller(p)
        self.reference = build.build_reference(p)
        self.k = 0
        self.x_d_external = 0.0
        self.rejected = 0
        qos = topics.loop()
        self.pub = {name: self.create_publisher(Float64, name, qos)
                    for name in ("w", "reference", "tracking_error", "sliding_surface", "modulation")}
        self.create_subscription(Float64, "y", self._on_y, qos)
        if p["reference.source"] == "topic":
            self.create_subscription(Float64, "reference_in", self._on_reference, qos)
        self._msg = Float64()

    def apply_parameter(self, name: str, value: Any) -> None:
        if name.startswith("reference."):
            self.reference = build.build_reference(self.values)
        else:
            build.set_live(self.controller, name, value)

    def _on_reference(self, msg: Float64) -> None:
        if finite(msg.data):
            self.x_d_external = msg.data

    def _on_y(self, msg: Float64) -> None:
        y = msg.data
        if self.values["reference.source"] == "topic":
            x_d = self.x_d_external
        else:
            x_d = float(self.reference.value(self.k * self.ts))
        self.k += 1
        if not finite(y):
            self.rejected += 1
            self.get_logger().warn(f"rejected y = {y!r}; the controller holds its output",
                                   throttle_duration_sec=1.0)
        w = self.controller.step(x_d, y)
        d = self.controller.diagnostics()
        self._publish("w", w)
        self._publish("reference", x_d)
        self._publish("tracking_error", y - x_d)
        self._publish("sliding_surface", d.get("s", 0.0))
        self._publish("modulation", d.get("m", 0.0))

    def _publish(self, name: str, value: float) -> None:
        self._msg.data = float(value)
        self.pub[name].publish(self._msg)


def main(args: list[str] | None = None) -> int:
    return run_nodes([GNNCController], args)


if __name__ == "__main__":
    raise SystemExit(main())
