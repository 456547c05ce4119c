"""Issue 14.6, one loop per namespace: a second publisher on ``u`` is reported on /diagnostics,
and while it is there the plant applies ``safe_command``, neither stream's commands; with
``allow_multiple_publishers`` both streams are applied, as asked. The guard's bookkeeping
(a killed peer's ghost, a stopped one, a publisher matched before the graph shows it) on a
graph made by hand."""

import time
from types import SimpleNamespace

from std_msgs.msg import Float64

from fault_harness import CLAMP_PLANT, STABLE_PLANT, Probe, wait_until
from hysteresis_control.nodes.graph_guard import SILENCE, GraphGuard
from hysteresis_control.nodes.health import Health
from hysteresis_control.topics import LOOP_QOS
from loop_harness import start, stop

PLANT = "/actuator_plant"
SAFE, ROGUE = 0.7, -0.35


def _rogue_commands(probe, seconds):
    """Publish ROGUE on u at ~1 kHz for ``seconds`` from a second publisher; return the
    number of v samples seen when it went."""
    pub = probe.node.create_publisher(Float64, "u", LOOP_QOS.to_rclpy())
    assert wait_until(lambda: pub.get_subscription_count() >= 1, 10)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        pub.publish(Float64(data=ROGUE))
        time.sleep(1e-3)
    probe.node.destroy_publisher(pub)
    return len(probe.samples["v"])


def _loop(allow):
    # v = clamp(u) (CLAMP_PLANT) shows the command the actuator applied.
    # No tracking bound: the rogue's 3 s of safe_command take y off the reference on purpose.
    common = ("-p", "mode:=realtime", "-p", f"allow_multiple_publishers:={str(allow).lower()}",
              "-p", "safety.tracking_bound:=1e6")
    return [start("drnn_compensator", *common, "-p", "compensator.kind:=none"),
            start("gnnc_controller", *common),
            start("actuator_plant", *common, *STABLE_PLANT, *CLAMP_PLANT,
                  "-p", f"safe_command:={SAFE}")]


def _run_with_rogue(allow):
    """The loop, a rogue on u for 3 s, then 2 s without; (probe, the plant's output)."""
    probe = Probe(["v"])
    procs = _loop(allow)
    with probe:
        try:
            assert wait_until(lambda: len(probe.samples["v"]) > 1000, 60), "the loop did not start"
            n_gone = _rogue_commands(probe, 3.0)
            assert wait_until(lambda: len(probe.samples["v"]) > n_gone + 1000, 60)
        finally:
            outputs = stop(*procs)
    return probe, outputs[-1]


def test_plant_applies_safe_command_while_u_has_a_second_publisher():
    probe, output = _run_with_rogue(allow=False)
    v = probe.samples["v"]
    assert ROGUE not in v, "a rogue command was applied"
    # On /diagnostics the counter (the level and message of a second may be a command
    # timeout's on a loaded machine: one state per node), in the log both transitions.
    assert probe.counters(PLANT).get("second_publisher", 0) >= 1, probe.counters(PLANT)
    assert "one publisher per loop input again" in output
    # The rogue's 3 s were ticked on safe_command (how many ticks a loaded machine gives them
    # varies, and the probe lags the stream: count them rather than look for a window).
    assert v.count(SAFE) >= 500, (v.count(SAFE), output[-2000:])
    assert set(v[-500:]) != {SAFE}, "the loop did not resume after the rogue left"
    assert "more than one publisher on /u" in output


def test_a_second_publisher_allowed_on_purpose_is_applied():
    probe, _ = _run_with_rogue(allow=True)
    assert ROGUE in probe.samples["v"]
    assert not any("publisher" in msg for _, msg, _ in probe.reports.get(PLANT, []))


class _Graph:
    """A node's view of the graph for the guard: publishers per topic, no timers."""

    def __init__(self):
        self.publishers = {"/u": ["compensator"]}

    def get_publishers_info_by_topic(self, topic):
        return [SimpleNamespace(endpoint_gid=[ord(c) for c in name], node_name=name,
                                node_namespace="/") for name in self.publishers[topic]]

    def create_timer(self, period, callback):
        pass


class _Health:
    def __init__(self):
        self.counts, self.level, self.message = {}, Health.OK, ""

    def count(self, kind, detail):
        self.counts[kind] = self.counts.get(kind, 0) + 1

    def set_state(self, level, message):
        self.level, self.message = level, message


def _guard():
    now = [0.0]
    graph, health = _Graph(), _Health()
    guard = GraphGuard(graph, health, allowed=False, consequence="safe_command",
                       clock=lambda: now[0])
    watched = guard.watch("/u")

    def after(seconds, publishers=None, heard=True):
        now[0] += seconds
        if publishers is not None:
            graph.publishers["/u"] = publishers
        if heard:
            guard.heard(watched)
        guard.check()
        return guard.clear

    return guard, watched, health, after


def test_guard_reports_a_second_publisher_while_it_is_there():
    guard, _, health, after = _guard()
    assert after(0.1)
    assert not after(0.1, ["compensator", "rogue"]) and health.level == Health.ERROR
    assert "/u" in health.message and health.counts == {"second_publisher": 1}
    assert not after(0.1) and health.counts == {"second_publisher": 1}   # reported once
    assert after(0.1, ["compensator"]) and health.level == Health.OK


def test_guard_takes_a_silent_publisher_for_dead_and_a_newcomer_for_its_restart():
    _, _, health, after = _guard()
    assert after(0.1)
    assert after(SILENCE + 0.1, heard=False)                 # killed: silent, still on the graph
    assert after(0.1, ["compensator", "restarted"], heard=False)
    assert after(0.1)                                        # the restarted one speaks
    assert after(20.0, ["restarted"])                        # the lease of the dead one expired
    assert not after(0.1, ["restarted", "rogue"])


def test_guard_counts_a_stopped_publisher_again_when_it_resumes():
    _, watched, _, after = _guard()
    assert after(0.1)
    assert after(SILENCE + 0.1, heard=False) and watched.ghosts   # SIGSTOP
    assert after(0.1)                                        # SIGCONT, nobody new: alive after all
    assert not after(0.1, ["compensator", "rogue"])


def test_guard_catches_a_publisher_its_subscription_matched_before_the_graph_shows_it():
    guard, watched, health, _ = _guard()
    watched.matched = lambda: 2
    guard.heard(watched)
    assert not guard.clear and health.counts == {"second_publisher": 1}
