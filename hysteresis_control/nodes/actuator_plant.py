"""``actuator_plant``: the simulated hysteretic actuator followed by the plant.

Subscribes ``u``; publishes ``v``, ``y``, ``loop_stats`` and, in lock-step mode,
``/clock``; in real-time mode ``u_applied``, the command the actuator applied at each tick
(the last u received, held when none arrived in time, after the limits), which the
compensator learns from, and ``stale_tick`` (the step k) before y(k+1) of every tick that did
not apply a fresh command of the loop, so neither the controller nor the compensator learns
from its samples. The actuator clamps every command to its own limits and replaces
a non-finite one by the last valid command, so no publisher on the graph can drive it
out of range.

lock-step: publish y(k) and /clock(k), wait for u(k), apply it, publish v(k), then
y(k+1) — time advances only when the command for the current step has arrived.
real-time: a 1 kHz wall-clock tick applies the latest command (or holds the last one),
counting late/missing commands, stalls, period jitter and the y→u round trip; after
``command_timeout`` of its own periods without a command it applies ``safe_command``.
While ``u`` has a second publisher (:mod:`~hysteresis_control.nodes.graph_guard`) it applies
``safe_command`` in either mode. In real time, when the controller reports the loop's safe
state (``safe_state``, latched) the plant applies ``safe_command`` and stops stepping
(``halt_on_safe_state``): a loop that lost the plant on a starved machine cannot hold an
open-loop unstable one at rest either, and the run ends bounded and reported instead (a
run with a ``duration`` finishes there: it can no longer reach it).
"""

from __future__ import annotations

import json
import time
from typing import Any

from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from hysteresis_control import build, topics
from hysteresis_control.core.hysteresis import Limits
from hysteresis_control.nodes.base import LoopNode, finite, run_nodes
from hysteresis_control.nodes.health import Health
from hysteresis_control.nodes.timing import LoopTiming, health_figures
from hysteresis_control.topics import CLOCK_QOS, LATCHED_QOS, LOOP_QOS

__all__ = ["ActuatorPlant", "main"]


class ActuatorPlant(LoopNode):
    """The plant side of the loop; owns time in lock-step mode."""

    NAME = "actuator_plant"
    WHILE_INTRUDED = "applying safe_command instead of either command stream"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        p = self.values
        self.ts = p["ts"]
        self.lockstep = p["mode"] == "lockstep"
        self.actuator = build.build_actuator(p)
        self.plant = build.build_plant(p)
        self.steps = round(p["duration"] / self.ts) if p["duration"] > 0 else None
        self.k = 0
        self.command = p["safe_command"]
        self.fresh = False
        self.rejected = 0
        self.timed_out = False
        self.last_command_time = 0.0
        self.health = Health(self)
        self.timing = LoopTiming(self.ts, p["stall_gap"])
        self.started = False
        self.finished = False

        self.pub_y = self.create_loop_publisher("y", LOOP_QOS.to_rclpy())
        self.pub_v = self.create_loop_publisher("v", LOOP_QOS.to_rclpy())
        self.pub_stats = self.create_publisher(String, "loop_stats", LATCHED_QOS.to_rclpy())
        self.pub_clock = (
            self.create_publisher(Clock, "/clock", CLOCK_QOS.to_rclpy()) if self.lockstep else None
        )
        # In lock-step a command is applied as sent unless a limit acts: u_applied only then.
        self.pub_applied = self.create_loop_publisher("u_applied", LOOP_QOS.to_rclpy())
        self.pub_stale = (
            None if self.lockstep else self.create_loop_publisher("stale_tick", LOOP_QOS.to_rclpy())
        )
        # Before y(k+1), the actuator's saturation report (anti-windup): in lock-step every
        # step (0: free), which the controller and the compensator pair with y and v by count;
        # in real time on the steps at which a limit acted.
        self.pub_saturation = self.create_loop_publisher(
            topics.SATURATION_TOPIC, LOOP_QOS.to_rclpy()
        )
        self.saturated = 0
        self.create_loop_subscription("u", self._on_u, LOOP_QOS.to_rclpy())
        self.halted = False
        if not self.lockstep and p["halt_on_safe_state"]:
            self.create_subscription(
                Float64, topics.SAFE_STATE_TOPIC, self._on_safe_state, LATCHED_QOS.to_rclpy()
            )
        self._clock_msg = Clock()
        # Start once the controller and the compensator (and any observer) are matched, so
        # step 0 is not published into the void.
        observers = p["observers"]
        controller, compensator = p["peers.controller"], p["peers.compensator"]
        self.join_when_matched(
            [(self.pub_y, 1 + observers, controller), (self.pub_v, 1 + observers, compensator)]
            + ([(self.pub_clock, observers, None)] if self.pub_clock else [])
            + [(self.pub_applied, 1, compensator)],
            self._ready,
        )
        self._tick_timer = None
        if self.lockstep:
            self.create_timer(0.01, self._watchdog)
        self.on_peer_return(self.resolve_topic_name("y"), controller, self._resend_state)

    def check_parameters(self, values: dict[str, Any]) -> str | None:
        if values["actuator.command_min"] > values["actuator.command_max"]:
            return (
                f"actuator.command_min = {values['actuator.command_min']} must not exceed "
                f"actuator.command_max = {values['actuator.command_max']}"
            )
        return None

    def apply_parameter(self, name: str, value: Any) -> None:
        if name in ("actuator.command_min", "actuator.command_max"):
            self.actuator.command_limits = Limits(
                self.values["actuator.command_min"], self.values["actuator.command_max"]
            )
        elif name == "actuator.slew_limit":
            self.actuator.slew_limit = value

    # -- start-up -------------------------------------------------------------------
    def _ready(self) -> None:
        self._start_timer = self.create_timer(max(self.values["start_delay"], 1e-3), self._start)

    def _start(self) -> None:
        self._start_timer.cancel()
        self.started = True
        self.create_timer(1.0, self._report_progress)
        self.get_logger().info(
            f"loop starting: {self.values['mode']}, ts = {self.ts * 1e3:g} ms, "
            f"{'until shutdown' if self.steps is None else f'{self.steps} steps'}"
        )
        self.timing.start(time.perf_counter())
        if self.lockstep:
            self._publish_state()
        else:
            self._tick_timer = self.create_timer(self.ts, self.tick)

    # -- the loop ---------------------------------------------------------------------
    def _publish_state(self) -> None:
        """Publish /clock(k) (lock-step), then y(k), which starts the round trip to u(k).

        Clock first: everything computed from y(k) (w, u, the controller's outputs) is then
        published after /clock(k), so a recorder stamping by the clock at publication puts it
        at k·ts (y first left w(k) at (k−1)·ts in a third of the steps, from a race with the
        controller). It cost no measurable speed: 2.30/2.56/2.46× against 2.44/2.60/2.33×.
        """
        if self.pub_clock is not None:
            ns = round(self.k * self.ts * 1e9)
            self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(ns, 1_000_000_000)
            self.pub_clock.publish(self._clock_msg)
        self.timing.state_sent(time.perf_counter())
        self.pub_y.publish(topics.encode(self.plant.output))

    def _on_u(self, data: bytes) -> None:
        if not self.started or self.finished:
            return
        now = time.perf_counter()
        # While u has a second publisher: neither stream's command.
        u = topics.decode(data) if self.graph_guard.clear else self.values["safe_command"]
        if finite(u):
            self.command = u
        else:
            self.rejected += 1
            self.health.count(
                "rejected_command", f"u = {u!r} at step {self.k}; holding {self.command}"
            )
        self.fresh = True  # the peer did answer, even if the answer was unusable
        self.last_command_time = now
        if self.timed_out:
            self.timed_out = False
            self.health.set_state(Health.OK, f"commands resumed at step {self.k}")
        self.timing.command_received(now)
        if self.lockstep:
            self._advance()

    def _watchdog(self) -> None:
        """Lock-step, a dead peer: report the stall and wait."""
        if not self.started or self.finished or self.timed_out:
            return
        silent = time.perf_counter() - max(self.last_command_time, self.timing.started_at)
        if silent > self.values["lockstep_timeout"]:
            self._time_out(f"loop stalled at step {self.k}: no command for {silent:.2f} s "
                           "(is drnn_compensator running?); waiting")

    def _hold(self) -> None:
        """Real time, a tick without a fresh command: after ``command_timeout`` of the loop's own
        periods, safe_command. Counted in ticks, not wall time: a plant that was not scheduled
        itself has missed no command and must not switch to safe_command when it wakes."""
        silent = self.timing.stale_run * self.ts
        if not self.timed_out and silent >= self.values["command_timeout"]:
            self.command = self.values["safe_command"]
            self._time_out(f"no command for {silent * 1e3:.0f} ms at step {self.k}: "
                           f"applying safe_command = {self.command}")

    def _time_out(self, message: str) -> None:
        """Report a command timeout (ERROR until the next command) and count it."""
        self.timed_out = True
        self.health.set_state(Health.ERROR, message)
        self.health.count("command_timeout", f"step {self.k}")

    def _resend_state(self) -> None:
        """A restarted controller missed y(k): send the pending state again (lock-step)."""
        if self.lockstep and self.started and not self.finished:
            self.health.count(
                "peer_returned", f"gnnc_controller came back at step {self.k}; re-sending y"
            )
            self._publish_state()

    def _on_safe_state(self, msg: Float64) -> None:
        """Real time, the loop's safe state: safe_command, and the plant stops stepping."""
        if not msg.data or not self.started or self.finished or self.halted:
            return
        self.halted = True
        self._tick_timer.cancel()
        self.command = self.values["safe_command"]
        self.health.count("safe_state_halt", f"step {self.k}")
        self.health.set_state(
            Health.ERROR,
            f"safe state (gnnc_controller) at step {self.k}: plant halted on "
            f"safe_command = {self.command}; restart the loop to leave it",
        )
        if self.steps is None:
            self._report_progress()
        else:  # a run with a duration will never reach it: the experiment is over
            self._finish()

    def tick(self) -> None:
        """One real-time period: apply the latest command, whether fresh or held; a tick that
        applies no fresh command of the loop says so on ``stale_tick`` before y(k+1)."""
        if self.finished:
            return
        fresh = self.fresh
        self.timing.tick(time.perf_counter(), fresh=fresh)
        if not fresh:
            self._hold()
        if not (fresh and self.graph_guard.clear):
            self.pub_stale.publish(topics.encode(float(self.k)))
        self._advance()

    def _advance(self) -> None:
        """Apply the command: v(k) = H(u(k)), y(k+1); publish y(k+1) first (it is on the
        round trip's critical path), then v(k), which the compensator pairs by count."""
        self.fresh = False
        v = self.actuator.step(self.command)
        saturation = self.actuator.saturation
        if saturation or self.lockstep:
            self.pub_saturation.publish(topics.encode(saturation))
        if saturation:
            self.saturated += 1
            self.health.count(
                "saturated",
                f"{self.actuator.saturated.name.lower()} limit at "
                f"step {self.k} (the loop's adaptation pauses)",
            )
        self.plant.step(v)
        self.k += 1
        done = self.steps is not None and self.k >= self.steps
        if not done:
            self._publish_state()
        if saturation or not self.lockstep:  # before v: real time pairs v with the latest one
            self.pub_applied.publish(topics.encode(self.actuator.u_applied))
        self.pub_v.publish(topics.encode(v))
        if done:
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        if self._tick_timer is not None:
            self._tick_timer.cancel()
        stats = self.stats()
        self.pub_stats.publish(String(data=json.dumps(stats)))
        self.get_logger().info("loop finished: " + json.dumps(stats))
        # A run with a duration is a finished experiment: end the process, but only once every
        # subscriber (a recorder, a slow viewer) has acknowledged the last samples.
        for pub in (self.pub_y, self.pub_v, self.pub_stats):
            pub.wait_for_all_acked(Duration(seconds=5.0))
        self.create_timer(0.1, self.context.try_shutdown)

    def stats(self, final: bool = True) -> dict[str, Any]:
        return {
            "final": final,
            "steps": self.k,
            "planned_steps": self.steps,
            "mode": self.values["mode"],
            "rejected_commands": self.rejected,
            "halted_on_safe_state": self.halted,
            "saturated_steps": self.saturated,
            "saturated_share": self.saturated / self.k if self.k else 0.0,
            **self.timing.summary(time.perf_counter()),
        }

    def _report_progress(self) -> None:
        if not self.finished:
            stats = self.stats(final=False)
            self.health.figures.update(health_figures(stats))
            self.pub_stats.publish(String(data=json.dumps(stats)))

    def close(self) -> None:
        super().close()
        if self.started and not self.finished:
            stats = json.dumps(self.stats(final=True))
            self.get_logger().info("loop stopped: " + stats)
            # Gone only after a second Ctrl-C or an external shutdown (nodes.shutdown).
            if self.context.ok():
                self.pub_stats.publish(String(data=stats))


def main(args: list[str] | None = None) -> int:
    return run_nodes([ActuatorPlant], args)


if __name__ == "__main__":
    raise SystemExit(main())
