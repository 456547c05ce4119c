"""Reproduce chapter 7 (examples 7.1–7.4, Figs 7.1–7.4) with the in-process simulator.

Each example runs the GNNC with the thesis's gains ("thesis") and with our tuned
settings ("tuned"), behind each compensator (DRNN, exact Duhem inverse, none), plus a
PID baseline and an acyclic reference. The result is a JSON-able dict with the
thesis's claimed bound (0.005) beside every measured figure; :func:`plot_chapter7`
draws the figures (reference & output, tracking error vs time).

Start-up. Every reference is faded in, x_d(t) = φ(t/T)·r(t) with the quintic
smoothstep φ over T = ``fade_in`` s, so x_d, ẋ_d, ẍ_d start at the resting plant's 0.
Without it, sin(t) has ẋ_d(0) = 1 against ẏ(0) = 0 and s = 2λẋ̃ asks for
|w| ≈ k_d·2λ = 4400 at k = 1 in example 7.3 — far outside the range where the
forward-difference Duhem model (4.2) means anything (|Δu| ≪ 1/α per sample), and it
drives ĥ to its bound. The fade-in lies inside the first period, which the tracking
figures exclude anyway.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ...core.baselines import PIDController
from ...core.gnnc import GaussianNetworkController
from ...core.hysteresis import DuhemHysteresis
from ...core.metrics import tracking_summary
from ...core.plant import EXAMPLE_PLANTS, DiscreteTransferFunction
from ...core.references import BandLimitedRandom, Reference, Sine, SumOfSines
from ...core.simulator import ClosedLoop, DivergenceError

__all__ = ["EXAMPLES", "THESIS_BOUND", "TARGET_BOUND", "FadeIn", "run_case", "run_chapter7",
           "plot_chapter7"]

#: The thesis's accuracy goal for all four examples, and the issue's target.
THESIS_BOUND = 0.005
TARGET_BOUND = 0.001


@dataclass
class FadeIn(Reference):
    """x_d(t) = φ(t/T)·r(t), φ the C² quintic smoothstep: a reference that starts at rest."""

    reference: Reference
    duration: float = 2.0

    def __post_init__(self) -> None:
        if not self.duration > 0.0:
            raise ValueError(f"fade-in duration = {self.duration!r} is outside (0, inf)")
        self.period = self.reference.period

    def value(self, t):
        x = np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)
        return x * x * x * (10.0 + x * (-15.0 + 6.0 * x)) * self.reference.value(t)


@dataclass(frozen=True)
class Example:
    """One example of chapter 7: plant, reference and the thesis's GNNC gains."""

    plant: str
    order: int
    reference: Callable[[], Reference]
    thesis_gains: dict
    tuned_gains: dict = field(default_factory=dict)
    pid_gains: dict = field(default_factory=dict)


# Tuned settings (see the report in run_chapter7's docstring):
# * n = 2: k_a = 2000, λ = 20. With the thesis's k_a = 50 the network needs several
#   periods to learn f(x, ẋ) ≈ 4.8ẋ − 18x of the unstable plant (|f| ~ 20 against
#   k_d = 100) and the first periods stay at ~5e-3; a faster rate converges inside a
#   period, and λ = 20 halves the floor Φ/λ. Measured with the exact inverse (3 periods):
#   k_a = 500: 2.6e-3; 2000: 1.8e-3; 500 & λ = 20: 1.3e-3; 2000 & λ = 20: 8.9e-4.
# * n = 3: A stretched along ẍ (m_3 = 16, |ẍ| <= 1.67 in A_d) so the faded-in
#   reference's ẍ_d (up to ~1.2) stays out of the sliding band, where k_sl/Φ = 4000
#   with ts/h = 2e-3 gives a loop gain of 8 per sample and chatters.
# * γ = 0.1, ĥ <= 10 everywhere: slower ĥ, so it does not chase the unlearnt f.
_COMMON_TUNED = {"gamma": 0.1, "h_max": 10.0}
_PID_2 = {"k_p": 2500.0, "k_i": 25000.0, "k_d": 78.0, "derivative_filter": 1e-3}
_PID_3 = {"k_p": 4.9, "k_i": 1.2, "k_d": 4.7, "derivative_filter": 1e-3}

EXAMPLES = {
    "7.1": Example("second_order", 2, Sine, {"k_d": 100.0, "k_a": 50.0, "k_sl": 10.0},
                   {**_COMMON_TUNED, "k_a": 2000.0, "lam": 20.0}, _PID_2),
    "7.2": Example("second_order", 2, SumOfSines, {"k_d": 100.0, "k_a": 50.0, "k_sl": 10.0},
                   {**_COMMON_TUNED, "k_a": 2000.0, "lam": 20.0}, _PID_2),
    "7.3": Example("third_order", 3, Sine, {"k_d": 220.0, "k_a": 0.01, "k_sl": 20.0},
                   {**_COMMON_TUNED, "region_nodes": (11, 11, 16)}, _PID_3),
    "7.4": Example("third_order", 3, SumOfSines, {"k_d": 220.0, "k_a": 10.0, "k_sl": 30.0},
                   {**_COMMON_TUNED, "region_nodes": (11, 11, 16)}, _PID_3),
}

#: Shared parameters of all four examples (Φ, β, θ, l of chapter 7).
THESIS_NETWORK = {"phi": 0.005, "beta": 2.0, "theta": 2.0, "truncation": 4}


def _compensator(kind: str):
    from ...core import inverse  # the other engineer's module: imported when used
    if kind == "drnn":
        from ...core.compensator import DRNNCompensator
        return DRNNCompensator()
    if kind == "exact_inverse":
        return inverse.DuhemInverse()
    if kind == "none":
        return inverse.PassThrough()
    raise ValueError(f"unknown compensator {kind!r}; choose drnn, exact_inverse or none")


def run_case(example: str, controller: str = "gnnc_thesis", compensator: str = "drnn",
             reference: Reference | None = None, periods: float = 3.0, fade_in: float = 2.0,
             ts: float = 1e-3, keep_trajectory: bool = False) -> dict:
    """One closed-loop run: example 7.x, a controller setting and a compensator.

    ``controller`` is ``gnnc_thesis``, ``gnnc_tuned`` or ``pid``. Returns the metrics of
    :func:`~hysteresis_control.core.metrics.tracking_summary` (after the first period),
    ``diverged_at`` (s, or None) and, with ``keep_trajectory``, the Trajectory.
    """
    ex = EXAMPLES[example]
    num, den, delay, gain = EXAMPLE_PLANTS[ex.plant]
    plant = DiscreteTransferFunction(num, den, delay, gain)
    if controller == "pid":
        ctrl = PIDController(**ex.pid_gains, ts=ts)
    elif controller in ("gnnc_thesis", "gnnc_tuned"):
        extra = ex.tuned_gains if controller == "gnnc_tuned" else {}
        ctrl = GaussianNetworkController(order=ex.order, ts=ts, **THESIS_NETWORK,
                                         **{**ex.thesis_gains, **extra})
    else:
        raise ValueError(f"unknown controller {controller!r}")
    base = reference if reference is not None else ex.reference()
    period = base.period if base.period is not None else 2.0 * math.pi
    ref = FadeIn(base, fade_in)
    loop = ClosedLoop(ctrl, _compensator(compensator), DuhemHysteresis(), plant, ref, ts=ts)
    diverged_at = None
    try:
        traj = loop.run(duration=periods * period)
    except DivergenceError as err:
        traj, diverged_at = err.trajectory, err.step * ts
    out = {"example": example, "controller": controller, "compensator": compensator,
           "reference": type(base).__name__, "settle_time": period,
           **tracking_summary(traj, settle_time=period, residual_window=period),
           "diverged_at": diverged_at, "thesis_bound": THESIS_BOUND, "target_bound": TARGET_BOUND}
    if diverged_at is not None:
        out["tracking_max"] = out["tracking_rms"] = math.inf
    out["meets_target"] = bool(out["tracking_max"] <= TARGET_BOUND)
    if keep_trajectory:
        out["trajectory"] = traj
    return out


def run_chapter7(examples: Sequence[str] = tuple(EXAMPLES), periods: float = 3.0,
                 compensators: Sequence[str] = ("drnn", "exact_inverse", "none"),
                 controllers: Sequence[str] = ("gnnc_thesis", "gnnc_tuned", "pid"),
                 acyclic: bool = True, keep_trajectories: bool = False) -> dict:
    """All runs of chapter 7 as a JSON-able dict (trajectories only if asked for).

    ``runs`` lists one summary per (example, controller, compensator); ``acyclic`` adds
    the tuned GNNC + DRNN on a band-limited random reference per example; ``ratios``
    gives, per example and controller, no-compensator max error / DRNN max error
    (the issue asks for >= 10).
    """
    runs = []
    for ex in examples:
        for ctrl in controllers:
            for comp in compensators:
                runs.append(run_case(ex, ctrl, comp, periods=periods,
                                     keep_trajectory=keep_trajectories))
        if acyclic:
            runs.append(run_case(ex, "gnnc_tuned", "drnn",
                                 reference=BandLimitedRandom(amplitude=1.0, bandwidth=1.0),
                                 periods=periods, keep_trajectory=keep_trajectories))
    ratios = {}
    for r in runs:
        if r["compensator"] == "drnn" and r["reference"] != "BandLimitedRandom":
            base = [b for b in runs if b["example"] == r["example"] and b["controller"] == r["controller"]
                    and b["compensator"] == "none" and b["reference"] == r["reference"]]
            if base:
                ratios[f'{r["example"]}/{r["controller"]}'] = base[0]["tracking_max"] / r["tracking_max"]
    return {"thesis_bound": THESIS_BOUND, "target_bound": TARGET_BOUND, "runs": runs,
            "ratios_none_over_drnn": ratios}


def plot_chapter7(runs: Sequence[dict], outdir: str | Path) -> list[Path]:
    """Figs 7.1–7.4 style PNGs (Agg) for runs made with ``keep_trajectory``: (a) x_d & y, (b) y − x_d."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in runs:
        traj = r.get("trajectory")
        if traj is None:
            continue
        fig, (ax_a, ax_b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ax_a.plot(traj["t"], traj["reference"], label="reference $x_d$")
        ax_a.plot(traj["t"], traj["y"], "--", label="output $x$")
        ax_a.set_ylabel("(a) input & output")
        ax_a.legend(loc="upper right")
        ax_b.plot(traj["t"], traj["tracking_error"])
        for bound, style in ((THESIS_BOUND, ":"), (TARGET_BOUND, "-.")):
            ax_b.axhline(bound, ls=style, color="gray")
            ax_b.axhline(-bound, ls=style, color="gray")
        ax_b.set_ylim(-4 * THESIS_BOUND, 4 * THESIS_BOUND)
        ax_b.set_ylabel("(b) tracking error $x - x_d$")
        ax_b.set_xlabel("t [s]")
        fig.suptitle(f'Example {r["example"]}: {r["controller"]} + {r["compensator"]} '
                     f'({r["reference"]}), max after 1st period {r["tracking_max"]:.2e}')
        name = f'fig7_{r["example"]}_{r["controller"]}_{r["compensator"]}_{r["reference"]}.png'
        path = outdir / name.replace(".", "_", 1)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths
