"""identify: from a bag's u and v to a Duhem fit, the Table 4.1 metric and a warm start."""

import numpy as np

from hysteresis_control.core.checkpoint import load_checkpoint, save_checkpoint
from hysteresis_control.core.drnn_compensator import DRNNCompensator
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.tools.identify import identify


def test_identify_recovers_the_duhem_parameters_and_a_usable_inverse(tmp_path):
    t = np.arange(0, 4 * np.pi, 1e-3)
    u = 2.0 * np.sin(t)
    v = DuhemHysteresis(1.2, 2.5, 0.4).run(u)
    report, state = identify(u, v, None, 1e-3, period=2 * np.pi)
    fit = report["duhem_fit"]
    assert (
        abs(fit["alpha"] - 1.2) < 1e-6
        and abs(fit["c"] - 2.5) < 1e-6
        and abs(fit["b1"] - 0.4) < 1e-6
    )
    assert report["identifier_max_error_percent"] < 0.5
    # The saved weights warm-start a compensator: it starts where the training ended.
    path = save_checkpoint(tmp_path / "drnn.json", "drnn", state)
    comp = DRNNCompensator()
    comp.load_state_dict(load_checkpoint(path, "drnn"))
    np.testing.assert_array_equal(comp.state_dict()["W_o"], state["W_o"])
    assert np.any(state["W_o"] != DRNNCompensator().state_dict()["W_o"]), "nothing was learned"
