"""Microseconds per state: the closed-form wrench (all arms), numpy reference and compiled, vs RNEA.

Run: ``python benchmarks/bench_wrench.py [--repeat N] [--states N] [--detail] [--no-compile-time]
[--all-robots]``.

Prints, for the paper robot (``--all-robots``: also the test suite's prismatic-arm and three-arm
robots), at the same random states (Pinocchio's q, v, a; the rounds of
the evaluations are interleaved, so the ratios are of one run):

- the reference closed form (:func:`swmr.closed_form.interaction_wrenches`, eqs 7a-20 in numpy,
  from q, v, a through ``base_motion_from_pinocchio`` / ``arm_motion_from_pinocchio``);
- the compiled closed form (:class:`swmr.closed_form.WrenchEvaluator`: the same sums in one numba
  kernel), the call a control loop makes, and its kernel alone (without the argument checks);
- one ``pinocchio.rnea`` on the whole robot (every joint's torque and local wrench), and RNEA
  plus the forward kinematics and rotations that give the closed form's world-frame wrenches;
- with ``--detail``, the reference's parts (kinematics, conversions, Jacobians read).

Times are the median over ``--repeat`` rounds of ``--states`` states. Then the largest
difference, over those states, of the compiled closed form from the reference and from RNEA
(relative to each arm's wrench scale, as ``swmr.verify.wrench``), and the kernel's compile
time in a fresh process with an empty numba cache and its load time in a second process that
finds the cache (each the time to import :mod:`swmr.compiled.wrench` and make a first call).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import pinocchio as pin

import swmr
from swmr.closed_form import (
    WrenchEvaluator,
    arm_kinematics,
    arm_motion_from_pinocchio,
    base_motion_from_pinocchio,
    interaction_wrenches,
    robot_arm_geometries,
)
from swmr.verify.wrench import locate_arms, pinocchio_joint_wrenches, random_state

# A fresh process: import the kernels (compiled for their signature at import, or loaded from the
# cache) and make one call on the paper robot; prints the times [s] as JSON.
_CHILD = r"""
import json, time
t0 = time.perf_counter()
import numpy as np, swmr
from swmr.closed_form import robot_arm_geometries
from swmr.verify.wrench import locate_arms
t1 = time.perf_counter()
from swmr.compiled import wrench as kernels
t2 = time.perf_counter()
robot = swmr.build_robot(swmr.PAPER)
arms = locate_arms(robot.model, robot_arm_geometries(robot))
geo, ints = kernels.pack_geometry([x.geometry for x in arms], [x.idx_q for x in arms],
                                  [x.idx_v for x in arms], np.array(robot.model.gravity.linear))
import pinocchio as pin
q, v = pin.neutral(robot.model), np.zeros(robot.model.nv)
t3 = time.perf_counter()
kernels.wrenches_from_pinocchio(q, v, v, np.zeros((len(arms), 6)), geo, ints)
t4 = time.perf_counter()
print(json.dumps({"swmr_import": t1 - t0, "kernel_import": t2 - t1, "first_call": t4 - t3}))
"""


def _child_times(cache_dir: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _interleaved(fns: dict, states, repeat: int) -> dict:
    """Median microseconds per call of each function over ``repeat`` rounds; in each round every
    function runs over all states in turn (so load changes hit them alike), after an untimed
    pass over 20 of them (so that none pays for the caches that the previous one filled)."""
    rounds = {label: [] for label in fns}
    for _ in range(repeat):
        for label, fn in fns.items():
            for s in states[:20]:
                fn(*s)
            t0 = time.perf_counter()
            for s in states:
                fn(*s)
            rounds[label].append((time.perf_counter() - t0) / len(states) * 1e6)
    return {label: statistics.median(us) for label, us in rounds.items()}


def _worst_differences(model, arms, evaluator, states_ee) -> tuple[float, float]:
    """Largest |compiled - reference| and |compiled - RNEA| over states, joints and f, n, tau,
    each relative to the arm's scale (F = max |f|, N = max(|n|, L F) with L the lever sum)."""
    data = model.createData()
    g = np.array(model.gravity.linear)
    worst_ref = worst_pin = 0.0
    for q, v, a, ee in states_ee:
        fast = evaluator(q, v, a, np.array([np.concatenate(w) for w in ee]))
        motions = [arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a, ee_force=f, ee_moment=n)
                   for x, (f, n) in zip(arms, ee)]  # fmt: skip
        ref = interaction_wrenches([x.geometry for x in arms], base_motion_from_pinocchio(q, v, a), motions, gravity=g)
        pins = pinocchio_joint_wrenches(model, data, q, v, a, arms, ee)
        for x, r, (f_p, n_p, tau_p), (f_ee, n_ee) in zip(arms, ref, pins, ee):
            rows = evaluator.rows[x.geometry.name]
            F = max(np.abs(r.f).max(), np.abs(f_ee).max())
            L = np.linalg.norm(r.kinematics.l, axis=1).sum() + np.linalg.norm(r.kinematics.rt, axis=1).sum()
            N = max(np.abs(r.n).max(), np.abs(n_ee).max(), L * F)
            for other, target in ((r.f, r.n, r.tau), "ref"), ((f_p, n_p, tau_p), "pin"):
                err = max(np.abs(fast.f[rows] - other[0]).max() / F, np.abs(fast.n[rows] - other[1]).max() / N,
                          np.abs(fast.tau[rows] - other[2]).max() / N)  # fmt: skip
                if target == "ref":
                    worst_ref = max(worst_ref, err)
                else:
                    worst_pin = max(worst_pin, err)
    return worst_ref, worst_pin


def bench(name, model, geoms, *, n_states=200, repeat=7, seed=0, detail=False):
    arms = locate_arms(model, geoms)
    rng = np.random.default_rng(seed)
    weight = np.mean([x.geometry.total_mass for x in arms]) * 9.81
    states_ee = [random_state(model, arms, rng, wrench_scale=weight) for _ in range(n_states)]
    states = [s[:3] for s in states_ee]
    data = model.createData()
    g = np.array(model.gravity.linear)
    evaluator = WrenchEvaluator(model, geoms)

    no_ee = np.zeros((len(arms), 6))

    def reference(q, v, a):
        base = base_motion_from_pinocchio(q, v, a)
        motions = [arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a) for x in arms]
        return interaction_wrenches(geoms, base, motions, gravity=g)

    def kernel(q, v, a):
        return evaluator._kernel(q, v, a, no_ee, evaluator._geo, evaluator._ints)

    def rnea(q, v, a):
        return pin.rnea(model, data, q, v, a)

    def rnea_and_world_wrenches(q, v, a):
        pin.rnea(model, data, q, v, a)
        pin.forwardKinematics(model, data, q)
        return [data.oMi[int(j)].act(data.f[int(j)]) for x in arms for j in x.joint_ids]

    fns = {
        "reference closed form (numpy), all arms": reference,
        "compiled closed form, WrenchEvaluator(q, v, a)": evaluator,
        "  of which the kernel alone": kernel,
        "pinocchio.rnea, whole robot": rnea,
        "rnea + forwardKinematics + f to world": rnea_and_world_wrenches,
    }
    if detail:
        def motions(q, v, a):
            return [arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a) for x in arms]

        def kinematics_only(q, v, a):
            base = base_motion_from_pinocchio(q, v, a)
            return [arm_kinematics(x.geometry, base, mo) for x, mo in zip(arms, motions(q, v, a))]

        def conversions_only(q, v, a):
            return base_motion_from_pinocchio(q, v, a), motions(q, v, a)

        def with_jacobians(q, v, a):
            return [k.J_L for k in kinematics_only(q, v, a)]

        fns.update({
            "reference: kinematics (7a)-(17) only": kinematics_only,
            "reference: q, v, a to Base/ArmMotion only": conversions_only,
            "reference: kinematics + Jacobians read": with_jacobians,
        })  # fmt: skip
    for fn in fns.values():  # warm up (and compile nothing: the kernel's signature is fixed)
        fn(*states[0])
    times = _interleaved(fns, states, repeat)

    dofs = "+".join(str(x.geometry.n_joints) for x in arms)
    print(f"\n{name}: nv = {model.nv}, arms {dofs} DOF, {n_states} states x {repeat} rounds (interleaved)")
    print(f"  {'evaluation':<48} {'us/state':>9} {'x rnea':>8} {'x compiled':>11}")
    ref_us = times["pinocchio.rnea, whole robot"]
    fast_us = times["compiled closed form, WrenchEvaluator(q, v, a)"]
    for label, us in times.items():
        print(f"  {label:<48} {us:>9.2f} {us / ref_us:>8.2f} {us / fast_us:>11.2f}")
    worst_ref, worst_pin = _worst_differences(model, arms, evaluator, states_ee)
    print(f"  compiled vs reference: largest difference {worst_ref:.1e} of the arm's scale (tests: <= 1e-12)")
    print(f"  compiled vs RNEA:      largest difference {worst_pin:.1e} of the arm's scale (tests: <= 1e-9)")
    return times


def compile_times() -> None:
    with tempfile.TemporaryDirectory(prefix="swmr_numba_cache_") as cache:
        first = _child_times(cache)
        second = _child_times(cache)
    print("\nkernel compile and cache (fresh processes; NUMBA_CACHE_DIR an empty temporary directory)")
    print(f"  {'process':<48} {'import [s]':>11} {'1st call [s]':>13}")
    print(f"  {'first (empty cache: compiles)':<48} {first['kernel_import']:>11.2f} {first['first_call']:>13.4f}")
    print(f"  {'second (finds the cache: loads)':<48} {second['kernel_import']:>11.2f} {second['first_call']:>13.4f}")
    print(f"  (import of swmr itself, not counted: {first['swmr_import']:.2f} s, {second['swmr_import']:.2f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--states", type=int, default=200)
    parser.add_argument("--detail", action="store_true", help="also time the reference's parts")
    parser.add_argument("--no-compile-time", action="store_true", help="skip the two fresh processes")
    parser.add_argument("--all-robots", action="store_true",
                        help="also the test suite's prismatic-arm and three-arm (1+3+6 DOF) robots")
    args = parser.parse_args()
    import numba

    print(f"pinocchio {pin.__version__}, numpy {np.__version__}, numba {numba.__version__}, "
          f"python {platform.python_version()}, {platform.machine()}")
    robot = swmr.build_robot(swmr.PAPER)
    bench("paper robot (two 3-DOF arms)", robot.model, robot_arm_geometries(robot),
          n_states=args.states, repeat=args.repeat, detail=args.detail)
    if args.all_robots:
        sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        from tests.robots import prismatic_arm_params, three_arms_params

        for label, params in (("prismatic-arm robot (R-P-R + 3-DOF)", prismatic_arm_params()),
                              ("three-arm robot (1 + 3 + 6 DOF)", three_arms_params())):  # fmt: skip
            other = swmr.build_robot(params)
            bench(label, other.model, robot_arm_geometries(other),
                  n_states=args.states, repeat=args.repeat, detail=args.detail)
    if not args.no_compile_time:
        compile_times()


if __name__ == "__main__":
    main()
