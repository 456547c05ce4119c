"""``composed_loop``: the three loop nodes in one process on one executor.

Each node reads its own section of the parameter file, exactly as when started
separately; only the process boundary is gone. The loop's edges (y, w, u, v, u_applied)
go from node to node through a :class:`~hysteresis_control.nodes.local_bus.LocalBus`
instead of through DDS and back; DDS still carries every topic to any other listener.
"""

from __future__ import annotations

from functools import partial

from hysteresis_control.nodes.actuator_plant import ActuatorPlant
from hysteresis_control.nodes.base import run_nodes
from hysteresis_control.nodes.drnn_compensator import DRNNCompensatorNode
from hysteresis_control.nodes.gnnc_controller import GNNCController
from hysteresis_control.nodes.local_bus import LocalBus

__all__ = ["main"]


def main(args: list[str] | None = None) -> int:
    bus = LocalBus()
    return run_nodes(
        [partial(cls, bus=bus) for cls in (GNNCController, DRNNCompensatorNode, ActuatorPlant)],
        args,
        doc=__doc__,
    )


if __name__ == "__main__":
    raise SystemExit(main())
