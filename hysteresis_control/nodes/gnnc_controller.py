"""``gnnc_controller``: the Gaussian-network + sliding-mode controller (chapter 6).

Subscribes ``y`` (and ``reference_in`` when ``reference.source`` is ``topic``);
publishes ``w``, ``reference``, ``tracking_error`` (y − x_d), ``sliding_surface`` (s)
and ``modulation`` (m). Step k is the k-th sample of ``y``: x_d(k) = x_d(k·ts), so
a lock-step run is the in-process simulation, sample for sample. A controller
restarted in the middle of a lock-step run picks k up from ``/clock``. In real time, a y
from a tick that applied no fresh command (``stale_tick`` came before it) is stepped
without adaptation, and a backlog of y queued behind a stall of this node is stepped
without adaptation and answered with no output
(:class:`~hysteresis_control.nodes.timing.CatchUp`).

Safety (:mod:`hysteresis_control.core.safety`, the simulator's code): at start the
reference's envelope is checked against the lattice (``safety.envelope``: the lattice is
sized to it and the log says so, or the node refuses to start naming the parameters; a live
reference change beyond it is refused). A ``saturation`` report of the plant (before y(k+1))
pauses adaptation and holds w at step k+1: in lock-step the plant reports every step and
y(k+1) waits for the report of step k, so a saturating run is the simulation sample for
sample too; in real time the latest report counts. A tracking error beyond ``safety.tracking_bound``
latches the safe state: adaptation frozen, ``safe_state`` (latched) published for the
compensator, ERROR on ``/diagnostics`` with the record.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from hysteresis_control import build, topics
from hysteresis_control.core.safety import SafeState, SupervisedController
from hysteresis_control.nodes.base import LoopNode, finite, run_nodes
from hysteresis_control.nodes.health import Health
from hysteresis_control.nodes.timing import CatchUp
from hysteresis_control.topics import (
    CLOCK_QOS,
    LATCHED_QOS,
    LOOP_QOS,
    SAFE_STATE_TOPIC,
    SATURATION_TOPIC,
)

__all__ = ["GNNCController", "main"]

OUTPUTS = ("w", "reference", "tracking_error", "sliding_surface", "modulation")


class GNNCController(LoopNode):
    NAME = "gnnc_controller"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        p, tracking_bound, note = build.fit_reference(self.values)
        if note:
            self.get_logger().warn(note)
        self.region_nodes = p["gnnc.region_nodes"]   # as sized: what a live change must fit
        self.ts = p["ts"]
        self.controller = build.build_controller(p)
        build.build_controller(p).step(0.0, 0.0)  # compile / load the kernels now, not at step 0
        self.supervisor = SupervisedController(self.controller, tracking_bound, self.ts,
                                               on_safe_state=self._on_safe_state)
        self.lockstep = p["mode"] == "lockstep"
        self.saturation = 0.0   # real time: the plant's latest report, for the next y
        self.reports: deque[float] = deque()   # lock-step: the plant's report of every step
        self.pending_y: bytes | None = None    # lock-step: a y that waits for its report
        self.reference = build.build_reference(p)
        self.k: int | None = None
        self.clock_k = 0
        self.x_d_external = 0.0
        self.held = 0   # stale_tick samples not yet paired with their y
        self.catch_up = None if p["mode"] == "lockstep" else CatchUp(self.ts, p["stall_gap"])
        self.health = Health(self)
        self.health.figures["steps_without_adaptation"] = 0
        self.setup_checkpoint(self.controller, p["controller.kind"])
        qos = LOOP_QOS.to_rclpy()
        self.pub = {name: self.create_loop_publisher(name, qos) for name in OUTPUTS}
        self.listened = self.track_listeners(self.pub)
        self.pub_safe_state = self.create_publisher(Float64, SAFE_STATE_TOPIC,
                                                    LATCHED_QOS.to_rclpy())
        self._clock_sub = self.create_subscription(Clock, "/clock", self._on_clock,
                                                   CLOCK_QOS.to_rclpy())
        if p["reference.source"] == "topic":
            self.create_subscription(Float64, "reference_in", self._on_reference, qos, raw=True)
        # Join the loop (take y) only when the compensator and any observer hear every output.
        n = p["observers"]
        compensator = p["peers.compensator"]
        self.join_when_matched([(pub, n + (name == "w"), compensator if name == "w" else None)
                                for name, pub in self.pub.items()], self._join)
        self.on_peer_return(self.resolve_topic_name("w"), compensator, self._resend)
        self._last = {name: 0.0 for name in OUTPUTS}
        # Lock-step: w last, so every output of step k is out before the loop can move /clock
        # on and a recorder stamps all of them k·ts (w first left up to 5 % of the diagnostics
        # on k + 1; recorded runs 1.42× against 1.49× real time, median of 3; unrecorded, the
        # diagnostics are not published at all). Real time: w first, it is the loop's latency.
        self._order = tuple(enumerate(OUTPUTS))
        if p["mode"] == "lockstep":
            self._order = self._order[1:] + self._order[:1]

    def _join(self) -> None:
        if self.catch_up is not None:
            self.create_loop_subscription("stale_tick", self._on_stale_tick, LOOP_QOS.to_rclpy())
        self.create_loop_subscription(SATURATION_TOPIC, self._on_saturation, LOOP_QOS.to_rclpy())
        self.create_loop_subscription("y", self._on_y, LOOP_QOS.to_rclpy())

    def _on_stale_tick(self, data: bytes) -> None:
        # Counted, not flagged: behind a stall the executor may take several stale_tick
        # samples before the y they precede.
        self.held += 1

    def _on_saturation(self, data: bytes) -> None:
        if not self.lockstep:
            self.saturation = topics.decode(data)
            return
        self.reports.append(topics.decode(data))
        if self.pending_y is not None:
            data, self.pending_y = self.pending_y, None
            self._on_y(data)

    def _take_saturation(self, first: bool) -> float | None:
        """The plant's report of the step before this y; None: a lock-step y must wait for it.
        The first y after joining pairs with none (a fresh run's y(0), or a restart's)."""
        if not self.lockstep:
            saturation, self.saturation = self.saturation, 0.0
            return saturation
        if first:
            self.reports.clear()
            return 0.0
        return self.reports.popleft() if self.reports else None

    def _on_safe_state(self, record: SafeState) -> None:
        self.pub_safe_state.publish(Float64(data=1.0))
        self.health.set_state(Health.ERROR, f"{record}; restart the loop to leave it")

    def check_parameters(self, values: dict[str, Any]) -> str | None:
        """A live reference must fit the running lattice (at start, __init__ fits it)."""
        if not hasattr(self, "supervisor"):
            return None
        try:
            build.fit_reference({**values, "gnnc.region_nodes": self.region_nodes}, live=True)
        except ValueError as exc:
            return str(exc)
        return None

    def apply_parameter(self, name: str, value: Any) -> None:
        if name.startswith(("reference.", "safety.")):
            # blended in from the running reference (a step of x_d would trip the tracking bound)
            now = (self.k if self.k is not None else self.clock_k) * self.ts
            self.reference = build.retune_reference(self.reference, self.values, now)
            self.supervisor.tracking_bound = build.fit_reference(
                {**self.values, "gnnc.region_nodes": self.region_nodes}, live=True)[1]
        elif name.startswith(self.values["controller.kind"] + "."):
            build.set_live(self.controller, name, value)

    def _on_clock(self, msg: Clock) -> None:
        self.clock_k = round((msg.clock.sec + msg.clock.nanosec * 1e-9) / self.ts)

    def _on_reference(self, data: bytes) -> None:
        x_d = topics.decode(data)
        if finite(x_d):
            self.x_d_external = x_d
        else:
            self.health.count("rejected_reference",
                              f"reference = {x_d!r}; holding {self.x_d_external}")

    def _on_y(self, data: bytes) -> None:
        saturation = self._take_saturation(first=self.k is None)
        if saturation is None:
            self.pending_y = data
            return
        if self.k is None:  # first sample: step 0 of a fresh run, or where a restart joined
            self.k = self.clock_k
            # From here k counts y; taking /clock every step would only cost time.
            self.destroy_subscription(self._clock_sub)
        y = topics.decode(data)
        if self.values["reference.source"] == "topic":
            x_d = self.x_d_external
        else:
            x_d = float(self.reference.value(self.k * self.ts))
        self.k += 1
        if not finite(y):
            # Stepping on it would poison the adapted weights: hold every output instead.
            self.health.count("rejected_y", f"y = {y!r} at step {self.k - 1}; holding w")
            for name in OUTPUTS:
                self._publish(name, self._last[name])
            return
        answer = self.catch_up is None or self.catch_up.answer(time.monotonic())
        held = self.held > 0
        self.held -= held
        adapt = answer and not held
        if not adapt:
            self.health.figures["steps_without_adaptation"] += 1
        w = self.supervisor.step(x_d, y, saturation, adapt=adapt)
        if not answer:
            self.health.count("backlog_passed",
                              f"y of step {self.k - 1} arrived behind a "
                              f"{self.catch_up.last_gap * 1e3:.0f} ms stall or back to back "
                              "after it; stepped without adaptation, no w from it")
            return
        ctrl = self.controller
        # NaN for a controller without a sliding surface (PID), as the simulator records it.
        values = (w, x_d, y - x_d, getattr(ctrl, "s", math.nan), getattr(ctrl, "m", math.nan))
        for i, name in self._order:
            self._publish(name, values[i])

    def _publish(self, name: str, value: float) -> None:
        self._last[name] = value = float(value)
        if name == "w" or self.listened[name]:
            self.pub[name].publish(topics.encode(value))

    def _resend(self) -> None:
        """A restarted compensator missed w(k): send it again so the loop resumes."""
        if self.k:
            self.health.count("peer_returned",
                              f"drnn_compensator came back at step {self.k}; re-sending w")
            self.pub["w"].publish(topics.encode(self._last["w"]))


def main(args: list[str] | None = None) -> int:
    return run_nodes([GNNCController], args)


if __name__ == "__main__":
    raise SystemExit(main())
