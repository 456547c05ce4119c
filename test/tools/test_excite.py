"""excite: the Table 4.1 command u(k) = A sin(k·ts) as a bag, and clear errors for bad lengths."""

import numpy as np
import pytest

from hysteresis_control.bag.loop_metrics import signal
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.cli import main as cli
from hysteresis_control.tools.excite import excitation


def test_sine_is_table_4_1s_command():
    u = excitation("sine", amplitude=3.0, ts=1e-3, periods=2)
    assert len(u) == round(2 * 2 * np.pi / 1e-3)
    k = np.arange(1, len(u) + 1)
    np.testing.assert_allclose(u, 3.0 * np.sin(k * 1e-3), rtol=0, atol=1e-15)


def test_acyclic_needs_a_duration():
    with pytest.raises(ValueError, match="not periodic"):
        excitation("band_limited_random", amplitude=1.0, ts=1e-3)
    assert len(excitation("chirp", amplitude=1.0, ts=1e-3, duration=2.0)) == 2000
    with pytest.raises(ValueError, match="no samples"):
        excitation("sine", amplitude=1.0, ts=1e-3, duration=1e-4)


def test_cli_writes_a_bag_and_never_overwrites(tmp_path, capsys):
    out = tmp_path / "excitation"
    assert cli(["excite", str(out), "--amplitude", "2", "--periods", "1"]) == 0
    bag = read_bag(out)
    np.testing.assert_array_equal(signal(bag, "u"), excitation("sine", 2.0, 1e-3, periods=1))
    assert bag.run_info["experiment"] == "excitation"
    assert cli(["excite", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
