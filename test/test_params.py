"""The parameter table: YAML files are read as rcl reads them, and bad values are named."""

import math

import pytest

from hysteresis_control.nodes.parameter_tables import markdown_table
from hysteresis_control.params import (
    NODE_PARAMETERS,
    ParameterError,
    load_parameter_file,
    node_parameters,
    spec_for,
    validate,
)


def write(tmp_path, text):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    return path


def test_every_shipped_config_validates():
    from pathlib import Path
    configs = sorted((Path(__file__).parents[1] / "config").glob("*.yaml"))
    assert len(configs) >= 5
    for path in configs:
        node_parameters(path)


def test_nested_keys_flatten_and_node_section_overrides_wildcard(tmp_path):
    path = write(tmp_path, """
/**:
  ros__parameters:
    ts: 0.002
/ns/gnnc_controller:
  ros__parameters:
    ts: 0.0005
    gnnc:
      k_d: 120.0
""")
    raw = load_parameter_file(path)
    assert raw["actuator_plant"]["ts"] == 0.002
    assert raw["gnnc_controller"] == {"ts": 0.0005, "gnnc.k_d": 120.0}


@pytest.mark.parametrize(
    "text, words",
    [
        (
            "gnnc_controller:\n  ros__parameters:\n    gnnc.k_d: -1.0\n",
            ["gnnc.k_d", "-1.0", "out of range", "[1e-09"],
        ),
        (
            "gnnc_controller:\n  ros__parameters:\n    gnnc.k_dd: 1.0\n",
            ["gnnc_controller", "unknown", "gnnc.k_dd"],
        ),
        (
            "actuator_plant:\n  ros__parameters:\n    actuator.model: spring\n",
            ["actuator.model", "spring", "duhem"],
        ),
        ("actuator_plant:\n  ros__parameters:\n    plant.delay: 1.5\n", ["plant.delay", "integer"]),
        ("/**:\n  ros__parameters:\n    nonsense: 1\n", ["nonsense"]),
        ("gnnc_controller:\n  k_d: 1\n", ["ros__parameters"]),
    ],
)
def test_bad_files_are_refused_with_the_parameter_the_value_and_the_range(tmp_path, text, words):
    with pytest.raises(ParameterError) as err:
        node_parameters(write(tmp_path, text))
    for word in words:
        assert word in str(err.value)


def test_integer_is_accepted_for_a_float_but_not_a_boolean():
    assert validate("gnnc_controller", {"gnnc.k_d": 100})["gnnc.k_d"] == 100.0
    with pytest.raises(ParameterError):
        validate("gnnc_controller", {"gnnc.k_d": True})
    with pytest.raises(ParameterError):
        validate("gnnc_controller", {"gnnc.k_d": math.nan})


def test_markdown_table_lists_every_parameter_once():
    table = markdown_table()
    for node, specs in NODE_PARAMETERS.items():
        assert f"#### `{node}`" in table
        for s in specs:
            assert f"| `{s.name}` |" in table
    assert (
        spec_for("gnnc_controller", "gnnc.k_d").live
        and not spec_for("gnnc_controller", "gnnc.order").live
    )


def test_params_check_exits_2_naming_the_bad_value_and_0_for_a_good_file(tmp_path, capsys):
    from pathlib import Path

    from hysteresis_control.cli import main

    bad = write(tmp_path, "gnnc_controller:\n  ros__parameters:\n    ts: -1.0\n")
    assert main(["params", "--check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "'ts' = -1.0" in err and "out of range" in err
    good = Path(__file__).parents[1] / "config" / "example_7_1.yaml"
    assert main(["params", "--check", str(good)]) == 0
    assert "OK" in capsys.readouterr().out
