"""Build the core's step objects from validated node parameters.

The ROS nodes and ``hysteresis-control simulate`` both call these, so a YAML file
means the same loop in both.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from hysteresis_control.core.references import FadeIn, Reference, Transition, make_reference

if TYPE_CHECKING:
    from hysteresis_control.core.hysteresis import HystereticActuator
    from hysteresis_control.core.plant import DiscreteTransferFunction

__all__ = ["build_actuator", "build_plant", "build_reference", "build_controller",
           "build_compensator", "build_drnn", "build_identifier", "build_loop", "set_live",
           "fit_reference", "retune_reference"]

_REFERENCE_FIELDS = {
    "sine": ("amplitude", "omega", "offset"),
    "triangle": ("amplitude", "omega", "offset"),
    "modulated_sine": ("amplitude", "omega", "modulation_omega", "modulation_depth"),
    "sum_of_sines": ("amplitude", "weights", "omegas"),
    "smoothed_steps": ("levels", "dwell", "rise"),
    "chirp": ("amplitude", "f0", "f1", "duration"),
    "band_limited_random": ("amplitude", "bandwidth", "components", "seed"),
}


def build_actuator(p: Mapping[str, Any]) -> HystereticActuator:
    """The actuator of ``actuator_plant``: model plus the command limits it enforces itself."""
    # the numba-backed modules load on first use: a bag reader asks only for the reference
    from hysteresis_control.core.hysteresis import (
        Backlash,
        DuhemHysteresis,
        Limits,
        PrandtlIshlinskii,
    )

    guard = {"command_limits": Limits(p["actuator.command_min"], p["actuator.command_max"]),
             "slew_limit": p["actuator.slew_limit"]}
    model = p["actuator.model"]
    if model == "duhem":
        return DuhemHysteresis(p["actuator.alpha"], p["actuator.c"], p["actuator.b1"],
                               v0=p["actuator.v0"], **guard)
    if model == "backlash":
        return Backlash(p["actuator.backlash_width"], p["actuator.backlash_slope"],
                        p["actuator.initial_contact"], **guard)
    return PrandtlIshlinskii(p["actuator.pi_thresholds"], p["actuator.pi_weights"], **guard)


def build_plant(p: Mapping[str, Any]) -> DiscreteTransferFunction:
    from hysteresis_control.core.plant import DiscreteTransferFunction

    if p["plant.continuous"]:
        return DiscreteTransferFunction.from_continuous(p["plant.numerator"],
                                                        p["plant.denominator"], p["ts"])
    return DiscreteTransferFunction(p["plant.numerator"], p["plant.denominator"],
                                    delay=p["plant.delay"], gain=p["plant.gain"])


def build_reference(p: Mapping[str, Any]) -> Reference:
    kind = p["reference.kind"]
    ref = make_reference(kind, **{f: p[f"reference.{f}"] for f in _REFERENCE_FIELDS[kind]})
    return FadeIn(ref, p["reference.fade_in"]) if p["reference.fade_in"] > 0 else ref


def retune_reference(running: Reference, p: Mapping[str, Any], t: float) -> Reference:
    """The reference of ``p`` that a running loop at time ``t`` changes to: blended in from
    ``running`` over ``reference.fade_in`` s (:class:`~hysteresis_control.core.references.
    Transition`), at once if that is 0."""
    target = build_reference(p)
    if p["reference.fade_in"] <= 0.0:
        return target
    return Transition(running, target, start=t, duration=p["reference.fade_in"])


def _section(p: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """``prefix.name`` parameters as constructor keywords ``name``."""
    return {k[len(prefix) + 1:]: v for k, v in p.items() if k.startswith(prefix + ".")}


def fit_reference(p: Mapping[str, Any], live: bool = False) -> tuple[dict[str, Any], float, str]:
    """The reference of ``gnnc_controller`` against its lattice and the tracking bound.

    The reference's envelope (:func:`~hysteresis_control.core.safety.reference_envelope`:
    |x_d| and its backward differences up to the plant order, over a period after the
    fade-in, or 600 s of an acyclic one) must stay in the GNNC's region A_d. Beyond it,
    ``safety.envelope: resize`` grows ``gnnc.region_nodes`` to hold it (not ``live``: the
    lattice of a running loop cannot change), else a :class:`ValueError` names the parameters.

    Returns
    -------
    tuple
        The parameters (``gnnc.region_nodes`` sized), the tracking bound (``safety.tracking_bound``
        or 5 % of the reference's range) and what to log ('' if nothing).
    """
    from hysteresis_control.core import safety

    reference = build_reference(p)
    order = p["gnnc.order"]
    window = safety.envelope_window(reference, lead_in=p["reference.fade_in"])
    envelope = safety.reference_envelope(reference, order, p["ts"], *window)
    bound = p["safety.tracking_bound"] or safety.default_tracking_bound(envelope)
    if p["controller.kind"] != "gnnc":
        return dict(p), bound, ""
    controller = build_controller(p)
    outside = safety.region_violations(envelope, controller.design_region)
    if not outside:
        return dict(p), bound, ""
    sized = safety.region_for(envelope, controller.lattice.region_nodes, controller.lattice.delta,
                              controller.psi)
    what = "; ".join(f"max |x_d^({j})| = {peak:.4g} > {limit:.4g}" for j, peak, limit in outside)
    if live or p["safety.envelope"] == "refuse":
        raise ValueError(
            f"the reference leaves the GNNC lattice's region A_d ({what}): lower "
            f"reference.amplitude "
            f"or its speed (reference.omega, ...), or set gnnc.region_nodes to {list(sized)}"
            + ("" if live else " (or safety.envelope: resize)"))
    p = {**p, "gnnc.region_nodes": tuple(float(m) for m in sized)}
    size = build_controller(p).lattice.size
    return p, bound, (f"the reference leaves the GNNC lattice's region A_d ({what}): "
                      f"gnnc.region_nodes "
                      f"sized to {list(sized)} ({size} nodes) to hold it (safety.envelope: resize)")


def build_controller(p: Mapping[str, Any]):
    """The tracking controller of ``gnnc_controller``: GNNC (chapter 6) or the PID baseline."""
    if p["controller.kind"] == "pid":
        from hysteresis_control.core.baselines import PIDController
        return PIDController(ts=p["ts"], **_section(p, "pid"))
    from hysteresis_control.core.gnnc import GaussianNetworkController
    kw = _section(p, "gnnc")
    kw["region_nodes"] = tuple(int(m) for m in kw["region_nodes"])
    if len(kw["region_nodes"]) == 1:
        kw["region_nodes"] = kw["region_nodes"] * kw["order"]
    return GaussianNetworkController(ts=p["ts"], **kw)


def set_live(component: Any, name: str, value: Any) -> None:
    """Apply a live parameter ``section.attribute`` to its step object; effective next step.

    ``fallback.*`` belongs to the supervisor, everything else to the object it wraps.
    """
    section, attribute = name.split(".", 1)
    if section == "fallback":
        setattr(component, f"fallback_{attribute}", value)
    else:
        setattr(getattr(component, "inner", component), attribute, value)


def build_compensator(p: Mapping[str, Any]):
    """The inverse compensator of ``drnn_compensator``."""
    kind = p["compensator.kind"]
    if kind == "none":
        from hysteresis_control.core.inverse import PassThrough
        return PassThrough()
    if kind == "duhem_inverse":
        from hysteresis_control.core.inverse import DuhemInverse
        return DuhemInverse(p["inverse.alpha"], p["inverse.c"], p["inverse.b1"])
    if kind == "pi_inverse":
        from hysteresis_control.core.inverse_pi import PrandtlIshlinskiiInverse
        return PrandtlIshlinskiiInverse(p["inverse.pi_thresholds"], p["inverse.pi_weights"])
    if kind == "backlash_inverse":
        from hysteresis_control.core.inverse_backlash import BacklashInverse
        return BacklashInverse(p["inverse.backlash_width"], p["inverse.backlash_slope"],
                               p["inverse.initial_contact"])
    if kind == "gain_matched":
        from hysteresis_control.core.gain_matched import GainMatchedPassThrough
        return GainMatchedPassThrough(slope=p["gain_matched.slope"] or None)  # 0: fitted on line
    from hysteresis_control.core.supervisor import SupervisedCompensator
    return SupervisedCompensator(build_drnn(p),
                                 holdoff_steps=max(1, round(p["fallback.holdoff"] / p["ts"])),
                                 fallback_gain=p["fallback.gain"])


def build_drnn(p: Mapping[str, Any]):
    """The DRNN compensator of ``drnn.learning_rule``, from the ``drnn.*`` parameters it uses."""
    rule = p["drnn.learning_rule"]
    monitor = {k: p[f"drnn.{k}"] for k in ("command_limit", "diverge_residual", "diverge_steps")}
    if rule == "model_free":
        from hysteresis_control.core.model_free import ModelFreeDRNNCompensator
        return ModelFreeDRNNCompensator(
            n_hidden=p["drnn.identifier_hidden"], s_min=p["drnn.s_min"], trust=p["drnn.trust"],
            anticipate=p["drnn.reversal_look_ahead"], safety=p["drnn.safety"],
            move_max=p["drnn.move_max"], correction=p["drnn.correction"],
            correction_chatter=p["drnn.correction_chatter"], v_noise=p["drnn.v_noise"],
            excitation=p["drnn.excitation"],
            excitation_steps=max(1, round(p["drnn.excitation_window"] / p["ts"])),
            quiet_steps=round(p["drnn.look_ahead_quiet"] / p["ts"]),
            forgetting=p["drnn.forgetting"], input_scale=p["drnn.input_scale"], **monitor)
    if rule == "identifier":
        from hysteresis_control.core.identifier_compensator import IdentifierDRNNCompensator
        return IdentifierDRNNCompensator(
            n_hidden=p["drnn.n_hidden"], identifier_hidden=p["drnn.identifier_hidden"],
            theta=p["drnn.input_scale"], mu=min(p["drnn.mu"], 1.0),
            init_weight=p["drnn.init_weight"], weight_limit=p["drnn.weight_limit"],
            du_max=p["drnn.du_max"], **monitor)
    from hysteresis_control.core.drnn_compensator import DRNNCompensator
    kw = {k: v for k, v in _section(p, "drnn").items()
          if k not in ("learning_rule", "identifier_hidden", "trust", "s_min", "input_scale",
                       "forgetting", "correction", "correction_chatter", "v_noise", "move_max",
                       "reversal_look_ahead",
                       "look_ahead_quiet", "excitation", "excitation_window")}
    # the Duhem-parametric rule keeps its historical internal name
    return DRNNCompensator(learning_rule="normalised" if rule == "duhem_rls" else rule, **kw)


def build_identifier(p: Mapping[str, Any]):
    """The on-line DRNN identifier of ``drnn_identifier`` (DRNNI, chapter 4)."""
    from hysteresis_control.core.drnn import DRNNIdentifier
    return DRNNIdentifier(variant=p["identifier.variant"], n_hidden=p["identifier.n_hidden"],
                          theta=p["identifier.theta"], learning_rate=p["identifier.learning_rate"],
                          mu=p["identifier.mu"], spread_input_weights=False)


def build_loop(params: Mapping[str, Mapping[str, Any]]):
    """The in-process loop of a whole parameter file (``{node: values}``, see
    ``params.node_parameters``)."""
    from hysteresis_control.core.simulator import ClosedLoop

    plant_p = params["actuator_plant"]
    ctrl_p, bound, note = fit_reference(params["gnnc_controller"])
    if note:
        logging.getLogger("hysteresis_control").warning(note)
    return ClosedLoop(build_controller(ctrl_p), build_compensator(params["drnn_compensator"]),
                      build_actuator(plant_p), build_plant(plant_p), build_reference(ctrl_p),
                      ts=plant_p["ts"], tracking_bound=bound)
