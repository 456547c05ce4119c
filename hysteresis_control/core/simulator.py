"""In-process closed loop of Fig. 6.7, stepped exactly as the ROS nodes step it.

One loop step k (section 6.4)::

    w = controller.step(x_d(k), y(k), sat)  # w(k); the controller adapts ĉ, ĥ unless sat
    u = compensator.step(w)                 # u(k)
    v = actuator.step(u)                    # v(k) = H(u(k))
    sat = actuator.saturation               # which limit acted at step k (0: none)
    y_next = plant.step(v)                  # y(k+1)
    compensator.learn(v)                    # e(k) = w(k) − v(k); at a limit:
                                            # learn(v, u_applied, adapt=False)

The controller is wrapped in a :class:`~hysteresis_control.core.safety.SupervisedController`
(anti-windup, the safe state on a tracking error beyond ``tracking_bound``); entering the
safe state switches the compensator to pass-through (``enter_safe_state()``, if it has one:
pass-through and the exact inverses learn nothing) and the run goes on to its end, with
the record in :attr:`Trajectory.safe_state`.

The recorded signals are keyed by the topic names the nodes publish, so a bag of a
lock-step ROS run and a :class:`Trajectory` compare key by key.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np

from hysteresis_control.core.safety import SafeState, SupervisedController

__all__ = ["ClosedLoop", "Trajectory", "DivergenceError", "TOPICS"]

#: Recorded signals, by the topic names of the node graph ("t" is k·ts).
TOPICS = ("t", "reference", "y", "w", "u", "v", "tracking_error", "compensation_error",
          "sliding_surface", "modulation", "saturation", "safe_state")

#: Minimum wall-clock seconds between two progress callbacks (at most ~10 per second).
_PROGRESS_PERIOD = 0.1
#: The wall clock is read every this many steps only, to keep it off the hot path.
_PROGRESS_STRIDE = 1024


class Trajectory(Mapping):
    """Float64 arrays of one run keyed by topic name (:data:`TOPICS`); ``traj["y"][k]`` = y(k).

    ``tracking_error`` is y − x_d and ``compensation_error`` is w − v; ``sliding_surface``
    and ``modulation`` are the controller's s and m (NaN for controllers without them);
    ``saturation`` is the actuator's report of step k (0: no limit acted, see
    :attr:`~hysteresis_control.core.hysteresis.HystereticActuator.saturation`) and
    ``safe_state`` is 1 from the step the loop entered its safe state on, else 0.
    :attr:`safe_state` is that entry's :class:`~hysteresis_control.core.safety.SafeState`
    (None: never entered).
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], ts: float,
                 safe_state: SafeState | None = None) -> None:
        self._arrays = dict(arrays)
        self.ts = float(ts)
        self.safe_state = safe_state

    def __getitem__(self, key: str) -> np.ndarray:
        return self._arrays[key]

    def __iter__(self):
        return iter(self._arrays)

    def __len__(self) -> int:
        return len(self._arrays)

    @property
    def steps(self) -> int:
        """Number of recorded steps."""
        return len(self._arrays["t"])

    @property
    def saturated_share(self) -> float:
        """Share of the steps with the actuator at a limit (0 for an empty run)."""
        return float(np.mean(self._arrays["saturation"] != 0.0)) if self.steps else 0.0


class DivergenceError(RuntimeError):
    """The loop left its bound; ``step`` is the k at which y(k+1) did, ``trajectory`` the steps
    before."""

    def __init__(self, step: int, value: float, bound: float, trajectory: Trajectory) -> None:
        super().__init__(f"closed loop diverged at step {step} (t = {step * trajectory.ts:.6g} s): "
                         f"y(k+1) = {value!r} is non-finite or beyond the bound {bound:g}")
        self.step, self.value, self.bound, self.trajectory = step, value, bound, trajectory


class ClosedLoop:
    """Controller → compensator → actuator → plant, stepped in the order of section 6.4.

    Parameters
    ----------
    controller : object
        ``step(x_d, y, adapt) -> w``; if it has attributes ``s`` and ``m`` (the GNNC) they
        are recorded as ``sliding_surface`` and ``modulation``.
    compensator : object
        ``step(w) -> u`` and ``learn(v, u=None, adapt=True)``.
    actuator : object
        ``step(u) -> v``, e.g. :class:`~hysteresis_control.core.hysteresis.DuhemHysteresis`;
        with ``saturation`` and ``u_applied`` (a guarded actuator) the loop's anti-windup
        acts on its limits.
    plant : object
        ``step(v(k)) -> y(k+1)`` and ``output`` (the current y), e.g.
        :class:`~hysteresis_control.core.plant.DiscreteTransferFunction`.
    reference : object
        ``value(t)`` vectorised over arrays (:mod:`hysteresis_control.core.references`).
    ts : float
        Sample time in s, > 0.
    divergence_bound : float
        |y| above this (or a non-finite y) stops the run with :class:`DivergenceError`, > 0.
    tracking_bound : float
        |y − x_d| above this puts the loop in its safe state, > 0 (inf: never; the
        parameter files' default is 5 % of the reference's range, see
        :func:`~hysteresis_control.build.build_loop`).

    The loop keeps its step counter between :meth:`run` calls (a second call continues
    the first); :meth:`reset` resets every component that has ``reset()`` and k to 0.
    """

    def __init__(self, controller, compensator, actuator, plant, reference, ts: float = 1e-3,
                 divergence_bound: float = 1e6, tracking_bound: float = math.inf) -> None:
        if not (isinstance(ts, (int, float)) and ts > 0.0 and math.isfinite(ts)):
            raise ValueError(f"ts = {ts!r} is outside (0, inf)")
        if not divergence_bound > 0.0:
            raise ValueError(f"divergence_bound = {divergence_bound!r} is outside (0, inf]")
        self.controller, self.compensator = controller, compensator
        self.actuator, self.plant, self.reference = actuator, plant, reference
        self.ts, self.divergence_bound = float(ts), float(divergence_bound)
        self.supervisor = SupervisedController(controller, tracking_bound, self.ts,
                                               on_safe_state=self._enter_safe_state)
        self._records_surface = hasattr(controller, "s") and hasattr(controller, "m")
        self._guarded = hasattr(actuator, "saturation") and hasattr(actuator, "u_applied")
        self.k = 0
        self.saturation = 0.0

    def reset(self) -> None:
        """Reset all components (those with ``reset()``), the safe state and the step counter."""
        for part in (self.supervisor, self.compensator, self.actuator, self.plant):
            if hasattr(part, "reset"):
                part.reset()
        self.k = 0
        self.saturation = 0.0

    def _enter_safe_state(self, record: SafeState) -> None:
        enter = getattr(self.compensator, "enter_safe_state", None)
        if enter is not None:
            enter()

    def run(self, steps: int | None = None, duration: float | None = None,
            progress: Callable[[int, int], None] | None = None) -> Trajectory:
        """Advance ``steps`` steps (or ``round(duration/ts)``) and return what was recorded.

        ``progress(done, total)`` is called at most ~10 times per second and once at the end.
        Raises :class:`DivergenceError` (with the partial trajectory) if |y| leaves the
        divergence bound; a tracking error beyond the tracking bound is no error: the loop
        goes on in its safe state (:attr:`Trajectory.safe_state`).
        """
        if (steps is None) == (duration is None):
            raise ValueError("give exactly one of steps or duration")
        if steps is None:
            if not duration >= 0.0:
                raise ValueError(f"duration = {duration!r} is outside [0, inf)")
            steps = int(round(duration / self.ts))
        if int(steps) != steps or steps < 0:
            raise ValueError(f"steps = {steps!r} must be an integer >= 0")
        steps = int(steps)
        k0 = self.k
        t = (k0 + np.arange(steps)) * self.ts
        x_d = np.asarray(self.reference.value(t), dtype=float)
        # Python lists while stepping (a list store costs a fraction of a numpy element store);
        # arrays once at the end.
        nan = [math.nan] * steps
        y_rec, w_rec, u_rec, v_rec, s_rec, m_rec = (list(nan) for _ in range(6))
        sat_rec = [0.0] * steps
        controller_step, controller = self.supervisor.step, self.controller
        compensator_step, learn = self.compensator.step, self.compensator.learn
        actuator, actuator_step, plant_step = self.actuator, self.actuator.step, self.plant.step
        surface, guarded, bound = self._records_surface, self._guarded, self.divergence_bound
        saturation = self.saturation
        y = float(self.plant.output)
        xd_list = x_d.tolist()  # python floats: no numpy scalar boxing inside the loop
        last_report = time.perf_counter()
        k = 0
        try:
            for k in range(steps):
                y_rec[k] = y
                w = controller_step(xd_list[k], y, saturation)
                u = compensator_step(w)
                v = actuator_step(u)
                if guarded:
                    saturation = actuator.saturation
                y_next = plant_step(v)
                if saturation:
                    # Anti-windup: v says nothing about the inverse, and the compensator's
                    # state follows the command the actuator applied, not the one it asked for.
                    learn(v, actuator.u_applied, adapt=False)
                else:
                    learn(v)
                w_rec[k], u_rec[k], v_rec[k], sat_rec[k] = w, u, v, saturation
                if surface:
                    s_rec[k], m_rec[k] = controller.s, controller.m
                if not abs(y_next) <= bound:
                    raise _Diverged(y_next)
                y = y_next
                if progress is not None and k % _PROGRESS_STRIDE == 0:
                    now = time.perf_counter()
                    if now - last_report >= _PROGRESS_PERIOD:
                        progress(k, steps)
                        last_report = now
        except _Diverged as stop:
            self.k = k0 + k + 1
            self.saturation = saturation
            n = k + 1
            recorded = (y_rec, w_rec, u_rec, v_rec, s_rec, m_rec, sat_rec)
            partial = self._trajectory(t[:n], x_d[:n], *(r[:n] for r in recorded))
            raise DivergenceError(k0 + k, stop.value, bound, partial) from None
        self.k = k0 + steps
        self.saturation = saturation
        if progress is not None:
            progress(steps, steps)
        return self._trajectory(t, x_d, y_rec, w_rec, u_rec, v_rec, s_rec, m_rec, sat_rec)

    def _trajectory(self, t, x_d, *recorded) -> Trajectory:
        y, w, u, v, s, m, saturation = (np.array(r, dtype=float) for r in recorded)
        record = self.supervisor.safe_state
        k = np.rint(t / self.ts)
        safe = np.zeros(len(t)) if record is None else (k >= record.step).astype(float)
        return Trajectory({"t": t, "reference": x_d, "y": y, "w": w, "u": u, "v": v,
                           "tracking_error": y - x_d, "compensation_error": w - v,
                           "sliding_surface": s, "modulation": m, "saturation": saturation,
                           "safe_state": safe}, self.ts, record)


class _Diverged(Exception):
    """Internal: carries the offending y(k+1) out of the hot loop."""

    def __init__(self, value: float) -> None:
        self.value = value
