"""The state derivative of the robot on Pinocchio.

State: Pinocchio's ``(q, v)`` (see :mod:`swmr.model`). External forces:

- suspension: a generalized force ``-F_s`` in each prismatic joint (it pushes
  the wheel down and, through the joint, the base up);
- tire and course-keeper forces: applied to each wheel at its contact point
  (the ground point below the wheel centre) through Pinocchio's ``fext``,
  expressed in the wheel joint's local frame about its origin;
- heading moment Nn: a pure moment on the base, in ``fext`` of the root joint.

Arm motion is prescribed by default (hybrid dynamics): the arm joint
accelerations are given, the base and wheels are free, the arm torques come
out. With ``M`` partitioned into free (f) and prescribed (p) rates and
``b = RNEA(q, v, [0; a_p], fext)``, the free accelerations solve
``M_ff a_f = tau_f - b_f`` and the arm torques are ``tau_p = b_p + M_pf a_f``.
The torque-driven option feeds a computed-torque law through ABA instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from swmr.forces import CourseKeeper, suspension_preload, tire_force
from swmr.frames import base_rotation
from swmr.maneuver import Scenario
from swmr.model import Robot
from swmr.params import WHEEL_NAMES


@dataclass
class Evaluation:
    """Everything computed for one state; arrays per wheel in order FR, FL, BR, BL.

    Attributes:
        a: Pinocchio acceleration, ``(nv,)``.
        tau_arm: Arm joint torques (forces for prismatic joints), in
            ``robot.arm_idx_v`` order, [N m] or [N].
        wheel_centre: World wheel-centre positions, ``(4, 3)``, [m].
        ground: Ground height under each wheel centre, ``(4,)``, [m].
        suspension: Force pushing base and wheel apart, ``(4,)``, [N].
        tire: Vertical ground force on each wheel, ``(4,)``, [N].
        drive: ``(FT, Ffric, Nn)`` of the course keeper, [N], [N], [N m].
    """

    a: np.ndarray
    tau_arm: np.ndarray
    wheel_centre: np.ndarray
    ground: np.ndarray
    suspension: np.ndarray
    tire: np.ndarray
    drive: tuple[float, float, float]


class RobotDynamics:
    """State derivative of ``robot`` in ``scenario`` (forces, terrain, manoeuvre).

    Args:
        robot: From :func:`swmr.build_robot` of ``scenario.robot``.
        scenario: Terrain, manoeuvre and force-law settings.
    """

    def __init__(self, robot: Robot, scenario: Scenario):
        self.robot = robot
        self.scenario = scenario
        self.params = robot.params
        model = self.model = robot.model
        self.data = model.createData()
        self.terrain = scenario.terrain
        self.prescribed = scenario.prescribed_arms

        self.iq_s = robot.suspension_idx_q
        self.iv_s = robot.suspension_idx_v
        self.iq_arm = robot.arm_idx_q
        self.iv_arm = robot.arm_idx_v
        self.iv_free = np.sort(np.concatenate([np.arange(6), self.iv_s]))
        self._ix_ff = np.ix_(self.iv_free, self.iv_free)
        self._ix_pf = np.ix_(self.iv_arm, self.iv_free)
        self._zero3 = np.zeros(3)
        self.wheel_joint = [robot.wheels[w].joint.joint_id for w in WHEEL_NAMES]
        self.r_w = np.array(self.params.wheel.positions)  # (4, 3) base frame
        self.radius = self.params.wheel.radius
        self.k_s = self.params.suspension.stiffness
        self.c_s = self.params.suspension.damping

        self._trajectories = [
            (scenario.arm_trajectory(a.name), robot.arms[a.name].idx_q) for a in self.params.arms
        ]
        self._arm_cache: dict[float, tuple] = {}
        self.fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self.fext.append(pin.Force.Zero())

        q_home = robot.home_configuration()
        self.preload = suspension_preload(self.params, self._sprung_com_xy(q_home))
        M = pin.crba(model, self.data, q_home)
        self.keeper = CourseKeeper(scenario.maneuver.keeper, robot.total_mass, float(M[5, 5]))
        self.speed = scenario.maneuver.speed

    def _sprung_com_xy(self, q: np.ndarray) -> np.ndarray:
        """Horizontal CM of base + arms in the base frame at ``q`` (base at the origin, level)."""
        q = q.copy()
        q[:7] = pin.neutral(self.model)[:7]
        com = pin.centerOfMass(self.model, self.data, q)
        wheels = self.params.wheel.mass * self.r_w.sum(axis=0)
        return ((self.robot.total_mass * com - wheels) / self.params.sprung_mass)[:2]

    # --- the prescribed arm motion ----------------------------------------------------------------

    def arm_reference(self, t: float):
        """Arm joint values, rates and accelerations at ``t`` [s], in ``arm_idx`` order."""
        cached = self._arm_cache.get(t)
        if cached is not None:
            return cached
        if not self._trajectories:
            z = np.zeros(0)
            out = (z, z, z)
        else:
            parts = [traj(t) for traj, _ in self._trajectories]
            out = tuple(np.concatenate([p[k] for p in parts]) for k in range(3))
        if len(self._arm_cache) > 8:
            self._arm_cache.clear()
        self._arm_cache[t] = out
        return out

    def impose_arms(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Overwrite the arm joints of (q, v) in place with the reference at ``t``."""
        if self.prescribed and len(self.iq_arm):
            qa, va, _ = self.arm_reference(t)
            q[self.iq_arm] = qa
            v[self.iv_arm] = va

    # --- forces -----------------------------------------------------------------------------------

    def _forces(self, t, q, v):
        """Suspension, tire and course-keeper forces; fills ``self.fext``.

        Returns ``(tau, centre, ground, susp, tire, drive)`` with ``tau`` the
        generalized joint forces of the suspensions, shape ``(nv,)``.
        """
        R = base_rotation(q)
        p = q[:3]
        v_lin, w = v[:3], v[3:6]
        s, sd = q[self.iq_s], v[self.iv_s]
        r = self.r_w.copy()
        r[:, 2] += s
        centre = p + r @ R.T
        # wheel-centre velocity, base frame: v + w x r + sdot e_z  (w x r = r @ skew(w).T)
        vel_b = v_lin + r @ np.array([[0.0, w[2], -w[1]], [-w[2], 0.0, w[0]], [w[1], -w[0], 0.0]])
        vel_b[:, 2] += sd
        vel = vel_b @ R.T
        ground, gx, gy = self.terrain.height_and_slope(centre[:, 0], centre[:, 1])
        penetration = ground + self.radius - centre[:, 2]
        rate = gx * vel[:, 0] + gy * vel[:, 1] - vel[:, 2]
        tire = tire_force(self.params, penetration, rate)
        susp = self.preload + self.k_s * s + self.c_s * sd

        # course keeper, on the base CM in the world frame
        x_ref, v_ref, a_ref = self.speed(t)
        yaw = math.atan2(-R[0, 1], R[0, 0])
        yaw_rate = R[2] @ w
        ft, ffric, nn = self.keeper(x_ref, v_ref, a_ref, p, R @ v_lin, yaw, yaw_rate)

        # world forces on the wheels at their contact points
        force = np.zeros((4, 3))
        force[:, 2] = tire
        contact = tire > 0.0
        n_contact = int(np.count_nonzero(contact))
        if n_contact and (ft or ffric):
            c, sn = math.cos(yaw), math.sin(yaw)
            force[contact, 0] += (ft * c - ffric * sn) / n_contact
            force[contact, 1] += (ft * sn + ffric * c) / n_contact
        # moment about the wheel centre of a force at (centre + lever e_z), lever = ground - centre_z
        lever = ground - centre[:, 2]
        moment = np.zeros((4, 3))
        moment[:, 0] = -lever * force[:, 1]
        moment[:, 1] = lever * force[:, 0]
        f_local = force @ R  # rows R^T F: the wheel joint frame is parallel to the base frame
        m_local = moment @ R
        fext = self.fext
        for i, jid in enumerate(self.wheel_joint):
            fext[jid] = pin.Force(f_local[i], m_local[i])
        fext[1] = pin.Force(self._zero3, nn * R[2])  # R^T (0, 0, Nn) = Nn * (row 2 of R)
        tau = np.zeros(self.model.nv)
        tau[self.iv_s] = -susp
        return tau, centre, ground, susp, tire, (ft, ffric, nn)

    # --- the derivative ---------------------------------------------------------------------------

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Pinocchio acceleration ``a = dv/dt`` at time ``t`` [s], shape ``(nv,)``."""
        tau = self._forces(t, q, v)[0]
        qa, va, aa = self.arm_reference(t)
        if self.prescribed or not len(self.iv_arm):
            return self._hybrid(q, v, tau, aa)[0]
        tau[self.iv_arm] = self._computed_torque(q, v, tau, qa, va, aa)
        return pin.aba(self.model, self.data, q, v, tau, self.fext)

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray) -> Evaluation:
        """Forces, accelerations and arm torques at time ``t`` [s], state (q, v)."""
        tau, centre, ground, susp, tire, drive = self._forces(t, q, v)
        qa, va, aa = self.arm_reference(t)
        if self.prescribed or not len(self.iv_arm):
            a, tau_arm = self._hybrid(q, v, tau, aa, torques=True)
        else:
            tau_arm = self._computed_torque(q, v, tau, qa, va, aa)
            tau[self.iv_arm] = tau_arm
            a = pin.aba(self.model, self.data, q, v, tau, self.fext)
        return Evaluation(a, tau_arm, centre, ground, susp, tire, drive)

    def _computed_torque(self, q, v, tau, qa, va, aa):
        """Arm torques of a computed-torque law tracking the reference (torque-driven arms)."""
        kp, kd = 400.0, 40.0  # [1/s^2], [1/s]: a critically damped 20 rad/s loop
        a_des = aa + kd * (va - v[self.iv_arm]) + kp * (qa - q[self.iq_arm])
        return self._hybrid(q, v, tau, a_des, torques=True)[1]

    def _hybrid(self, q, v, tau, a_arm, torques=False):
        """Free accelerations (and arm torques) for given arm accelerations ``a_arm``."""
        model, data = self.model, self.data
        a = np.zeros(model.nv)
        a[self.iv_arm] = a_arm
        b = pin.rnea(model, data, q, v, a, self.fext)
        M = pin.crba(model, data, q)  # the binding returns the full symmetric matrix
        f = self.iv_free
        _, a_f, info = dposv(M[self._ix_ff], tau[f] - b[f], lower=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"mass matrix not positive definite (LAPACK dposv info {info})")
        a[f] = a_f
        if not torques:
            return a, None
        return a, b[self.iv_arm] + M[self._ix_pf] @ a_f

    # --- joint wrenches ---------------------------------------------------------------------------

    def arm_base_wrenches(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> dict[str, np.ndarray]:
        """Force and moment that the base exerts on each arm's first link.

        From RNEA's ``Data.f`` at the arm's first joint (the spatial force that
        the parent applies to the joint's subtree), rotated to the world frame;
        the moment is about the joint-1 origin. Call after :meth:`evaluate` at
        the same state, so that ``fext`` holds that state's forces.

        Returns:
            ``{arm: array (6,)}``: ``[f_x, f_y, f_z, n_x, n_y, n_z]`` in [N] and [N m].
        """
        model, data = self.model, self.data
        pin.rnea(model, data, q, v, a, self.fext)
        pin.forwardKinematics(model, data, q)
        out = {}
        for name, ref in self.robot.arms.items():
            jid = ref.joints[0].joint_id
            R = data.oMi[jid].rotation
            f = data.f[jid]
            out[name] = np.concatenate([R @ f.linear, R @ f.angular])
        return out
