"""Simulator speed on examples 7.1–7.4: steps/s and × real time (target >= 100×, <= 10 µs/step).

Run: ``.venv/bin/python benchmarks/bench_simulator.py [seconds]``. Each example is built from
its config file exactly as ``hysteresis-control simulate`` and the nodes build it
(``build.build_loop(params.node_parameters(path))``, DRNN compensator), warmed up (numba
compile / cache load), then timed with ``perf_counter`` over ``seconds`` simulated (>= 20).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from hysteresis_control import build, params
from hysteresis_control.core.simulator import DivergenceError

CONFIG = Path(__file__).resolve().parent.parent / "config"
EXAMPLES = ("7.1", "7.2", "7.3", "7.4")


def bench_example(example: str, seconds: float) -> tuple[float, float, str]:
    """(steps/s, × real time, note) of a run of config/example_7_x.yaml after a warm-up."""
    p = params.node_parameters(CONFIG / f"example_{example.replace('.', '_')}.yaml")
    build.build_loop(p).run(duration=0.2)
    loop = build.build_loop(p)
    t0 = time.perf_counter()
    try:
        steps, note = loop.run(duration=seconds).steps, ""
    except DivergenceError as err:
        steps, note = err.trajectory.steps, f"(diverged at t = {err.step * loop.ts:.3f} s)"
    rate = steps / (time.perf_counter() - t0)
    return rate, rate * loop.ts, note


def main(seconds: float = 20.0) -> None:
    print(f"{'example':8} {'steps/s':>10} {'us/step':>8} {'x real time':>12}")
    for example in EXAMPLES:
        rate, x_rt, note = bench_example(example, seconds)
        print(f"{example:8} {rate:10.0f} {1e6 / rate:8.2f} {x_rt:12.1f} {note}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 20.0)
