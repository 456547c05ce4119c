"""Issue 5.1, bad parameters: at start-up the node exits with status 2 and one message naming
node, parameter, value and allowed range; at run time the change is refused and nothing is
half-applied.

``set_parameters_atomically`` is all or nothing. rclpy's ``set_parameters`` sets the
parameters one at a time by design (each has its own result), so a list mixing a good and
a bad value applies the good one: the last test pins that documented behaviour down.
"""

import subprocess
import sys

import pytest
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from fault_harness import Probe, wait_until
from loop_harness import start, stop

NODE = "actuator_plant"

STARTUP_FAULTS = {
    "wrong_type": ("ts: fast", "parameter 'ts' = 'fast' is not a number; allowed: [1e-05, 0.1]"),
    "unknown_key": ("actuator.comand_max: 5.0", "unknown parameter(s) 'actuator.comand_max'"),
    "missing_value": (
        "safe_command:",
        "parameter 'safe_command' = None is not a number; allowed: [-1e+06, 1e+06]",
    ),
    "out_of_range": (
        "command_timeout: 1000.0",
        "parameter 'command_timeout' = 1000.0 is out of range; allowed: [0.001, 60]",
    ),
}


def test_bad_parameters_at_startup_exit_2_naming_node_parameter_value_range(tmp_path):
    runs = {}
    for case, (line, _) in STARTUP_FAULTS.items():
        path = tmp_path / f"{case}.yaml"
        path.write_text(f"{NODE}:\n  ros__parameters:\n    {line}\n")
        runs[case] = _run(["--params-file", str(path)])
    runs["out_of_range_command_line"] = _run(["-p", "command_timeout:=1000.0"])
    results = {case: (p.wait(timeout=60), p.stdout.read()) for case, p in runs.items()}
    for p in runs.values():
        p.stdout.close()
    for case, (_, message) in STARTUP_FAULTS.items():
        status, output = results[case]
        assert status == 2 and f"error: {NODE}: {message}" in output, (case, status, output)
    # -p values are declared through rclpy, whose range check words it differently.
    status, output = results["out_of_range_command_line"]
    assert (
        status == 2
        and output.startswith(f"error: {NODE}: ")
        and all(s in output for s in ("command_timeout", "1000.0", "[0.001, 60]"))
    ), output
    assert not any("Traceback" in out for _, out in results.values()), results


def _run(ros_args):
    return subprocess.Popen(
        [sys.executable, "-m", f"hysteresis_control.nodes.{NODE}", "--ros-args", *ros_args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


@pytest.fixture(scope="module")
def live_plant():
    """A running actuator_plant (waiting for peers: its parameter services are up) and a client."""
    probe = Probe([])
    plant = start(NODE, "-r", "__ns:=/params")
    try:
        client = AsyncParameterClient(probe.node, f"/params/{NODE}")
        assert client.wait_for_services(timeout_sec=30.0)
        yield client
    finally:
        (output,) = stop(plant)
        probe.close()
        assert "Traceback" not in output, output


def _call(future, timeout=10.0):
    assert wait_until(future.done, timeout), "parameter service did not answer"
    return future.result()


def _values(client, *names):
    return [parameter_value_to_python(v) for v in _call(client.get_parameters(list(names))).values]


def _atomic(client, **values):
    return _call(
        client.set_parameters_atomically(
            [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]
        )
    ).result


def test_live_changes_are_all_or_nothing(live_plant):
    client = live_plant
    before = _values(
        client, "safe_command", "command_timeout", "actuator.command_min", "actuator.command_max"
    )
    assert before == [0.0, 0.1, -10.0, 10.0]

    refused = {
        "out of range": _atomic(client, safe_command=1.5, command_timeout=1000.0),
        "wrong type": _atomic(client, safe_command="high"),
        "min above max": _atomic(client, actuator__command_min=5.0, actuator__command_max=4.0),
        "read-only": _atomic(client, ts=0.002),
    }
    assert not any(r.successful for r in refused.values()), refused
    reason = refused["out of range"].reason
    assert all(s in reason for s in (NODE, "command_timeout", "1000.0", "[0.001, 60]")), reason
    assert (
        "safe_command" in refused["wrong type"].reason and "'high'" in refused["wrong type"].reason
    )
    assert (
        "command_min = 5.0 must not exceed actuator.command_max = 4.0"
        in refused["min above max"].reason
    )
    assert "read-only" in refused["read-only"].reason
    # Nothing of a refused set was applied, not even its valid part.
    assert _values(
        client,
        "safe_command",
        "command_timeout",
        "actuator.command_min",
        "actuator.command_max",
        "ts",
    ) == before + [0.001]

    assert _atomic(client, safe_command=1.5, command_timeout=0.2).successful
    assert _values(client, "safe_command", "command_timeout") == [1.5, 0.2]


def test_non_atomic_set_parameters_applies_each_parameter_on_its_own(live_plant):
    client = live_plant
    (timeout_before,) = _values(client, "command_timeout")
    results = _call(
        client.set_parameters(
            [Parameter("safe_command", value=2.5), Parameter("command_timeout", value=1000.0)]
        )
    ).results
    assert [r.successful for r in results] == [True, False]
    assert _values(client, "safe_command", "command_timeout") == [2.5, timeout_before]
