"""Microseconds per evaluation: the closed-form wrench (both arms) vs one RNEA call, same run.

Run: ``python benchmarks/bench_wrench.py [--repeat N]``. Prints a table per robot:
the closed form (eqs 7a-20 for every arm, from Pinocchio's q, v, a through
swmr.frames), its kinematics part and q, v, a conversion alone, the kinematics
with the Jacobian matrices read (built on demand), and ``pinocchio.rnea`` on the whole
robot (which gives every joint's wrench and torque at once), at the same
random states. Times are the median over ``--repeat`` rounds of 200 states.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import pinocchio as pin

import swmr
from swmr.closed_form import (
    arm_kinematics,
    arm_motion_from_pinocchio,
    base_motion_from_pinocchio,
    interaction_wrenches,
    robot_arm_geometries,
)
from swmr.verify.wrench import locate_arms, random_state


def _time_per_call(fn, states, repeat):
    rounds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for s in states:
            fn(*s)
        rounds.append((time.perf_counter() - t0) / len(states) * 1e6)
    return statistics.median(rounds)


def bench(name, model, geoms, *, n_states=200, repeat=7, seed=0):
    arms = locate_arms(model, geoms)
    rng = np.random.default_rng(seed)
    states = [random_state(model, arms, rng)[:3] for _ in range(n_states)]
    data = model.createData()
    g = np.array(model.gravity.linear)

    def closed_form(q, v, a):
        base = base_motion_from_pinocchio(q, v, a)
        motions = [arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a) for x in arms]
        return interaction_wrenches(geoms, base, motions, gravity=g)

    def kinematics_only(q, v, a):
        base = base_motion_from_pinocchio(q, v, a)
        return [arm_kinematics(x.geometry, base, arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a)) for x in arms]

    def conversions_only(q, v, a):
        base = base_motion_from_pinocchio(q, v, a)
        return base, [arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a) for x in arms]

    def with_jacobians(q, v, a):
        base = base_motion_from_pinocchio(q, v, a)
        kins = [arm_kinematics(x.geometry, base, arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a)) for x in arms]
        return [k.J_L for k in kins]

    def rnea(q, v, a):
        return pin.rnea(model, data, q, v, a)

    def rnea_and_world_wrenches(q, v, a):
        pin.rnea(model, data, q, v, a)
        pin.forwardKinematics(model, data, q)
        return [data.oMi[int(j)].act(data.f[int(j)]) for x in arms for j in x.joint_ids]

    rows = [
        ("closed form, all arms (7a)-(20)", _time_per_call(closed_form, states, repeat)),
        ("  of which kinematics (7a)-(17)", _time_per_call(kinematics_only, states, repeat)),
        ("  of which q, v, a to Base/ArmMotion", _time_per_call(conversions_only, states, repeat)),
        ("kinematics + Jacobians (13)-(14) read", _time_per_call(with_jacobians, states, repeat)),
        ("pinocchio.rnea, whole robot", _time_per_call(rnea, states, repeat)),
        ("rnea + forwardKinematics + f to world", _time_per_call(rnea_and_world_wrenches, states, repeat)),
    ]
    dofs = "+".join(str(x.geometry.n_joints) for x in arms)
    print(f"\n{name}: nv = {model.nv}, arms {dofs} DOF, {n_states} states x {repeat} rounds")
    print(f"  {'evaluation':<40} {'us/call':>10} {'x rnea':>8}")
    ref = next(us for label, us in rows if label.startswith("pinocchio.rnea"))
    for label, us in rows:
        print(f"  {label:<40} {us:>10.1f} {us / ref:>8.1f}")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--states", type=int, default=200)
    args = parser.parse_args()
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}")
    robot = swmr.build_robot(swmr.PAPER)
    bench("paper robot (two 3-DOF arms)", robot.model, robot_arm_geometries(robot),
          n_states=args.states, repeat=args.repeat)


if __name__ == "__main__":
    main()
