"""``composed_loop``: the three loop nodes in one process on one executor.

Each node reads its own section of the parameter file, exactly as when started
separately; only the process boundary is gone, which saves the context switches of
three processes on a two-core machine.
"""

from __future__ import annotations

from hysteresis_control.nodes.actuator_plant import ActuatorPlant
from hysteresis_control.nodes.base import run_nodes
from hysteresis_control.nodes.drnn_compensator import DRNNCompensatorNode
from hysteresis_control.nodes.gnnc_controller import GNNCController

__all__ = ["main"]


def main(args: list[str] | None = None) -> int:
    return run_nodes([GNNCController, DRNNCompensatorNode, ActuatorPlant], args)


if __name__ == "__main__":
    raise SystemExit(main())
