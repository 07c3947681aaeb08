"""The paper manoeuvre's step against its Pinocchio floor, same run, both engines.

Run: ``python benchmarks/bench_floor.py [--rounds N] [--duration S] [--json PATH]``.

The floor of a step is the Pinocchio calls one RK4 (Munthe-Kaas) step of the engine that
ran makes: 4 x (``crba`` + ``rnea``) for the four stage derivatives, 4 x ``integrate``
(three stages and the update) and 3 x ``exp6`` + ``Jlog6`` (the stage tangents), called
from Python on the states the run went through, in the same process right after the runs.
The Python path (:class:`swmr.simulate.Integrator`, :mod:`swmr.dynamics`) calls ``rnea``
with the accelerations and ``fext`` and ``exp6`` on a ``pin.Motion``; the compiled one
(:mod:`swmr.compiled.integrator`) ``rnea`` at zero acceleration without ``fext`` and
``exp6`` on the array: each step is divided by its own engine's floor. The step is
``result.info["us_per_step"]`` of a run that records only its first and last sample
(``output_dt = duration``). A run recording every step (``output_dt = dt``) gives the
cost of one recorded sample: the difference of the two runs' loop wall time over the
difference of their sample counts (and, incl. the table build, of their whole calls).

Each round, per engine: the floor, the step-only run, the floor again, the run recording
every step. A round's ratio is its step over the mean of the two floors around it (this
machine's load changes within seconds); the table shows medians over rounds (of the ratios
too).
"""

from __future__ import annotations

import argparse
import json
import platform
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
    accelerations ``a`` and ``fext``, ``exp6`` of a ``pin.Motion``; ``"compiled"``
    (:mod:`swmr.compiled.integrator`): ``rnea`` at zero acceleration without ``fext`` (the
    ground forces enter as J^T f), ``exp6`` of the array. Both: 4 x crba, 4 x rnea,
    4 x integrate, 3 x exp6 + Jlog6.
    """
    if engine == "python":
        for _ in range(4):
            pin.crba(model, data, q)
            pin.rnea(model, data, q, v, a, fext)
        for _ in range(4):
            pin.integrate(model, q, xi)
        for _ in range(3):
            pin.Jlog6(pin.exp6(pin.Motion(xi[:6])))
    else:
        zero = np.zeros(model.nv)
        for _ in range(4):
            pin.crba(model, data, q)
            pin.rnea(model, data, q, v, zero)
        for _ in range(4):
            pin.integrate(model, q, xi)
        for _ in range(3):
            pin.Jlog6(pin.exp6(xi[:6]))


def time_floor(model, data, fext, states, h):
    """Microseconds per step of each engine's floor and per call of its parts, over ``states`` = [(q, v, a)]."""
    xis = [h * v for _, v, _ in states]
    zero = np.zeros(model.nv)
    parts = {
        "crba": lambda q, v, a, xi: pin.crba(model, data, q),
        "rnea (a, fext): python": lambda q, v, a, xi: pin.rnea(model, data, q, v, a, fext),
        "rnea (a = 0): compiled": lambda q, v, a, xi: pin.rnea(model, data, q, v, zero),
        "integrate": lambda q, v, a, xi: pin.integrate(model, q, xi),
        "exp6(Motion) + Jlog6: python": lambda q, v, a, xi: pin.Jlog6(pin.exp6(pin.Motion(xi[:6]))),
        "exp6(array) + Jlog6: compiled": lambda q, v, a, xi: pin.Jlog6(pin.exp6(xi[:6])),
    }
    out = {}
    for engine in ENGINES:
        t0 = time.perf_counter()
        for (q, v, a), xi in zip(states, xis):
            step_floor_calls(model, data, fext, q, v, a, xi, engine)
        out[f"floor per step: {engine}"] = 1e6 * (time.perf_counter() - t0) / len(states)
    for name, fn in parts.items():
        t0 = time.perf_counter()
        for (q, v, a), xi in zip(states, xis):
            fn(q, v, a, xi)
        out[name] = 1e6 * (time.perf_counter() - t0) / len(states)
    return out


def run(scenario, robot, engine, output_dt):
    """One simulate() call: (its info, the whole call's wall time [s], the Result)."""
    t0 = time.perf_counter()
    res = simulate(scenario.replace(output_dt=output_dt), robot=robot, engine=engine)
    return res.info, time.perf_counter() - t0, res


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
    robot = build_robot(scenario.robot)
    dyn = RobotDynamics(robot, scenario)  # a Data and an fext of the model, as a step uses
    model, data, fext = robot.model, dyn.data, dyn.fext
    simulate(scenario.replace(duration=min(T, 0.2)), robot=robot, engine="compiled")  # imports, numba cache

    # the states the steps start from, for the floor: a run recording every step
    res = simulate(scenario.replace(output_dt=h), robot=robot, engine="python")
    states = list(zip(res.q[:-1], res.v[:-1], res.a[:-1]))
    samples = {e: {"step": [], "every": [], "sample_loop": [], "sample_call": [], "floor": [], "ratio": []}
               for e in ENGINES}
    engine_ran = {}
    floor_rounds = []
    for _ in range(args.rounds):
        for engine in ENGINES:
            before = time_floor(model, data, fext, states, h)  # the floor brackets the step's run
            info_none, call_none, _ = run(scenario, robot, engine, T)
            after = time_floor(model, data, fext, states, h)
            info_every, call_every, _ = run(scenario, robot, engine, h)
            floor_rounds += [before, after]
            n_extra = (info_every["steps"] + 1) - 2  # samples recorded: every step + the last, against 2
            kind = info_none["engine"]  # the calls of the engine that ran
            fl = 0.5 * (before["floor per step: " + kind] + after["floor per step: " + kind])
            s = samples[engine]
            s["step"].append(info_none["us_per_step"])
            s["floor"].append(fl)
            s["ratio"].append(info_none["us_per_step"] / fl)
            s["every"].append(info_every["us_per_step"])
            s["sample_loop"].append(1e6 * (info_every["wall_time"] - info_none["wall_time"]) / n_extra)
            s["sample_call"].append(1e6 * (call_every - call_none) / n_extra)
            engine_ran[engine] = (kind, info_none.get("engine_note", ""))

    med = lambda xs: statistics.median(xs)  # noqa: E731
    floor = {k: med([r[k] for r in floor_rounds]) for k in floor_rounds[0]}
    print(f"paper manoeuvre, {T:g} s simulated, dt = {1e3 * h:g} ms, {int(round(T / h))} steps per run; "
          f"median of {args.rounds} interleaved rounds; pinocchio {pin.__version__}, {platform.processor() or platform.machine()}")
    print("\nPinocchio floor of one step (the same calls a step makes, on the run's states)")
    print(f"{'call':<32}{'us per call':>12}{'calls/step':>12}")
    for name, n in (("crba", 4), ("rnea (a, fext): python", 4), ("rnea (a = 0): compiled", 4), ("integrate", 4),
                    ("exp6(Motion) + Jlog6: python", 3), ("exp6(array) + Jlog6: compiled", 3)):
        print(f"{name:<32}{floor[name]:>12.2f}{n:>12d}")
    for engine in ENGINES:
        print(f"{'floor per step: ' + engine:<32}{floor['floor per step: ' + engine]:>12.2f}")

    print(f"\n{'engine asked':<14}{'engine ran':<14}{'us/step':>10}{'floor':>9}{'step/floor':>12}"
          f"{'us/step, every':>16}{'us/sample':>11}{'incl. table':>13}")
    table = {}
    for engine in ENGINES:
        s = samples[engine]
        step = med(s["step"])
        row = {
            "engine_ran": engine_ran[engine][0], "engine_note": engine_ran[engine][1],
            "us_per_step": step, "floor_us_per_step": med(s["floor"]), "step_over_floor": med(s["ratio"]),
            "us_per_step_recording_every_step": med(s["every"]),
            "us_per_sample_in_loop": med(s["sample_loop"]), "us_per_sample_incl_table": med(s["sample_call"]),
            "rounds": {k: v for k, v in s.items()},
        }
        table[engine] = row
        print(f"{engine:<14}{row['engine_ran']:<14}{step:>10.1f}{row['floor_us_per_step']:>9.1f}"
              f"{row['step_over_floor']:>11.1f}x{row['us_per_step_recording_every_step']:>16.1f}"
              f"{row['us_per_sample_in_loop']:>11.1f}{row['us_per_sample_incl_table']:>13.1f}")
    for engine in ENGINES:
        if engine_ran[engine][1]:
            print(f"note ({engine}): {engine_ran[engine][1]}")
    print("\nus/step: loop wall time / steps of a run recording 2 samples (output_dt = duration);"
          "\nus/step, every: the same recording every step (output_dt = dt); us/sample: the extra"
          "\nloop time per recorded sample; incl. table: the extra whole-call time per sample"
          "\n(the data-contract table built at the end included). Target (issue 13): step/floor <= 3.")
    out = {"duration": T, "dt": h, "rounds": args.rounds, "floor": floor, "floor_rounds": floor_rounds,
           "engines": table, "pinocchio": pin.__version__}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
