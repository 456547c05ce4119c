"""Build the core's step objects from validated node parameters.

The ROS nodes and ``hysteresis-control simulate`` both call these, so a YAML file
means the same loop in both.
"""

from __future__ import annotations

from typing import Any, Mapping

from hysteresis_control.core.hysteresis import (Backlash, DuhemHysteresis, HystereticActuator,
                                                Limits, PrandtlIshlinskii)
from hysteresis_control.core.plant import DiscreteTransferFunction
from hysteresis_control.core.references import Reference, make_reference

__all__ = ["build_actuator", "build_plant", "build_reference"]

_REFERENCE_FIELDS = {
    "sine": ("amplitude", "omega"),
    "sum_of_sines": ("amplitude", "weights", "omegas"),
    "smoothed_steps": ("levels", "dwell", "rise"),
    "chirp": ("amplitude", "f0", "f1", "duration"),
    "band_limited_random": ("amplitude", "bandwidth", "components", "seed"),
}


def build_actuator(p: Mapping[str, Any]) -> HystereticActuator:
    """The actuator of ``actuator_plant``: model plus the command limits it enforces itself."""
    limits = Limits(p["actuator.command_min"], p["actuator.command_max"])
    model = p["actuator.model"]
    if model == "duhem":
        return DuhemHysteresis(p["actuator.alpha"], p["actuator.c"], p["actuator.b1"],
                               v0=p["actuator.v0"], command_limits=limits)
    if model == "backlash":
        return Backlash(p["actuator.backlash_width"], p["actuator.backlash_slope"],
                        p["actuator.initial_contact"], command_limits=limits)
    return PrandtlIshlinskii(p["actuator.pi_thresholds"], p["actuator.pi_weights"],
                             command_limits=limits)


def build_plant(p: Mapping[str, Any]) -> DiscreteTransferFunction:
    if p["plant.continuous"]:
        return DiscreteTransferFunction.from_continuous(p["plant.numerator"], p["plant.denominator"], p["ts"])
    return DiscreteTransferFunction(p["plant.numerator"], p["plant.denominator"],
                                    delay=p["plant.delay"], gain=p["plant.gain"])


def build_reference(p: Mapping[str, Any]) -> Reference:
    kind = p["reference.kind"]
    return make_reference(kind, **{f: p[f"reference.{f}"] for f in _REFERENCE_FIELDS[kind]})
