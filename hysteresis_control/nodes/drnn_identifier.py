"""``drnn_identifier``: the on-line DRNN identifier of the actuator (DRNNI, chapter 4).

Subscribes ``u`` (or ``u_applied``, see ``identifier.command_topic``) and ``v``; publishes
``v_model``, the identifier's a-priori prediction y_m(k) of v(k) from u(k) and v(k−1)
(fig. 4.2), and ``identification_error``, e_m(k) = v(k) − y_m(k) (4.3), then learns from
e_m (4.5–4.40). Float64 carries no sequence number, so the k-th command is paired with the
k-th v, which is what a lock-step run or the replay of its bag delivers (``hysteresis-control
play BAG --topics u v``). A non-finite or absurd sample is not learned from: the pair is
dropped, counted and reported on ``/diagnostics``. At shutdown the node logs the Table 4.1
metric: max |e_m| over the last ``identifier.report_samples`` pairs, as % of the range of v.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from hysteresis_control import build, topics
from hysteresis_control.nodes.base import LoopNode, finite, run_nodes
from hysteresis_control.nodes.health import Health
from hysteresis_control.topics import LOOP_QOS

__all__ = ["DRNNIdentifierNode", "main"]


class DRNNIdentifierNode(LoopNode):
    NAME = "drnn_identifier"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        p = self.values
        self.identifier = build.build_identifier(p)
        self.commands: deque[float] = deque()
        self.outputs: deque[float] = deque()
        window = p["identifier.report_samples"]
        self.recent_error: deque[float] = deque(maxlen=window)
        self.recent_v: deque[float] = deque(maxlen=window)
        self.pairs = 0
        self.health = Health(self)
        qos = LOOP_QOS.to_rclpy()
        self.pub_model = self.create_loop_publisher("v_model", qos)
        self.pub_error = self.create_loop_publisher("identification_error", qos)
        self.create_loop_subscription(p["identifier.command_topic"], self._on_command, qos)
        self.create_loop_subscription("v", self._on_v, qos)

    def apply_parameter(self, name: str, value: Any) -> None:
        build.set_live(self.identifier, name, value)

    def _on_command(self, data: bytes) -> None:
        self.commands.append(topics.decode(data))
        self._pair()

    def _on_v(self, data: bytes) -> None:
        self.outputs.append(topics.decode(data))
        self._pair()

    def _pair(self) -> None:
        while self.commands and self.outputs:
            u, v = self.commands.popleft(), self.outputs.popleft()
            if not (finite(u) and finite(v)):
                self.health.count("rejected_pair", f"u = {u!r}, v = {v!r}; not learned from")
                continue
            y_m = self.identifier.predict(u)
            e_m = self.identifier.learn(v)
            self.pairs += 1
            self.recent_error.append(abs(e_m))
            self.recent_v.append(v)
            self.pub_model.publish(topics.encode(y_m))
            self.pub_error.publish(topics.encode(e_m))

    def report(self) -> str:
        """The Table 4.1 metric over the most recent pairs, as one line."""
        if not self.pairs:
            return "identified nothing: no (command, v) pair arrived"
        worst = max(self.recent_error)
        span = max(self.recent_v) - min(self.recent_v)
        share = f" = {100.0 * worst / span:.4g} % of the range of v" if span > 0 else ""
        return (
            f"identified {self.pairs} samples; max |e_m| over the last {len(self.recent_error)}: "
            f"{worst:.6g}{share}"
        )

    def close(self) -> None:
        super().close()
        self.get_logger().info(self.report())


def main(args: list[str] | None = None) -> int:
    return run_nodes([DRNNIdentifierNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
