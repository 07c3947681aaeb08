"""The paper's closed-form wrench (swmr.closed_form) against Pinocchio's RNEA and hand calculations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import swmr
from swmr import PAPER, ArmParams, JointType
from swmr.arm_geometry import ArmGeometry, arm_geometry_from_model, arm_geometry_from_params
from swmr.closed_form import (
    ArmMotion,
    BaseMotion,
    arm_kinematics,
    arm_motion_from_pinocchio,
    arm_wrenches,
    base_motion_from_pinocchio,
    interaction_wrenches,
    robot_arm_geometries,
)
from swmr.errors import ParameterError
from swmr.frames import nudot_from_a, rotation_from_euler_xyz
from swmr.verify.wrench import locate_arms, pinocchio_joint_wrenches

from tests.robots import PANDA_JOINTS, example_robot_data_urdf, prismatic_arm_params, three_arms_params, ur5_panda_model

G = 9.81
# Both sides are exact formulas evaluated in double precision: measured disagreement is a few
# eps (<1e-14) of the wrench's scale; 1e-9 (the bound) leaves 5 orders of margin while a
# wrong term, frame or sign gives errors of order 1.
RTOL = 1e-9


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
    """(model, data, arms located in the model) for each test robot."""
    model, geoms = SUBJECTS[request.param]()
    return model, model.createData(), locate_arms(model, geoms)


def _closed_form_at(model, arms, q, v, a, ee):
    base = base_motion_from_pinocchio(q, v, a)
    motions = [
        arm_motion_from_pinocchio(x.idx_q, x.idx_v, q, v, a, ee_force=f, ee_moment=n) for x, (f, n) in zip(arms, ee)
    ]
    return interaction_wrenches([x.geometry for x in arms], base, motions, gravity=model.gravity.linear)


def _assert_agree(model, data, arms, q, v, a, ee):
    cf = _closed_form_at(model, arms, q, v, a, ee)
    ref = pinocchio_joint_wrenches(model, data, q, v, a, arms, ee)
    for arm, w, (f, n, tau), (f_ee, n_ee) in zip(arms, cf, ref, ee):
        F = max(np.abs(f).max(), np.abs(f_ee).max())  # the arm's force scale [N]
        reach = np.linalg.norm(w.kinematics.l, axis=1).sum() + np.linalg.norm(w.kinematics.rt, axis=1).sum()
        N = max(np.abs(n).max(), np.abs(n_ee).max(), reach * F)  # its moment scale [N m]
        name = arm.geometry.name
        np.testing.assert_allclose(w.f, f, rtol=RTOL, atol=RTOL * F, err_msg=f"{name}: f_e")
        np.testing.assert_allclose(w.n, n, rtol=RTOL, atol=RTOL * N, err_msg=f"{name}: n_e")
        scale = np.where(arm.geometry.prismatic, F, N)
        err = np.abs(w.tau - tau)
        assert np.all(err <= RTOL * (np.abs(tau) + scale)), f"{name}: tau_e {w.tau} != {tau}" 
        np.testing.assert_allclose(w.W1, np.concatenate([n[0], f[0]]), rtol=RTOL, atol=RTOL * max(F, N))


unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def states(draw, model, arms):
    """A state far from small angles: roll and pitch up to 80 deg, any yaw, joints over a full turn."""
    roll, pitch = draw(st.floats(-1.4, 1.4)), draw(st.floats(-1.4, 1.4))
    yaw = draw(st.floats(-np.pi, np.pi))
    q = np.zeros(model.nq)
    q[:3] = draw(hnp.arrays(float, 3, elements=st.floats(-10.0, 10.0)))
    q[3:7] = pin.Quaternion(rotation_from_euler_xyz(roll, pitch, yaw)).coeffs()
    q[7:] = np.pi * draw(hnp.arrays(float, model.nq - 7, elements=unit))
    for arm in arms:  # prismatic joints over +-1 m
        q[arm.idx_q] = np.where(arm.geometry.prismatic, q[arm.idx_q] / np.pi, q[arm.idx_q])
    v = 3.0 * draw(hnp.arrays(float, model.nv, elements=unit))
    a = 10.0 * draw(hnp.arrays(float, model.nv, elements=unit))
    ee = []
    for arm in arms:
        w = arm.geometry.total_mass * G * draw(hnp.arrays(float, 6, elements=unit))
        ee.append((w[:3], w[3:]))
    return q, v, a, ee


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_matches_rnea_at_random_states(subject, data):
    """At 200 random states per robot (+ end-effector wrenches), f_e, n_e at every joint, W_1 and
    tau_e from (18)-(20) equal RNEA's Data.f (world frame, about the joint) and tau."""
    model, pdata, arms = subject
    q, v, a, ee = data.draw(states(model, arms))
    _assert_agree(model, pdata, arms, q, v, a, ee)


# --- the Jacobians' time derivatives, against finite differences --------------------------------


def _kin_along(geom, t, *, p0, R0, v0, w0, q0, qd):
    """Kinematics at time t on the curve p = p0 + v0 t, R = exp(t [w0]x) R0, q = q0 + qd t."""
    base = BaseMotion(p0 + t * v0, pin.exp3(t * w0) @ R0, np.concatenate([v0, w0]), np.zeros(6))
    return arm_kinematics(geom, base, ArmMotion(q0 + t * qd, qd, np.zeros_like(qd)))


@pytest.mark.parametrize("params", [PAPER, prismatic_arm_params(), three_arms_params()], ids=lambda p: p.name)
def test_jacobians_are_derivatives(params, rng):
    """J_L nu, J_A nu are the rates of (7a), (8); Jd_L, Jd_A the rates of J_L, J_A (central differences)."""
    h = 1e-5
    for geom in map(arm_geometry_from_params, params.arms):
        P = geom.n_joints
        curve = dict(
            p0=rng.normal(size=3), R0=pin.exp3(rng.normal(size=3)), v0=rng.normal(size=3),
            w0=rng.normal(size=3), q0=rng.uniform(-3, 3, P), qd=rng.normal(size=P),
        )  # fmt: skip
        k0, kp, km = (_kin_along(geom, t, **curve) for t in (0.0, h, -h))
        nu = np.concatenate([curve["v0"], curve["w0"], curve["qd"]])
        # O(h^2) truncation ~1e-10 and round-off ~1e-16/h ~1e-11 against O(1)..O(10) values
        np.testing.assert_allclose((kp.R_C - km.R_C) / (2 * h), k0.J_L @ nu, atol=1e-7)
        np.testing.assert_allclose(k0.J_A @ nu, k0.omega, atol=1e-12)
        np.testing.assert_allclose((kp.J_L - km.J_L) / (2 * h), k0.Jd_L, atol=1e-7)
        np.testing.assert_allclose((kp.J_A - km.J_A) / (2 * h), k0.Jd_A, atol=1e-7)


# --- special cases by hand ----------------------------------------------------------------------


def _static_state(robot, *, euler, arm_q):
    q = robot.home_configuration()
    q[3:7] = pin.Quaternion(rotation_from_euler_xyz(*euler)).coeffs()
    for name, values in arm_q.items():
        q[robot.arms[name].idx_q] = values
    return q, np.zeros(robot.model.nv), np.zeros(robot.model.nv)


def _wrench_at(robot, q, v, a, arm_name):
    geoms = robot_arm_geometries(robot)
    k = robot.params.arm_names.index(arm_name)
    ref = robot.arms[arm_name]
    base = base_motion_from_pinocchio(q, v, a)
    motion = arm_motion_from_pinocchio(ref.idx_q, ref.idx_v, q, v, a)
    return arm_wrenches(geoms[k], base, motion, gravity=np.array([0.0, 0.0, -robot.params.gravity]))


def test_arm_at_rest_holds_its_weight(paper_robot):
    """At rest, the base holds armR up: f_1 = -M g = (0, 0, +M 9.81) in the world whatever the base
    orientation, and n_1 = sum_i (R_Ci - joint 1) x m_i 9.81 e_z, CMs placed by hand (PUMA geometry)."""
    euler = (0.5, -0.4, 1.1)  # a rotated base: a wrong frame gives another number
    q1, q2, q3 = 0.7, 0.4, -0.9  # a non-zero waist angle
    q, v, a = _static_state(paper_robot, euler=euler, arm_q={"armR": (q1, q2, q3)})
    w = _wrench_at(paper_robot, q, v, a, "armR")
    M = 2_000.0 + 1_830.0 + 688.0
    # 1e-12: a sum of three exactly representable masses times g, round-off only
    np.testing.assert_allclose(w.f[0], [0.0, 0.0, M * G], rtol=0, atol=1e-12 * M * G)
    # by hand, mount frame (parallel to the base): link 1 vertical (1.0 m), links 2, 3 (5.2, 1.8 m)
    # in the vertical plane at azimuth q1, elevations q2 and q2 + q3, CMs at mid-length
    def up(elev):
        return np.array([np.cos(elev) * np.cos(q1), np.cos(elev) * np.sin(q1), np.sin(elev)])

    cms = [np.array([0, 0, 0.5]), np.array([0, 0, 1.0]) + 2.6 * up(q2), np.array([0, 0, 1.0]) + 5.2 * up(q2) + 0.9 * up(q2 + q3)]
    R0 = rotation_from_euler_xyz(*euler)
    n1 = sum(np.cross(R0 @ c, [0.0, 0.0, m * G]) for c, m in zip(cms, (2_000.0, 1_830.0, 688.0)))
    np.testing.assert_allclose(w.n[0], n1, rtol=0, atol=1e-12 * M * G * 8.0)
    # the same value is NOT what a joint-local or base-frame reading would give
    assert np.linalg.norm(R0.T @ w.f[0] - w.f[0]) > 0.1 * M * G


def test_spinning_link_centripetal_force():
    """A single horizontal link (mass m, CM at d from a vertical axis) spinning at a constant rate
    omega on a still base needs f_1 = m g up plus m omega^2 d towards the axis."""
    m, L, omega, q1 = 300.0, 2.0, 1.7, 0.6
    arm = ArmParams(name="spin", mount=(0.0, 0.0, 0.5), link_masses=(m,), link_lengths=(L,),
                    joint_axes=((0, 0, 1),), link_directions=((1, 0, 0),))  # fmt: skip
    geom = arm_geometry_from_params(arm)
    R0 = rotation_from_euler_xyz(0.0, 0.0, 0.4)  # yaw only: the axis stays vertical
    base = BaseMotion(np.zeros(3), R0, np.zeros(6), np.zeros(6))
    w = arm_wrenches(geom, base, ArmMotion([q1], [omega], [0.0]), gravity=np.array([0, 0, -G]))
    d = L / 2
    radial = R0 @ np.array([np.cos(q1), np.sin(q1), 0.0])  # from the axis to the CM
    expected = m * G * np.array([0, 0, 1.0]) - m * omega**2 * d * radial
    # closed-form arithmetic on O(1e3) numbers: round-off ~1e-13 N
    np.testing.assert_allclose(w.f[0], expected, rtol=0, atol=1e-10)
    assert np.linalg.norm(w.f[0][:2]) == pytest.approx(m * omega**2 * d, rel=1e-12)
    # a principal axis through the joint: the waist needs no torque at constant rate
    assert abs(w.tau[0]) < 1e-10


def test_prismatic_joint_force_is_along_its_axis(rng):
    """A vertical prismatic joint at rest carries the weight outboard of it: tau = f . z = M_e 9.81."""
    arm = ArmParams(
        name="lift", mount=(0.0, 0.0, 0.5), link_masses=(50.0, 30.0), link_lengths=(1.0, 0.5),
        joint_types=(JointType.PRISMATIC, JointType.REVOLUTE), joint_axes=((0, 0, 1), (0, 1, 0)),
        link_directions=((0, 0, 1), (1, 0, 0)),
    )  # fmt: skip
    geom = arm_geometry_from_params(arm)
    base = BaseMotion(np.zeros(3), np.eye(3), np.zeros(6), np.zeros(6))
    w = arm_wrenches(geom, base, ArmMotion([0.3, 0.8], [0.0, 0.0], [0.0, 0.0]), gravity=np.array([0, 0, -G]))
    assert w.tau[0] == pytest.approx(80.0 * G, rel=1e-14)
    # the revolute joint 2 holds link 2's gravity moment: m d g cos(q2) about its axis (-y is up)
    assert w.tau[1] == pytest.approx(-30.0 * 0.25 * G * np.cos(0.8), rel=1e-12)


# --- sign and frame conventions ------------------------------------------------------------------


def test_f1_is_the_force_of_the_base_on_link_1(paper_robot):
    """Sign: at rest the base pushes link 1 UP (+z world), so f_1 . e_z = +M g > 0, at a rotated base."""
    q, v, a = _static_state(paper_robot, euler=(0.3, 0.5, -2.0), arm_q={"armL": (1.2, 0.3, 0.5)})
    w = _wrench_at(paper_robot, q, v, a, "armL")
    assert w.f[0][2] == pytest.approx(4_518.0 * G, rel=1e-14)
    np.testing.assert_allclose(w.wrench_on_base[3:], [0.0, 0.0, -4_518.0 * G], atol=1e-9)


def test_reaction_on_the_base_is_minus_w1(paper_robot, rng):
    """Newton-Euler of the base body alone closes with the arms' reactions -f_1, -n_1 (at joint 1):
    what RNEA's root joint applies, minus the wheels' and the arms' pulls, accelerates the base."""
    model, data = paper_robot.model, paper_robot.model.createData()
    m0, I0_body = PAPER.base.mass, PAPER.base.inertia_matrix
    for _ in range(5):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        q[3:7] = pin.Quaternion(rng.normal(size=4)).normalized().coeffs()
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        pin.rnea(model, data, q, v, a)
        pin.forwardKinematics(model, data, q)
        R0, c0 = data.oMi[1].rotation, data.oMi[1].translation
        F = R0 @ data.f[1].linear
        Nm = R0 @ data.f[1].angular  # about the base origin = base CM
        for wheel in paper_robot.wheels.values():
            M = data.oMi[wheel.joint.joint_id]
            f_w = M.rotation @ data.f[wheel.joint.joint_id].linear
            F -= f_w
            Nm -= M.rotation @ data.f[wheel.joint.joint_id].angular + np.cross(M.translation - c0, f_w)
        for name in paper_robot.params.arm_names:
            w = _wrench_at(paper_robot, q, v, a, name)
            F += w.wrench_on_base[3:]  # -f_1
            Nm += w.wrench_on_base[:3] + np.cross(w.kinematics.joints[0] - c0, w.wrench_on_base[3:])
        nudot = nudot_from_a(q, v, a)
        omega = R0 @ v[3:6]
        I0 = R0 @ I0_body @ R0.T
        # both sides O(1e5..1e6): round-off ~1e-9 relative
        np.testing.assert_allclose(F, m0 * (nudot[:3] - model.gravity.linear), rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(Nm, I0 @ nudot[3:6] + np.cross(omega, I0 @ omega), rtol=1e-9, atol=1e-5)


# --- geometry and input checks -------------------------------------------------------------------


@pytest.mark.parametrize("params", [PAPER, prismatic_arm_params(), three_arms_params()], ids=lambda p: p.name)
def test_geometry_from_params_equals_geometry_from_model(params):
    """Reading the params or the model's kinematic tree gives the same arm (URDF round trip: 1e-12)."""
    robot = swmr.build_robot(params)
    for arm in params.arms:
        a = arm_geometry_from_params(arm)
        b = arm_geometry_from_model(robot.model, arm.joint_names, tip_frame=f"{arm.name}_tip", name=arm.name)
        for key in ("prismatic", "placement_rotations", "placement_translations", "axes", "masses", "coms", "inertias", "tip"):
            np.testing.assert_allclose(getattr(a, key), getattr(b, key), atol=1e-12, err_msg=key)


def test_wrong_joint_count_is_refused():
    geom = arm_geometry_from_params(PAPER.arms[0])
    base = BaseMotion(np.zeros(3), np.eye(3), np.zeros(6), np.zeros(6))
    with pytest.raises(ParameterError, match=r"armR\.q = \(2,\) must have shape \(3,\)"):
        arm_kinematics(geom, base, ArmMotion([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]))
    with pytest.raises(ParameterError, match=r"arm\.qdot = \(3,\) must have shape \(2,\)"):
        ArmMotion([0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0])


def test_bad_geometry_is_refused():
    good = arm_geometry_from_params(PAPER.arms[0])
    fields = {k: getattr(good, k) for k in ArmGeometry.__dataclass_fields__}
    with pytest.raises(ParameterError, match=r"armR\.masses\[1\] = -1\.0 must be > 0 \[kg\]"):
        ArmGeometry(**{**fields, "masses": np.array([1.0, -1.0, 1.0])})
    with pytest.raises(ParameterError, match=r"armR\.axes = .* must be unit vectors"):
        ArmGeometry(**{**fields, "axes": 2 * good.axes})


def test_tree_arm_is_refused():
    """The closed form is for serial chains: a Panda with its two fingers is a tree."""
    from swmr.arm_geometry import append_arm

    base = swmr.build_robot(PAPER.__class__(arms=()))
    model = append_arm(base.model, example_robot_data_urdf("panda_description/urdf/panda.urdf"))
    with pytest.raises(ParameterError, match="panda_finger_joint1.*buildReducedModel"):
        arm_geometry_from_model(model, PANDA_JOINTS)
