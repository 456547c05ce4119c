r"""Model-free DRNN inverse compensator: each command is solved through a learnt DRNN identifier.

Structure (fig. 5.2, "with identifier"): a DRNN identifier learns the actuator on-line
(:class:`~hysteresis_control.core.slope_identifier.OneSidedSlopeIdentifier`: the sensitivity
y_s of each direction of motion at the current state), and every step the compensator solves
the identifier for the command that brings the predicted output onto the target: inverse
learning through a forward model (Jordan & Rumelhart's distal teacher), with no parametric
hysteresis model anywhere. The solve is an inner feedback loop w → v closed at every sample
(the correction term below), so the command does not rest on the identifier alone: with the
identifier frozen at its prior (ŷ_s = k̂ = 1) it still linearises a Prandtl–Ishlinskii
operator, and what the identifier adds is the size of the move where the slope is far from
its mean (dead bands, the negative slope after a reversal, the start of a branch).

One step k
----------
With the target w(k), the last applied command u(k−1) and output v(k−1), the change of v
the move is to make is

    d = [w(k) − w(k−1)] + λ [w(k−1) − v(k−1)],   σ = sgn d,

the target's own change plus the share λ of the last residual: λ = 1 is dead-beat; λ < 1
makes the inner loop a first-order lag of pole 1 − λ (at an exact slope), which does not
ring when a sliding-mode controller's w chatters. λ is ``correction_chatter`` while w
chatters, that is while its last two reversals (sign changes of w(k) − w(k−1)) came within
``quiet_steps`` samples of each other and the last of them within ``quiet_steps`` samples,
and ``correction`` otherwise. Behind the GNNC the residual it corrects is mostly the
chatter's, and a fast correction hands it back to the controller (λ = 0.5 there left
example 7.3 with α = 3 at the gain-matched loop's error; 0.1 brought it to the exact
inverse's, and met every closed-loop target of ``evaluate`` that the exact inverse meets),
while open loop the smooth w wants the faster correction (0.25 everywhere lost 6 of 63
cells). With noise of standard deviation ``v_noise`` on the measured v, a residual within
``RESIDUAL_NOISE``·v_noise is not corrected (it is the noise's).

*The natural move* (:func:`solve_move`) is the distance x >= 0 along σ at which the
identifier's v has changed by d: ∫₀ˣ ŷ_s(σ; u(k−1) + σξ, v(ξ)) dξ = |d|, a left Riemann sum
in steps of ``roll_step``·Θ. A small d ends in the first step (x = |d|/ŷ_s, the local
inverse); across a dead band (ŷ_s ≈ 0) or the negative slope right after a reversal of the
Duhem model (4.2) the sum runs on to where v reaches d. Along the sum the network's recurrent
state advances as real samples there would advance it (:func:`roll_features`), so it is asked
about a motion in direction σ, not about the first step of one. Such a crossing goes at most
``span``·|d|/k_max (k_max the largest slope seen), so an identifier wrong about that region
cannot throw v further than a gain-matched step would; where its uncertainty at the start
or at the end exceeds ``trust`` the move is the cautious |d|/k_max.

*The reversal move* (only with ``anticipate``, for a smooth w) turns u before a turning point
of w: once the remaining travel of w, ẇ²/(2|ẅ|) from w(k), w(k−1), w(k−2), is at most
(1 + safety) R + 10⁻⁴, where R is the rise of v the identifier predicts along a reversal
(its slope ŷ_s(−σ) integrated until it is no longer negative), u turns early and v follows
w over its peak; each step goes at most ``REACH_SHARE`` of the remaining
reach. Only on an actuator seen to move against its command
(``MIN_NEGATIVE_SAMPLES`` samples with Δv/Δu < −0.02); only while w moves in σ (σ is the
residual's sense where v lags behind a w that has turned); latched while the reversal slope
stays negative and σ holds; no further than the look-ahead's end.

Only for a smooth w, one whose curvature w(k) − 2w(k−1) + w(k−2) has kept its sign for
``quiet_steps`` samples. Behind the GNNC the sliding term makes w chatter (on examples
7.3/7.4 Δw changes sign 150–200 times a second), ẇ²/(2|ẅ|) then predicts a turning point
every few samples, and the turns it set off took example 7.3 with α = 3 to the safe state
and example 7.1 at amplitude 1.4 to 4× the gain-matched error. A sine keeps the sign of its
curvature between two zero crossings (785 samples at 4 rad/s and 1 kHz); the default 100
lets every open-loop signal of ``evaluate`` through and keeps the loop's w out.

Every move is clipped to ``move_max`` and u to ``command_limit``.

*A late command.* Where v(k−1) answered one of the two commands sent before the last one (a
real-time tick late), the last one is still on its way: the move starts from it, at the v
the identifier predicts it will give (:func:`roll_change`), not from the actuator's command,
which would drop its increment. A command a limit clipped is not in flight; the move then
starts at the applied one (anti-windup).

Learning (in :meth:`learn`): each applied move Δu(k) = u(k) − u(k−1) with Δv(k) is one
sample of the identifier (with ``v_noise`` > 0: each stride of moves in one direction whose
expected change of v, |Δu|·k̂, reaches ``STRIDE_SNR``·v_noise; at 1 kHz a single move of a
slow signal is below a sensor's noise, and its Δv/Δu is noise) — none while u rests, none
with ``adapt=False``, and none while u has spanned less than ``excitation``·Θ over the
current and the last block of ``excitation_steps`` samples: a loop at rest teaches nothing,
and its dither, all at one state, would walk the weights along the directions it does not
excite. Behind the GNNC that
dither spans ~10⁻⁵ in a block; the default 0.002·Θ (0.008 at Θ = 4) keeps it out and lets in
the top of a sine of 0.4 rad/s, which ten times that threshold starved (ŷ_s half the slope).
The run-away test and its flag are the same as the other DRNN compensator's: |e| above
``diverge_residual`` × min(range of w, range of v) for ``diverge_steps`` steps, or u on
``command_limit``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .compensator import Compensator, predicted_travel
from .records import field, field_views, kernel_argument, record
from .slope_identifier import (
    IDENTIFIER_STATE,
    OneSidedSlopeIdentifier,
    advance_state,
    head_slope,
    head_uncertainty,
    hidden_layer,
    learn_sample,
    mean_slope,
    turning_point,
)

__all__ = ["ModelFreeDRNNCompensator", "BRANCHES"]

# the names of core.duhem's inverse moves, kept here: nothing of the Duhem model is imported
BRANCHES = ("hold", "natural", "reversal", "infeasible")
HOLD, NATURAL, REVERSAL, INFEASIBLE = range(4)

#: Live tunables, read by the kernel by name.
PARAMETERS = np.dtype([
    ("s_min", "f8"), ("move_max", "f8"), ("safety", "f8"), ("anticipate", "i8"), ("trust", "f8"),
    ("roll_step", "f8"), ("roll_steps", "i8"), ("command_limit", "f8"),
    ("diverge_residual", "f8"), ("diverge_steps", "i8"),
    ("correction", "f8"), ("span", "f8"), ("excitation", "f8"), ("excitation_steps", "i8"),
    ("quiet_steps", "i8"), ("correction_chatter", "f8"), ("v_noise", "f8"),
])

#: Step memory and the run-away test's statistics.
STATE = np.dtype([
    ("u_prev", "f8"),      # u(k−1): the applied command that produced v(k−1)
    ("v_prev", "f8"),      # v(k−1)
    ("u_command", "f8"),   # u(k): the command of the last step
    ("w", "f8"), ("w1", "f8"), ("w2", "f8"),   # w(k), w(k−1), w(k−2)
    ("w_sense", "f8"),     # sgn of the last non-zero w(k) − 2w(k−1) + w(k−2)
    ("w_quiet", "i8"),     # samples since it last changed sign
    ("dw_sense", "f8"),    # sgn of the last non-zero w(k) − w(k−1)
    ("dw_since", "i8"),    # samples since it last changed sign
    ("dw_gap", "i8"),      # samples between its last two changes of sign
    ("stepped", "i8"),     # 1: a command of ours is waiting for its v
    ("u_sent1", "f8"), ("u_sent2", "f8"),   # the two commands sent before u_command
    ("in_flight", "i8"),   # 1: the last v answered an earlier command; u_command is on its way
    ("latched", "f8"),     # σ of the reversal move u is on (0: none)
    ("branch", "i8"), ("y_s", "f8"), ("rise", "f8"), ("residual", "f8"),
    ("w_min", "f8"), ("w_max", "f8"), ("v_min", "f8"), ("v_max", "f8"), ("n_large", "i8"),
    # excitation: the span of u in the current block of excitation_steps samples, and the last
    ("block_low", "f8"), ("block_high", "f8"), ("block_steps", "i8"), ("last_span", "f8"),
    # the stride a sample is learnt over: its start and direction
    ("stride_u", "f8"), ("stride_v", "f8"), ("stride_sigma", "f8"),
])

RUNAWAY_RESIDUAL, RUNAWAY_COMMAND = 1, 2
STRIDE_SNR = 10.0
"""A stride is learnt once its expected change of v is this many times the noise on v."""
RESIDUAL_NOISE = 3.0
"""Residuals within this many times the noise on v are not corrected."""
REACH_SHARE = 0.25
"""A reversal move goes at most this share of the look-ahead's remaining reach per step. Near
the end of the negative slope the local inverse d/ŷ_s grows without bound, and a reach the
identifier overestimates then threw u past it in one step (Duhem α = 3 at sin 4t: v fell by
1.2 % of the range); in quarters, each step asks the identifier again from where u is."""
MIN_NEGATIVE_SAMPLES = 3
"""Negative-slope samples the identifier must have seen before a reversal move is made. A
missed turn of the thesis's Duhem loop crossed in a few large steps gives 9; with the turn
weighted (``slope_identifier``) one turn teaches the reversal's slope, and 10 here left the
second turn of a 0.4 rad/s sine unanticipated (its max |w − v| 0.44 against 0.03)."""


@njit(cache=True)
def roll_features(W_I, X_roll, sigma, u, v, u_turn, ident, phi):
    """The regressor at a point (u, v) of a virtual move in direction σ begun at ``u_turn``,
    into φ; the recurrent state X_roll then advances to it, as a real sample there would.

    The hidden state is the network's memory of the way the actuator has been moving
    (3.14–3.15). The identifier learnt a reversal's slopes from samples whose state had
    already turned with the motion, so a roll that kept the state of the motion before it
    asks the reversal head about features it never saw. On the thesis's Duhem loop (sin 0.4t)
    the rise of a reversal it predicted then ranged from 0.6 to 3.9 times the analytic R(ζ)
    (10th to 90th percentile); with the state advancing, from 1.09 to 1.53 times, median 1.13
    (``test_model_free``).
    """
    hidden_layer(W_I, X_roll, sigma, u, v, u_turn, ident, phi)
    X_roll[:] = phi[:X_roll.shape[0]]


@njit(cache=True)
def roll_change(W_I, W_o, X_id, phi, X_roll, ident, u, v, distance, step):
    """The identifier's change of v over a move of u by ``distance`` from (u, v): its slope
    integrated in steps of ``step`` (the last one partial), the recurrent state advancing."""
    sigma = 1.0 if distance > 0.0 else -1.0
    head = 0 if sigma > 0.0 else 1
    left = abs(distance)
    dv = 0.0
    X_roll[:] = X_id
    u_turn = turning_point(ident, sigma, u)
    while left > 0.0:
        h = min(step, left)
        roll_features(W_I, X_roll, sigma, u, v + dv, u_turn, ident, phi)
        dv += sigma * head_slope(W_o, head, phi, ident) * h
        u += sigma * h
        left -= h
    return dv


@njit(cache=True)
def look_ahead(W_I, W_o, P, X_id, phi, X_roll, ident, u, v, sigma, stop_slope, step, steps,
               trust):
    """Roll the identifier from (u, v) in direction σ until its slope reaches ``stop_slope``
    from below (σ·stop > 0 stops on ŷ_s >= stop_slope, the other sign on ŷ_s > stop_slope).

    The recurrent state advances along the roll (:func:`roll_features`). Returns (distance
    travelled by u, change of v, found). Unfound after ``steps`` steps, or where the
    identifier's uncertainty at the stopping point exceeds ``trust``.
    """
    head = 0 if sigma > 0.0 else 1
    dist = 0.0
    dv = 0.0
    X_roll[:] = X_id
    u_turn = turning_point(ident, sigma, u)
    for _ in range(steps):
        roll_features(W_I, X_roll, sigma, u, v, u_turn, ident, phi)
        s = head_slope(W_o, head, phi, ident)
        if s >= stop_slope:
            # the uncertainty costs n_h² a query: asked only where the answer is taken
            return dist, dv, head_uncertainty(P, head, phi, ident) <= trust
        u += sigma * step
        v += s * sigma * step
        dist += step
        dv += s * sigma * step
    return dist, dv, False


@njit(cache=True)
def trusted_slope(W_I, W_o, P, X_id, phi, ident, u, v, sigma, trust, fallback):
    """ŷ_s(σ) at (u, v), or ``fallback`` where the head's uncertainty exceeds ``trust``."""
    hidden_layer(W_I, X_id, sigma, u, v, turning_point(ident, sigma, u), ident, phi)
    head = 0 if sigma > 0.0 else 1
    if head_uncertainty(P, head, phi, ident) > trust:
        return fallback, False
    return head_slope(W_o, head, phi, ident), True


@njit(cache=True)
def solve_move(W_I, W_o, P, X_id, phi, X_roll, ident, u, v, sigma, d, step, steps, trust,
               fallback, longest):
    """How far u must move in direction σ for the identifier's v to change by d.

    Integrates v(u) = v + ∫ ŷ_s(σ) du through the identifier from (u, v) in steps of
    ``step`` until the change of v reaches d, the last step interpolated: for a small d it is
    the local inverse d/ŷ_s(σ); across a dead band (ŷ_s = 0) or the negative slope just after
    a reversal it is the whole way to where v reaches d. Where the identifier's uncertainty
    at the start exceeds ``trust``, the local move at the ``fallback`` slope is the answer;
    a crossing whose end is not trusted is not taken either. A crossing stops at ``longest``.
    The recurrent state advances along the roll (:func:`roll_features`). Returns (distance,
    found); unfound after ``steps`` steps, the distance is |d|/fallback.
    """
    head = 0 if sigma > 0.0 else 1
    dist = 0.0
    dv = 0.0                      # change of v so far, in the sense of d
    need = abs(d)
    X_roll[:] = X_id
    u_turn = turning_point(ident, sigma, u)
    for i in range(steps):
        roll_features(W_I, X_roll, sigma, u, v, u_turn, ident, phi)
        # the uncertainty costs n_h² a query: asked at the start and where the answer is taken
        if i == 0 and head_uncertainty(P, head, phi, ident) > trust:
            return need / fallback, False
        s = head_slope(W_o, head, phi, ident)
        if i == 0 and s >= 0.2 * mean_slope(ident):
            # a slope near the mean: the local inverse is the move (nothing to cross, and the
            # discrete Duhem model (4.2) moves by its start slope over any step)
            return need / s, True
        # d has the sign of σ here, so σ·s·step is this step's change of v towards d
        gain = s * step
        if gain > 0.0 and dv + gain >= need:
            if i > 0 and head_uncertainty(P, head, phi, ident) > trust:
                return need / fallback, False
            return dist + (need - dv) / s, True
        u += sigma * step
        v += sigma * gain
        dist += step
        dv += gain
        if dist >= longest:
            return longest, True     # as far as a crossing may go
    # the identifier sees no way to d within its reach: the cautious local move
    return need / fallback, False


@njit(cache=True)
def _sense(x):
    """sgn x, 0 for 0 and NaN."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
def command_step(W_I, W_o, P, X_id, phi, X_roll, ident_words, par_words, st_words, w):
    """u(k) for w(k) (module docstring, "One step k"); the branch and slope go into the state.

    The records come as one-element arrays and are indexed here, so numba writes through.
    """
    ident = ident_words.view(IDENTIFIER_STATE)[0]
    par, st = par_words.view(PARAMETERS)[0], st_words.view(STATE)[0]
    st.w2, st.w1, st.w = st.w1, st.w, w
    sense = _sense(w - 2.0 * st.w1 + st.w2)   # of the curvature; NaN without w(k−2): 0
    if sense != 0.0 and sense != st.w_sense:
        st.w_sense, st.w_quiet = sense, 0
    else:
        st.w_quiet += 1
    sense = _sense(w - st.w1)                 # of the motion: a reversal where it flips
    if sense != 0.0 and sense != st.dw_sense:
        st.dw_sense, st.dw_gap, st.dw_since = sense, st.dw_since, 0
    else:
        st.dw_since += 1
    st.w_min = min(st.w_min, w)
    st.w_max = max(st.w_max, w)
    st.stepped = 1
    u0, v0 = st.u_prev, st.v_prev
    if st.in_flight != 0:
        # the actuator answered an earlier command: ours is still on its way, so the move
        # starts where it will leave v (the identifier's slope over the gap), not where the
        # actuator is, which would drop its increment
        gap = st.u_command - u0
        v0 = v0 + roll_change(W_I, W_o, X_id, phi, X_roll, ident, u0, v0, gap,
                              par.roll_step * ident.theta)
        u0 = st.u_command
    st.u_sent2, st.u_sent1 = st.u_sent1, st.u_command
    if math.isfinite(st.w1):
        chatter = st.dw_gap < par.quiet_steps and st.dw_since < par.quiet_steps
        lam = par.correction_chatter if chatter else par.correction
        # a residual within the noise on v is not corrected (it is the noise's)
        r = st.w1 - v0
        r = 0.0 if abs(r) <= RESIDUAL_NOISE * par.v_noise else r - math.copysign(
            RESIDUAL_NOISE * par.v_noise, r)
        d = (w - st.w1) + lam * r
    else:
        d = w - v0
    if d == 0.0:
        st.branch, st.u_command = HOLD, u0
        return u0
    sd = 1.0 if d > 0.0 else -1.0
    # Where the identifier is not trusted, the largest slope seen stands in: a move of
    # d/max slope never overshoots, so the inner loop w -> v stays a stable first-order lag
    # (with the mean slope, y_s/k̂ reaches 2.5 on the Duhem loop and a fast controller
    # makes it oscillate).
    k_hat = max(ident.max_slope, par.s_min)
    step = par.roll_step * ident.theta
    # a move solved across a region of no or negative slope (beyond one integration step)
    # goes at most span·|d|/(largest slope seen): where the identifier is wrong about that
    # region, v is not thrown further than this
    crossing = par.span * abs(d) / k_hat
    natural, solved = solve_move(W_I, W_o, P, X_id, phi, X_roll, ident, u0, v0, sd, d, step,
                                 par.roll_steps, par.trust, k_hat, crossing)
    if natural > step:
        natural = min(natural, crossing)
    s_nat = abs(d) / natural if natural > 0.0 else k_hat
    # a reversal move only on an actuator that has been seen to move against its command
    # (elsewhere a negative slope is the identifier extrapolating), and from a state the
    # identifier knows: near a command limit it has never reached, a guessed reversal made
    # the loops of examples 7.1/7.2 at 1.4× their amplitude ring until the safe state; and
    # only for a smooth w, whose curvature has kept its sign for quiet_steps (ẇ²/(2|ẅ|) of
    # a sliding-mode controller's chattering w predicts a turning point every few samples)
    rev_ok = (par.anticipate != 0 and ident.negative_samples >= MIN_NEGATIVE_SAMPLES
              and solved and st.w_quiet >= par.quiet_steps)
    s_rev = 0.0
    if rev_ok:
        s_rev, rev_known = trusted_slope(W_I, W_o, P, X_id, phi, ident, u0, v0, -sd, par.trust,
                                         k_hat)
        rev_ok = rev_known and s_rev <= -par.s_min
    st.rise = 0.0
    take = False
    if rev_ok:
        reach, dv, _ = look_ahead(W_I, W_o, P, X_id, phi, X_roll, ident, u0, v0, -sd, -par.s_min,
                                  step, par.roll_steps, par.trust)
        st.rise = dv * sd
        # latched for the turning point it was made for: once w itself turns (σ flips) the
        # move has done its work, and holding it would turn u back against the new motion
        take = st.latched == sd
        # anticipation is for a v that follows w onto its turning point: with v away from w
        # by more than the rise (saturated, or after a miss) a turning point says nothing
        if not take and abs(w - v0) <= st.rise:
            travel = predicted_travel(w, st.w1, st.w2, sd)
            # travel 0: w already moves against σ (σ is the residual's sense then); its
            # turning point is behind it, not ahead
            take = 0.0 < travel <= (1.0 + par.safety) * st.rise + 1e-4
    if take:
        du, st.branch, st.y_s = -sd * min(abs(d / s_rev), REACH_SHARE * reach), REVERSAL, s_rev
    else:
        du, st.branch, st.y_s = sd * natural, NATURAL if solved else INFEASIBLE, s_nat
    st.latched = sd if take else 0.0
    du = min(par.move_max, max(-par.move_max, du))
    u = min(par.command_limit, max(-par.command_limit, u0 + du))
    st.u_command = u
    return u


@njit(cache=True)
def observe(W_I, W_o, P, X_id, phi, Pphi, ident_words, par_words, st_words, v, u, adapt):
    """learn(v(k), u(k)): the identifier's sample, the step memory, the run-away code (0: none)."""
    ident = ident_words.view(IDENTIFIER_STATE)[0]
    par, st = par_words.view(PARAMETERS)[0], st_words.view(STATE)[0]
    st.block_low = min(st.block_low, u)
    st.block_high = max(st.block_high, u)
    span = max(st.last_span, st.block_high - st.block_low)
    st.block_steps += 1
    if st.block_steps >= par.excitation_steps:
        st.last_span = st.block_high - st.block_low
        st.block_low = st.block_high = u
        st.block_steps = 0
    # a loop at rest teaches nothing: its dither, all at one state, would only walk the
    # weights along what it does not excite
    # a sample is a stride of moves in one direction whose change of v stands above the
    # noise on v: with v_noise = 0 every move is one
    du = u - st.u_prev
    if du != 0.0 and _sense(du) != st.stride_sigma:
        st.stride_u, st.stride_v, st.stride_sigma = st.u_prev, st.v_prev, _sense(du)
    stride = u - st.stride_u
    learning = adapt and span >= par.excitation * ident.theta
    above = abs(stride) * max(abs(mean_slope(ident)), par.s_min) >= STRIDE_SNR * par.v_noise
    if learning and above:
        learn_sample(W_I, W_o, P, X_id, phi, Pphi, ident, stride, st.stride_u, st.stride_v,
                     v - st.stride_v)
        st.stride_u, st.stride_v = u, v
    else:
        advance_state(W_I, X_id, phi, ident, du, st.u_prev, st.v_prev)
        if not learning:
            st.stride_u, st.stride_v = u, v
    st.u_prev, st.v_prev = u, v
    # v answered u: our last command (on time), one sent before it (late: ours is in flight),
    # or neither (a limit clipped it: the actuator's u is where the next move starts). Only
    # on a sample the loop learns from: a clipped command can equal an earlier one (moves
    # of move_max from −9 to −10 to −11 against a limit of −10), and the loop does not
    # adapt while the actuator is at its limit
    st.in_flight = 1 if (adapt and u != st.u_command
                         and (u == st.u_sent1 or u == st.u_sent2)) else 0
    st.v_min = min(st.v_min, v)
    st.v_max = max(st.v_max, v)
    if st.stepped == 0:
        return 0
    st.stepped = 0
    e = st.w - v
    st.residual = e
    if not adapt:
        return 0
    scale = max(min(st.w_max - st.w_min, st.v_max - st.v_min), 1e-3)
    if st.w_max - st.w_min > 1e-3 and abs(e) > par.diverge_residual * scale:
        st.n_large += 1
    else:
        st.n_large = 0
    if st.n_large > par.diverge_steps:
        return RUNAWAY_RESIDUAL
    if abs(st.u_command) >= par.command_limit:
        return RUNAWAY_COMMAND
    return 0


class ModelFreeDRNNCompensator(Compensator):
    """The default compensator: each command solved through an on-line DRNN identifier.

    Parameters
    ----------
    n_hidden : int
        Hidden neurons of the identifier, >= 1.
    s_min : float
        Smallest |slope| a move is solved with, > 0.
    trust : float
        Largest identifier uncertainty (φᵀPφ/(p0 φᵀφ)) at which its slope is used, in (0, 1].
    anticipate, safety, quiet_steps : bool, float, int
        Turn u before a turning point of w (module docstring); safety >= 0; only once the
        curvature of w has kept its sign for quiet_steps >= 0 samples (also the window of
        the chatter test that picks correction_chatter).
    v_noise : float
        Standard deviation of the noise on the measured v, >= 0 (module docstring).
    roll_step, roll_steps : float, int
        Look-ahead step (× Θ) and largest number of steps.
    move_max : float
        Largest command change per step, > 0.
    command_limit : float
        |u| is clipped to this, > 0.
    diverge_residual, diverge_steps : float, int
        Run-away test (module docstring).
    forgetting, p0, seed : float, float, int
        The identifier's least-squares forgetting, initial covariance and weight seed.
    input_scale : float
        Initial Θ of the identifier's inputs, > 0 (it grows to the largest |u|, |v| seen).
    correction, correction_chatter : float
        λ, the share of the last residual a move corrects, for a smooth and for a chattering
        w, in (0, 1] (module docstring).
    span : float
        A move solved across a dead band or a negative slope goes at most span·|d|/k_max, > 0.
    excitation, excitation_steps : float, int
        The identifier learns only while u spans excitation·Θ over the current and the last
        block of excitation_steps samples; excitation >= 0, excitation_steps >= 1.
    """

    name = "drnn"
    learning_rule = "model_free"

    def __init__(self, n_hidden: int = 16, s_min: float = 0.02, trust: float = 0.02,
                 anticipate: bool = True, safety: float = 0.3, roll_step: float = 0.01,
                 roll_steps: int = 64, move_max: float = 1.0, command_limit: float = 1e3,
                 diverge_residual: float = 0.5, diverge_steps: int = 200,
                 forgetting: float = 0.99999, p0: float = 100.0, seed: int = 0,
                 input_scale: float = 4.0, correction: float = 0.5, span: float = 2.0,
                 excitation: float = 0.002, excitation_steps: int = 250,
                 quiet_steps: int = 100, correction_chatter: float = 0.1,
                 v_noise: float = 0.0) -> None:
        self.identifier = OneSidedSlopeIdentifier(n_hidden, theta=input_scale,
                                                  forgetting=forgetting, p0=p0, seed=seed)
        self._par = record(PARAMETERS)
        self._st = record(STATE)
        self._par_words, self._st_words = kernel_argument(self._par), kernel_argument(self._st)
        self._fields = field_views(self._par)   # what the live parameters read and write
        self._phi = np.empty(self.identifier.n_features)   # the regressor φ of a query
        self._X_roll = np.empty(self.identifier.n_hidden)
        self._Pphi = np.empty(self.identifier.n_features)
        for name, value in (("s_min", s_min), ("trust", trust), ("safety", safety),
                            ("roll_step", roll_step), ("roll_steps", roll_steps),
                            ("move_max", move_max), ("command_limit", command_limit),
                            ("diverge_residual", diverge_residual),
                            ("diverge_steps", diverge_steps), ("anticipate", anticipate),
                            ("correction", correction), ("span", span),
                            ("excitation", excitation), ("excitation_steps", excitation_steps),
                            ("quiet_steps", quiet_steps),
                            ("correction_chatter", correction_chatter),
                            ("v_noise", v_noise)):
            setattr(self, name, value)
        self.reset()

    # -- live parameters: kept in the kernel's record, checked as they are set
    s_min = field("smallest |slope| a move is solved with", low=0.0, low_open=True)
    trust = field("largest uncertainty at which a slope is used", low=0.0, high=1.0,
                  low_open=True)
    safety = field("anticipation margin", low=0.0)
    anticipate = field("turn u before a turning point of w", kind=bool)
    roll_step = field("look-ahead step, × Θ", low=0.0, low_open=True)
    roll_steps = field("look-ahead steps", low=0, low_open=True, kind=int)
    move_max = field("largest command change per step", low=0.0, low_open=True)
    command_limit = field("|u| is clipped to this", low=0.0, low_open=True)
    diverge_residual = field("run-away test: residual fraction", low=0.0, low_open=True)
    diverge_steps = field("run-away test: steps above it", low=0, low_open=True, kind=int)
    correction = field("share of the last residual corrected per step", low=0.0, high=1.0,
                       low_open=True)
    correction_chatter = field("the same behind a chattering w", low=0.0, high=1.0,
                               low_open=True)
    v_noise = field("standard deviation of the noise on the measured v", low=0.0)
    span = field("a solved move is at most span·|d|/k̂", low=0.0, low_open=True)
    excitation = field("learning needs u to span this share of Θ over the last block",
                       low=0.0)
    excitation_steps = field("samples in a block", low=0, low_open=True, kind=int)
    quiet_steps = field("w is smooth once its curvature has kept its sign this long, and "
                        "chatters while its reversals come faster", low=0, kind=int)

    def reset(self) -> None:
        self.identifier.reset()
        self._st[:] = 0
        st = self._st[0]
        st["w"] = st["w1"] = st["w2"] = math.nan   # no w history: no look-ahead yet
        st["dw_gap"] = st["dw_since"] = 1 << 40      # no reversal of w seen: not chattering
        st["y_s"] = 1.0
        st["w_min"] = st["v_min"] = st["block_low"] = math.inf
        st["w_max"] = st["v_max"] = st["block_high"] = -math.inf
        self._u = 0.0      # u(k) of the last step, kept in Python for learn()
        self.diverged = False
        self.diverge_reason = ""
        self.n_nonfinite = 0

    @property
    def u(self) -> float:
        return float(self._st[0]["u_command"])

    @property
    def residual(self) -> float:
        return float(self._st[0]["residual"])

    def step(self, w: float) -> float:
        w = float(w)
        if not math.isfinite(w):
            self.n_nonfinite += 1
            self._st[0]["stepped"] = 0
            return self._u
        idf = self.identifier
        self._u = command_step(idf.W_I, idf.W_o, idf.P, idf.X, self._phi, self._X_roll,
                               idf.state_words, self._par_words, self._st_words, w)
        return self._u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        v = float(v)
        if not math.isfinite(v):
            self.n_nonfinite += 1
            return
        applied = float(u) if u is not None and math.isfinite(u) else self._u
        idf = self.identifier
        code = observe(idf.W_I, idf.W_o, idf.P, idf.X, self._phi, self._Pphi, idf.state_words,
                       self._par_words, self._st_words, v, applied, bool(adapt))
        if code == 0:
            return
        st = self._st[0]
        if code == RUNAWAY_RESIDUAL:
            self._diverge(f"|w − v| = {abs(st['residual']):.3g} above {self.diverge_residual:g} × "
                          f"the range for {int(st['n_large'])} steps")
        elif code == RUNAWAY_COMMAND:
            self._diverge(f"u = {st['u_command']:.3g} on the command limit {self.command_limit:g}")

    def _diverge(self, reason: str) -> None:
        self.diverged = True
        self.diverge_reason = reason

    def diagnostics(self) -> dict:
        st = self._st[0]
        return {"residual": float(st["residual"]), "u": float(st["u_command"]),
                "diverged": self.diverged, "y_s": float(st["y_s"]),
                "branch": BRANCHES[int(st["branch"])], "reversal_rise": float(st["rise"]),
                "mean_slope": self.identifier.mean_slope, "samples": self.identifier.samples,
                "nonfinite_inputs": self.n_nonfinite}

    def state_dict(self) -> dict:
        d = {f"identifier.{k}": v for k, v in self.identifier.state_dict().items()}
        st = self._st[0]
        d["memory"] = np.array([st["u_prev"], st["v_prev"], st["u_command"]])
        return d

    def load_state_dict(self, state: dict) -> None:
        prefix = "identifier."
        self.identifier.load_state_dict({k[len(prefix):]: v for k, v in state.items()
                                         if k.startswith(prefix)})
        mem = np.array(state.get("memory", (0.0, 0.0, 0.0)), dtype=float)
        if mem.shape != (3,) or not np.all(np.isfinite(mem)):
            raise ValueError(f"memory must be 3 finite values, got {mem!r}")
        st = self._st[0]
        st["u_prev"], st["v_prev"], st["u_command"] = mem
        st["stride_sigma"] = 0.0      # the next move starts a stride
        self._u = float(mem[2])
