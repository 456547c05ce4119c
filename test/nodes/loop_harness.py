"""Start loop executables as real processes and collect what they publish over DDS."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64

from hysteresis_control.topics import LOOP_QOS

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"


def start(executable: str, *ros_args: str, namespace: str | None = None) -> subprocess.Popen:
    module = {"composed_loop": "composed"}.get(executable, executable)
    args = [sys.executable, "-m", f"hysteresis_control.nodes.{module}", "--ros-args", *ros_args]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def stop(*procs: subprocess.Popen, timeout: float = 10.0) -> list[str]:
    """SIGINT every process, then collect its output (SIGKILL after ``timeout``)."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    outputs = []
    for p in procs:
        try:
            out, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            out, _ = p.communicate()
        outputs.append(out)
    return outputs


class Collector:
    """Subscribes to Float64 topics and keeps every sample in arrival order, per topic."""

    def __init__(self, names, namespace: str = "") -> None:
        if not rclpy.ok():
            rclpy.init()
        self.node = Node("test_collector", namespace=namespace or None)
        self.samples: dict[str, list[float]] = {n: [] for n in names}
        for name in names:
            self.node.create_subscription(
                Float64, name, lambda m, n=name: self.samples[n].append(m.data), LOOP_QOS.to_rclpy()
            )
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop:
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for(self, name: str, count: int, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if len(self.samples[name]) >= count:
                return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        self._stop = True
        self._thread.join()
        self.executor.shutdown()
        self.node.destroy_node()


@contextmanager
def collector(names, namespace: str = ""):
    c = Collector(names, namespace)
    try:
        yield c
    finally:
        c.close()


def assert_lockstep_matches_simulator(path: Path, topics, steps: int, composed: bool = False,
                                      timeout: float = 90.0):
    """Run the loop of parameter file ``path`` in lock-step for ``steps`` steps — three node
    processes, or the composed one — and assert that every sample of ``topics`` equals the
    in-process simulation's, bit for bit. Returns the simulated trajectory and the processes'
    outputs (the plant's last)."""
    import numpy as np

    from hysteresis_control import build
    from hysteresis_control.params import node_parameters

    expected = build.build_loop(node_parameters(path)).run(steps=steps)
    args = ("--params-file", str(path), "-p", "observers:=1")
    duration = ("-p", f"duration:={steps * 1e-3}")
    with collector(topics) as got:
        procs = ([start("composed_loop", *args, *duration)] if composed else
                 [start("drnn_compensator", *args), start("gnnc_controller", *args),
                  start("actuator_plant", *args, *duration)])
        try:
            done = got.wait_for("compensation_error", steps, timeout=timeout)
        finally:
            outputs = stop(*procs)
        counts = {name: len(got.samples[name]) for name in topics}
        assert done, f"loop did not finish: {counts}\n" + "\n".join(outputs)
        for name in topics:
            values = np.array(got.samples[name])
            assert values.shape == (steps,), name
            np.testing.assert_array_equal(values, expected[name], err_msg=name)
    return expected, outputs
