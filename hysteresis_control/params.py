"""Parameter specifications shared by the ROS nodes and the in-process simulator.

One table says, for every tunable of every node, its default, unit, range, whether it
may change while the loop runs, and what it means. The nodes turn it into ROS
parameter descriptors; ``hysteresis-control simulate`` validates the same YAML file
against it. Nothing here imports rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hysteresis_control.topics import LOOP_TOPICS

DEFAULT_CONFIG = "example_7_1.yaml"
"""The default example of every command (thesis example 7.1)."""

__all__ = ["ParameterSpec", "ParameterError", "NODE_PARAMETERS", "NODE_NAMES", "spec_for",
           "validate", "load_parameter_file", "node_parameters"]

Value = bool | int | float | str | tuple


class ParameterError(ValueError):
    """A parameter value that its specification refuses; the message names all of it."""


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter: name, default, meaning, unit, allowed range, live or read-only.

    The type is the type of ``default``: bool, int, float, str, or a tuple of ``item``
    (floats: a ROS double array; ``item=str``: a string array). ``low``/``high`` bound
    numbers (and every element of a double array); ``choices`` restricts strings.
    """

    name: str
    default: Value
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    live: bool = False
    item: type = float

    @property
    def kind(self) -> type:
        return type(self.default)

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.low is None and self.high is None:
            if self.kind is tuple and self.item is str:
                return "any list of strings"
            names = {bool: "boolean", str: "string", tuple: "list of numbers"}
            return "any " + names.get(self.kind, "number")
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        return f"[{lo}, {hi}]"

    def check(self, value: Any, node: str = "") -> Value:
        """Return ``value`` coerced to this parameter's type, or raise :class:`ParameterError`."""
        where = f"{node}: " if node else ""

        def fail(why: str) -> ParameterError:
            return ParameterError(f"{where}parameter '{self.name}' = {value!r} {why}; "
                                  f"allowed: {self.range_text()} ({self.description})")

        kind = self.kind
        if kind is bool:
            if not isinstance(value, bool):
                raise fail("is not a boolean")
            return value
        if kind is str:
            if not isinstance(value, str):
                raise fail("is not a string")
            if self.choices and value not in self.choices:
                raise fail("is not an allowed choice")
            return value
        if kind is tuple and self.item is str:
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) \
                    or not all(isinstance(x, str) for x in value):
                raise fail("is not a list of strings")
            return tuple(value)
        if kind is tuple:
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
                raise fail("is not a list of numbers")
            items = tuple(self._number(x, float, fail) for x in value)
            return items
        return self._number(value, kind, fail)

    def _number(self, value: Any, kind: type, fail) -> float | int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise fail("is not a number")
        if kind is int and not float(value).is_integer():
            raise fail("is not an integer")
        x = kind(value)
        if not math.isfinite(x):
            raise fail("is not finite")
        if (self.low is not None and x < self.low) or (self.high is not None and x > self.high):
            raise fail("is out of range")
        return x


P = ParameterSpec

_COMMON = (
    P("mode", "lockstep", "timing mode: the plant owns time and waits for each command "
      "(lockstep), or steps on a 1 kHz wall clock holding the latest command (realtime)",
      choices=("lockstep", "realtime")),
    P("ts", 0.001, "sample time of the discrete loop", "s", 1e-5, 0.1),
    P("executor", "auto", "rclpy executor: events (rclpy.experimental.EventsExecutor, the least "
      "CPU per callback; benchmarks/bench_transport.py), lean (SingleThreadedExecutor checking "
      "services and QoS events every 10 ms), default (SingleThreadedExecutor); auto: events",
      choices=("auto", "lean", "events", "default")),
    P("realtime_priority", 0, "SCHED_FIFO priority of every thread of the process (needs root or "
      "CAP_SYS_NICE; refused: a warning, normal scheduling); 0: normal scheduling", "", 0, 99),
    P("peers.plant", "actuator_plant", "node name of the loop's plant (its peers wait for it)"),
    P("peers.controller", "gnnc_controller", "node name of the loop's controller"),
    P("peers.compensator", "drnn_compensator", "node name of the loop's compensator"),
    P("observers", 0, "subscribers besides the loop peers (a recorder, a viewer) that every "
      "output of this node must be matched with before it joins the loop, so they miss no step "
      "(bringup sets 1 when recording)", "", 0, 100),
    P("allow_multiple_publishers", False, "accept more than one publisher on a loop input (u, w, "
      "y, v, u_applied, stale_tick): off, a second one — another loop in the namespace, a stray "
      "tool — is reported on /diagnostics and the plant applies safe_command while it is there, "
      "rather than a mix of two command streams"),
    P("view_rate", 100.0, "rate of the view feed: of each loop topic this node publishes, the "
      "first sample in every 1/view_rate period of the wall clock also goes to view/<topic>, "
      "while someone (live_view) listens there, so a viewer in another process is handed "
      "view_rate samples a second rather than every step's (0: no feed)", "Hz", 0.0, 1000.0),
    P("stall_gap", 0.02, "real time: a gap of at least this long between two plant ticks, or "
      "between two samples of a loop input, is a stall; the backlog that arrives back to back "
      "behind it is passed over (no command, no learning from it) until samples come at the "
      "loop's pace again", "s", 2e-3, 10.0),
)

_REFERENCE = (
    P("reference.source", "internal", "generate x_d here (internal) or follow the 'reference' "
      "topic (topic)", choices=("internal", "topic")),
    P("reference.kind", "sine", "reference signal shape",
      choices=("sine", "sum_of_sines", "smoothed_steps", "chirp", "band_limited_random", "triangle",
               "modulated_sine")),
    P("reference.fade_in", 2.0, "the reference is faded in from rest over this time, and a live "
      "change of it blended in over the same time (0: start at full amplitude, change at once; "
      "the thesis's sin(t) then asks for a huge first command)", "s", 0.0, 1e4),
    P("reference.amplitude", 1.0, "amplitude A of the reference",
      "plant output units", -100.0, 100.0, live=True),
    P("reference.omega", 1.0, "angular frequency of 'sine', 'triangle' and the carrier of "
      "'modulated_sine'", "rad/s", 1e-3, 1e3, live=True),
    P("reference.offset", 0.0, "constant added to 'sine' and 'triangle'",
      "plant output units", -100.0, 100.0),
    P("reference.modulation_omega", 0.25, "angular frequency of the envelope of 'modulated_sine'",
      "rad/s", 1e-3, 1e3),
    P("reference.modulation_depth", 0.7, "'modulated_sine': the envelope falls from A to A(1 − "
      "depth)", "", 0.0, 1.0),
    P("reference.weights", (0.5, 0.5), "weights a_i of 'sum_of_sines'", "", -10.0, 10.0),
    P("reference.omegas", (1.0, 1.0 / 3.0), "angular frequencies ω_i of 'sum_of_sines'",
      "rad/s", 1e-3, 1e3),
    P("reference.levels", (0.0, 0.5, -0.3, 0.8, 0.2), "levels of 'smoothed_steps'",
      "", -100.0, 100.0),
    P("reference.dwell", 2.0, "hold time per level of 'smoothed_steps'", "s", 1e-3, 1e4),
    P("reference.rise", 0.5, "transition time of 'smoothed_steps'", "s", 1e-3, 1e4),
    P("reference.f0", 0.05, "start frequency of 'chirp'", "Hz", 1e-4, 100.0),
    P("reference.f1", 0.5, "end frequency of 'chirp'", "Hz", 1e-4, 100.0),
    P("reference.duration", 20.0, "sweep time of 'chirp'", "s", 1e-3, 1e6),
    P("reference.bandwidth", 2.0, "highest angular frequency of 'band_limited_random'",
      "rad/s", 1e-3, 1e3),
    P("reference.components", 12, "number of sines of 'band_limited_random'", "", 1, 1000),
    P("reference.seed", 0, "random seed of 'band_limited_random'", "", 0, 2**31 - 1),
)

_ACTUATOR_PLANT = (
    P("actuator.model", "duhem", "hysteresis model of the actuator",
      choices=("duhem", "backlash", "prandtl_ishlinskii")),
    P("actuator.alpha", 1.0, "Duhem α of (4.2)", "", 0.0, 1e3),
    P("actuator.c", 3.1635, "Duhem c of (4.2)", "", -1e3, 1e3),
    P("actuator.b1", 0.345, "Duhem B1 of (4.2)", "", -1e3, 1e3),
    P("actuator.v0", 0.0, "initial actuator output v(0)", "actuator units", -1e6, 1e6),
    P("actuator.backlash_width", 0.2, "backlash dead-band width", "command units", 0.0, 1e3),
    P("actuator.backlash_slope", 1.0, "backlash slope in contact", "", 1e-6, 1e6),
    P("actuator.initial_contact", "centre", "backlash contact at start",
      choices=("centre", "upper", "lower")),
    P("actuator.pi_thresholds", (0.0, 0.2, 0.4, 0.6, 0.8), "Prandtl–Ishlinskii play radii r_i",
      "command units", 0.0, 1e6),
    P("actuator.pi_weights", (1.0, 0.4, 0.3, 0.2, 0.1), "Prandtl–Ishlinskii weights w_i",
      "", -1e6, 1e6),
    P("actuator.command_min", -10.0, "lowest command the actuator accepts (clamped here)",
      "command units", -1e6, 1e6, live=True),
    P("actuator.command_max", 10.0, "highest command the actuator accepts (clamped here)",
      "command units", -1e6, 1e6, live=True),
    P("actuator.slew_limit", 1.0, "largest command change per sample, as an amplifier's slew "
      "rate; also keeps the discrete Duhem model (4.2) stable (needs α·|Δu| < 2)",
      "command units", 1e-9, 1e6, live=True),
    P("plant.numerator", (5.4735, 5.464), "B(z⁻¹) coefficients b_0..b_m (or b(s) if "
      "plant.continuous)", "", -1e12, 1e12),
    P("plant.denominator", (1.0, -1.9948, 0.99478), "A(z⁻¹) coefficients 1, a_1..a_n (or a(s))",
      "", -1e12, 1e12),
    P("plant.delay", 1, "pure delay d in samples (>= 1: strictly causal)", "samples", 1, 1000),
    P("plant.gain", 1e-7, "gain g multiplying B", "", -1e12, 1e12),
    P("plant.continuous", False, "numerator/denominator are in s and are discretised by ZOH at ts"),
    P("duration", 0.0, "stop after this much simulated time (0: run until shut down)",
      "s", 0.0, 1e7),
    P("start_delay", 0.5, "grace period between the peers appearing on the graph and step 0, so "
      "late-matching subscribers (a recorder) miss nothing", "s", 0.0, 60.0),
    P("command_timeout", 0.1, "without a fresh command for this long the plant applies "
      "safe_command (realtime) or reports a stalled loop (lockstep); holding the last command "
      "through a short hiccup is the gentler of the two (example 7.1 rides out a 100 ms hold, but "
      "not a switch to 0 after 50 ms)", "s", 1e-3, 60.0, live=True),
    P("lockstep_timeout", 2.0, "lock-step: report a stalled loop after this long without the "
      "command for the current step (the plant keeps waiting and resumes when a peer comes back)",
      "s", 0.01, 3600.0, live=True),
    P("safe_command", 0.0, "command applied when the command stream times out",
      "command units", -1e6, 1e6, live=True),
    P("halt_on_safe_state", True, "real time: when the controller reports the loop's safe state "
      "(tracking error beyond safety.tracking_bound), apply safe_command and stop stepping, so "
      "the run ends bounded and reported; off: keep stepping with the safe state's commands"),
)

_CHECKPOINT = (
    P("checkpoint.file", "", "learned weights: loaded at start if the file exists (warm start; a "
      "damaged file is refused and the node starts cold), saved every checkpoint.period and at "
      "shutdown; empty: no checkpoints"),
    P("checkpoint.period", 10.0, "wall time between periodic checkpoints (0: only at shutdown)",
      "s", 0.0, 86400.0),
)

_CONTROLLER = (
    P("controller.kind", "gnnc", "tracking controller: the chapter-6 GNNC, or the PID baseline",
      choices=("gnnc", "pid")),
    P("gnnc.order", 2, "plant order n (dimension of the error state and of the Gaussian lattice)",
      "", 2, 3),
    P("gnnc.k_d", 100.0, "feedback gain k_d of (6.16)", "", 1e-9, 1e7, live=True),
    P("gnnc.k_a", 50.0, "adaptation rate k_a of the network weights (6.32)",
      "", 0.0, 1e7, live=True),
    P("gnnc.k_sl", 10.0, "sliding-mode gain k_sl of (6.18)", "", 0.0, 1e7, live=True),
    P("gnnc.phi", 0.005, "boundary layer Φ of (6.18) and dead zone of (6.25)",
      "", 1e-9, 1e3, live=True),
    P("gnnc.gamma", 1.0, "adaptation rate γ of the input gain ĥ (6.17)", "", 0.0, 1e6, live=True),
    P("gnnc.psi", 0.2, "transition width Ψ of the modulation m(k) (6.19)", "", 1e-6, 1e3),
    P("gnnc.lam", 10.0, "λ of the sliding surface s = Λᵀx̃ (6.6)", "rad/s", 1e-6, 1e5),
    P("gnnc.h_hat0", 1.0, "initial input gain estimate ĥ(0) = 1/b", "", 1e-9, 1e9),
    P("gnnc.h_min", 0.01, "lower projection bound of ĥ (keeps sgn ĥ > 0)", "", 1e-12, 1e9),
    P("gnnc.h_max", 100.0, "upper projection bound of ĥ", "", 1e-12, 1e12),
    P("gnnc.beta", 2.0, "smoothness (band-limit) parameter β; σ² = πβ² (6.28)", "", 1e-6, 1e3),
    P("gnnc.theta", 2.0, "oversampling θ; mesh Δ = 1/(2θβ) (6.29)", "", 1.0, 1e3),
    P("gnnc.truncation", 4, "truncation radius l in mesh steps (6.30)", "", 1, 50),
    P("gnnc.region_nodes", (11.0,), "half-widths m_i of the region A in mesh steps, one per state "
      "dimension or one for all (N = Π(2(m_i+l)+1), 6.31)", "", 1, 1000),
    P("gnnc.c_max", 100.0, "projection bound |ĉ_i| <= c_max of the network weights",
      "", 1e-9, 1e12),
    P("pid.k_p", 1.0, "PID baseline: proportional gain", "", 0.0, 1e9, live=True),
    P("pid.k_i", 0.0, "PID baseline: integral gain", "1/s", 0.0, 1e9, live=True),
    P("pid.k_d", 0.0, "PID baseline: derivative gain (on the measurement)",
      "s", 0.0, 1e9, live=True),
    P("pid.derivative_filter", 0.0, "PID baseline: time constant T_f of the derivative filter", "s",
      0.0, 10.0),
    P("pid.tracking_time", 0.05, "PID baseline: back-calculation anti-windup time constant T_t",
      "s", 1e-6, 1e3),
    P("safety.tracking_bound", 0.0, "a tracking error |y - x_d| beyond this puts the loop in its "
      "safe state (adaptation frozen, compensator in pass-through, reported on /diagnostics) "
      "until restart; 0: 5 % of the reference's range", "plant output units", 0.0, 1e12, live=True),
    P("safety.envelope", "resize", "a reference whose peaks (|x_d| and its derivatives up to the "
      "plant order, over a period or 600 s) leave the GNNC lattice's region: resize (the lattice "
      "grows to hold it at start, and says so in the log) or refuse (the node does not start; the "
      "message names the parameters); a live change beyond the region is refused either way",
      choices=("resize", "refuse")),
)

_COMPENSATOR = (
    P("compensator.kind", "drnn", "inverse compensator: the on-line DRNN (chapter 5); the exact "
      "inverse of the actuator model (an upper bound; needs its parameters, inverse.*): "
      "duhem_inverse, pi_inverse (Prandtl–Ishlinskii), backlash_inverse; gain_matched (u = w/k̂ "
      "with k̂ the actuator's mean slope: the uncompensated loop at the gain of an exact "
      "inverse); none (u = w, hysteresis ignored)",
      choices=("drnn", "duhem_inverse", "pi_inverse", "backlash_inverse", "gain_matched", "none")),
    P("fallback.gain", 1.0, "safe mode command u = gain·w; 1/c (the inverse of the hysteresis' "
      "mean slope) keeps the loop gain the controller was tuned for", "", 1e-6, 1e6, live=True),
    P("fallback.holdoff", 1.0, "after the DRNN runs away: time in pass-through (u = w) before the "
      "reset network takes over again", "s", 1e-3, 3600.0),
    P("drnn.learning_rule", "model_free", "model_free: the inverse of an on-line DRNN "
      "identifier of the actuator's one-sided sensitivity, solved through it every step (no "
      "hysteresis model); duhem_rls: a Duhem-parametric inverse, (4.2) solved with (α, c, B1) "
      "identified by recursive least squares and the DRNNC trained onto it; identifier: the "
      "thesis's §5.2, a DRNNC trained by (5.9) with y_s (5.25) of a DRNNI; thesis: the fixed "
      "rate of (5.33)/(5.34), which drops y_s",
      choices=("duhem_rls", "model_free", "identifier", "thesis")),
    P("drnn.n_hidden", 7, "hidden neurons of the DRNNC (thesis 3×7×1; identifier, thesis and "
      "duhem_rls rules)", "", 1, 100),
    P("drnn.identifier_hidden", 16, "hidden neurons of the DRNN identifier (model_free and "
      "identifier rules; the thesis's DRNNI has 5)", "", 1, 200),
    P("drnn.trust", 0.02, "model_free: largest uncertainty φᵀPφ/(p0 φᵀφ) of the identifier at "
      "which its slope is used (elsewhere the largest slope seen, a move that cannot overshoot)",
      "", 1e-6, 1.0, live=True),
    P("drnn.s_min", 0.02, "model_free: smallest |slope| a move is solved with",
      "", 1e-6, 1e3, live=True),
    P("drnn.input_scale", 4.0, "scale Θ of the identifier's inputs u, v (model_free: initial, "
      "grows to the largest |u|, |v| seen; identifier: Θ of the DRNNI's fixed input weights "
      "(4.39))", "command units", 1e-6, 1e6),
    P("drnn.forgetting", 0.99999, "model_free: forgetting factor λ of the identifier's least "
      "squares", "", 0.9, 1.0),
    P("drnn.correction", 0.5, "model_free: share λ of the last residual w(k−1) − v(k−1) that "
      "a move corrects besides following w(k) − w(k−1) (1: dead-beat; below 1 the inner loop "
      "w → v is slower but does not ring with a chattering w); used while w is smooth (see "
      "drnn.look_ahead_quiet)", "", 1e-3, 1.0, live=True),
    P("drnn.v_noise", 0.0, "model_free: standard deviation of the noise on the measured v: the "
      "identifier learns from strides of moves whose change of v is 10× above it, and the "
      "inner loop leaves residuals within 3× of it alone (0: every move is a sample)",
      "output units", 0.0, 1e3, live=True),
    P("drnn.correction_chatter", 0.1, "model_free: the share λ while w chatters (its curvature "
      "changed sign within drnn.look_ahead_quiet): behind a sliding-mode controller the "
      "residual is mostly the chatter's, and correcting it fast feeds it back", "", 1e-3, 1.0,
      live=True),
    P("drnn.move_max", 1.0, "model_free: largest command change per step (a sliding-mode "
      "controller's w asks for fast moves; the actuator's own slew limit acts after it)",
      "command units", 1e-9, 1e6, live=True),
    P("drnn.reversal_look_ahead", True, "model_free: turn u before a turning point of w where "
      "the identifier predicts a rise of v after a reversal; only for a smooth w (see "
      "drnn.look_ahead_quiet)"),
    P("drnn.look_ahead_quiet", 0.1, "model_free: the look-ahead acts only once the curvature "
      "of w has kept its sign for this long (a sliding-mode controller's w chatters and never "
      "does; 0: always); w counts as chattering (drnn.correction_chatter) while its last two "
      "reversals came within this long of each other and of now", "s", 0.0, 60.0),
    P("drnn.excitation", 0.002, "model_free: the identifier learns only while u has spanned at "
      "least this share of Θ within the last excitation_window (a loop at rest teaches "
      "nothing, and its dither would walk the weights)", "", 0.0, 1.0, live=True),
    P("drnn.excitation_window", 0.25, "model_free: the block over which the span of u is "
      "taken (the test looks at this block and the last)", "s", 1e-3, 60.0),
    P("drnn.init_weight", 1e-5, "uniform initial weight (thesis 1e-5)", "", -10.0, 10.0),
    P("drnn.mu", 1.0, "normalised step μ; (5.16) needs 0 < μ < 2", "", 1e-6, 1.999, live=True),
    P("drnn.omega", 0.9, "Ω of (5.33), thesis rule", "", 1e-6, 0.999999, live=True),
    P("drnn.anticipate", True, "reverse u early before a turning point of w (the Duhem loop's "
      "after-reversal rise)"),
    P("drnn.safety", 0.3, "anticipation margin: reverse when the predicted rise of w <= (1 + "
      "safety)·R(z)", "", 0.0, 10.0, live=True),
    P("drnn.weight_limit", 100.0, "projection bound of every network weight", "", 1e-6, 1e9),
    P("drnn.du_max", 0.1, "largest command change per step", "command units", 1e-9, 1e6, live=True),
    P("drnn.command_limit", 1e3, "|u| is clipped to this", "command units", 1e-9, 1e9, live=True),
    P("drnn.diverge_residual", 0.5, "run-away test: |w − v| above this fraction of the range of w "
      "...", "", 1e-6, 1e6, live=True),
    P("drnn.diverge_steps", 200, "... for more than this many consecutive steps",
      "", 1, 10**9, live=True),
    P("inverse.alpha", 1.0, "α the duhem_inverse assumes", "", 0.0, 1e3),
    P("inverse.c", 3.1635, "c the duhem_inverse assumes", "", -1e3, 1e3),
    P("inverse.b1", 0.345, "B1 the duhem_inverse assumes", "", -1e3, 1e3),
    P("inverse.pi_thresholds", (0.0, 0.2, 0.4, 0.6, 0.8), "play radii r_i the pi_inverse assumes "
      "(needs a radius 0)", "command units", 0.0, 1e6),
    P("inverse.pi_weights", (1.0, 0.4, 0.3, 0.2, 0.1), "weights w_i the pi_inverse assumes (the "
      "partial sums by ascending radius must be > 0)", "", -1e6, 1e6),
    P("inverse.backlash_width", 0.2, "dead-band width the backlash_inverse assumes",
      "command units", 0.0, 1e3),
    P("inverse.backlash_slope", 1.0, "slope in contact the backlash_inverse assumes",
      "", 1e-6, 1e6),
    P("inverse.initial_contact", "centre", "backlash contact at start the backlash_inverse assumes",
      choices=("centre", "upper", "lower")),
    P("gain_matched.slope", 0.0, "mean slope k̂ of the actuator that gain_matched divides by (c "
      "for the Duhem model, Σ w_i for Prandtl–Ishlinskii, the backlash slope); 0: fitted on line "
      "(least squares of v on u weighted by |Δu|)", "", 0.0, 1e6),
)

_IDENTIFIER = (
    P("identifier.command_topic", "u", "the command each v is paired with, sample by sample: u (a "
      "lock-step run, an excitation) or u_applied (a real-time run, whose u skips held ticks)",
      choices=("u", "u_applied")),
    P("identifier.variant", "fixed", "DRNNI of chapter 4: fixed input weights (4.25–4.40) or "
      "adaptive input and output weights (4.12)", choices=("fixed", "adaptive")),
    P("identifier.n_hidden", 5, "hidden neurons (thesis 2×5×1)", "", 1, 100),
    P("identifier.theta", 40.0, "Θ >= max |u|, |v| the identifier will see (Theorem 4.1; e.g. the "
      "command limit times the hysteresis' slope c)", "", 1e-6, 1e9),
    P("identifier.learning_rate", "normalised", "thesis: the fixed rate (4.22)/(4.24); normalised: "
      "η_k = μ/(ε + ‖∂O/∂W‖²)", choices=("normalised", "thesis")),
    P("identifier.mu", 1.6, "normalised step μ (0 < μ < 2; 1.6 meets Table 4.1's target)",
      "", 1e-6, 1.999, live=True),
    P("identifier.report_samples", 6283, "the final report's max |e_m| is over the last this many "
      "samples (Table 4.1: the last period; 6283 = one period of sin t at 1 ms)", "", 1, 10**8),
)

LIVE_VIEW_PARAMETERS = (
    P("host", "127.0.0.1", "address the Foxglove WebSocket server binds to: 127.0.0.1 serves this "
      "machine only; 0.0.0.0 (or one interface's address) lets other machines connect"),
    P("port", 8765, "TCP port of the Foxglove WebSocket server (Foxglove's default; 0: any free "
      "port)", "", 0, 65535),
    P("source", "feed", "where the loop topics' samples come from: feed, the view feeds the "
      "loop nodes publish at their view_rate (view/<topic>; what costs the loop least), or raw, "
      "every sample of the topics themselves, decimated here to rate (for topics no loop node "
      "of this package publishes: a replayed bag, another driver)", choices=("feed", "raw")),
    P("rate", 100.0, "viewer rate with source raw: of every topic, the first sample in each "
      "1/rate period is forwarded (the periods of one time grid for all topics), so a slow link "
      "never backs up the 1 kHz loop", "Hz", 0.1, 1000.0),
    P("topics", (*LOOP_TOPICS, "/diagnostics"), "topics to serve (relative names resolve in the "
      "node's namespace): the loop topics and the nodes' /diagnostics", item=str),
)
"""Parameters of the ``live_view`` node (:mod:`hysteresis_control.nodes.live_view`)."""

NODE_PARAMETERS: dict[str, tuple[ParameterSpec, ...]] = {
    "actuator_plant": _COMMON + _ACTUATOR_PLANT,
    "gnnc_controller": _COMMON + _REFERENCE + _CONTROLLER + _CHECKPOINT,
    "drnn_compensator": _COMMON + _COMPENSATOR + _CHECKPOINT,
    "drnn_identifier": _IDENTIFIER,
}
NODE_NAMES = tuple(NODE_PARAMETERS)


def spec_for(node: str, name: str) -> ParameterSpec:
    for spec in NODE_PARAMETERS[node]:
        if spec.name == name:
            return spec
    raise ParameterError(f"{node}: unknown parameter '{name}'")


def validate(node: str, values: Mapping[str, Any]) -> dict[str, Value]:
    """All parameters of ``node``: defaults overridden by ``values``, each checked.

    Unknown names are refused (a typo in a YAML file must not pass silently).
    """
    known = {s.name: s for s in NODE_PARAMETERS[node]}
    unknown = sorted(set(values) - set(known) - {"use_sim_time"})
    if unknown:
        raise ParameterError(f"{node}: unknown parameter(s) {', '.join(repr(u) for u in unknown)}")
    out = {name: spec.default for name, spec in known.items()}
    for name, value in values.items():
        if name in known:
            out[name] = known[name].check(value, node)
    return out


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML mappings become dotted names, as the rcl YAML parser does."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = tuple(value) if isinstance(value, list) else value
    return flat


def config_dir() -> Path:
    """The folder of the shipped parameter files: ``./config`` in the source tree (where
    ``make run`` works), else the installed ``share/hysteresis_control/config`` (found through
    the ament index in a ROS workspace, under the interpreter's prefix after ``pip install .``),
    else the one beside this package (an editable install run from elsewhere)."""
    import sys

    local = Path("config")
    if (local / DEFAULT_CONFIG).exists():
        return local
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("hysteresis_control")) / "config"
    except Exception:  # noqa: BLE001 - not installed through ament
        pass
    installed = Path(sys.prefix) / "share" / "hysteresis_control" / "config"
    if (installed / DEFAULT_CONFIG).exists():
        return installed
    return Path(__file__).resolve().parents[1] / "config"


def load_parameter_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 parameter YAML file into ``{node_name: {param: value}}``.

    Sections ``/**`` (all nodes) and ``node`` or ``/namespace/node`` (one node) are
    understood; a node's own section overrides ``/**``.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc}") from exc
    if not isinstance(doc, Mapping):
        raise ParameterError(f"{path}: not a ROS 2 parameter file (top level must be a mapping)")
    shared: dict[str, Any] = {}
    per_node: dict[str, dict[str, Any]] = {}
    for section, body in doc.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ParameterError(f"{path}: section {section!r} has no 'ros__parameters'")
        params = _flatten(body["ros__parameters"] or {})
        name = str(section).strip("/").split("/")[-1]
        if str(section) in ("/**", "**"):
            shared.update(params)
        else:
            per_node.setdefault(name, {}).update(params)
    orphans = sorted(k for k in shared if not any(_known(node, k) for node in NODE_NAMES)
                     and k != "use_sim_time")
    if orphans:
        raise ParameterError(f"{path}: '/**' sets parameter(s) no node has: {', '.join(orphans)}")
    return {node: {**{k: v for k, v in shared.items() if _known(node, k)}, **per_node.get(node, {})}
            for node in NODE_NAMES}


def _known(node: str, name: str) -> bool:
    return any(s.name == name for s in NODE_PARAMETERS[node])


def node_parameters(path: str | Path | None) -> dict[str, dict[str, Value]]:
    """Validated parameters of every node from a YAML file (or the defaults)."""
    raw = load_parameter_file(path) if path else {node: {} for node in NODE_NAMES}
    return {node: validate(node, raw[node]) for node in NODE_NAMES}
