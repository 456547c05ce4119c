"""Issue 5.2, bad messages: NaN, ±Inf and absurd samples on every input topic never reach
the actuator; the receiving node holds its last valid output, counts the event and reports
it in its log and on /diagnostics; the plant clamps any command to its own limits.

Each node runs as its own process in its own namespace with the test probe as its only
peer, so the probe decides exactly what arrives on each input.
"""

import math

from fault_harness import CLAMP_PLANT, Probe, wait_until
from loop_harness import start, stop

BAD = (math.nan, math.inf, -math.inf, 1e300)
COMMAND_MAX = 10.0


# The probe stands in for every node's loop peers.
AS_PEER = ("-p", "peers.plant:=test_collector", "-p", "peers.controller:=test_collector",
           "-p", "peers.compensator:=test_collector")


def test_bad_samples_are_held_counted_and_reported():
    # v = clamp(u), no slew limit: v shows exactly what the actuator applied.
    probe = Probe(["plant/y", "plant/v", "plant/u_applied", "ctrl/w", "comp/u"])
    plant = start(
        "actuator_plant",
        *CLAMP_PLANT,
        "-p",
        f"actuator.command_max:={COMMAND_MAX}",
        "-p",
        "actuator.slew_limit:=1000.0",
        "-p",
        "command_timeout:=60.0",
        *AS_PEER,
        namespace="/plant",
    )
    controller = start("gnnc_controller", *AS_PEER, namespace="/ctrl")
    compensator = start("drnn_compensator", *AS_PEER, namespace="/comp")
    procs = (plant, controller, compensator)
    with probe:
        try:
            # The plant: once it ticks, a valid command, the bad ones, then one beyond its limit.
            probe.publish("plant/u", [], timeout=60)
            assert wait_until(lambda: probe.samples["plant/v"], 30), "the plant did not start"
            probe.publish("plant/u", [1.0])
            assert wait_until(lambda: 1.0 in probe.samples["plant/v"], 30)
            probe.publish("plant/u", BAD, period=0.05)
            probe.publish("plant/u", [1e5])
            assert wait_until(lambda: COMMAND_MAX in probe.samples["plant/v"], 10)
            # The controller: each y is one step; a bad y must repeat the last w.
            # (in lock-step each y after the first is paired with the plant's saturation
            # report of its step: the probe stands in for the plant and sends them after y(0))
            probe.publish("ctrl/y", [0.0], timeout=60)
            assert wait_until(lambda: probe.samples["ctrl/w"], 30), "the controller did not start"
            probe.publish("ctrl/saturation", [0.0] * (3 + len(BAD)), timeout=60)
            probe.publish("ctrl/y", [0.01, 0.02, *BAD, 0.03], timeout=60)
            # The compensator turns w(k) into u(k) once it has learned v(k−1); bad samples on
            # both inputs, each v sent only after the u it answers (DDS does not order topics).
            probe.publish("comp/w", [0.1], timeout=60)
            for k, (v, w) in enumerate(
                zip([0.05, math.nan, -math.inf, 0.1], [math.nan, math.inf, 1e300, 0.2])
            ):
                n_u = k + 1
                assert wait_until(lambda n_u=n_u: len(probe.samples["comp/u"]) == n_u, 30), (
                    probe.samples["comp/u"])
                # in lock-step v(k) is learnt once the plant's saturation report of step k
                # has come (it reports every step): the probe stands in for the plant
                probe.publish("comp/saturation", [0.0])
                probe.publish("comp/v", [v])
                probe.publish("comp/w", [w])
            assert wait_until(
                lambda: len(probe.samples["ctrl/w"]) == 8 and len(probe.samples["comp/u"]) == 5, 60
            ), (len(probe.samples["ctrl/w"]), probe.samples["ctrl/w"], probe.samples["comp/u"])
            expected = {
                "/plant/actuator_plant": {"rejected_command": 4},
                "/ctrl/gnnc_controller": {"rejected_y": 4},
                "/comp/drnn_compensator": {"rejected_w": 3, "rejected_v": 2},
            }
            reported = wait_until(
                lambda: all(
                    {k: probe.counters(n).get(k) for k in c} == c for n, c in expected.items()
                ),
                5,
            )
            v, w, u, applied = (
                list(probe.samples[t]) for t in ("plant/v", "ctrl/w", "comp/u", "plant/u_applied")
            )
        finally:
            outputs = dict(zip(("plant", "controller", "compensator"), stop(*procs)))
    assert reported, {n: probe.counters(n) for n in expected}
    # The actuator applied only the safe start command, the valid one and its own limit.
    assert set(v) <= {0.0, 1.0, COMMAND_MAX}, sorted(set(v))
    assert v[-1] == COMMAND_MAX and v.index(COMMAND_MAX) > v.index(1.0)
    # ...and says so on u_applied, tick by tick.
    assert set(applied) <= {0.0, 1.0, COMMAND_MAX} and applied[-1] == COMMAND_MAX, sorted(
        set(applied)
    )
    # The controller's w during the four bad samples is the w of the last good one.
    assert all(math.isfinite(x) for x in w) and w[3:7] == [w[2]] * 4 and w[7] != w[2]
    # The compensator's u is finite whatever came in.
    assert all(math.isfinite(x) for x in u), u
    for name, kind in (
        ("plant", "rejected_command"),
        ("controller", "rejected_y"),
        ("compensator", "rejected_w"),
    ):
        assert kind in outputs[name], outputs[name]
