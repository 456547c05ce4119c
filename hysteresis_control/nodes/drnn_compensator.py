"""``drnn_compensator``: the on-line DRNN inverse of the actuator (DRNNC, chapter 5).

Subscribes ``w`` and ``v``; publishes ``u`` and ``compensation_error`` (w − v).
Float64 carries no sequence number and DDS does not order samples across topics. In
lock-step, samples are paired by count: w(k) is turned into u(k) only after v(k−1) has been
learned, exactly the order of the in-process loop. In real time w is answered at once, and
each v is learned together with the command that produced it, ``u_applied`` from the plant
(published just before v; the latest one is used): when u(k) came too late and the actuator
held the last command, the network must not learn the held command's v as the answer to
u(k). Learning it so taught the slope estimator Δv = 0 for Δu ≠ 0 and made the default
example run away within seconds. A v whose tick applied no fresh command (``stale_tick``
came before it) is recorded without learning, and a backlog of w queued behind a stall
of this node is passed over without a command (:class:`~hysteresis_control.nodes.timing.CatchUp`).
If the network runs away it falls
back to pass-through (see :mod:`hysteresis_control.core.supervisor`) and reports it
on ``/diagnostics``. A v of a step at which a limit of the actuator acted is recorded with
``adapt=False`` (anti-windup) and the command the actuator applied: in lock-step v(k) is
paired by count with the plant's ``saturation`` report of step k (it reports every step)
and, at a limit, with ``u_applied`` (sent on those steps only), as the simulator learns it;
in real time a report that came before v counts; and ``safe_state`` from the
controller puts the compensator in pass-through until restart (WARN on ``/diagnostics``).
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

from std_msgs.msg import Float64

from hysteresis_control import build, topics
from hysteresis_control.nodes.base import LoopNode, finite, run_nodes
from hysteresis_control.nodes.health import Health
from hysteresis_control.nodes.timing import CatchUp
from hysteresis_control.topics import LATCHED_QOS, LOOP_QOS

__all__ = ["DRNNCompensatorNode", "main"]


class DRNNCompensatorNode(LoopNode):
    NAME = "drnn_compensator"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        p = self.values
        self.lockstep = p["mode"] == "lockstep"
        self.compensator = build.build_compensator(p)
        warm = build.build_compensator(p)  # compile / load the kernels now, not at step 0
        warm.step(0.0)
        warm.learn(0.0)
        self.pending_w: deque[float] = deque()
        self.stepped = 0   # u sent
        self.learned = 0   # v learned
        self.w_last = 0.0
        self.v_last = 0.0
        self.fallbacks_seen = 0
        self.held = 0   # stale_tick samples not yet paired with their v
        self.saturated = False   # real time: the next v is from a step at an actuator limit
        self.reports: deque[float] = deque()   # lock-step: the plant's report of every step
        self.applied: deque[float] = deque()   # lock-step: u_applied of the steps at a limit
        self.pending_v: float | None = None    # lock-step: a v that waits for its report
        self.catch_up = None if self.lockstep else CatchUp(p["ts"], p["stall_gap"])
        self.in_fallback = False
        self.health = Health(self)
        self.health.figures["v_without_learning"] = 0
        self.setup_checkpoint(self.compensator, p["compensator.kind"])
        qos = LOOP_QOS.to_rclpy()
        self.pub_u = self.create_loop_publisher("u", qos)
        self.pub_e = self.create_loop_publisher("compensation_error", qos)
        self.listened = self.track_listeners({"compensation_error": self.pub_e})
        # Join the loop only when the plant and any observer hear both outputs.
        n = p["observers"]
        self.u_applied: float | None = None
        self.join_when_matched(
            [(self.pub_u, n + 1, p["peers.plant"]), (self.pub_e, n, None)], self._join
        )
        self.create_subscription(
            Float64, topics.SAFE_STATE_TOPIC, self._on_safe_state, LATCHED_QOS.to_rclpy()
        )

    def _join(self) -> None:
        qos = LOOP_QOS.to_rclpy()
        if not self.lockstep:
            self.create_loop_subscription("stale_tick", self._on_stale_tick, qos)
        self.create_loop_subscription("u_applied", self._on_u_applied, qos)
        self.create_loop_subscription(topics.SATURATION_TOPIC, self._on_saturation, qos)
        self.create_loop_subscription("w", self._on_w, qos)
        self.create_loop_subscription("v", self._on_v, qos)

    def apply_parameter(self, name: str, value: Any) -> None:
        build.set_live(self.compensator, name, value)

    def _on_w(self, data: bytes) -> None:
        if self.catch_up is not None and not self.catch_up.answer(time.monotonic()):
            self.health.count(
                "backlog_passed",
                f"w arrived behind a {self.catch_up.last_gap * 1e3:.0f} ms "
                "stall or back to back after it; no command from it",
            )
            return
        self.pending_w.append(topics.decode(data))
        self._drain()

    def _on_stale_tick(self, data: bytes) -> None:
        # Counted, not flagged: behind a stall the executor may take several stale_tick
        # samples before the v they precede.
        self.held += 1

    def _on_saturation(self, data: bytes) -> None:
        if not self.lockstep:
            self.saturated = True
        elif self.learned < self.stepped:  # a report of a step of ours
            self.reports.append(topics.decode(data))
            self._learn_pending()

    def _on_safe_state(self, msg: Float64) -> None:
        enter = getattr(self.compensator, "enter_safe_state", None)
        if msg.data and enter is not None:
            enter()
            self.health.set_state(
                Health.WARN, "safe state (gnnc_controller): pass-through (u = gain·w) until restart"
            )

    def _on_u_applied(self, data: bytes) -> None:
        u = topics.decode(data)
        self.u_applied = u if finite(u) else None
        if self.lockstep:
            self.applied.append(self.u_applied)
            self._learn_pending()

    def _learn_pending(self) -> None:
        """Lock-step: learn the pending v(k) once the report of step k (and, at a limit, the
        command applied) has come."""
        if self.pending_v is None or not self.reports or (self.reports[0] and not self.applied):
            return
        v, self.pending_v = self.pending_v, None
        saturated = self.reports.popleft()
        self._learn(v, saturated, self.applied.popleft() if saturated else None)
        self._drain()

    def _on_v(self, data: bytes) -> None:
        if self.lockstep and self.learned == self.stepped:
            return  # lock-step: only after a step of ours (a v from before it is not new data)
        v = topics.decode(data)
        if not finite(v):
            self.health.count("rejected_v", f"v = {v!r}; learning from the last valid v")
            v = self.v_last
        if self.lockstep:
            self.pending_v = v
            self._learn_pending()
            return
        self._learn(v, self.saturated, self.u_applied)
        self.saturated = False
        self._drain()

    def _learn(self, v: float, saturated: bool, u: float | None) -> None:
        self.v_last = v
        held = self.held > 0
        self.held -= held
        if held:
            self.health.figures["v_without_learning"] += 1
        # At an actuator limit v says nothing about the inverse (anti-windup); after a held
        # command, v is not the answer to the u sent.
        adapt = not (saturated or held)
        self.compensator.learn(v, u, adapt=adapt)
        self.learned += 1
        if self.listened["compensation_error"]:
            self.pub_e.publish(topics.encode(self.w_last - v))
        fallbacks = getattr(self.compensator, "fallbacks", 0)
        if fallbacks != self.fallbacks_seen:
            self.fallbacks_seen = fallbacks
            reason = getattr(self.compensator, "last_reason", "")
            self.health.count(
                "fallback",
                f"compensator ran away at step {self.learned} ({reason}); pass-through "
                f"for {self.values['fallback.holdoff']} s, then relearning",
            )

    def _drain(self) -> None:
        while self.pending_w and (self.learned == self.stepped or not self.lockstep):
            w = self.pending_w.popleft()
            if finite(w):
                self.w_last = w
            else:
                self.health.count("rejected_w", f"w = {w!r}; holding the last valid w")
            # One step per w keeps the count pairing; a rejected w is replaced, never used.
            u = self.compensator.step(self.w_last)
            self.stepped += 1
            self.pub_u.publish(topics.encode(u))
        in_fallback = getattr(self.compensator, "in_fallback", False)
        if in_fallback != self.in_fallback:
            self.in_fallback = in_fallback
            self.health.set_state(
                self.health.WARN if in_fallback else self.health.OK,
                "fallback: pass-through (u = w)" if in_fallback else "compensating",
            )


def main(args: list[str] | None = None) -> int:
    return run_nodes([DRNNCompensatorNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
