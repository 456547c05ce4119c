"""Test signals for the baselines (exact inverses, gain matching): smooth, with corners, with minor
loops, and jumping."""

import numpy as np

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
