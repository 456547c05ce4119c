"""Test signals for the baselines (exact inverses, gain matching): smooth, with corners, with minor
loops, and jumping; and the slope fit of a recorded (u, v)."""

import numpy as np

from hysteresis_control.core.gain_matched import SlopeFit

N = 6000
_K = np.arange(1, N + 1)


def _triangle(amplitude, period):
    phase = (_K % period) / period
    return amplitude * (4.0 * np.abs(phase - 0.5) - 1.0)


def signals(amplitude=1.0):
    """{name: array} of N samples each, scaled by ``amplitude``; seeded, so repeatable."""
    rng = np.random.default_rng(12)
    return {
        "sine": amplitude * np.sin(_K * 3e-3),
        "offset_sine": amplitude * (0.5 + np.sin(_K * 5e-3)),
        "triangle": _triangle(amplitude, 1500),
        "minor_loops": amplitude * np.sin(_K * 2e-3) * (0.6 + 0.4 * np.sin(_K * 2e-2)),
        "random_walk": amplitude * np.cumsum(rng.normal(0.0, 0.02, N)),
        "random": amplitude * rng.uniform(-1.0, 1.0, N),
    }


def fitted(u, v):
    """:class:`SlopeFit` of the pairs (u_k, v_k), weighted by |u_k − u_{k−1}| from u_0 = 0."""
    fit, u_prev = SlopeFit(), 0.0
    for x, y in zip(np.asarray(u).tolist(), np.asarray(v).tolist()):
        fit.add(x, y, abs(x - u_prev))
        u_prev = x
    return fit
