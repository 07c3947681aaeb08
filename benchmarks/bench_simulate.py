"""Wall time of the paper manoeuvre at the default step, and where it goes.

Run: python benchmarks/bench_simulate.py [--repeat N] [--engine compiled|python] [--profile]
Prints a table: wall time, microseconds per step, real-time factor (of the engine
that ran, ``result.info["engine"]``), and the cost of one state-derivative
evaluation of the Python path and its parts, all in the same run.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
import timeit

import numpy as np
import pinocchio as pin

from swmr.dynamics import RobotDynamics
from swmr.maneuver import Scenario
from swmr.model import build_robot
from swmr.simulate import simulate, static_equilibrium


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--engine", choices=("compiled", "python"), default="compiled",
                        help="simulate(engine=...) (default compiled)")
    parser.add_argument("--profile", action="store_true", help="also print a cProfile of one run")
    args = parser.parse_args()

    scenario = Scenario.paper()
    robot = build_robot(scenario.robot)
    simulate(scenario, robot=robot, duration=0.2, engine=args.engine)  # warm up imports and caches
    runs = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = simulate(scenario, robot=robot, engine=args.engine)
        runs.append((time.perf_counter() - t0, res.info))
    wall, info = min(runs, key=lambda r: r[0])
    steps = info["steps"]
    print(f"paper manoeuvre: {scenario.duration:g} s simulated, dt = {1e3 * scenario.dt:g} ms, {steps} steps "
          f"(best of {args.repeat}), engine {info['engine']}")
    print(f"{'':<34}{'value':>12}")
    print(f"{'wall time (incl. setup) [s]':<34}{wall:>12.3f}")
    print(f"{'integration wall time [s]':<34}{info['wall_time']:>12.3f}")
    print(f"{'us per step':<34}{info['us_per_step']:>12.1f}")
    print(f"{'real-time factor':<34}{info['real_time_factor']:>12.1f}")

    dyn = RobotDynamics(robot, scenario)
    q, v = static_equilibrium(dyn)
    q[0] = 30.0  # on the waves
    n = 5000
    parts = {
        "state derivative (one stage)": lambda: dyn.acceleration(4.0, q, v),
        "  forces + fext": lambda: dyn._forces(4.0, q, v),
        "  pinocchio.rnea": lambda: pin.rnea(robot.model, dyn.data, q, v, v, dyn.fext),
        "  pinocchio.crba": lambda: pin.crba(robot.model, dyn.data, q),
        "  terrain query (4 wheels)": lambda: dyn.terrain.height_and_slope(np.array([30.0] * 4), np.array([-1.7, 1.7, -1.7, 1.7])),
        "  arm reference": lambda: dyn.arm_reference(4.0 + np.random.rand()),
        "pinocchio.integrate": lambda: pin.integrate(robot.model, q, v),
    }
    print(f"\n{'part (the Python path)':<34}{'us per call':>12}")
    for name, fn in parts.items():
        print(f"{name:<34}{1e6 * min(timeit.repeat(fn, number=n, repeat=3)) / n:>12.2f}")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        simulate(scenario, robot=robot, engine=args.engine)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()
