"""The case grids of ``hysteresis-control evaluate``: actuators, signals, plants, subsets.

Every case is parameter overrides on a shipped configuration, so a case means the same
loop as ``hysteresis-control simulate`` of that file with those values changed:

* open loop — the defaults of ``actuator_plant`` with the actuator overrides (command limits
  ±:data:`OUTPUT_REACH`/mean slope), the signal w built as a reference (faded in over 2 s);
* closed loop — one of the shipped ``example_7_*.yaml`` files with *one* thing changed: the
  actuator, or the reference (or nothing: ``shipped``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Spec", "Case", "ACTUATORS", "OPEN_SIGNALS", "CLOSED_REFERENCES", "PLANTS",
           "HOLDOUT_ACTUATORS", "HOLDOUT_OPEN_SIGNALS", "HOLDOUT_CLOSED_REFERENCES", "SUBSETS",
           "grid"]


@dataclass(frozen=True)
class Spec:
    """A named set of parameter overrides (``actuator.*`` or ``reference.*``)."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    description: str = ""


@dataclass(frozen=True)
class Case:
    """One cell of the grid: an actuator and a signal, in open loop or around a shipped plant.

    Attributes
    ----------
    mode : {"open", "closed"}
    actuator, signal : Spec
        Overrides of ``actuator_plant`` and of the reference (``gnnc_controller``); empty
        params keep the configuration's own (closed loop).
    plant : str
        Closed loop: the stem of the shipped configuration (``example_7_1``); open: "".
    """

    mode: str
    actuator: Spec
    signal: Spec
    plant: str = ""

    @property
    def row(self) -> str:
        """The heat map's row: the actuator (open loop) or the plant (closed loop)."""
        return self.actuator.name if self.mode == "open" else self.plant

    @property
    def column(self) -> str:
        """The heat map's column: the signal (open) or the one change (closed loop)."""
        if self.mode == "open":
            return self.signal.name
        if self.signal.params:
            return f"ref:{self.signal.name}"
        return f"act:{self.actuator.name}" if self.actuator.params else "shipped"

    @property
    def id(self) -> str:
        return f"{self.mode}/{self.row}/{self.column}"


#: Every actuator may deliver what the thesis's does: |v| up to c·10 = 31.635 on its large
#: loops. Its command limits are ±OUTPUT_REACH / k, k its mean slope: an actuator of a
#: flatter loop (smaller c, backlash of slope 1) gets a wider command range instead of
#: leaving the unstable plant of example 7.1 without authority (at ±10, backlash reaches
#: |v| = 10 and every compensator's loop, the exact inverse's too, diverges).
OUTPUT_REACH = 31.635


def _actuator(name: str, description: str, **params: Any) -> Spec:
    from hysteresis_control import build
    from hysteresis_control.core.actuator_baselines import mean_slope
    from hysteresis_control.params import validate

    p = {f"actuator.{k}": v for k, v in params.items()}
    reach = OUTPUT_REACH / mean_slope(build.build_actuator(validate("actuator_plant", p)))
    return Spec(name, {**p, "actuator.command_min": -reach, "actuator.command_max": reach},
                description)


def _reference(name: str, description: str, **params: Any) -> Spec:
    return Spec(name, {f"reference.{k}": v for k, v in params.items()}, description)


def _duhem(name: str, alpha: float, c: float, b1: float, description: str) -> Spec:
    # (4.2) is stable for α|Δu| < 2: the slew limit (1 per sample by default) keeps α·slew <= 1.5.
    return _actuator(name, description, model="duhem", alpha=alpha, c=c, b1=b1,
                     slew_limit=min(1.0, 1.5 / alpha))


def _pi(name: str, thresholds: tuple, weights: tuple, description: str) -> Spec:
    return _actuator(name, description, model="prandtl_ishlinskii", pi_thresholds=thresholds,
                     pi_weights=weights)


def _backlash(width: float) -> Spec:
    return _actuator(f"backlash_{width:g}", f"backlash of width {width:g}, slope 1",
                     model="backlash", backlash_width=width, backlash_slope=1.0)


#: The actuators, by name; the first is the thesis's (the shipped one).
ACTUATORS = {s.name: s for s in (
    _duhem("duhem_thesis", 1.0, 3.1635, 0.345, "Duhem (4.2), the thesis's α=1, c=3.1635, B1=0.345"),
    _duhem("duhem_c1.5", 1.0, 1.5, 0.345, "Duhem, smaller c: a flatter, thinner loop"),
    _duhem("duhem_a3", 3.0, 3.1635, 0.345, "Duhem, larger α: branches saturate 3× sooner"),
    _duhem("duhem_b1_1", 1.0, 3.1635, 1.0, "Duhem, larger B1: a steeper start of every branch"),
    _pi("pi_default", (0.0, 0.2, 0.4, 0.6, 0.8), (1.0, 0.4, 0.3, 0.2, 0.1),
        "Prandtl–Ishlinskii, the package's default (5 plays, r ≤ 0.8)"),
    _pi("pi_wide", (0.0, 0.1, 0.3, 0.6, 1.0, 1.5), (0.5, 0.3, 0.3, 0.2, 0.2, 0.1),
        "Prandtl–Ishlinskii, 6 plays up to r = 1.5 (a wide loop, weak elastic part)"),
    _backlash(0.1),
    _backlash(0.3),
    _backlash(0.5),
)}


def _sine(name: str, amplitude: float, omega: float, offset: float = 0.0) -> Spec:
    return _reference(name, f"{amplitude:g} sin({omega:g} t) + {offset:g}", kind="sine",
                      amplitude=amplitude, omega=omega, offset=offset)


def _modulated(amplitude: float, omega: float) -> Spec:
    return _reference("modulated", f"{amplitude:g}(1 − 0.6(1 − cos 0.25t)/2) sin {omega:g}t: "
                      "nested minor loops", kind="modulated_sine", amplitude=amplitude,
                      omega=omega, modulation_omega=0.25, modulation_depth=0.6)


def _random(amplitude: float) -> Spec:
    return _reference("random", f"band-limited random (12 sines up to 2 rad/s, seed 7), peak <= "
                      f"{amplitude:g}", kind="band_limited_random", amplitude=amplitude,
                      bandwidth=2.0, components=12, seed=7)


def _steps(levels: tuple, dwell: float, rise: float) -> Spec:
    return _reference("steps", f"smoothed steps {levels[:4]}…, dwell {dwell:g} s, rise {rise:g} s",
                      kind="smoothed_steps", levels=levels, dwell=dwell, rise=rise)


_STEP_CYCLE = (0.0, 0.8, -0.5, 1.0, 0.2, -0.8, 0.5, -0.2)
#: Open-loop signals w (actuator output units); 60 s each.
OPEN_SIGNALS = {s.name: s for s in (
    _sine("sine_a1", 1.0, 1.0), _sine("sine_a3", 3.0, 1.0), _sine("sine_fast", 1.0, 4.0),
    _sine("sine_slow", 1.0, 0.4), _sine("offset_sine", 1.0, 1.0, offset=2.0),
    _reference("triangle", "triangle of peak 2, ω = 1", kind="triangle", amplitude=2.0, omega=1.0),
    _modulated(3.0, 2.0), _random(2.0), _steps(tuple(2.0 * x for x in _STEP_CYCLE * 3), 3.0, 0.8),
)}
#: Closed-loop references x_d (plant output units; the shipped ones have amplitude 1). Each is
#: smooth enough for the third-order plants' lattice: x_d and its first two derivatives
#: bounded (a sharp triangle's x_d'' is a train of impulses of 1/ts, whose A_d would take
#: 10^7 nodes), so the triangle is its first three odd harmonics.
CLOSED_REFERENCES = {s.name: s for s in (
    _sine("sine_w0.5", 1.0, 0.5), _sine("sine_w1.5", 1.0, 1.5), _sine("sine_a1.4", 1.4, 1.0),
    _sine("offset_sine", 0.5, 1.0, offset=0.5),
    _reference("triangle", "band-limited triangle (8/π²)(sin t − sin 3t/9 + sin 5t/25)",
               kind="sum_of_sines", amplitude=1.0,
               weights=tuple(8.0 / math.pi**2 * a for a in (1.0, -1.0 / 9.0, 1.0 / 25.0)),
               omegas=(1.0, 3.0, 5.0)),
    _modulated(1.0, 1.0), _random(1.0), _steps((0.0, 0.6, -0.4, 0.8, 0.2, -0.6, 0.4), 4.0, 2.0),
    _reference("chirp", "slow chirp 0.02 → 0.2 Hz over 30 s", kind="chirp", amplitude=1.0,
               f0=0.02, f1=0.2, duration=30.0),
)}
#: The shipped configurations of chapter 7 (config/<name>.yaml).
PLANTS = ("example_7_1", "example_7_2", "example_7_3", "example_7_4")

_SHIPPED = Spec("shipped")


def _full_open() -> list[Case]:
    return [Case("open", a, s) for a in ACTUATORS.values() for s in OPEN_SIGNALS.values()]


def _full_closed() -> list[Case]:
    changes = ([(_SHIPPED, _SHIPPED)] + [(_SHIPPED, r) for r in CLOSED_REFERENCES.values()]
               + [(a, _SHIPPED) for a in list(ACTUATORS.values())[1:]])
    return [Case("closed", a, r, plant) for plant in PLANTS for a, r in changes]


def _ci() -> list[Case]:
    return [Case("open", ACTUATORS["duhem_thesis"], OPEN_SIGNALS["sine_a1"]),
            Case("open", ACTUATORS["backlash_0.3"], OPEN_SIGNALS["triangle"]),
            Case("closed", _SHIPPED, _SHIPPED, "example_7_1"),
            Case("closed", ACTUATORS["pi_default"], _SHIPPED, "example_7_3")]


#: Held out of all tuning: actuators, signals and changes of the loop that no default of
#: the package was chosen on. Their figures are reported apart (``--subset holdout``), as the
#: test of whether what the full grid shows carries to cases nobody looked at.
HOLDOUT_ACTUATORS = {s.name: s for s in (
    _duhem("duhem_a2_c2.5", 2.0, 2.5, 0.6, "Duhem, α = 2, c = 2.5, B1 = 0.6"),
    _duhem("duhem_a0.5_c4", 0.5, 4.0, 0.2, "Duhem, α = 0.5, c = 4, B1 = 0.2: a fat, slow loop"),
    _pi("pi_4", (0.0, 0.25, 0.5, 1.0), (0.8, 0.4, 0.3, 0.2),
        "Prandtl–Ishlinskii, 4 plays up to r = 1"),
    _backlash(0.2),
)}
HOLDOUT_OPEN_SIGNALS = {s.name: s for s in (
    _sine("sine_a2_w0.7", 2.0, 0.7), _sine("offset_sine_neg", 1.5, 1.3, offset=-1.5),
    _reference("two_tone_open", "0.7 sin 0.6t + 0.3 sin 2.3t", kind="sum_of_sines", amplitude=1.0,
               weights=(0.7, 0.3), omegas=(0.6, 2.3)),
    _reference("chirp_0.3hz", "chirp 0.02 → 0.3 Hz over 60 s, amplitude 1.5", kind="chirp",
               amplitude=1.5, f0=0.02, f1=0.3, duration=60.0),
    _reference("random_b1.5", "band-limited random (12 sines up to 1.5 rad/s, seed 11), peak "
               "<= 1.5", kind="band_limited_random", amplitude=1.5, bandwidth=1.5,
               components=12, seed=11),
)}
HOLDOUT_CLOSED_REFERENCES = {s.name: s for s in (
    _sine("sine_a0.8_w0.75", 0.8, 0.75),
    _reference("two_tone", "0.6 sin 0.5t + 0.3 sin 1.7t", kind="sum_of_sines", amplitude=1.0,
               weights=(0.6, 0.3), omegas=(0.5, 1.7)),
)}


def _holdout() -> list[Case]:
    opened = [Case("open", a, s) for a in HOLDOUT_ACTUATORS.values()
              for s in HOLDOUT_OPEN_SIGNALS.values()]
    changes = ([(_SHIPPED, r) for r in HOLDOUT_CLOSED_REFERENCES.values()]
               + [(a, _SHIPPED) for a in HOLDOUT_ACTUATORS.values()])
    return opened + [Case("closed", a, r, plant) for plant in PLANTS for a, r in changes]


#: Subset name -> the cases it runs.
SUBSETS = {"full": lambda: _full_open() + _full_closed(), "ci": _ci, "holdout": _holdout}


def grid(subset: str = "full", only: str | None = None) -> list[Case]:
    """The cases of ``subset`` ("full", "ci" or "holdout"), optionally only the ``open`` or
    ``closed`` ones."""
    if subset not in SUBSETS:
        raise ValueError(f"unknown subset {subset!r}; choose one of {sorted(SUBSETS)}")
    if only not in (None, "open", "closed"):
        raise ValueError(f"only must be 'open' or 'closed', got {only!r}")
    return [c for c in SUBSETS[subset]() if only in (None, c.mode)]
