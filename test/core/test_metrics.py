"""Metrics: windows, max/RMS against closed forms."""

import math

import numpy as np
import pytest

from hysteresis_control.core.metrics import max_abs, percent_of_range, rms, tracking_summary, window


def test_rms_of_a_sine_over_whole_periods_is_amplitude_over_root_two():
    t = np.arange(0.0, 4 * math.pi, 1e-3)
    assert rms(0.3 * np.sin(t)) == pytest.approx(0.3 / math.sqrt(2.0), rel=1e-3)


def test_window_is_half_open_and_checks_shapes():
    t = np.arange(10.0)
    np.testing.assert_array_equal(window(t, t, 2.0, 5.0), [2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match="shape"):
        window(t, t[:3])


def test_empty_window_gives_nan_and_percent_of_range():
    assert math.isnan(max_abs(np.array([])))
    assert math.isnan(rms(np.array([])))
    assert percent_of_range(0.01, np.array([-1.0, 1.0])) == pytest.approx(0.5)


def test_tracking_summary_ignores_the_transient():
    t = np.arange(0.0, 10.0, 0.01)
    err = np.where(t < 2.0, 1.0, 1e-3 * np.sin(t))
    traj = {"t": t, "reference": np.sin(t), "tracking_error": err,
            "compensation_error": np.where(t > 9.0, 0.02, 0.5)}
    summary = tracking_summary(traj, settle_time=2.0, residual_window=0.9)
    assert summary["tracking_max"] == pytest.approx(1e-3, rel=1e-3)
    assert summary["tracking_max_percent"] == pytest.approx(0.05, rel=1e-3)
    assert summary["compensation_max"] == 0.02
