"""Baseline controller: a discrete PID with back-calculation anti-windup.

The no-compensator baseline is :class:`~hysteresis_control.core.inverse.PassThrough`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PIDController"]


class PIDController:
    r"""Discrete PID on e = x_d − y with output limits and back-calculation anti-windup.

    .. math::

        w_\mathrm{raw}(k) &= k_p e(k) + I(k) - k_d \dot y_f(k),\qquad
        w(k) = \mathrm{clamp}(w_\mathrm{raw}(k), w_\min, w_\max) \\
        I(k+1) &= I(k) + t_s\bigl(k_i e(k) + (w(k) - w_\mathrm{raw}(k))/T_t\bigr)

    The derivative acts on the measurement (no kick on reference steps), through a
    first-order filter :math:`\dot y_f \mathrel{+}= (t_s/(T_f+t_s))(\nabla y/t_s - \dot y_f)`.
    Back-calculation (Åström–Hägglund): while the output saturates, the integrator
    is pulled back towards the value that just keeps w at the limit, with time
    constant T_t, instead of winding up. Forward-Euler integration.

    Parameters
    ----------
    k_p, k_i, k_d : float
        Gains (>= 0) in output units per unit error, per unit error·s, per unit error/s.
    output_min, output_max : float
        Output limits, output_min < output_max (±inf: unlimited).
    tracking_time : float
        T_t of the back-calculation in s, > 0.
    derivative_filter : float
        T_f of the derivative filter in s, >= 0 (0: raw backward difference).
    ts : float
        Sample time in s, > 0.
    """

    def __init__(self, k_p: float = 1.0, k_i: float = 0.0, k_d: float = 0.0,
                 output_min: float = -math.inf, output_max: float = math.inf,
                 tracking_time: float = 0.05, derivative_filter: float = 0.0,
                 ts: float = 1e-3) -> None:
        for name, value in (("k_p", k_p), ("k_i", k_i), ("k_d", k_d),
                            ("derivative_filter", derivative_filter)):
            if not value >= 0.0 or not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is outside [0, inf)")
        for name, value in (("tracking_time", tracking_time), ("ts", ts)):
            if not value > 0.0 or not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is outside (0, inf)")
        if not output_min < output_max:
            raise ValueError(f"output_min = {output_min!r} must be < output_max = {output_max!r}")
        self.k_p, self.k_i, self.k_d = float(k_p), float(k_i), float(k_d)
        self.output_min, self.output_max = float(output_min), float(output_max)
        self.tracking_time, self.ts = float(tracking_time), float(ts)
        self.derivative_filter = float(derivative_filter)
        self._alpha = self.ts / (self.derivative_filter + self.ts)
        self.reset()

    def reset(self) -> None:
        """I = 0, no previous measurement, w = 0."""
        self.integral = 0.0
        self.y_prev: float | None = None
        self.dy = 0.0
        self.w = self.w_raw = self.e = 0.0

    def step(self, x_d: float, y: float, adapt: bool = True) -> float:
        """Return w(k) from x_d(k), y(k); non-finite input holds the last w.

        Without ``adapt`` the integrator holds (conditional integration, for the steps
        at an actuator limit, in the loop's safe state or on a stale tick)."""
        if not (math.isfinite(x_d) and math.isfinite(y)):
            return self.w
        e = x_d - y
        if self.y_prev is not None:
            self.dy += self._alpha * ((y - self.y_prev) / self.ts - self.dy)
        self.y_prev = y
        w_raw = self.k_p * e + self.integral - self.k_d * self.dy
        w = min(self.output_max, max(self.output_min, w_raw))
        if adapt:
            self.integral += self.ts * (self.k_i * e + (w - w_raw) / self.tracking_time)
        self.w, self.w_raw, self.e = w, w_raw, e
        return w

    def diagnostics(self) -> dict[str, float]:
        """e, the integrator I, the filtered ẏ, w before and after the limits."""
        return {"e": self.e, "integral": self.integral, "dy": self.dy,
                "w_raw": self.w_raw, "w": self.w}

    def state_dict(self) -> dict[str, np.ndarray]:
        """The integrator state I (shape ())."""
        return {"integral": np.array(self.integral)}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore I; a missing key, wrong shape or non-finite value raises ValueError."""
        if "integral" not in state:
            raise ValueError("state dict lacks 'integral'")
        value = np.asarray(state["integral"], dtype=float)
        if value.shape != () or not np.isfinite(value):
            raise ValueError(f"integral must be a finite scalar array, got shape {value.shape}")
        self.integral = float(value)
