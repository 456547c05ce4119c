"""The loop never runs away silently (issue 12, item 4): envelope, anti-windup, safe state,
drift."""

import math

import numpy as np
import pytest

from hysteresis_control import build
from hysteresis_control.bag.loop_metrics import loop_metrics
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.core import safety
from hysteresis_control.core.baselines import PIDController
from hysteresis_control.core.hysteresis import Backlash, DuhemHysteresis, Limits, Saturation
from hysteresis_control.core.references import Sine
from hysteresis_control.core.simulator import DivergenceError
from hysteresis_control.core.supervisor import SupervisedCompensator
from hysteresis_control.params import load_parameter_file, validate

EXAMPLE_7_1 = "config/example_7_1.yaml"


def loop_params(controller=None, compensator=None, config=EXAMPLE_7_1):
    """Validated parameters of a shipped config, some controller/compensator values changed."""
    raw = load_parameter_file(config)
    raw["gnnc_controller"].update(controller or {})
    raw["drnn_compensator"].update(compensator or {})
    return {node: validate(node, values) for node, values in raw.items()}


# -- envelope -------------------------------------------------------------------------------------
def test_envelope_of_a_sine_is_its_amplitude_times_powers_of_omega():
    amplitude, omega, ts = 0.7, 2.0, 1e-3
    env = safety.reference_envelope(Sine(amplitude, omega), 3, ts, 0.0, 2 * math.pi / omega)
    # Backward differences lag by ts/2 per order, so each peak is within O(ω·ts) of A·ωʲ.
    np.testing.assert_allclose(env.peaks, [amplitude * omega ** j for j in range(4)], rtol=5e-3)
    assert env.span == pytest.approx(2 * amplitude, rel=1e-6)
    assert safety.default_tracking_bound(env) == pytest.approx(0.05 * 2 * amplitude, rel=1e-6)


def test_the_shipped_example_fits_the_thesis_lattice():
    p, bound, note = build.fit_reference(loop_params()["gnnc_controller"])
    assert note == "" and p["gnnc.region_nodes"] == (11.0,)
    # A_d = {r <= 1}: half-width m·Δ/(1 + Ψ) = 11 · 0.125 / 1.2 (sections 6.2-6.3, Ψ = 0.2).
    assert build.build_controller(p).design_region == pytest.approx((11 * 0.125 / 1.2,) * 2)
    assert bound == pytest.approx(0.1, rel=1e-6)   # 5 % of the range of sin t


def test_a_reference_beyond_the_lattice_is_refused_naming_the_parameters():
    p = loop_params({"reference.amplitude": 1.4, "safety.envelope": "refuse"})["gnnc_controller"]
    with pytest.raises(ValueError,
                       match=r"reference\.amplitude.*gnnc\.region_nodes to \[15, 15\]"):
        build.fit_reference(p)
    # The suggested lattice holds it: 15 · 0.125 / 1.2 = 1.5625 >= 1.4 (14 would hold only 1.46).
    held = {**p, "gnnc.region_nodes": (15.0,)}
    assert build.fit_reference(held)[2] == ""


def test_resize_grows_only_the_axes_the_reference_leaves_and_says_so():
    p = loop_params({"reference.omega": 1.5})["gnnc_controller"]
    sized, _, note = build.fit_reference(p)
    # |x_d'| = 1.5 > 1.146; ceil(1.2 · 1.1 · 1.5 / 0.125) = 16; |x_d| = 1 keeps m = 11.
    assert sized["gnnc.region_nodes"] == (11.0, 16.0)
    assert "gnnc.region_nodes sized to [11, 16]" in note
    with pytest.raises(ValueError, match="gnnc.region_nodes"):
        build.fit_reference(p, live=True)   # a running lattice cannot grow


# -- what the actuator reports, what the controllers pause ------------------------------------
def test_the_guard_reports_which_limit_acted_and_on_which_side():
    act = DuhemHysteresis(command_limits=Limits(-1.0, 1.0), slew_limit=0.5)
    reports = []
    for u in (0.3, 0.9, 2.0, -3.0):
        act.step(u)
        reports.append((act.u_applied, act.saturated, act.saturation))
    assert reports == [(0.3, Saturation(0), 0.0),
                       (0.8, Saturation.SLEW, 2.0),          # 0.9 − 0.3 > 0.5, rising
                       (1.0, Saturation.COMMAND, 1.0),       # 2 > 1, then 0.2 within the slew
                       (0.5, Saturation.COMMAND | Saturation.SLEW, -3.0)]   # −3 → −1 → 1 − 0.5
    play = Backlash(width=0.0, output_limits=Limits(-0.5, 0.5))
    assert play.step(2.0) == 0.5 and play.saturated == Saturation.OUTPUT and play.saturation == 4.0
    assert play.step(-2.0) == -0.5 and play.saturation == -4.0
    play.reset()
    assert play.saturation == 0.0


def test_the_pid_holds_its_integrator_while_adaptation_pauses():
    pid = PIDController(k_p=1.0, k_i=10.0)
    pid.step(1.0, 0.0, adapt=False)
    assert pid.integral == 0.0
    pid.step(1.0, 0.0)
    assert pid.integral == pytest.approx(1e-3 * 10.0)


# -- the supervised controller, in isolation ---------------------------------------------
class Ramp:
    """A controller whose w rises by 1 per step, recording the adapt flags it was given."""

    def __init__(self):
        self.adapted, self.w = [], 0.0

    def step(self, x_d, y, adapt=True):
        self.adapted.append(adapt)
        self.w += 1.0
        return self.w

    def diagnostics(self):
        return {"w": self.w}


def test_at_a_limit_adaptation_pauses_and_w_does_not_grow_towards_it():
    ramp = Ramp()
    ctrl = safety.SupervisedController(ramp)
    saturation = [0.0, 0.0, 1.0, 3.0, 0.0, -1.0]
    w = [ctrl.step(0.0, 0.0, s) for s in saturation]
    # Steps 3-4 at the upper limit: w held at 2; free again at step 5 (5); at the lower limit
    # it may rise.
    assert w == [1.0, 2.0, 2.0, 2.0, 5.0, 6.0]
    assert ramp.adapted == [True, True, False, False, True, False]
    assert ctrl.saturated_share == pytest.approx(3 / 6)


def test_the_safe_state_latches_once_with_its_record():
    entered = []
    ramp = Ramp()
    ctrl = safety.SupervisedController(ramp, tracking_bound=0.5, ts=1e-3,
                                       on_safe_state=entered.append)
    for y in (0.1, 0.4, -0.7, 0.0, 0.9):
        ctrl.step(0.0, y)
    assert ramp.adapted == [True, True, False, False, False]
    assert len(entered) == 1 and entered[0] == ctrl.safe_state
    assert (ctrl.safe_state.step, ctrl.safe_state.error, ctrl.safe_state.bound) == (2, -0.7, 0.5)
    assert ctrl.safe_state.held_reference == 0.0
    assert ctrl.safe_state.time == pytest.approx(2e-3)
    assert "tracking bound 0.5" in ctrl.diagnostics()["safe_state"]


# -- the closed loop -------------------------------------------------------------------------
@pytest.mark.parametrize("compensator", ["drnn", "none"])
def test_a_fast_reference_on_example_7_1_ends_bounded_and_reported(compensator, tmp_path):
    # A chirp to 0.6 Hz asks for more than the ±10 command can give; before anti-windup the
    # compensated loop ran away to 1e6 (w to 2.8e9) and the uncompensated one wound w up to 5e3.
    params = loop_params({"reference.kind": "chirp", "reference.f1": 0.6},
                         {"compensator.kind": compensator})
    loop = build.build_loop(params)
    traj = loop.run(duration=40.0)
    saturated = np.flatnonzero(traj["saturation"])
    assert traj.saturated_share > 0.01
    # It saturates first; once the error passes the bound the safe state holds the reference
    # and the unstable plant comes to rest instead of leaving for 1e6.
    record = traj.safe_state
    assert record is not None and saturated[0] < record.step
    assert np.max(np.abs(traj["y"])) < 1.5
    at_rest = traj["y"][-5000:]
    assert np.ptp(at_rest) < 1e-6 and np.max(np.abs(at_rest - record.held_reference)) < record.bound
    assert np.max(np.abs(traj["w"])) < 100.0
    # The saturated steps are the ones the actuator's guard reported, and the loop summary of
    # the run's bag counts the same share.
    assert np.count_nonzero(traj["saturation"]) == round(traj.saturated_share * traj.steps)
    events = {name: traj[name] for name in ("saturation", "safe_state")}   # a small bag: only these
    bag = write_trajectory(tmp_path / "bag", events, traj.ts, {})
    metrics = loop_metrics(read_bag(bag), traj.ts)
    assert metrics["saturated_share"] == pytest.approx(traj.saturated_share)
    assert metrics["safe_state"] is (traj.safe_state is not None)


class Saboteur:
    """A compensator that turns against the loop after ``after`` steps: u = −w."""

    diverged = False

    def __init__(self, after):
        self.after, self.k = after, 0

    def reset(self):
        self.k = 0

    def step(self, w):
        self.k += 1
        return w if self.k <= self.after else -w

    def learn(self, v, u=None, adapt=True):
        pass

    def diagnostics(self):
        return {"diverged": False}


def sabotaged_loop(tracking_bound=None):
    """Example 7.1 whose compensator turns against the loop at 8 s; its safe state is the
    gain-1 pass-through that 'compensator.kind: none' runs."""
    loop = build.build_loop(loop_params())
    loop.compensator = SupervisedCompensator(Saboteur(after=8000))
    if tracking_bound is not None:
        loop.supervisor.tracking_bound = tracking_bound
    return loop


def test_a_forced_run_away_enters_the_safe_state_and_ends_bounded():
    with pytest.raises(DivergenceError):   # without the bound the sabotage runs away
        sabotaged_loop(math.inf).run(duration=20.0)
    loop = sabotaged_loop()
    traj = loop.run(duration=20.0)
    record = traj.safe_state
    assert record is not None and record.step > 8000 and abs(record.error) > record.bound
    assert record.bound == pytest.approx(0.1, rel=1e-6)   # the default, 5 % of the range of sin t
    assert traj["safe_state"][record.step] == 1.0 and traj["safe_state"][record.step - 1] == 0.0
    assert loop.compensator.safe_state and loop.compensator.in_fallback
    # Caught early, the unstable plant is brought back and held at x_d of that step.
    assert record.held_reference == traj["reference"][record.step]
    assert np.max(np.abs(traj["y"][record.step:] - record.held_reference)) < 10.0 * record.bound
    assert np.max(np.abs(traj["y"][-5000:] - record.held_reference)) < 1e-3


def test_no_controller_weight_or_estimate_drifts_over_60_s_of_a_reference_at_rest():
    # To 0.5 in 2 s, then at rest: nothing moves, so nothing may walk away. Pass-through, so
    # that only the controller adapts (the compensator's own test is the next one).
    params = loop_params({"reference.kind": "smoothed_steps", "reference.levels": [0.0, 0.5],
                          "reference.dwell": 4.0, "reference.rise": 2.0},
                         {"compensator.kind": "none"})
    loop = build.build_loop(params)
    loop.run(duration=10.0)
    gnnc = loop.controller
    c_hat, h_hat = gnnc.lattice.weights.copy(), gnnc.h_hat
    assert np.max(np.abs(c_hat)) > 0.1   # it did learn on the way
    traj = loop.run(duration=60.0)
    np.testing.assert_array_equal(gnnc.lattice.weights, c_hat)
    assert gnnc.h_hat == h_hat
    assert np.max(np.abs(traj["tracking_error"])) < 1e-3
    assert traj.safe_state is None and traj.saturated_share == 0.0


#: The compensator's learned estimates in its state_dict: weights, covariances, slope sums (not
#: its step memory, its recurrent state or its sample counters, which move with every step).
#: A model-free DRNN that learnt from the loop's dither at rest moved its identifier's W_o by
#: 50 and P by up to 91 here.
LEARNED = ("W_o", "W_I", "P", "k_num", "k_den")


_CHATTER_AT_REST = pytest.mark.xfail(
    strict=True, reason="open (issue 12): behind the GNNC of examples 7.3/7.4 the sliding "
    "term's chatter spans u by 3-5 at rest, and the identifier learns from it")


@pytest.mark.parametrize(("config", "level"), [
    (EXAMPLE_7_1, 0.5), (EXAMPLE_7_1, -0.5), (EXAMPLE_7_1, 0.8), (EXAMPLE_7_1, 0.3),
    pytest.param("config/example_7_4.yaml", 0.5, marks=_CHATTER_AT_REST),
])
def test_the_compensator_learns_nothing_over_60_s_of_a_reference_at_rest(config, level):
    """After one smoothed step to ``level``, 60 s at rest move no learnt weight by more than
    10⁻³ of its scale."""
    params = loop_params({"reference.kind": "smoothed_steps", "reference.levels": [0.0, level],
                          "reference.dwell": 4.0, "reference.rise": 2.0}, config=config)
    loop = build.build_loop(params)
    loop.run(duration=10.0)

    def learned():
        return {k: np.asarray(v, dtype=float) for k, v in loop.compensator.state_dict().items()
                if k.rsplit(".", 1)[-1] in LEARNED}

    before = learned()
    assert before, "no learned estimate found in the compensator's state"
    loop.run(duration=60.0)
    for name, value in learned().items():
        scale = 1.0 + float(np.max(np.abs(before[name])))
        assert float(np.max(np.abs(value - before[name]))) <= 1e-3 * scale, name
