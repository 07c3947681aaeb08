"""swmr against MuJoCo on the paper manoeuvre, same run: model C and MuJoCo's bare step.

Run: ``python benchmarks/bench_engines.py [--rounds N] [--duration S] [--json PATH]``.

Rows (microseconds per step, the paper manoeuvre at its default step, 5 ms):

- ``swmr python`` / ``swmr compiled``: ``swmr.simulate(engine=...)``, recording only its first
  and last sample (``output_dt = duration``), ``result.info["us_per_step"]``; the engine that
  ran is ``result.info["engine"]``; ``swmr compiled, no estimate``: the same with the run's error
  estimate off (``swmr.step_size.ERROR_ESTIMATE_EVERY = 0``), the step alone.
- ``model C``: :func:`swmr.crosscheck.mujoco.simulate_mujoco`, the same robot in MuJoCo with
  swmr's force laws and the prescribed arm motion in Python callbacks (``mjcb_passive``,
  ``mjcb_control``, called at every RK4 stage), two samples recorded as well.
- ``MuJoCo bare, Python loop``: ``mujoco.mj_step`` on the same MJCF model
  (:func:`swmr.crosscheck.mujoco.mjcf_string`, RK4 at the same dt), no callbacks, from the same
  initial state, in a Python ``for`` loop: what a MuJoCo user modelling this robot natively
  (forces as MJCF elements, here none) pays per step from Python. Without the force laws the
  robot falls (contacts are off): the cost of a step does not depend on that.
- ``MuJoCo bare, rollout``: the same steps by ``mujoco.rollout`` (the loop in C, no Python
  per step), the engine's own floor.

All times are CPU time of this process (``time.process_time``: on a shared machine the
other processes deschedule this one, which wall time would count); for the swmr and model C
rows the difference of a whole run and a one-step run of the same setup, over the steps
between (setup cancels), from the same static equilibrium; their wall time per step (the
runs' own figure) is printed beside.

Every round runs all rows one after the other, the bare Python loop between each two (this
machine's load changes within seconds). The table shows each row's best (smallest) time over
the rounds, the least disturbed by the other load, and the ratios of those; "(median)" is the
median over rounds of a row's time over the mean of the bare loops just before and after it. Target (issue 13): swmr <= 3x MuJoCo's bare step.
"""

from __future__ import annotations

import argparse
import json
import statistics

import numpy as np
from bench_floor import CLOCK, cpu_per_step

from swmr.dynamics import RobotDynamics
from swmr.maneuver import Scenario
from swmr.model import build_robot
from swmr.simulate import simulate, static_equilibrium


def bare_mujoco(scenario, robot, q0, v0):
    """``(mujoco module, model, data, initial full-physics state)`` of model C's MJCF, no callbacks."""
    import mujoco

    from swmr.crosscheck.mujoco import MujocoRobot, mjcf_string

    for get in (mujoco.get_mjcb_passive, mujoco.get_mjcb_control, mujoco.get_mjcb_act_dyn):
        if get() is not None:
            raise RuntimeError(f"a MuJoCo callback is installed ({get.__name__}): the bare step must run without")
    m = mujoco.MjModel.from_xml_string(mjcf_string(scenario.robot, dt=scenario.dt, robot=robot))
    d = mujoco.MjData(m)
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        raise RuntimeError("model C's MJCF is expected to use RK4")
    mapper = MujocoRobot(scenario, robot=robot)  # only for the state mapping Pinocchio -> MuJoCo
    d.qpos[:], d.qvel[:] = mapper.qpos_qvel_from_pinocchio(robot, q0, v0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    return mujoco, m, d, state


def time_bare_loop(mujoco, m, d, state, n_steps):
    """CPU microseconds per ``mj_step`` in a Python loop, from ``state``."""
    mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    step = mujoco.mj_step
    t0 = CLOCK()
    for _ in range(n_steps):
        step(m, d)
    return 1e6 * (CLOCK() - t0) / n_steps


def time_bare_rollout(mujoco, m, d, state, n_steps):
    """Microseconds per step of ``mujoco.rollout`` (one trajectory of ``n_steps``), from ``state``."""
    from mujoco import rollout

    init = state[None, :]
    out = np.empty((1, n_steps, state.size))
    t0 = CLOCK()
    rollout.rollout(m, d, init, nstep=n_steps, state=out)
    return 1e6 * (CLOCK() - t0) / n_steps


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    parser.add_argument("--duration", type=float, default=8.0, help="simulated time per run [s] (default 8)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 [s], got {args.duration}")

    from swmr.crosscheck.mujoco import simulate_mujoco

    scenario = Scenario.paper().replace(duration=args.duration)
    scenario = scenario.replace(output_dt=scenario.duration)  # two samples: the step's cost
    h, n_steps = scenario.dt, round(scenario.duration / scenario.dt)
    robot = build_robot(scenario.robot)
    q0, v0 = static_equilibrium(RobotDynamics(robot, scenario), 0.0)
    mujoco, m, d, state = bare_mujoco(scenario, robot, np.asarray(q0), np.asarray(v0))
    simulate(scenario.replace(duration=min(0.2, scenario.duration), output_dt=min(0.2, scenario.duration)),
             robot=robot, engine="compiled")  # imports, numba cache
    time_bare_rollout(mujoco, m, d, state, 10)

    names = ("swmr python", "swmr compiled", "swmr compiled, no estimate", "model C", "MuJoCo bare, Python loop",
             "MuJoCo bare, rollout")
    rows = {k: [] for k in names}
    ratios = {k: [] for k in names}  # per round, against the bare loop timed around each row
    ran = {}

    def bare():
        return time_bare_loop(mujoco, m, d, state, n_steps)

    wall = {"swmr python": [], "swmr compiled": [], "swmr compiled, no estimate": [], "model C": []}

    def swmr_row(engine, estimate=True):
        from swmr import step_size

        name = f"swmr {engine}" + ("" if estimate else ", no estimate")
        every = step_size.ERROR_ESTIMATE_EVERY
        step_size.ERROR_ESTIMATE_EVERY = every if estimate else 0  # the run's step alone, as MuJoCo's
        try:
            us, info = cpu_per_step(lambda sc: simulate(sc, robot=robot, engine=engine, initial_state=(q0, v0)),
                                    scenario)
        finally:
            step_size.ERROR_ESTIMATE_EVERY = every
        ran[name] = info["engine"] + (f" ({info['engine_note']})" if info.get("engine_note") else "")
        wall[name].append(info["us_per_step"])
        return us

    def model_c_row():
        us, info = cpu_per_step(lambda sc: simulate_mujoco(sc, initial_state=(q0, v0)), scenario)
        ran["model C"] = info["engine"] + " + Python callbacks"
        wall["model C"].append(1e6 * info["wall_time"] / info["steps"])
        return us

    timed = {"swmr python": lambda: swmr_row("python"), "swmr compiled": lambda: swmr_row("compiled"),
             "swmr compiled, no estimate": lambda: swmr_row("compiled", estimate=False),
             "model C": model_c_row, "MuJoCo bare, rollout": lambda: time_bare_rollout(mujoco, m, d, state, n_steps)}
    for _ in range(args.rounds):
        before = bare()
        for name, fn in timed.items():
            us = fn()
            after = bare()
            rows[name].append(us)
            ratios[name].append(us / (0.5 * (before + after)))
            rows["MuJoCo bare, Python loop"].append(after)
            before = after
    ratios["MuJoCo bare, Python loop"] = [1.0]
    ran["MuJoCo bare, Python loop"] = ran["MuJoCo bare, rollout"] = f"mujoco {mujoco.__version__}, RK4, no callbacks"

    med = {k: min(v) for k, v in rows.items()}  # the best of the rounds
    ratio_median = {k: statistics.median(v) for k, v in ratios.items()}
    ratio = {k: v / med["MuJoCo bare, Python loop"] for k, v in med.items()}
    print(f"paper manoeuvre, {scenario.duration:g} s, dt = {1e3 * h:g} ms, {n_steps} steps; "
          f"CPU time, best of {args.rounds} interleaved rounds")
    print(f"{'row':<28}{'us/step':>10}{'/ bare loop':>13}{'(median)':>10}{'/ model C':>11}{'wall us/step':>14}   ran")
    for k, v in med.items():
        w = f"{statistics.median(wall[k]):>14.1f}" if k in wall else f"{'':>14}"
        print(f"{k:<28}{v:>10.1f}{ratio[k]:>12.1f}x{ratio_median[k]:>9.1f}x{v / med['model C']:>10.2f}x{w}   {ran[k]}")
    print("\nswmr's rows include its run loop (divergence checks) and, but for the 'no estimate' row, the error\n"
          "estimate of every run (step doubling every 32nd step: swmr.step_size); MuJoCo's bare step has neither.\n"
          "Target (issue 13): swmr's step <= 3x MuJoCo's bare step (Python loop) on the same model, same run.")
    out = {"clock": "process_time", "wall_us_per_step": wall, "duration": scenario.duration, "dt": h, "rounds": args.rounds, "median_us_per_step": med,
           "all_us_per_step": rows, "ran": ran,
           "ratios_to_bare_loop": ratio, "ratios_to_bare_loop_median_of_rounds": ratio_median,
           "all_ratios_to_bare_loop": ratios,
           "ratios_to_model_c": {k: v / med["model C"] for k, v in med.items()}}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
