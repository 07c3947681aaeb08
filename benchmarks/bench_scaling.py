"""Cost growth of a step with arm DOF (2x3 to 8x6) and with the output rate, same run.

Run: ``python benchmarks/bench_scaling.py [--configs 2x3,2x6,4x3,4x6,8x3,8x6] [--duration S]
[--rounds N] [--json PATH]``.

Arm DOF: robots of N arms of P revolute joints each (the paper's base, wheels and
suspensions; arms of :class:`swmr.ArmParams` mounted in two rows on the base top, every arm
of equal mass, all arms together as heavy as the paper's two; joint axes z, -y, -y, x, -y, x
and links z, x, x, x, z, x, the first P of each), every joint moving on a quintic over the
run, on the paper terrain at 8 m/s. Per robot: microseconds per step of ``swmr.simulate``
(both engines, ``output_dt = duration``: the step alone), and in the same round the Pinocchio
calls alone on states of the run: the ``4 x (crba + rnea)`` of a step, and the whole floor of
a step (those plus 4 x ``integrate``, as ``bench_floor.py``), both as
the compiled step calls them (``rnea`` at zero acceleration, no ``fext``: the fewer).
The extra cost per arm DOF is the least-squares slope over the robots of us/step against
the total arm DOF; the target (issue 13) is slope(step) / slope(crba + rnea) <= 1.5.

Output rate: the paper manoeuvre recording a sample every k steps (k = 1, 2, 5, 20 and only
the ends); the slope of us/step against samples per step is the cost of one recorded sample,
against the Pinocchio calls a sample adds (one more ``crba + rnea`` for the sample's full
evaluation, ``rnea + forwardKinematics`` for the arm wrenches).

All times are CPU time of this process (``time.process_time``; other processes of a shared
machine deschedule this one, which wall time would count); a run's us/step is the difference
of the whole run and a one-step run of the same setup over the steps between
(:func:`bench_floor.cpu_per_step`; for the output rate the one-step run is subtracted from
each rate's run, so a sample's cost includes the table built at the end). Rounds interleave
everything; the tables give the best (smallest) figure of each over the rounds, the least
disturbed by the machine's other load (CPU time varies with it too: shared caches, stolen time).
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np
import pinocchio as pin
from bench_floor import CLOCK, cpu_one_and_whole, step_floor_calls

from swmr import PAPER, ArmParams
from swmr.dynamics import RobotDynamics
from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
from swmr.model import build_robot
from swmr.simulate import simulate, static_equilibrium
from swmr.terrain import PaperTerrain

ENGINES = ("python", "compiled")
AXES = ((0, 0, 1), (0, -1, 0), (0, -1, 0), (1, 0, 0), (0, -1, 0), (1, 0, 0))
DIRECTIONS = ((0, 0, 1), (1, 0, 0), (1, 0, 0), (1, 0, 0), (0, 0, 1), (1, 0, 0))
LENGTHS = (1.0, 2.5, 1.5, 0.4, 0.3, 0.2)
MASS_SHARE = (0.40, 0.30, 0.15, 0.07, 0.05, 0.03)
MOTION = 0.3
"""Travel of every arm joint over a run [rad] (a quintic, rest to rest)."""


def robot_params(n_arms: int, n_joints: int):
    """The paper robot with ``n_arms`` arms of ``n_joints`` (<= 6) revolute joints each."""
    if not 1 <= n_joints <= len(AXES):
        raise ValueError(f"arms of 1..{len(AXES)} joints, got {n_joints}")
    arm_mass = sum(sum(a.link_masses) for a in PAPER.arms) / n_arms
    share = np.array(MASS_SHARE[:n_joints]) / sum(MASS_SHARE[:n_joints])
    per_row = (n_arms + 1) // 2
    xs = np.linspace(-2.0, 2.0, per_row) if per_row > 1 else np.zeros(1)
    arms = []
    for i in range(n_arms):
        x, y = xs[i // 2], (-0.9 if i % 2 == 0 else 0.9)
        arms.append(ArmParams(
            name=f"arm{i + 1}", mount=(float(x), y, 0.5), link_masses=tuple(float(m) for m in arm_mass * share),
            link_lengths=LENGTHS[:n_joints], joint_axes=AXES[:n_joints], link_directions=DIRECTIONS[:n_joints],
        ))
    return dataclasses.replace(PAPER, name=f"swmr_{n_arms}x{n_joints}", arms=tuple(arms))


def scenario_of(params, duration: float) -> Scenario:
    """Every arm joint moving by :data:`MOTION` over the run, paper terrain, 8 m/s."""
    arms = {a.name: QuinticTrajectory(times=(0.0, duration),
                                      positions=(tuple(a.home), tuple(np.array(a.home) + MOTION)))
            for a in params.arms}
    return Scenario(name=params.name, robot=params, terrain=PaperTerrain(),
                    maneuver=Maneuver(arms=arms, speed=SpeedProfile.constant(8.0)),
                    duration=duration, output_dt=duration)


def time_calls(fn, states, min_calls=400) -> float:
    """CPU microseconds per call of ``fn(q, v, a)`` over ``states`` (cycled to ``min_calls`` calls)."""
    reps = max(1, -(-min_calls // len(states)))
    t0 = CLOCK()
    for _ in range(reps):
        for q, v, a in states:
            fn(q, v, a)
    return 1e6 * (CLOCK() - t0) / (reps * len(states))


def slope(x, y) -> float:
    """Least-squares slope of y against x."""
    return float(np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)[0])


class Case:
    """One robot: its scenario, equilibrium and a Data/fext to time Pinocchio on."""

    def __init__(self, n_arms, n_joints, duration):
        self.label = f"{n_arms}x{n_joints}"
        self.dof = n_arms * n_joints
        self.scenario = scenario_of(robot_params(n_arms, n_joints), duration)
        self.robot = build_robot(self.scenario.robot)
        dyn = RobotDynamics(self.robot, self.scenario)
        self.data, self.fext = dyn.data, dyn.fext
        self.state0 = tuple(np.array(x) for x in static_equilibrium(dyn, 0.0))
        every = max(1, round(duration / self.scenario.dt) // 40)
        res = simulate(self.scenario.replace(output_dt=every * self.scenario.dt), robot=self.robot,
                       initial_state=self.state0, engine="python")  # states to time Pinocchio on
        self.states = list(zip(res.q, res.v, res.a))

    def step_cpu(self, engine):
        """CPU seconds of a one-step run and of the whole run (:func:`bench_floor.cpu_one_and_whole`)
        and the engine that ran."""
        one, whole, info = cpu_one_and_whole(
            lambda sc: simulate(sc, robot=self.robot, initial_state=self.state0, engine=engine), self.scenario)
        return one, whole, info["engine"]

    def us_per_step(self, ones, wholes) -> float:
        """CPU microseconds per step from the best one-step and whole runs."""
        return 1e6 * (min(wholes) - min(ones)) / (round(self.scenario.duration / self.scenario.dt) - 1)

    def pinocchio_us(self):
        model, data, fext, h = self.robot.model, self.data, self.fext, self.scenario.dt

        zero = np.zeros(model.nv)

        def crba_rnea(q, v, a):  # as the compiled step calls them (the fewer: no fext, a = 0)
            for _ in range(4):
                pin.crba(model, data, q)
                pin.rnea(model, data, q, v, zero)

        return (time_calls(crba_rnea, self.states),
                time_calls(lambda q, v, a: step_floor_calls(model, data, fext, q, v, a, h * v), self.states))


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", default="2x3,2x6,4x3,4x6,8x3,8x6",
                        help="robots NxP (N arms of P joints), comma separated (default 2x3,2x6,4x3,4x6,8x3,8x6)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time per run [s] (default 2)")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    parser.add_argument("--output-every", default="1,2,5,20",
                        help="steps per recorded sample for the output-rate table (default 1,2,5,20; plus only the ends)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    args = parser.parse_args(argv)
    try:
        configs = [tuple(int(x) for x in c.lower().split("x")) for c in args.configs.split(",")]
        everies = [int(k) for k in args.output_every.split(",")]
    except ValueError:
        parser.error("--configs must be like 2x3,8x6 and --output-every like 1,2,5")
    if any(len(c) != 2 or c[0] < 1 or not 1 <= c[1] <= len(AXES) for c in configs):
        parser.error(f"--configs: N >= 1 arms of 1..{len(AXES)} joints, got {args.configs!r}")
    if len({n * p for n, p in configs}) < 2:
        parser.error("--configs needs at least two different arm DOF counts (a slope)")
    if args.rounds < 1 or not args.duration > 0 or any(k < 1 for k in everies):
        parser.error("--rounds >= 1, --duration > 0, --output-every >= 1")

    cases = [Case(n, p, args.duration) for n, p in configs]
    for case in cases:  # warm up (imports, numba cache)
        case.step_cpu("compiled")
    paper = Scenario.paper()
    paper_robot = build_robot(paper.robot)
    paper_dyn = RobotDynamics(paper_robot, paper)
    paper_state = tuple(np.array(x) for x in static_equilibrium(paper_dyn, 0.0))
    n_paper = round(paper.duration / paper.dt)
    everies = sorted(set(everies)) + [n_paper]

    step = {(c.label, e): [] for c in cases for e in ENGINES}
    ran = {}
    pin_rnea, pin_floor = {c.label: [] for c in cases}, {c.label: [] for c in cases}
    out_rate = {(k, e): [] for k in everies for e in ENGINES}
    setups = {e: [] for e in ENGINES}  # CPU seconds of a one-step run (the setup) per round
    for _ in range(args.rounds):
        for case in cases:
            for engine in ENGINES:
                one, whole, ran[(case.label, engine)] = case.step_cpu(engine)
                step[(case.label, engine)].append((one, whole))
            cr, fl = case.pinocchio_us()
            pin_rnea[case.label].append(cr)
            pin_floor[case.label].append(fl)
        for engine in ENGINES:
            kw = {"robot": paper_robot, "engine": engine, "initial_state": paper_state}
            t0 = CLOCK()
            simulate(paper.replace(duration=paper.dt, output_dt=paper.dt), **kw)  # the setup alone
            setups[engine].append(CLOCK() - t0)
            for k in everies:
                t0 = CLOCK()
                info = simulate(paper.replace(output_dt=k * paper.dt), **kw).info
                out_rate[(k, engine)].append(CLOCK() - t0)
                ran[("paper", engine)] = info["engine"]
    # the Pinocchio calls a recorded sample adds, on the paper robot's states
    res = simulate(paper.replace(output_dt=20 * paper.dt), robot=paper_robot, engine="python")
    model, data, fext = paper_robot.model, paper_dyn.data, paper_dyn.fext

    def sample_calls(q, v, a):
        pin.crba(model, data, q)
        pin.rnea(model, data, q, v, a, fext)
        pin.rnea(model, data, q, v, a, fext)
        pin.forwardKinematics(model, data, q)

    pin_sample = time_calls(sample_calls, list(zip(res.q, res.v, res.a)))

    med = min  # the best of the rounds: the least disturbed by the machine's other load
    print(f"arm DOF scaling: {args.duration:g} s runs at dt = 5 ms (step alone: output_dt = duration); "
          f"CPU us per step, best of {args.rounds} interleaved rounds")
    print(f"{'robot':<7}{'arm DOF':>8}{'nv':>5}{'python':>10}{'compiled':>10}{'4x(crba+rnea)':>15}{'floor':>8}"
          f"{'py/pin':>8}   ran (compiled)")
    table = []
    for case in cases:
        row = {"robot": case.label, "arm_dof": case.dof, "nv": case.robot.model.nv,
               **{f"{e}_us_per_step": case.us_per_step(*zip(*step[(case.label, e)])) for e in ENGINES},
               "crba_rnea_us_per_step": med(pin_rnea[case.label]), "floor_us_per_step": med(pin_floor[case.label]),
               "compiled_ran": ran[(case.label, "compiled")]}
        table.append(row)
        print(f"{case.label:<7}{case.dof:>8}{row['nv']:>5}{row['python_us_per_step']:>10.1f}"
              f"{row['compiled_us_per_step']:>10.1f}{row['crba_rnea_us_per_step']:>15.1f}{row['floor_us_per_step']:>8.1f}"
              f"{row['python_us_per_step'] / row['crba_rnea_us_per_step']:>7.1f}x   {row['compiled_ran']}")
    dof = [r["arm_dof"] for r in table]
    s_pin, s_floor = slope(dof, [r["crba_rnea_us_per_step"] for r in table]), slope(dof, [r["floor_us_per_step"] for r in table])
    slopes = {"crba_rnea": s_pin, "floor": s_floor}
    print("\nextra cost per arm DOF [us per step per DOF] (least-squares slope over the robots):")
    print(f"  4 x (crba + rnea)        {s_pin:8.2f}")
    print(f"  the whole Pinocchio floor{s_floor:8.2f}")
    for e in ENGINES:
        s = slope(dof, [r[f"{e}_us_per_step"] for r in table])
        slopes[e] = s
        print(f"  swmr step, {e:<13} {s:8.2f}   = {s / s_pin:.2f}x crba + rnea's, {s / s_floor:.2f}x the floor's "
              f"(target <= 1.5x)")

    print(f"\noutput rate: paper manoeuvre, {paper.duration:g} s, dt = 5 ms")
    print(f"{'steps/sample':>12}{'samples/step':>14}" + "".join(f"{'us/step ' + e:>22}" for e in ENGINES))
    rate_rows = []
    for k in everies:
        per = (n_paper // k + 1) / n_paper
        row = {"steps_per_sample": k, "samples_per_step": per,
               **{f"{e}_us_per_step": 1e6 * (min(out_rate[(k, e)]) - min(setups[e])) / (n_paper - 1)
                  for e in ENGINES}}
        rate_rows.append(row)
        print(f"{k:>12}{per:>14.3f}" + "".join(f"{row[f'{e}_us_per_step']:>22.1f}" for e in ENGINES))
    per = [r["samples_per_step"] for r in rate_rows]
    sample_cost = {}
    for e in ENGINES:
        sample_cost[e] = slope(per, [r[f"{e}_us_per_step"] for r in rate_rows])
        print(f"cost of a recorded sample, {e:<9} {sample_cost[e]:8.1f} us "
              f"(= {sample_cost[e] / pin_sample:.1f}x its Pinocchio calls, {pin_sample:.1f} us; ran {ran[('paper', e)]})")

    out = {"duration": args.duration, "rounds": args.rounds, "robots": table, "slopes_us_per_dof": slopes,
           "output_rate": rate_rows, "sample_cost_us": sample_cost, "sample_pinocchio_us": pin_sample,
           "all": {"step_cpu_one_whole_s": {f"{k[0]} {k[1]}": v for k, v in step.items()}, "crba_rnea": pin_rnea, "floor": pin_floor}}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
