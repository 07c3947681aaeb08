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

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import cho_factor, cho_solve

from swmr.forces import CourseKeeper, suspension_preload, tire_force
from swmr.frames import base_rotation, euler_xyz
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
        self.wheel_joint = [robot.wheels[w].joint.joint_id for w in WHEEL_NAMES]
        self.r_w = np.array(self.params.wheel.positions)  # (4, 3) base frame
        self.radius = self.params.wheel.radius
        self.k_s = self.params.suspension.stiffness
        self.c_s = self.params.suspension.damping

        self._trajectories = [
            (scenario.arm_trajectory(a.name), robot.arms[a.name].idx_q) for a in self.params.arms
        ]
        self.fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self.fext.append(pin.Force.Zero())
        self._zero_force = pin.Force.Zero()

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
        if not self._trajectories:
            z = np.zeros(0)
            return z, z, z
        parts = [traj(t) for traj, _ in self._trajectories]
        return tuple(np.concatenate([p[k] for p in parts]) for k in range(3))

    def impose_arms(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Overwrite the arm joints of (q, v) in place with the reference at ``t``."""
        if self.prescribed and len(self.iq_arm):
            qa, va, _ = self.arm_reference(t)
            q[self.iq_arm] = qa
            v[self.iv_arm] = va

    # --- forces -----------------------------------------------------------------------------------

    def _forces(self, t, q, v):
        R = base_rotation(q)
        p = q[:3]
        v_lin, w = v[:3], v[3:6]
        s, sd = q[self.iq_s], v[self.iv_s]
        r = self.r_w.copy()
        r[:, 2] += s
        centre = p + r @ R.T
        vel_b = v_lin + np.cross(w, r)
        vel_b[:, 2] += sd
        vel = vel_b @ R.T
        ground = self.terrain.height(centre[:, 0], centre[:, 1])
        gx, gy = self.terrain.gradient(centre[:, 0], centre[:, 1])
        penetration = ground + self.radius - centre[:, 2]
        rate = gx * vel[:, 0] + gy * vel[:, 1] - vel[:, 2]
        tire = tire_force(self.params, penetration, rate)
        susp = self.preload + self.k_s * s + self.c_s * sd

        x_ref, v_ref, a_ref = self.speed(t)
        rpy = euler_xyz(R)
        w_world = R @ w
        v_world = R @ v_lin
        ft, ffric, nn = self.keeper(x_ref, v_ref, a_ref, p, v_world, rpy[2], w_world[2])
        contact = tire > 0.0
        n_contact = int(contact.sum())
        horizontal = np.zeros(3)
        if n_contact:
            c, sn = np.cos(rpy[2]), np.sin(rpy[2])
            horizontal = np.array([ft * c - ffric * sn, ft * sn + ffric * c, 0.0]) / n_contact

        fext = self.fext
        for i, jid in enumerate(self.wheel_joint):
            force = np.array([0.0, 0.0, tire[i]])
            if contact[i]:
                force += horizontal
            lever = np.array([0.0, 0.0, ground[i] - centre[i, 2]])  # contact point - centre, world
            fext[jid] = pin.Force(R.T @ force, R.T @ np.cross(lever, force))
        fext[1] = pin.Force(np.zeros(3), R.T @ np.array([0.0, 0.0, nn]))
        return centre, ground, susp, tire, (ft, ffric, nn)

    # --- the derivative ---------------------------------------------------------------------------

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray) -> Evaluation:
        """Forces, accelerations and arm torques at time ``t`` [s], state (q, v)."""
        model, data = self.model, self.data
        centre, ground, susp, tire, drive = self._forces(t, q, v)
        tau = np.zeros(model.nv)
        tau[self.iv_s] = -susp
        qa, va, aa = self.arm_reference(t)
        if self.prescribed or not len(self.iv_arm):
            a, tau_arm = self._hybrid(q, v, tau, aa)
        else:
            # torque-driven arms: computed torque on the tracking error, then ABA
            kp, kd = 400.0, 40.0  # [1/s^2], [1/s]: a critically damped 20 rad/s loop
            a_des = aa + kd * (va - v[self.iv_arm]) + kp * (qa - q[self.iq_arm])
            _, tau_arm = self._hybrid(q, v, tau, a_des)
            tau[self.iv_arm] = tau_arm
            a = pin.aba(model, data, q, v, tau, self.fext)
        return Evaluation(a, tau_arm, centre, ground, susp, tire, drive)

    def _hybrid(self, q, v, tau, a_arm):
        """Free accelerations and arm torques for given arm accelerations ``a_arm``."""
        model, data, f, p = self.model, self.data, self.iv_free, self.iv_arm
        a = np.zeros(model.nv)
        a[p] = a_arm
        b = pin.rnea(model, data, q, v, a, self.fext)
        M = pin.crba(model, data, q)  # only the upper triangle is filled
        M = np.triu(M) + np.triu(M, 1).T
        a_f = cho_solve(cho_factor(M[np.ix_(f, f)], check_finite=False), tau[f] - b[f], check_finite=False)
        a[f] = a_f
        return a, b[p] + M[np.ix_(p, f)] @ a_f

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Pinocchio acceleration ``a = dv/dt`` at time ``t`` [s], shape ``(nv,)``."""
        return self.evaluate(t, q, v).a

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
