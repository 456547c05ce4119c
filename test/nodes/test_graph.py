"""The loop as a ROS graph: namespaces and remaps move it; live parameters act on the next step."""

import time

import numpy as np
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from hysteresis_control import build
from hysteresis_control.params import node_parameters
from hysteresis_control.topics import LOOP_TOPICS as TOPICS
from loop_harness import CONFIG, collector, start, stop


def test_namespaced_and_remapped_loop_runs():
    steps, path = 400, str(CONFIG / "example_7_1.yaml")
    args = ("--params-file", path, "-r", "y:=position", "-p", "observers:=1")
    with collector(
        tuple("position" if t == "y" else t for t in TOPICS), namespace="/stage1"
    ) as got:
        procs = [
            start("drnn_compensator", *args, namespace="/stage1"),
            start("gnnc_controller", *args, namespace="/stage1"),
            start("actuator_plant", *args, "-p", f"duration:={steps * 1e-3}", namespace="/stage1"),
        ]
        try:
            done = got.wait_for("v", steps, timeout=90)
        finally:
            outputs = stop(*procs)
        assert done, "\n".join(outputs)
        expected = build.build_loop(node_parameters(path)).run(steps=steps)
        np.testing.assert_array_equal(got.samples["position"], expected["y"])
        assert len(got.samples["w"]) == steps


def test_live_gain_change_takes_effect_on_the_next_step():
    steps, path = 3000, CONFIG / "example_7_1.yaml"
    args = ("--params-file", str(path), "-p", "observers:=1")
    with collector(TOPICS) as got:
        procs = [
            start("drnn_compensator", *args),
            start("gnnc_controller", *args),
            start("actuator_plant", *args, "-p", f"duration:={steps * 1e-3}"),
        ]
        try:
            assert got.wait_for("w", 300, timeout=90), "loop did not start"
            client = got.node.create_client(SetParameters, "/gnnc_controller/set_parameters")
            assert client.wait_for_service(timeout_sec=10)
            request = SetParameters.Request(
                parameters=[Parameter("gnnc.k_d", value=150.0).to_parameter_msg()]
            )
            future = client.call_async(request)
            deadline = time.monotonic() + 10
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            assert future.result().results[0].successful
            assert got.wait_for("w", steps, timeout=90)
        finally:
            stop(*procs)
    w = np.array(got.samples["w"])
    params = node_parameters(path)
    unchanged = build.build_loop(params).run(steps=steps)["w"]
    k0 = int(np.argmax(w != unchanged))
    assert 300 <= k0 < steps, "the change never showed"
    # Replay: the same loop with k_d = 150 from step k0 on reproduces every later sample.
    loop = build.build_loop(params)
    first = loop.run(steps=k0)["w"]
    build.set_live(loop.controller, "gnnc.k_d", 150.0)
    rest = loop.run(steps=steps - k0)["w"]
    np.testing.assert_array_equal(w, np.concatenate([first, rest]))
