"""Reference trajectories x_d(t): the cyclic signals of chapters 5 and 7, and acyclic ones.

Each reference is a pure function of time, ``value(t)``, vectorised over numpy
arrays, so a node, the simulator and a plot all sample the same curve.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Reference", "Sine", "SumOfSines", "SmoothedSteps", "Chirp", "BandLimitedRandom",
           "Triangle", "AmplitudeModulatedSine", "FadeIn", "Transition", "make_reference",
           "REFERENCE_KINDS"]


def _period_of(omega: float) -> float:
    """2π/ω of a wave of angular frequency ω, checked > 0 rad/s."""
    if not omega > 0.0:
        raise ValueError(f"omega must be > 0 rad/s, got {omega}")
    return 2.0 * math.pi / omega


class Reference:
    """Base: ``value(t)`` for scalar or array t (seconds); ``period`` if cyclic, else None."""

    period: float | None = None

    def value(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, t):
        return self.value(t)


@dataclass
class Sine(Reference):
    """x_d(t) = A sin(ω t + φ) + offset; the thesis's sin(k·ts) is A = 1, ω = 1 rad/s."""

    amplitude: float = 1.0
    omega: float = 1.0
    phase: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        self.period = _period_of(self.omega)

    def value(self, t):
        t = np.asarray(t, dtype=float)
        return self.amplitude * np.sin(self.omega * t + self.phase) + self.offset


@dataclass
class SumOfSines(Reference):
    """x_d(t) = A Σ_i a_i sin(ω_i t); A(0.6 sin t + 0.6 sin(t/3)) is the chapter-5 signal.

    ``period`` is the common period when the ratios of the ω_i are rational (checked
    to 1e-9 over denominators up to 1000), else None.
    """

    amplitude: float = 1.0
    weights: Sequence[float] = (0.5, 0.5)
    omegas: Sequence[float] = (1.0, 1.0 / 3.0)

    def __post_init__(self) -> None:
        self.weights = tuple(float(x) for x in self.weights)
        self.omegas = tuple(float(x) for x in self.omegas)
        if len(self.weights) != len(self.omegas) or not self.omegas:
            raise ValueError("weights and omegas need the same, nonzero length")
        if min(self.omegas) <= 0.0:
            raise ValueError("every omega must be > 0 rad/s")
        self.period = _common_period(self.omegas)

    def value(self, t):
        t = np.asarray(t, dtype=float)
        return self.amplitude * sum(a * np.sin(w * t) for a, w in zip(self.weights, self.omegas))


def _common_period(omegas: Sequence[float]) -> float | None:
    from fractions import Fraction

    base = omegas[0]
    ratios = [Fraction(w / base).limit_denominator(1000) for w in omegas]
    if any(abs(float(r) - w / base) > 1e-9 for r, w in zip(ratios, omegas)):
        return None
    # ω_i = base·p_i/q_i: the common period is 2π/base times lcm(q)/gcd(p) of the reduced fractions.
    lcm_q = math.lcm(*(r.denominator for r in ratios))
    gcd_p = math.gcd(*(r.numerator * (lcm_q // r.denominator) for r in ratios))
    return 2.0 * math.pi / base * lcm_q / gcd_p


def _smoothstep(x):
    """C²-continuous 0→1 ramp on [0, 1] (quintic), so x_d has bounded third derivative."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


@dataclass
class SmoothedSteps(Reference):
    """Acyclic steps between ``levels``, each held ``dwell`` s, blended over ``rise`` s."""

    levels: Sequence[float] = (0.0, 0.5, -0.3, 0.8, 0.2)
    dwell: float = 2.0
    rise: float = 0.5

    def __post_init__(self) -> None:
        self.levels = tuple(float(x) for x in self.levels)
        if not self.levels or self.dwell <= 0.0 or not 0.0 < self.rise <= self.dwell:
            raise ValueError("SmoothedSteps needs levels, dwell > 0 and 0 < rise <= dwell")

    def value(self, t):
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.levels[0])
        for i in range(1, len(self.levels)):
            step = self.levels[i] - self.levels[i - 1]
            out = out + step * _smoothstep((t - i * self.dwell) / self.rise)
        return out


@dataclass
class Chirp(Reference):
    """Linear chirp A sin(2π(f0 t + (f1 − f0) t²/(2T))) from f0 to f1 Hz over T s, then held
    at f1."""

    amplitude: float = 1.0
    f0: float = 0.05
    f1: float = 0.5
    duration: float = 20.0

    def __post_init__(self) -> None:
        if self.f0 <= 0.0 or self.f1 <= 0.0 or self.duration <= 0.0:
            raise ValueError("Chirp needs f0, f1, duration > 0")

    def value(self, t):
        t = np.asarray(t, dtype=float)
        tc = np.minimum(t, self.duration)
        k = (self.f1 - self.f0) / self.duration
        phase = self.f0 * tc + 0.5 * k * tc * tc + self.f1 * (t - tc)
        return self.amplitude * np.sin(2.0 * math.pi * phase)


@dataclass
class BandLimitedRandom(Reference):
    """Deterministic band-limited noise: ``components`` sines, random phases, up to
    ``bandwidth`` rad/s.

    The amplitudes are scaled so the peak value is at most ``amplitude``.
    """

    amplitude: float = 1.0
    bandwidth: float = 2.0
    components: int = 12
    seed: int = 0
    _omegas: np.ndarray = field(init=False, repr=False)
    _phases: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.bandwidth <= 0.0 or self.components < 1:
            raise ValueError("BandLimitedRandom needs bandwidth > 0 and components >= 1")
        rng = np.random.default_rng(self.seed)
        self._omegas = rng.uniform(0.05, 1.0, self.components) * self.bandwidth
        self._phases = rng.uniform(0.0, 2.0 * math.pi, self.components)

    def value(self, t):
        t = np.asarray(t, dtype=float)
        s = np.sin(np.multiply.outer(t, self._omegas) + self._phases).sum(axis=-1)
        return self.amplitude * s / self.components


@dataclass
class Triangle(Reference):
    """Triangle wave A·(2/π)·arcsin(sin ω t) + offset: constant speed 2Aω/π, and the velocity
    reverses within one sample at every corner (a turning point no sine has).

    In phase with :class:`Sine` of the same ω: 0 at t = 0, peaks at ω t = π/2 + 2πj.
    """

    amplitude: float = 1.0
    omega: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        self.period = _period_of(self.omega)

    def value(self, t):
        wave = np.arcsin(np.sin(self.omega * np.asarray(t, dtype=float)))
        return self.amplitude * (2.0 / math.pi) * wave + self.offset


@dataclass
class AmplitudeModulatedSine(Reference):
    """x_d(t) = A·(1 − d·(1 − cos ω_m t)/2)·sin ω t: the envelope falls from A to A(1 − d) and back
    every 2π/ω_m s, so each cycle's loop lies inside the previous one (minor loops nested in the
    major loop) on the way down, and wipes them out on the way up.

    ``period`` is the common period of ω and ω_m when their ratio is rational, else None.
    """

    amplitude: float = 1.0
    omega: float = 2.0
    modulation_omega: float = 0.25
    modulation_depth: float = 0.7

    def __post_init__(self) -> None:
        if self.omega <= 0.0 or self.modulation_omega <= 0.0:
            raise ValueError("AmplitudeModulatedSine needs omega > 0 and modulation_omega > 0")
        if not 0.0 <= self.modulation_depth <= 1.0:
            raise ValueError(f"modulation_depth must be in [0, 1], got {self.modulation_depth}")
        self.period = _common_period((self.omega, self.modulation_omega))

    def value(self, t):
        t = np.asarray(t, dtype=float)
        envelope = 1.0 - 0.5 * self.modulation_depth * (1.0 - np.cos(self.modulation_omega * t))
        return self.amplitude * envelope * np.sin(self.omega * t)


class _Blend(Reference):
    """A reference that blends into ``_target`` over ``duration`` T (> 0 s) with the C² quintic
    smoothstep φ, and is then periodic with it."""

    duration: float
    _target: str
    _what: str

    def __post_init__(self) -> None:
        if not self.duration > 0.0:
            raise ValueError(f"{self._what} duration = {self.duration!r} is outside (0, inf)")
        self.period = getattr(self, self._target).period

    def _weight(self, elapsed):
        """φ(elapsed/T): 0 before the blend, 1 after it."""
        return _smoothstep(elapsed / self.duration)


@dataclass
class FadeIn(_Blend):
    """x_d(t) = φ(t/T)·r(t) with φ the C² quintic smoothstep: a reference that starts at rest.

    The thesis's sin(t) starts with ẋ_d(0) = 1 against a plant at rest; the backward
    differences of section 6.4 turn that step in velocity into a huge first w (|w| ≈ 4400
    for example 7.3), which no real actuator takes. Fading in over T (inside the first,
    excluded, reference period) removes the kick.
    """

    reference: Reference
    duration: float = 2.0
    _target, _what = "reference", "fade-in"

    def value(self, t):
        return self._weight(np.asarray(t, dtype=float)) * self.reference.value(t)


@dataclass
class Transition(_Blend):
    """x_d(t) = r₀(t) + φ((t − t₀)/T)·(r₁(t) − r₀(t)): a running loop's change from r₀ to r₁.

    A reference retuned live (``ros2 param set`` of its amplitude, ω, …) must not step: a
    jump of x_d is a jump of the tracking error that the tracking bound takes for a run-away,
    and the backward differences of section 6.4 turn it into a huge w. The change is blended
    in over T from t₀ with the quintic smoothstep φ of :class:`FadeIn`, so x_d stays C².
    """

    before: Reference
    after: Reference
    start: float
    duration: float = 2.0
    _target, _what = "after", "transition"

    def value(self, t):
        t = np.asarray(t, dtype=float)
        weight = self._weight(t - self.start)
        return self.before.value(t) + weight * (self.after.value(t) - self.before.value(t))


REFERENCE_KINDS = {
    "sine": Sine,
    "sum_of_sines": SumOfSines,
    "smoothed_steps": SmoothedSteps,
    "chirp": Chirp,
    "band_limited_random": BandLimitedRandom,
    "triangle": Triangle,
    "modulated_sine": AmplitudeModulatedSine,
}


def make_reference(kind: str, **kwargs) -> Reference:
    """Build a reference by its configuration name (``sine``, ``sum_of_sines``, …)."""
    try:
        cls = REFERENCE_KINDS[kind]
    except KeyError:
        raise ValueError(f"unknown reference kind {kind!r}; "
                         f"choose one of {sorted(REFERENCE_KINDS)}") from None
    return cls(**kwargs)
