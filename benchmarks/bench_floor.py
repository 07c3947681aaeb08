"""The paper manoeuvre's step against its Pinocchio floor, same run, both engines.

Run: ``python benchmarks/bench_floor.py [--rounds N] [--duration S] [--json PATH]``.

The floor of a step is the Pinocchio calls one RK4 (Munthe-Kaas) step of the engine that
ran makes: 4 x (``crba`` + ``rnea``) for the four stage derivatives and 4 x ``integrate``
(three stages and the update), called from Python on the states the run went through, in
the same process right after the runs. (The stage tangents ``Jlog6(exp6(xi))`` come from
:func:`swmr.lie.tangent_map`'s series at the paper run's angles, below 0.1 rad, not from
Pinocchio, whose ``Jlog6`` loses digits there.) The Python path
(:class:`swmr.simulate.Integrator`, :mod:`swmr.dynamics`) calls ``rnea`` with the
accelerations and ``fext``; the compiled one (:mod:`swmr.compiled.integrator`) ``rnea`` at
zero acceleration without ``fext``: each step is divided by its own engine's floor.

All figures are CPU time of this process (``time.process_time``): on a shared machine the
other processes deschedule this one, which wall time counts and CPU time does not. The step:
three ``simulate`` calls with the same setup, one step, the whole run recording only its
ends (``output_dt = duration``) and recording every step (``output_dt = dt``);
us/step = (whole - one step) / (n - 1) and the cost of one recorded sample =
(every step - whole) / (n - 1), the data-contract table built at the end included, each
run's CPU time the best of the rounds. The
run's own ``result.info["us_per_step"]`` (wall time) is printed beside.

Each round, per engine: the floor, the three runs, the floor again. The table shows the best
(smallest) figure over the rounds, the least disturbed by the machine's other load (CPU time
too varies with it: shared caches, a virtual machine's stolen time), and step/floor of the
bests; beside it the median over rounds of each round's step over the mean of the two floors
around it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import pinocchio as pin

from swmr.dynamics import RobotDynamics
from swmr.maneuver import Scenario
from swmr.model import build_robot
from swmr.simulate import simulate

ENGINES = ("python", "compiled")


def step_floor_calls(model, data, fext, q, v, a, xi, engine="compiled"):
    """The Pinocchio calls of one RK4 step of ``engine`` at state (q, v) (tangent ``xi``).

    ``"python"`` (:class:`swmr.simulate.Integrator` on :mod:`swmr.dynamics`): ``rnea`` with the
    accelerations ``a`` and ``fext``; ``"compiled"`` (:mod:`swmr.compiled.integrator`): ``rnea``
    at zero acceleration without ``fext`` (the ground forces enter as J^T f). Both: 4 x crba,
    4 x rnea, 4 x integrate.
    """
    if engine == "python":
        for _ in range(4):
            pin.crba(model, data, q)
            pin.rnea(model, data, q, v, a, fext)
        for _ in range(4):
            pin.integrate(model, q, xi)
    else:
        zero = np.zeros(model.nv)
        for _ in range(4):
            pin.crba(model, data, q)
            pin.rnea(model, data, q, v, zero)
        for _ in range(4):
            pin.integrate(model, q, xi)


CLOCK = time.process_time
"""The clock of every figure: this process's CPU time, so that the other processes of a shared
machine (descheduling us) do not enter the costs; wall times are printed beside."""


def time_floor(model, data, fext, states, h):
    """CPU microseconds per step of each engine's floor and per call of its parts, over ``states`` = [(q, v, a)]."""
    xis = [h * v for _, v, _ in states]
    zero = np.zeros(model.nv)
    parts = {
        "crba": lambda q, v, a, xi: pin.crba(model, data, q),
        "rnea (a, fext): python": lambda q, v, a, xi: pin.rnea(model, data, q, v, a, fext),
        "rnea (a = 0): compiled": lambda q, v, a, xi: pin.rnea(model, data, q, v, zero),
        "integrate": lambda q, v, a, xi: pin.integrate(model, q, xi),
    }
    out = {}
    for engine in ENGINES:
        t0 = CLOCK()
        for (q, v, a), xi in zip(states, xis):
            step_floor_calls(model, data, fext, q, v, a, xi, engine)
        out[f"floor per step: {engine}"] = 1e6 * (CLOCK() - t0) / len(states)
    for name, fn in parts.items():
        t0 = CLOCK()
        for (q, v, a), xi in zip(states, xis):
            fn(q, v, a, xi)
        out[name] = 1e6 * (CLOCK() - t0) / len(states)
    return out


def cpu_run(scenario, **kw):
    """One ``simulate(scenario, **kw)``: ``(CPU seconds of the whole call, its info)``."""
    t0 = CLOCK()
    info = simulate(scenario, **kw).info
    return CLOCK() - t0, info


def cpu_one_and_whole(call, scenario) -> tuple[float, float, dict]:
    """CPU seconds of ``call(scenario)`` (a simulate-like function returning a Result) for one step
    and for the whole run, both recording only their ends (the same setup), and the whole run's
    info; us/step = 1e6 (whole - one) / (n - 1)."""
    h = scenario.dt
    t0 = CLOCK()
    call(scenario.replace(duration=h, output_dt=h))
    t1 = CLOCK()
    info = call(scenario.replace(output_dt=scenario.duration)).info
    t2 = CLOCK()
    return t1 - t0, t2 - t1, info


def cpu_per_step(call, scenario) -> tuple[float, dict]:
    """CPU microseconds per step of ``call(scenario)`` recording only its ends: (whole run - a one-step
    run of the same setup) / (n - 1) (:func:`cpu_one_and_whole`); and the whole run's info."""
    one, whole, info = cpu_one_and_whole(call, scenario)
    return 1e6 * (whole - one) / (round(scenario.duration / scenario.dt) - 1), info


def cpu_three_runs(scenario, robot, engine, initial_state=None):
    """CPU seconds of three ``simulate`` calls on ``engine`` with the same setup: one step
    (2 samples), the whole run recording only its ends (2 samples) and recording every step
    (n + 1); and the infos of the last two. The setup cancels in the differences:
    us/step = (whole - one) / (n - 1), us/sample = (every - whole) / (n - 1) (the table built at
    the end included)."""
    h = scenario.dt
    kw = {"robot": robot, "engine": engine, "initial_state": initial_state}
    one, _ = cpu_run(scenario.replace(duration=h, output_dt=h), **kw)
    whole, info = cpu_run(scenario.replace(output_dt=scenario.duration), **kw)
    every, info_every = cpu_run(scenario.replace(output_dt=h), **kw)
    return one, whole, every, info, info_every


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    parser.add_argument("--duration", type=float, default=8.0, help="simulated time per run [s] (default 8, the paper's)")
    parser.add_argument("--dt", type=float, default=None, help="step [s] (default: the scenario's, 5 ms)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 [s], got {args.duration}")

    scenario = Scenario.paper().replace(duration=args.duration, **({"dt": args.dt} if args.dt else {}))
    h, T = scenario.dt, scenario.duration
    if round(T / h) < 2:
        parser.error("--duration must be at least two steps")
    robot = build_robot(scenario.robot)
    dyn = RobotDynamics(robot, scenario)  # a Data and an fext of the model, as a step uses
    model, data, fext = robot.model, dyn.data, dyn.fext
    simulate(scenario.replace(duration=min(T, 0.2)), robot=robot, engine="compiled")  # imports, numba cache

    # the states the steps start from, for the floor: a run recording every step
    res = simulate(scenario.replace(output_dt=h), robot=robot, engine="python")
    states = list(zip(res.q[:-1], res.v[:-1], res.a[:-1]))
    n_steps = round(T / h)
    samples = {e: {"one": [], "whole": [], "every": [], "wall_step": [], "wall_every": [], "floor": [], "ratio": []}
               for e in ENGINES}
    engine_ran = {}
    floor_rounds = []
    for _ in range(args.rounds):
        for engine in ENGINES:
            before = time_floor(model, data, fext, states, h)  # the floor brackets the runs
            one, whole, every, info, info_every = cpu_three_runs(scenario, robot, engine)
            after = time_floor(model, data, fext, states, h)
            floor_rounds += [before, after]
            kind = info["engine"]  # the calls of the engine that ran
            fl = 0.5 * (before["floor per step: " + kind] + after["floor per step: " + kind])
            s = samples[engine]
            s["one"].append(one)
            s["whole"].append(whole)
            s["every"].append(every)
            s["floor"].append(fl)
            s["ratio"].append(1e6 * (whole - one) / (n_steps - 1) / fl)
            s["wall_step"].append(info["us_per_step"])
            s["wall_every"].append(info_every["us_per_step"])
            engine_ran[engine] = (kind, info.get("engine_note", ""))

    med, best = statistics.median, min
    floor = {k: best([r[k] for r in floor_rounds]) for k in floor_rounds[0]}
    print(f"paper manoeuvre, {T:g} s simulated, dt = {1e3 * h:g} ms, {round(T / h)} steps per run; "
          f"CPU time, best of {args.rounds} interleaved rounds; pinocchio {pin.__version__}")
    print("\nPinocchio floor of one step (the same calls a step makes, on the run's states)")
    print(f"{'call':<32}{'us per call':>12}{'calls/step':>12}")
    for name, n in (("crba", 4), ("rnea (a, fext): python", 4), ("rnea (a = 0): compiled", 4), ("integrate", 4)):
        print(f"{name:<32}{floor[name]:>12.2f}{n:>12d}")
    for engine in ENGINES:
        print(f"{'floor per step: ' + engine:<32}{floor['floor per step: ' + engine]:>12.2f}")

    print(f"\n{'engine asked':<14}{'engine ran':<12}{'us/step':>9}{'floor':>8}{'step/floor':>12}{'(median)':>10}"
          f"{'us/sample':>11}{'wall us/step':>14}{'wall, every':>13}")
    table = {}
    for engine in ENGINES:
        s = samples[engine]
        step = 1e6 * (best(s["whole"]) - best(s["one"])) / (n_steps - 1)  # of the bests: the difference of noisy totals
        row = {
            "engine_ran": engine_ran[engine][0], "engine_note": engine_ran[engine][1],
            "us_per_step": step, "floor_us_per_step": best(s["floor"]),
            "step_over_floor": step / best(s["floor"]), "step_over_floor_median_of_rounds": med(s["ratio"]),
            "us_per_sample": 1e6 * (best(s["every"]) - best(s["whole"])) / (n_steps - 1),
            "wall_us_per_step": med(s["wall_step"]),
            "wall_us_per_step_recording_every_step": med(s["wall_every"]), "rounds": dict(s),
        }
        table[engine] = row
        print(f"{engine:<14}{row['engine_ran']:<12}{row['us_per_step']:>9.1f}{row['floor_us_per_step']:>8.1f}"
              f"{row['step_over_floor']:>11.1f}x{row['step_over_floor_median_of_rounds']:>9.1f}x"
              f"{row['us_per_sample']:>11.1f}{row['wall_us_per_step']:>14.1f}"
              f"{row['wall_us_per_step_recording_every_step']:>13.1f}")
    for engine in ENGINES:
        if engine_ran[engine][1]:
            print(f"note ({engine}): {engine_ran[engine][1]}")
    print("\nus/step, us/sample: CPU time of the step alone and of one recorded sample (the difference of"
          "\nruns recording 2 and every sample, the table built at the end included), of the best runs;"
          "\nstep/floor: of the bests; (median): the median over rounds of each round's step against the floor"
          "\ntimed just before and after it; wall us/step: result.info['us_per_step'] (median) of the run"
          "\nrecording its ends, and of the one recording every step. Target (issue 13): step/floor <= 3.")
    out = {"clock": "process_time", "duration": T, "dt": h, "rounds": args.rounds, "floor": floor,
           "floor_rounds": floor_rounds, "engines": table, "pinocchio": pin.__version__}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
