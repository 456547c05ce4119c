"""The in-process loop with every command applied one tick late: what a real-time round trip
longer than a period does to a loop (docs/realtime.md, "Late commands").

One step k as the real-time nodes take it, with the command the plant applies at tick k
being u(k − d): the controller turns y(k) into w(k) and adapts, the compensator turns w(k)
into u(k), the actuator applies u(k − d), and the compensator learns v(k) with the command
the actuator applied (``learn(v, u_applied)``, as ``drnn_compensator`` does in real time).
``--delay 0`` is the simulator's loop; ``--own-command`` lets the compensator learn v with
its own last command instead (``learn(v)``).

    python benchmarks/delay_sim.py [--config example_7_3.yaml] [--compensator none] [--delay 1]
                                   [--own-command]

Prints max |y − x_d| and max |w| per second of loop time.
"""

from __future__ import annotations

import argparse
import math
from collections import deque

import numpy as np

from hysteresis_control import build
from hysteresis_control.params import config_dir, node_parameters


def run(config: str, compensator: str | None, delay: int, seconds: float,
        own_command: bool = False) -> np.ndarray:
    """Rows (|y − x_d|, |w|) of each step until ``seconds`` or |y| > 1e3."""
    params = node_parameters(config_dir() / config)
    ctrl_p, _, _ = build.fit_reference(dict(params["gnnc_controller"]))
    comp_p = dict(params["drnn_compensator"])
    if compensator:
        comp_p["compensator.kind"] = compensator
    plant_p = params["actuator_plant"]
    controller, comp = build.build_controller(ctrl_p), build.build_compensator(comp_p)
    actuator, plant = build.build_actuator(plant_p), build.build_plant(plant_p)
    reference, ts = build.build_reference(ctrl_p), plant_p["ts"]
    in_flight = deque([0.0] * delay)   # commands sent, not yet applied
    rows = []
    for k in range(round(seconds / ts)):
        x_d, y = float(reference.value(k * ts)), plant.output
        w = controller.step(x_d, y, True)
        in_flight.append(comp.step(w))
        v = actuator.step(in_flight.popleft())
        plant.step(v)
        comp.learn(v, None if own_command else actuator.u_applied, adapt=True)
        rows.append((abs(y - x_d), abs(w)))
        if not math.isfinite(y) or abs(y) > 1e3:
            break
    return np.array(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="example_7_3.yaml", help="a file in config/")
    parser.add_argument("--compensator", default=None,
                        help="compensator.kind (default: the file's)")
    parser.add_argument("--delay", type=int, default=1, help="ticks between sending and applying")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--own-command", action="store_true",
                        help="learn v with the compensator's own last command, not u_applied")
    args = parser.parse_args()
    rows = run(args.config, args.compensator, args.delay, args.seconds, args.own_command)
    for s in range(0, len(rows), 1000):
        print(f"{s // 1000:3d} s  max |e| {rows[s:s + 1000, 0].max():.3g}  "
              f"max |w| {rows[s:s + 1000, 1].max():.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
