"""The compiled closed form (swmr.closed_form.WrenchEvaluator, swmr.compiled.wrench) against the
numpy reference (swmr.closed_form.interaction_wrenches) and against Pinocchio's RNEA."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER
from swmr.closed_form import (
    ArmMotion,
    BaseMotion,
    WrenchEvaluator,
    arm_motion_from_pinocchio,
    base_motion_from_pinocchio,
    interaction_wrenches,
    robot_arm_geometries,
)
from swmr.errors import ParameterError, UnknownNameError
from swmr.verify.wrench import locate_arms, pinocchio_joint_wrenches, random_state

from tests.robots import prismatic_arm_params, three_arms_params, ur5_panda_model

# The kernel evaluates the reference's formulas in double precision, associating the sums
# differently (and acting with R (I (R^T w)) instead of forming R I R^T): measured differences
# are at most 2e-15 of the arm's wrench scale (benchmarks/bench_wrench.py); 1e-12 leaves a
# few hundred eps of margin for longer arms, while any wrong term, sign or frame is of order 1.
SAME = 1e-12
# Against RNEA (an independent algorithm): the bound, as in tests/test_closed_form.py.
RNEA_RTOL = 1e-9


def _swmr_subject(params):
    robot = swmr.build_robot(params)
    return robot.model, robot_arm_geometries(robot)


SUBJECTS = {
    "paper": lambda: _swmr_subject(PAPER),
    "prismatic": lambda: _swmr_subject(prismatic_arm_params()),
    "three_arms": lambda: _swmr_subject(three_arms_params()),
    "ur5_panda": ur5_panda_model,
}


@pytest.fixture(scope="module", params=list(SUBJECTS))
def subject(request):
    """(model, arms located in the model, evaluator) for each test robot."""
    model, geoms = SUBJECTS[request.param]()
    return model, locate_arms(model, geoms), WrenchEvaluator(model, geoms)


def _scales(f, n, f_ee, n_ee, kin):
    """The arm's force scale F [N] and moment scale N [N m] (as swmr.verify.wrench: levers x forces)."""
    F = max(np.abs(f).max(), np.abs(f_ee).max())
    L = np.linalg.norm(kin.l, axis=1).sum() + np.linalg.norm(kin.rt, axis=1).sum()
    return F, max(np.abs(n).max(), np.abs(n_ee).max(), L * F)


def _assert_same(fast, evaluator, reference, motions):
    """``fast`` (JointWrenches) equals the reference's list of ArmWrenches to SAME of each arm's scale."""
    for k, (ref, mo) in enumerate(zip(reference, motions)):
        rows = evaluator.rows[ref.name]
        F, N = _scales(ref.f, ref.n, mo.ee_force, mo.ee_moment, ref.kinematics)
        np.testing.assert_allclose(fast.f[rows], ref.f, rtol=0, atol=SAME * F)
        np.testing.assert_allclose(fast.n[rows], ref.n, rtol=0, atol=SAME * N)
        tau_scale = np.where(evaluator.geometries[k].prismatic, F, N)
        assert np.all(np.abs(fast.tau[rows] - ref.tau) <= SAME * tau_scale)
        np.testing.assert_allclose(fast.W1[k], ref.W1, rtol=0, atol=SAME * N)


def test_equals_the_reference_at_random_states(subject):
    """At 100 random states (any base orientation, joints over their range, end-effector
    wrenches of the arms' weight), every joint's f, n, tau and each W_1 equal the numpy closed
    form's to 1e-12 of the arm's scale."""
    model, arms, evaluator = subject
    rng = np.random.default_rng(13)
    g = np.array(model.gravity.linear)
    weight = np.mean([x.geometry.total_mass for x in arms]) * 9.81
    for _ in range(100):
        q, v, a, ee = random_state(model, arms, rng, wrench_scale=weight)
        motions = [arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a, ee_force=f, ee_moment=n)
                   for x, (f, n) in zip(arms, ee)]  # fmt: skip
        base = base_motion_from_pinocchio(q, v, a)
        reference = interaction_wrenches([x.geometry for x in arms], base, motions, gravity=g)
        fast = evaluator(q, v, a, np.array([np.concatenate(w) for w in ee]))
        _assert_same(fast, evaluator, reference, motions)


def test_equals_rnea_at_random_states(subject):
    """At 100 random states, every joint's f, n, tau equal RNEA's (rotated to the world frame)
    to 1e-9 of the arm's scale."""
    model, arms, evaluator = subject
    rng = np.random.default_rng(7)
    data = model.createData()
    weight = np.mean([x.geometry.total_mass for x in arms]) * 9.81
    for _ in range(100):
        q, v, a, ee = random_state(model, arms, rng, wrench_scale=weight)
        fast = evaluator(q, v, a, np.array([np.concatenate(w) for w in ee]))
        rnea = pinocchio_joint_wrenches(model, data, q, v, a, arms, ee)
        for x, (f_pin, n_pin, tau_pin), (f_ee, n_ee) in zip(arms, rnea, ee):
            rows = evaluator.rows[x.geometry.name]
            F = max(np.abs(f_pin).max(), np.abs(f_ee).max())
            # lever lengths bound (swmr.verify.wrench's L), + 1 m for prismatic slides (|q| <= 1 m)
            L = np.abs(x.geometry.l_body).sum() + np.abs(x.geometry.r_body).sum() + 1.0
            N = max(np.abs(n_pin).max(), np.abs(n_ee).max(), L * F)
            np.testing.assert_allclose(fast.f[rows], f_pin, rtol=0, atol=RNEA_RTOL * F)
            np.testing.assert_allclose(fast.n[rows], n_pin, rtol=0, atol=RNEA_RTOL * N)
            np.testing.assert_allclose(fast.tau[rows], tau_pin, rtol=0, atol=RNEA_RTOL * N)


@pytest.mark.parametrize("params", [PAPER, prismatic_arm_params(), three_arms_params()], ids=lambda p: p.name)
def test_from_motions_equals_the_reference(params):
    """From the paper's BaseMotion / ArmMotion (not via Pinocchio's layout): prismatic joints
    beyond their usual range, large rates, equal to the reference to 1e-12 of the scale."""
    robot = swmr.build_robot(params)
    evaluator = WrenchEvaluator(robot)
    rng = np.random.default_rng(3)
    g = np.array(robot.model.gravity.linear)
    for _ in range(50):
        base = BaseMotion(rng.normal(size=3), pin.exp3(rng.normal(size=3)),
                          3 * rng.normal(size=6), 10 * rng.normal(size=6))  # fmt: skip
        motions = [ArmMotion(rng.uniform(-3, 3, gm.n_joints), 3 * rng.normal(size=gm.n_joints),
                             10 * rng.normal(size=gm.n_joints), 1e3 * rng.normal(size=3), 1e3 * rng.normal(size=3))
                   for gm in evaluator.geometries]  # fmt: skip
        _assert_same(evaluator.from_motions(base, motions), evaluator,
                     interaction_wrenches(evaluator.geometries, base, motions, gravity=g), motions)  # fmt: skip


def test_layout_of_the_result(paper_robot):
    """Rows are the arms' joints in arm order; W1 is [n_1, f_1] of each arm; tau = n . z (revolute);
    a call returns new arrays (a later call does not overwrite an earlier result)."""
    evaluator = WrenchEvaluator(paper_robot)
    model = paper_robot.model
    assert evaluator.names == ("armR", "armL") and evaluator.rows == {"armR": slice(0, 3), "armL": slice(3, 6)}
    rng = np.random.default_rng(1)
    arms = locate_arms(model, evaluator.geometries)
    q, v, a, _ = random_state(model, arms, rng)
    w = evaluator(q, v, a)
    assert w.f.shape == (6, 3) and w.n.shape == (6, 3) and w.tau.shape == (6,) and w.W1.shape == (2, 6)
    for k, s in enumerate(evaluator.rows.values()):
        np.testing.assert_array_equal(w.W1[k], np.concatenate([w.n[s.start], w.f[s.start]]))
    before = w.table.copy()
    evaluator(*random_state(model, arms, rng)[:3])
    np.testing.assert_array_equal(w.table, before)


def test_any_float_layout_is_taken_without_compiling_again(paper_robot):
    """Read-only, strided, integer or list inputs give the same numbers, and the kernel keeps its
    one compiled signature (no call compiles anew inside a control loop)."""
    from swmr.compiled import wrench as kernels

    evaluator = WrenchEvaluator(paper_robot)
    model = paper_robot.model
    q, v, a, _ = random_state(model, locate_arms(model, evaluator.geometries), np.random.default_rng(2))
    ref = evaluator(q, v, a).table
    q_ro = q.copy()
    q_ro.setflags(write=False)
    v_strided = np.repeat(v, 2)[::2]
    ee_ro = np.zeros((2, 6))
    ee_ro.setflags(write=False)
    np.testing.assert_array_equal(evaluator(q_ro, v_strided, list(a), ee_ro).table, ref)
    np.testing.assert_array_equal(evaluator(q, v, np.zeros(model.nv, dtype=int)).table,
                                  evaluator(q, v, np.zeros(model.nv)).table)  # fmt: skip
    assert len(kernels.wrenches_from_pinocchio.signatures) == 1


def test_bad_input_is_refused_naming_it(paper_robot):
    evaluator = WrenchEvaluator(paper_robot)
    model = paper_robot.model
    q, v, a, _ = random_state(model, locate_arms(model, evaluator.geometries), np.random.default_rng(4))
    with pytest.raises(ParameterError, match=rf"^q = \({model.nq - 1},\) must have shape \({model.nq},\)"):
        evaluator(q[:-1], v, a)
    with pytest.raises(ParameterError, match=r"^ee = \(6,\) must have shape \(2, 6\)"):
        evaluator(q, v, a, np.zeros(6))
    with pytest.raises(ParameterError, match="must hold real numbers"):
        evaluator(q, v + 1j, a)
    idx = int(model.idx_vs[model.getJointId("armL_q2")])
    v_bad = v.copy()
    v_bad[idx] = np.nan
    with pytest.raises(ParameterError, match=rf"^v\[{idx}\] = nan must be finite \(v of armL_q2\)"):
        evaluator(q, v_bad, a)
    a_bad = a.copy()
    a_bad[4] = np.inf
    with pytest.raises(ParameterError, match=r"^a\[4\] = inf must be finite"):
        evaluator(q, v, a_bad)
    ee = np.zeros((2, 6))
    ee[1, 5] = np.nan
    with pytest.raises(ParameterError, match=r"^ee\[1, 5\] = nan must be finite \(arm 'armL'\)"):
        evaluator(q, v, a, ee)
    with pytest.raises(ParameterError, match="one entry per arm"):
        evaluator.from_motions(base_motion_from_pinocchio(q, v, a), [])


def test_a_model_without_a_free_flyer_an_arm_or_an_arm_joint_is_refused(paper_robot):
    fixed = pin.Model()  # a fixed-base model with one revolute joint
    fixed.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    with pytest.raises(ParameterError, match="free-flyer root joint"):
        WrenchEvaluator(fixed, robot_arm_geometries(paper_robot))
    with pytest.raises(ParameterError, match="at least one arm"):
        WrenchEvaluator(paper_robot.model, ())
    other = swmr.build_robot(three_arms_params())
    with pytest.raises(UnknownNameError, match="model has no joint 'armR_q1'"):
        WrenchEvaluator(other.model, robot_arm_geometries(paper_robot))


def test_an_evaluator_goes_to_a_worker_process_by_pickle(paper_robot):
    """Pickled and loaded (as simulate_many's workers receive their arguments), it gives the
    same numbers bit for bit."""
    import pickle

    evaluator = WrenchEvaluator(paper_robot)
    model = paper_robot.model
    q, v, a, _ = random_state(model, locate_arms(model, evaluator.geometries), np.random.default_rng(6))
    copy = pickle.loads(pickle.dumps(evaluator))
    np.testing.assert_array_equal(copy(q, v, a).table, evaluator(q, v, a).table)
    assert copy.rows == evaluator.rows
