r"""The loop never runs away silently: the reference's envelope, anti-windup, the safe state.

Three guards around the controller of chapter 6 (any controller with
``step(x_d, y, adapt)``), used alike by the simulator and the ``gnnc_controller`` node:

* **Envelope check, at start.** The Gaussian network approximates only on its region A;
  the modulation (6.19) hands over to the sliding term on the band A \ A_d, and outside A
  the network has no nodes. A reference whose state :math:`\mathbf x_d = [x_d, \dot x_d,
  \dots, x_d^{(n-1)}]` leaves :math:`A_d = \{r(\mathbf x) \le 1\}` (6.21) asks the loop to
  track where it cannot learn. :func:`reference_envelope` measures the peaks of
  :math:`|x_d^{(j)}|` with the backward differences the controller itself takes (section
  6.4 step 1), :func:`region_violations` compares them with the half-widths of A_d, and
  :func:`region_for` sizes the lattice to hold them.
* **Anti-windup.** While the actuator sits at a limit (its guard's
  :attr:`~hysteresis_control.core.hysteresis.HystereticActuator.saturation`), the data
  say nothing about the plant: the adaptive laws (6.32) and step 11 pause (conditional
  integration, Åström & Hägglund), and w may not grow further towards the limit that acts,
  so it stays near what the actuator delivered when the limit was met instead of winding
  up. (Clipping w to the v seen at the limits was tried and dropped: with hysteresis the
  first v at a command limit can lie far inside, even on the other side of zero, after a
  slewed reversal, and a clip there locks the loop away from its own actuator.)
* **Safe state, during the run.** A tracking error :math:`|y - x_d|` beyond a bound
  (default: 5 % of the reference's range, :func:`default_tracking_bound`) latches the safe
  state: adaptation frozen, the compensator told to go to pass-through, the reference held
  at its value of that step, a :class:`SafeState` record kept — the loop ends bounded and
  says why, instead of growing to 10⁶. Holding the reference matters for a reference the
  actuator cannot follow on an open-loop unstable plant (example 7.1 on a chirp to 0.6 Hz):
  still following it, the loop with the exact Duhem inverse left for 10⁶ 7 s after entering
  the safe state; holding, y comes to rest (40 s: max |y| 1.02, the actuator free again).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Envelope", "reference_envelope", "region_violations", "region_for",
           "envelope_window", "default_tracking_bound", "SafeState", "SupervisedController",
           "ENVELOPE_HORIZON",
           "TRACKING_BOUND_SHARE"]

#: Seconds of an acyclic reference that :func:`reference_envelope` looks at when the caller
#: knows no run duration (a node runs until shut down).
ENVELOPE_HORIZON = 600.0
#: The default tracking bound as a share of the reference's range (:func:`default_tracking_bound`).
TRACKING_BOUND_SHARE = 0.05
#: Head-room :func:`region_for` leaves between the reference's peaks and A_d, for the
#: transient error on top of x_d.
REGION_MARGIN = 0.1


@dataclass(frozen=True)
class Envelope:
    """Peaks of a reference over a horizon: ``peaks[j]`` = max |∇ʲx_d / t_sʲ|, j = 0..n.

    ``low`` and ``high`` are min and max of x_d itself.
    """

    peaks: tuple[float, ...]
    low: float
    high: float

    @property
    def span(self) -> float:
        """max x_d − min x_d, the reference's range."""
        return self.high - self.low


def reference_envelope(reference, order: int, ts: float, start: float, stop: float) -> Envelope:
    """Peaks of x_d and of its backward differences up to order n over [start, stop].

    Parameters
    ----------
    reference : Reference
        ``value(t)`` vectorised over arrays.
    order : int
        n, the plant order: x_d^(n) is the feedforward of a_r (6.11), the lower orders are
        the state the lattice sees.
    ts : float
        Sample time, the controller's: ∇ʲx_d(k)/t_sʲ is what step 1 of section 6.4 computes.
    start, stop : float
        The window in s, from :func:`envelope_window`.
    """
    k0 = int(math.floor(start / ts))
    t = (k0 - order + np.arange(int(math.ceil(stop / ts)) - k0 + order + 1)) * ts
    x = np.asarray(reference.value(t), dtype=float)
    peaks, d = [], x
    for j in range(order + 1):
        peaks.append(float(np.max(np.abs(d[order - j:]))) if d.size > order - j else 0.0)
        d = np.diff(d) / ts
    return Envelope(tuple(peaks), float(np.min(x)), float(np.max(x)))


def envelope_window(reference, lead_in: float = 0.0,
                    run_duration: float = 0.0) -> tuple[float, float]:
    """Where :func:`reference_envelope` looks: after ``lead_in`` (a fade-in: the start-up
    transient of the excluded first period, whose quintic blend asks for up to 2.4× the
    sine's x_d''), one period of a cyclic reference, else to the end of the run
    (``run_duration``, or :data:`ENVELOPE_HORIZON`)."""
    period = getattr(reference, "period", None)
    if period:
        return lead_in, lead_in + period
    return lead_in, max(lead_in, run_duration if run_duration > 0.0 else ENVELOPE_HORIZON)


def region_violations(envelope: Envelope,
                      half_widths: Sequence[float]) -> list[tuple[int, float, float]]:
    """The state components whose peak leaves A_d: (j, max |x_d^(j)|, A_d's half-width)."""
    return [(j, envelope.peaks[j], limit) for j, limit in enumerate(half_widths)
            if envelope.peaks[j] > limit]


def region_for(envelope: Envelope, region_nodes: Sequence[int], delta: float,
               psi: float) -> tuple[int, ...]:
    r"""Half-widths m_j (mesh steps) whose A_d holds the reference, with :data:`REGION_MARGIN`
    on the axes it left.

    A_d's half-width on axis j is :math:`m_j\Delta/(1+\Psi)` (see
    :class:`~hysteresis_control.core.gnnc.GaussianNetworkController`), so an axis the
    reference leaves needs
    :math:`m_j = \lceil (1+\Psi)(1+\text{margin})\max|x_d^{(j)}|/\Delta\rceil`;
    the others keep their m_j.
    """
    sized = list(int(m) for m in region_nodes)
    limits = [m * delta / (1.0 + psi) for m in sized]
    for j, peak, _ in region_violations(envelope, limits):
        sized[j] = math.ceil((1.0 + psi) * (1.0 + REGION_MARGIN) * peak / delta)
    return tuple(sized)


def default_tracking_bound(envelope: Envelope) -> float:
    """:data:`TRACKING_BOUND_SHARE` of the reference's range (of its largest |x_d| if it has
    no range; 0.1 for x_d ≡ 0).

    Early enough to matter, late enough not to trip: the shipped examples' largest error,
    start-up included, is 0.2 % of the range (0.01–0.2 %; 0.1 % with amplitude 1.4 or
    ω = 1.5 on example 7.1). Example 7.1's plant is open-loop unstable (a pole at +2.6 rad/s)
    and its ±10 command holds it only while |y| ≲ 1.5: after a compensator that turns
    against the loop (u = −w), a bound of 5 % (0.1) brings the loop back to 0.002, one of
    10 % (0.2) is already too late (test_safety).
    """
    scale = envelope.span or envelope.peaks[0] or 2.0
    return TRACKING_BOUND_SHARE * scale


@dataclass(frozen=True)
class SafeState:
    """Why and when the loop entered its safe state."""

    step: int
    """k of the step whose error was beyond the bound."""
    time: float
    """k·t_s in s."""
    error: float
    """y(k) − x_d(k)."""
    bound: float
    """The tracking bound it exceeded."""
    held_reference: float
    """x_d(k), which the controller follows from then on."""

    def __str__(self) -> str:
        return (f"safe state at step {self.step} (t = {self.time:.6g} s): |y - x_d| = "
                f"{abs(self.error):.3g} > tracking bound {self.bound:.3g}; adaptation frozen, "
                f"compensator in pass-through, reference held at {self.held_reference:.6g}")


class SupervisedController:
    """Controller interface around ``inner``, with anti-windup and the safe state.

    One step k, given the actuator's saturation report of step k − 1::

        adapt = not saturated and not safe
        x_d = x_d of the step the safe state was entered on, if safe
        w = inner.step(x_d, y, adapt)
        w = min(w, w(k−1)) if saturated at the upper limit, max(…) at the lower one

    Parameters
    ----------
    inner : object
        ``step(x_d, y, adapt) -> w``: the GNNC or the PID baseline.
    tracking_bound : float
        |y − x_d| beyond this latches the safe state (> 0; inf: never).
    ts : float
        Sample time in s (for the time in :class:`SafeState`).
    on_safe_state : callable, optional
        Called once with the :class:`SafeState` when it is entered (the simulator switches
        the compensator to pass-through, the node publishes it).
    """

    def __init__(self, inner, tracking_bound: float = math.inf, ts: float = 1e-3,
                 on_safe_state: Callable[[SafeState], None] | None = None) -> None:
        if not tracking_bound > 0.0:
            raise ValueError(f"tracking_bound = {tracking_bound!r} is outside (0, inf]")
        self.inner, self.tracking_bound, self.ts = inner, float(tracking_bound), float(ts)
        self._inner_step = inner.step  # bound once: the hot path
        self.on_safe_state = on_safe_state
        self.reset()

    def reset(self) -> None:
        """The inner controller's reset, no safe state, no saturation seen."""
        if hasattr(self.inner, "reset"):
            self.inner.reset()
        self.safe_state: SafeState | None = None
        self.k = 0
        self.saturated_steps = 0
        self.w = 0.0

    @property
    def saturated_share(self) -> float:
        """Share of the steps so far taken with the actuator at a limit (0 before the first)."""
        return self.saturated_steps / self.k if self.k else 0.0

    def step(self, x_d: float, y: float, saturation: float = 0.0, adapt: bool = True) -> float:
        """w(k) from x_d(k), y(k) and the actuator's ``saturation`` report of step k − 1
        (signed: + the upper limit acted); ``adapt=False`` pauses adaptation for other
        reasons too (a stale real-time tick)."""
        error = y - x_d
        if self.safe_state is None:
            if abs(error) > self.tracking_bound:
                self.safe_state = SafeState(self.k, self.k * self.ts, error, self.tracking_bound,
                                            x_d)
                hold = getattr(self.inner, "hold_reference", None)   # the PID differences y only
                if hold is not None:
                    hold(x_d)
                if self.on_safe_state is not None:
                    self.on_safe_state(self.safe_state)
        else:
            x_d = self.safe_state.held_reference
        w = self._inner_step(x_d, y, adapt and not saturation and self.safe_state is None)
        if saturation:
            self.saturated_steps += 1
            # Not further towards the limit that acts: w stays at what was last asked for.
            w = min(w, self.w) if saturation > 0.0 else max(w, self.w)
        self.k += 1
        self.w = w
        return w

    def diagnostics(self) -> dict:
        """The inner controller's, plus the saturated share and the safe state (or None)."""
        return {**self.inner.diagnostics(), "saturated_share": self.saturated_share,
                "safe_state": None if self.safe_state is None else str(self.safe_state)}

    def state_dict(self) -> dict:
        return self.inner.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.inner.load_state_dict(state)
