"""The closed form's direct sums (no Jacobian matrices on the hot path) equal the Jacobian forms."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from swmr import PAPER
from swmr.arm_geometry import arm_geometry_from_params
from swmr.closed_form import ArmMotion, BaseMotion, arm_kinematics, arm_wrenches, base_motion_from_pinocchio
from swmr.frames import base_rotation, nu_from_v, nudot_from_a

from tests.robots import prismatic_arm_params, three_arms_params


def _random_case(geom, rng):
    P = geom.n_joints
    base = BaseMotion(rng.normal(size=3), pin.exp3(rng.normal(size=3)), 3 * rng.normal(size=6), 10 * rng.normal(size=6))
    motion = ArmMotion(rng.uniform(-3, 3, P), 3 * rng.normal(size=P), 10 * rng.normal(size=P), rng.normal(size=3), rng.normal(size=3))
    return base, motion


@pytest.mark.parametrize("params", [PAPER, prismatic_arm_params(), three_arms_params()], ids=lambda p: p.name)
def test_accelerations_equal_jacobian_products(params, rng):
    """a_C and alpha, summed directly, equal (16)-(17) ``Jd nu + J nudot`` to 1e-12 of their scale;
    ``J_L nu`` is the CM velocity and the Jacobians are computed once (cached)."""
    for geom in map(arm_geometry_from_params, params.arms):
        for _ in range(20):
            base, motion = _random_case(geom, rng)
            kin = arm_kinematics(geom, base, motion)
            nu = np.concatenate([base.nu, motion.qdot])
            nudot = np.concatenate([base.nudot, motion.qddot])
            a_C = kin.Jd_L @ nu + kin.J_L @ nudot
            alpha = kin.Jd_A @ nu + kin.J_A @ nudot
            np.testing.assert_allclose(kin.a_C, a_C, rtol=0, atol=1e-12 * max(1.0, np.abs(a_C).max()))
            np.testing.assert_allclose(kin.alpha, alpha, rtol=0, atol=1e-12 * max(1.0, np.abs(alpha).max()))
            assert kin.J_L is kin.J_L and kin.J_L.shape == (geom.n_joints, 3, 6 + geom.n_joints)


def test_wrench_kinematics_still_give_jacobians(rng):
    """``arm_wrenches(...).kinematics`` reads J_L, J_A as before (swmr.analytical uses them)."""
    geom = arm_geometry_from_params(PAPER.arms[0])
    base, motion = _random_case(geom, rng)
    w = arm_wrenches(geom, base, motion, gravity=np.array([0.0, 0.0, -9.81]))
    ref = arm_kinematics(geom, base, motion)
    np.testing.assert_array_equal(w.kinematics.J_L, ref.J_L)
    np.testing.assert_array_equal(w.kinematics.Jd_A, ref.Jd_A)


def test_geometry_constants_are_read_only():
    geom = arm_geometry_from_params(PAPER.arms[0])
    for a in (geom.delta, geom.Delta, geom.axes_in_parent, geom.body_vectors, *geom.turn_terms):
        assert not a.flags.writeable


def test_base_motion_is_the_frames_conversion(paper_robot):
    """base_motion_from_pinocchio gives exactly (bit for bit) swmr.frames' nu, nudot and rotation."""
    model = paper_robot.model
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        b = base_motion_from_pinocchio(q, v, a)
        np.testing.assert_array_equal(b.nu, nu_from_v(q, v)[:6])
        np.testing.assert_array_equal(b.nudot, nudot_from_a(q, v, a)[:6])
        np.testing.assert_array_equal(b.rotation, base_rotation(q))
        np.testing.assert_array_equal(b.position, q[:3])
