"""Simulator speed on examples 7.1–7.4: steps/s and × real time (target >= 100×).

Run: ``.venv/bin/python benchmarks/bench_simulator.py [seconds]``. Prints one line per
(example, compensator) and the per-component cost of one step.
"""

from __future__ import annotations

import math
import sys
import time
import timeit

from hysteresis_control.core.gnnc import GaussianNetworkController
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.core.plant import EXAMPLE_PLANTS, DiscreteTransferFunction
from hysteresis_control.core.simulator import ClosedLoop, DivergenceError
from hysteresis_control.tools.reproduce.chapter7 import (EXAMPLES, THESIS_NETWORK, FadeIn,
                                                         _compensator)

TS = 1e-3


def bench_loop(example: str, compensator: str, seconds: float) -> tuple[float, str]:
    """Steps per second of a ClosedLoop run of the tuned example (after warm-up), and a note.

    A run that diverges is timed up to the divergence and noted.
    """
    ex = EXAMPLES[example]
    num, den, delay, gain = EXAMPLE_PLANTS[ex.plant]

    def make():
        ctrl = GaussianNetworkController(order=ex.order, **THESIS_NETWORK,
                                         **{**ex.thesis_gains, **ex.tuned_gains})
        return ClosedLoop(ctrl, _compensator(compensator), DuhemHysteresis(),
                          DiscreteTransferFunction(num, den, delay, gain),
                          FadeIn(ex.reference(), 2.0), ts=TS)

    make().run(duration=0.1)  # numba compile / cache load outside the timing
    loop = make()
    t0 = time.perf_counter()
    try:
        steps, note = loop.run(duration=seconds).steps, ""
    except DivergenceError as err:
        steps, note = err.trajectory.steps, f"(diverged at t = {err.step * TS:.3f} s)"
    return steps / (time.perf_counter() - t0), note


def bench_controller(order: int, n: int = 20000) -> float:
    """Microseconds per GNNC step on a sine."""
    ctrl = GaussianNetworkController(order=order)
    k = [0]

    def step():
        k[0] += 1
        t = k[0] * TS
        ctrl.step(math.sin(t), 0.999 * math.sin(t))
    step()
    return timeit.timeit(step, number=n) / n * 1e6


def main(seconds: float = 20.0) -> None:
    print(f"GNNC step: n=2 {bench_controller(2):.2f} us, n=3 {bench_controller(3):.2f} us "
          "(includes the sin() calls of the harness)")
    print(f"{'example':8} {'compensator':14} {'steps/s':>10} {'x real time':>12}")
    for example in EXAMPLES:
        for comp in ("none", "exact_inverse", "drnn"):
            rate, note = bench_loop(example, comp, seconds)
            print(f"{example:8} {comp:14} {rate:10.0f} {rate * TS:12.1f} {note}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 20.0)
