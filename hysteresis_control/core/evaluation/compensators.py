"""The compensators ``evaluate`` compares, resolved at run time through one registry.

Each entry is a factory ``(actuator, nodes) -> Compensator``: ``actuator`` is the (fresh)
actuator the compensator will drive, ``nodes`` the validated parameters of every node of the
case (``params.node_parameters``). A compensator the package cannot build here — a learning
rule or model that has not landed, or no exact inverse for this actuator — raises
:class:`Unavailable`, and the report says so instead of failing.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from hysteresis_control.core.compensator import Compensator
from hysteresis_control.core.hysteresis import HystereticActuator

__all__ = ["Unavailable", "Factory", "COMPENSATORS", "LEARNED", "make_compensator"]

Nodes = Mapping[str, Mapping[str, Any]]
Factory = Callable[[HystereticActuator, Nodes], Compensator]


class Unavailable(LookupError):
    """This compensator cannot be built for this case; the message says why."""


def _drnn(*rules: str, **options: Any) -> Factory:
    """The ``drnn_compensator`` of the case with ``compensator.kind: drnn`` and the first of
    ``rules`` that ``drnn.learning_rule`` accepts (none given: the configured rule);
    ``options`` set ``drnn.<name>`` parameters."""
    def make(actuator: HystereticActuator, nodes: Nodes) -> Compensator:
        from hysteresis_control.params import spec_for

        overrides: dict[str, Any] = {"compensator.kind": "drnn",
                                     **{f"drnn.{k}": v for k, v in options.items()}}
        if rules:
            accepted = [r for r in rules if r in spec_for("drnn_compensator",
                                                          "drnn.learning_rule").choices]
            if not accepted:
                raise Unavailable(f"drnn.learning_rule has no {' or '.join(rules)} yet")
            overrides["drnn.learning_rule"] = accepted[0]
        return _from_parameters(nodes, overrides)
    return make


def _from_parameters(nodes: Nodes, overrides: Mapping[str, Any]) -> Compensator:
    """``build.build_compensator`` of the case's compensator parameters with ``overrides``."""
    from hysteresis_control import build
    from hysteresis_control.params import ParameterError, validate

    try:
        p = validate("drnn_compensator", {**nodes["drnn_compensator"], **overrides})
    except ParameterError as exc:
        raise Unavailable(str(exc)) from None
    return build.build_compensator(p)


def _exact(actuator: HystereticActuator, nodes: Nodes) -> Compensator:
    """The exact inverse of the actuator model in use, with its parameters."""
    try:
        from hysteresis_control.core.actuator_baselines import exact_inverse_for
    except ImportError as exc:
        raise Unavailable(f"no exact inverses in the core ({exc})") from None
    try:
        return exact_inverse_for(actuator)
    except TypeError as exc:
        raise Unavailable(str(exc)) from None


def _gain_matched(actuator: HystereticActuator, nodes: Nodes) -> Compensator:
    """u = w / k, k the mean slope of the actuator model (its large loops' average branch)."""
    try:
        from hysteresis_control.core.actuator_baselines import mean_slope
        from hysteresis_control.core.gain_matched import GainMatchedPassThrough
    except ImportError as exc:
        raise Unavailable(f"no gain-matched pass-through in the core ({exc})") from None
    return GainMatchedPassThrough(slope=mean_slope(actuator))


def _none(actuator: HystereticActuator, nodes: Nodes) -> Compensator:
    return _from_parameters(nodes, {"compensator.kind": "none"})


#: label -> factory, in the report's column order. ``drnn`` is the package's default rule.
COMPENSATORS: dict[str, Factory] = {
    "drnn": _drnn(),
    "model_free": _drnn("model_free"),
    "no_look_ahead": _drnn("model_free", reversal_look_ahead=False),
    "identifier": _drnn("identifier"),
    "thesis": _drnn("thesis"),
    "duhem_rls": _drnn("duhem_rls"),
    "exact": _exact,
    "gain_matched": _gain_matched,
    "none": _none,
}
#: The learning compensators the targets are evaluated for.
LEARNED = ("drnn", "model_free", "no_look_ahead", "identifier", "thesis", "duhem_rls")


def make_compensator(label: str, actuator: HystereticActuator, nodes: Nodes) -> Compensator:
    """The compensator ``label`` of :data:`COMPENSATORS` for this case; :class:`Unavailable`
    if it cannot be built, ValueError for an unknown label."""
    try:
        factory = COMPENSATORS[label]
    except KeyError:
        raise ValueError(f"unknown compensator {label!r}; choose from "
                         f"{', '.join(COMPENSATORS)}") from None
    return factory(actuator, nodes)
