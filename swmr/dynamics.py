"""The state derivative of the robot on Pinocchio.

State: Pinocchio's ``(q, v)`` (see :mod:`swmr.model`). External forces:

- suspension: a generalized force ``-F_s`` in each prismatic joint (it pushes
  the wheel down and, through the joint, the base up), with a bump stop beyond
  the stroke (:func:`swmr.forces.suspension_force`);
- tire and course-keeper forces: applied to each wheel at its contact point
  (the ground point below the wheel centre) through Pinocchio's ``fext``,
  expressed in the wheel joint's local frame about its origin; each wheel's share
  of the keeper's force is at most ``mu`` (the terrain's friction there) times its
  tire force, and nothing acts while no wheel touches the ground;
- heading moment Nn: a pure moment on the base, in ``fext`` of the root joint (0
  while no wheel touches the ground).

With ``traction = "tire"`` (:mod:`swmr.traction`) the wheels spin and the ground acts
through slip forces at the real contact points instead; the course keeper is off, the
wheel motors' torques (the driver's command, held over a step) act on the spin joints,
and the steer joints (servo law) and locked wheels are prescribed in the hybrid solve.
The slip states ``z`` then join the state: :meth:`RobotDynamics.derivative`.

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

from swmr.driver import DriveCommand, Driver, DriverInputs, DriverParams
from swmr.forces import CourseKeeper, suspension_force, suspension_preload
from swmr.maneuver import QuinticTrajectory, Scenario
from swmr.model import Robot
from swmr.params import WHEEL_NAMES
from swmr.traction import TireState, TireTraction


TRACKING_KP, TRACKING_KD = 400.0, 40.0
"""Gains of the torque-driven arms' computed-torque law, [1/s^2] and [1/s]: a critically damped
20 rad/s loop on the reference (``Scenario(prescribed_arms=False)``)."""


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
        drive: ``(FT, Ffric, Nn)`` of the course keeper, [N], [N], [N m] (zeros with tire traction).
        tires: With tire traction: the contact, slip and force quantities (:class:`swmr.traction.TireState`).
        z: With tire traction: the slip states ``[kappa (4), tan(slip angle) (4)]`` evaluated at.
        steer: With tire traction: the steer angle of each wheel, ``(4,)`` [rad] (0 if not steered).
        steer_torque: With tire traction: the torque of each steer joint's servo, ``(4,)`` [N m]
            (0 if not steered).
    """

    a: np.ndarray
    tau_arm: np.ndarray
    wheel_centre: np.ndarray
    ground: np.ndarray
    suspension: np.ndarray
    tire: np.ndarray
    drive: tuple[float, float, float]
    tires: TireState | None = None
    z: np.ndarray | None = None
    steer: np.ndarray | None = None
    steer_torque: np.ndarray | None = None


def _as_index(idx: np.ndarray):
    """A slice equal to the index array ``idx`` when it is a unit-step run, else ``idx``."""
    idx = np.asarray(idx)
    if len(idx) > 1 and np.all(np.diff(idx) == idx[1] - idx[0]) and abs(int(idx[1] - idx[0])) == 1:
        step = int(idx[1] - idx[0])
        stop = int(idx[-1]) + step
        return slice(int(idx[0]), None if stop < 0 else stop, step)
    return idx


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
        self.iq_arm = robot.arm_idx_q  # public order: arms as in params, proximal first
        self.iv_arm = robot.arm_idx_v
        self.iv_free = np.sort(np.concatenate([np.arange(6), self.iv_s]))
        # internally the arm joints are kept in model order, as slices where possible (speed)
        self.arm_order = np.argsort(self.iv_arm, kind="stable")  # public index of each arm joint in model order
        self._q_arm = _as_index(self.iq_arm[self.arm_order])
        self._v_arm = _as_index(self.iv_arm[self.arm_order])
        self._q_s = _as_index(self.iq_s)
        self._v_s = _as_index(self.iv_s)
        self._ix_ff = np.ix_(self.iv_free, self.iv_free)
        self._ix_pf = np.ix_(self.iv_arm[self.arm_order], self.iv_free)
        self.iv_prescribed = self._v_arm  # prescribed rates of the hybrid solve: the arms (and, with tires, more)
        self.iv_balance = self.iv_free  # the accelerations that vanish at rest (static equilibrium)
        self.tire_traction = self.params.traction == "tire"
        self.traction = None
        self.driver = None
        if self.tire_traction:
            self._init_tire_traction(robot, scenario)
        self._zero3 = np.zeros(3)
        self.wheel_joint = [robot.wheels[w].joint.joint_id for w in WHEEL_NAMES]
        self.r_w = np.array(self.params.wheel.positions)  # (4, 3) base frame
        self._r_w = self.r_w.tolist()  # the same, as floats for the scalar hot path (_forces)
        self.radius = self.params.wheel.radius
        self.k_s = self.params.suspension.stiffness
        self.c_s = self.params.suspension.damping
        self.stroke = self.params.suspension_stroke  # [m], bump stops beyond it
        self.k_b = self.params.suspension.bump_stop_stiffness
        self.k_t = self.params.tire.stiffness
        self.c_t = self.params.tire.damping

        self.trajectories = [scenario.arm_trajectory(a.name) for a in self.params.arms]  # per arm, params order
        if self.trajectories and all(tr.times == self.trajectories[0].times for tr in self.trajectories):
            # one trajectory over all arm joints, columns in model order: one call per time
            positions = np.hstack([np.array(tr.positions) for tr in self.trajectories])[:, self.arm_order]
            self._merged = QuinticTrajectory(self.trajectories[0].times, tuple(map(tuple, positions)))
        else:
            self._merged = None
        self._arm_cache: dict[float, tuple] = {}
        self._arm_table: dict[float, tuple] = {}
        self.fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self.fext.append(pin.Force.Zero())
        # the StdVec holds the Force objects: writing their .linear/.angular in place is cheap
        self._wheel_forces = [self.fext[j] for j in self.wheel_joint]
        self._base_force = self.fext[1]

        q_home = robot.home_configuration()
        self.preload = suspension_preload(self.params, self._sprung_com_xy(q_home))
        self._preload = self.preload.tolist()  # as floats for _forces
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

    # --- tire traction ---------------------------------------------------------------------------

    def _init_tire_traction(self, robot: Robot, scenario: Scenario) -> None:
        """Spinning wheels, slip forces, the driver and the steering servos (``traction = "tire"``)."""
        self.traction = TireTraction(robot, self.terrain)
        self.driver = Driver(scenario.maneuver.driver or DriverParams(), self.params, scenario.maneuver.speed)
        self.iv_spin = robot.spin_idx_v
        self.iv_steer = robot.steer_idx_v
        self.iq_steer = robot.steer_idx_q
        self.steer_wheels = np.array([WHEEL_NAMES.index(w) for w in self.params.steered_wheels], dtype=int)  # indices
        drive = self.params.drive
        self.servo_gains = (drive.steer_frequency**2, 2.0 * drive.steer_damping * drive.steer_frequency)  # wn^2, 2 zeta wn
        self.command = DriveCommand(
            wheel_torque=np.zeros(4), steer_angle=0.0, steer_angles=np.zeros(4), locked=False
        )
        self.locked = False
        self.iv_balance = np.sort(np.concatenate([np.arange(6), self.iv_s]))
        self._set_partition()

    def _set_partition(self) -> None:
        """Free and prescribed rates of the hybrid solve with tire traction: the arms (when
        prescribed or computed-torque), the steer joints and, once locked, the spin joints are
        prescribed; the base, suspensions and (rolling) spin joints are free."""
        prescribed = [np.asarray(self.iv_arm[self.arm_order], dtype=int), self.iv_steer]
        if self.locked:
            prescribed.append(self.iv_spin)
        p = np.concatenate(prescribed).astype(int)
        self.iv_prescribed = p
        self.iv_free = np.setdiff1d(np.arange(self.model.nv), p)
        self._ix_ff = np.ix_(self.iv_free, self.iv_free)
        self._ix_pf = np.ix_(p, self.iv_free)

    def slip_state_size(self) -> int:
        """Length of the slip state ``z``: 8 with tire traction (kappa, tan slip angle per wheel), else 0."""
        return 8 if self.tire_traction else 0

    def apply_command(self, command, v: np.ndarray) -> None:
        """Hold the driver's ``command`` over the next step. A first ``locked`` command locks the
        wheels: their spin rates in ``v`` are set to 0 (in place) and prescribed at rest from then on."""
        self.command = command
        if command.locked and not self.locked:
            self.locked = True
            self._set_partition()
        if self.locked:
            v[self.iv_spin] = 0.0

    def driver_inputs(self, t: float, q: np.ndarray, v: np.ndarray):
        """What the driver sees at (t, q, v): base CM position, yaw, forward speed and yaw rate."""
        R = pin.XYZQUATToSE3(q[:7]).rotation
        yaw = math.atan2(R[1, 0], R[0, 0])
        v_world = R @ v[:3]
        omega = R @ v[3:6]
        forward = math.cos(yaw) * v_world[0] + math.sin(yaw) * v_world[1]
        return DriverInputs(t=t, x=float(q[0]), y=float(q[1]), yaw=yaw, forward_speed=float(forward),
                            yaw_rate=float(omega[2]))

    def _tire_forces(self, t, q, v, z):
        """Generalized forces ``tau`` (suspensions, wheel motors) and the tire state; fills ``fext``."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v)
        tires = self.traction.evaluate(data, v, z, self.fext)
        susp = suspension_force(self.params, q[self._q_s], v[self._v_s], self.preload)
        tau = np.zeros(model.nv)
        tau[self._v_s] = -susp
        if not self.locked:
            tau[self.iv_spin] += self.command.wheel_torque
        return tau, tires, susp

    def _tire_prescribed(self, t, q, v):
        """Accelerations of the prescribed rates (``self.iv_prescribed`` order): arms, steer servos, locked spins."""
        qa, va, aa = self._arm_reference_model_order(t)
        if not self.prescribed and len(self.iv_arm):  # computed torque: the law's accelerations, exactly
            aa = aa + TRACKING_KD * (va - v[self._v_arm]) + TRACKING_KP * (qa - q[self._q_arm])
        wn2, two_zeta_wn = self.servo_gains
        target = self.command.steer_angles[self.steer_wheels]
        a_steer = wn2 * (target - q[self.iq_steer]) - two_zeta_wn * v[self.iv_steer]
        parts = [aa, a_steer]
        if self.locked:
            parts.append(np.zeros(len(self.iv_spin)))
        return np.concatenate(parts)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, z: np.ndarray):
        """``(dv/dt, dz/dt)`` with tire traction at time ``t`` [s], state (q, v) and slip states ``z``."""
        tau, tires, _ = self._tire_forces(t, q, v, z)
        a = self._hybrid(q, v, tau, self._tire_prescribed(t, q, v))[0]
        return a, tires.dz

    def _evaluate_tire(self, t, q, v, z) -> Evaluation:
        tau, tires, susp = self._tire_forces(t, q, v, z)
        a, tau_p = self._hybrid(q, v, tau, self._tire_prescribed(t, q, v), torques=True)
        n_arm = len(self.iv_arm)
        public = np.empty(n_arm)
        public[self.arm_order] = tau_p[:n_arm]
        ground = np.asarray(self.terrain.height(tires.centre[:, 0], tires.centre[:, 1]), dtype=float)
        steer, steer_torque = np.zeros(4), np.zeros(4)
        steer[self.steer_wheels] = q[self.iq_steer]
        steer_torque[self.steer_wheels] = tau_p[n_arm:n_arm + len(self.steer_wheels)]
        return Evaluation(a, public, tires.centre, ground, susp, tires.normal_force.copy(), (0.0, 0.0, 0.0),
                          tires=tires, z=np.array(z, dtype=float), steer=steer, steer_torque=steer_torque)

    def rolling_spin_rates(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Spin rates [rad/s] at which the wheels roll without slip at (q, v) (spin rates ignored)."""
        v = v.copy()
        v[self.iv_spin] = 0.0
        pin.forwardKinematics(self.model, self.data, q, v)
        return self.traction.rolling_spin_rates(self.data)

    # --- the prescribed arm motion ----------------------------------------------------------------

    def prime_arm_reference(self, times) -> None:
        """Evaluate the arm reference at all ``times`` [s] at once (vectorized) and keep it,
        so that the integrator's stage times become look-ups. Times must be given exactly
        as the caller will ask for them later (the float values are the keys)."""
        if self._merged is None or not len(times):
            return
        q, qd, qdd = self._merged.sample(times)
        self._arm_table = {float(t): (q[i], qd[i], qdd[i]) for i, t in enumerate(times)}

    def _arm_reference_model_order(self, t: float):
        hit = self._arm_table.get(t)
        if hit is not None:
            return hit
        cached = self._arm_cache.get(t)
        if cached is not None:
            return cached
        if not self.trajectories:
            z = np.zeros(0)
            out = (z, z, z)
        elif self._merged is not None:
            out = self._merged(t)
        else:
            parts = [traj(t) for traj in self.trajectories]
            out = tuple(np.concatenate([p[k] for p in parts])[self.arm_order] for k in range(3))
        if len(self._arm_cache) > 8:
            self._arm_cache.clear()
        self._arm_cache[t] = out
        return out

    def arm_reference(self, t: float):
        """Arm joint values, rates and accelerations at ``t`` [s], in ``robot.arm_idx_v`` order."""
        out = self._arm_reference_model_order(t)
        result = []
        for x in out:
            y = np.empty_like(x)
            y[self.arm_order] = x
            result.append(y)
        return tuple(result)

    def impose_arms(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Overwrite the arm joints of (q, v) in place with the reference at ``t``."""
        if self.prescribed and len(self.iq_arm):
            qa, va, _ = self._arm_reference_model_order(t)
            q[self._q_arm] = qa
            v[self._v_arm] = va

    # --- forces -----------------------------------------------------------------------------------

    def _forces(self, t, q, v):
        """Suspension, tire and course-keeper forces; fills ``self.fext``.

        Returns ``(tau, centre, ground, susp, tire, drive)`` with ``tau`` the
        generalized joint forces of the suspensions, shape ``(nv,)``.

        Written with plain floats over the four wheels: on arrays of four, each
        numpy call costs more than the arithmetic, and this runs four times per
        step (half the cost of a step). The laws are those of :mod:`swmr.forces`.
        """
        R = pin.XYZQUATToSE3(q[:7]).rotation  # pin.integrate keeps the quaternion unit
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
        px, py, pz = q[:3].tolist()
        vx, vy, vz, wx, wy, wz = v[:6].tolist()  # base frame
        s = q[self._q_s].tolist()
        sd = v[self._v_s].tolist()

        # wheel centres (world) and their velocities: R (v + w x r + sdot e_z), r = r_w + s e_z
        cx, cy, cz, vel = [], [], [], []
        for (rx, ry, rz), si, sdi in zip(self._r_w, s, sd):
            rz += si
            cx.append(px + r00 * rx + r01 * ry + r02 * rz)
            cy.append(py + r10 * rx + r11 * ry + r12 * rz)
            cz.append(pz + r20 * rx + r21 * ry + r22 * rz)
            bx, by, bz = vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx + sdi
            vel.append((r00 * bx + r01 * by + r02 * bz, r10 * bx + r11 * by + r12 * bz, r20 * bx + r21 * by + r22 * bz))
        ground, gx, gy = (a.tolist() for a in self.terrain.height_and_slope(np.array(cx), np.array(cy)))

        # tires: forces.tire_force, point by point (0 in the air, never pulling, NaN kept)
        tire, lever, n_contact = [], [], 0
        for i in range(4):
            lz = ground[i] - cz[i]  # contact point - wheel centre, along world z
            pen = lz + self.radius
            if pen > 0.0:
                f = self.k_t * pen + self.c_t * (gx[i] * vel[i][0] + gy[i] * vel[i][1] - vel[i][2])
                if f < 0.0:
                    f = 0.0
            elif pen <= 0.0:
                f = 0.0
            else:  # NaN: let the integrator see it
                f = math.nan
            tire.append(f)
            lever.append(lz)
            n_contact += f > 0.0
        # suspensions: forces.suspension_force; the bump stop only beyond the stroke (NaN passes)
        susp = []
        for p0, si, sdi in zip(self._preload, s, sd):
            f = p0 + self.k_s * si + self.c_s * sdi
            if abs(si) > self.stroke:
                f += self.k_b * (si - self.stroke if si > 0.0 else si + self.stroke)
            susp.append(f)

        # course keeper, on the base CM in the world frame
        x_ref, v_ref, a_ref = self.speed(t)
        yaw = math.atan2(-r01, r00)
        v_world = (r00 * vx + r01 * vy + r02 * vz, r10 * vx + r11 * vy + r12 * vz, r20 * vx + r21 * vy + r22 * vz)
        ft, ffric, nn = self.keeper(x_ref, v_ref, a_ref, (px, py, pz), v_world, yaw, r20 * wx + r21 * wy + r22 * wz)
        if not n_contact:  # nothing to push on: the keeper's forces and moment are not applied (nor reported)
            ft = ffric = nn = 0.0
        hx = hy = 0.0  # horizontal force per wheel in contact, world
        if n_contact and (ft or ffric):
            c, sn = math.cos(yaw), math.sin(yaw)
            hx, hy = (ft * c - ffric * sn) / n_contact, (ft * sn + ffric * c) / n_contact
            mu = self.terrain.friction(np.array(cx), np.array(cy)).tolist()

        # world force at the contact point -> wheel joint frame (parallel to the base): R^T F,
        # and its moment about the wheel centre, lever along world z: R^T (lever e_z x F)
        applied_x = applied_y = 0.0
        capped = False
        for i, force in enumerate(self._wheel_forces):
            fz = tire[i]
            fx, fy = (hx, hy) if fz > 0.0 else (0.0, 0.0)
            if (fx or fy) and fx * fx + fy * fy > (mu[i] * fz) ** 2:  # a wheel's share: at most mu x its load
                scale = mu[i] * fz / math.hypot(fx, fy)
                fx, fy = fx * scale, fy * scale
                capped = True
            applied_x += fx
            applied_y += fy
            mx, my = -lever[i] * fy, lever[i] * fx
            force.linear = np.array((r00 * fx + r10 * fy + r20 * fz, r01 * fx + r11 * fy + r21 * fz,
                                     r02 * fx + r12 * fy + r22 * fz))
            force.angular = np.array((r00 * mx + r10 * my, r01 * mx + r11 * my, r02 * mx + r12 * my))
        if capped:  # report what acts: the capped forces, along and across the heading
            c, sn = math.cos(yaw), math.sin(yaw)
            ft, ffric = c * applied_x + sn * applied_y, -sn * applied_x + c * applied_y
        self._base_force.angular = nn * R[2]  # R^T (0, 0, Nn)
        susp_arr = np.array(susp)
        tau = np.zeros(self.model.nv)
        tau[self._v_s] = -susp_arr
        return tau, np.array((cx, cy, cz)).T, np.array(ground), susp_arr, np.array(tire), (ft, ffric, nn)

    # --- the derivative ---------------------------------------------------------------------------

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Pinocchio acceleration ``a = dv/dt`` at time ``t`` [s], shape ``(nv,)``.

        With tire traction: at slip states 0 (a wheel rolling without slip carries no slip
        force), with the driver's current command; :meth:`derivative` takes the slip states."""
        if self.tire_traction:
            return self.derivative(t, q, v, np.zeros(8))[0]
        tau = self._forces(t, q, v)[0]
        qa, va, aa = self._arm_reference_model_order(t)
        if self.prescribed or not len(self.iv_arm):
            return self._hybrid(q, v, tau, aa)[0]
        tau[self._v_arm] = self._computed_torque(q, v, tau, qa, va, aa)
        return pin.aba(self.model, self.data, q, v, tau, self.fext)

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, z: np.ndarray | None = None) -> Evaluation:
        """Forces, accelerations and arm torques at time ``t`` [s], state (q, v); with tire
        traction also the slip states ``z`` (default 0)."""
        if self.tire_traction:
            return self._evaluate_tire(t, q, v, np.zeros(8) if z is None else z)
        tau, centre, ground, susp, tire, drive = self._forces(t, q, v)
        qa, va, aa = self._arm_reference_model_order(t)
        if self.prescribed or not len(self.iv_arm):
            a, tau_arm = self._hybrid(q, v, tau, aa, torques=True)
        else:
            tau_arm = self._computed_torque(q, v, tau, qa, va, aa)
            tau[self._v_arm] = tau_arm
            a = pin.aba(self.model, self.data, q, v, tau, self.fext)
        public = np.empty_like(tau_arm)
        public[self.arm_order] = tau_arm
        return Evaluation(a, public, centre, ground, susp, tire, drive)

    def _computed_torque(self, q, v, tau, qa, va, aa):
        """Arm torques (model order) of a computed-torque law tracking the reference."""
        a_des = aa + TRACKING_KD * (va - v[self._v_arm]) + TRACKING_KP * (qa - q[self._q_arm])
        return self._hybrid(q, v, tau, a_des, torques=True)[1]

    def _hybrid(self, q, v, tau, a_arm, torques=False):
        """Free accelerations (and the torques of the prescribed joints: the arms, in model order,
        then with tire traction the steer joints and locked spins) for prescribed accelerations ``a_arm``."""
        model, data = self.model, self.data
        a = np.zeros(model.nv)
        a[self.iv_prescribed] = a_arm
        b = pin.rnea(model, data, q, v, a, self.fext)
        M = pin.crba(model, data, q)  # the binding returns the full symmetric matrix
        f = self.iv_free
        _, a_f, info = dposv(M[self._ix_ff], tau[f] - b[f], lower=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"mass matrix not positive definite (its leading minor of order {info} is not)")
        a[f] = a_f
        if not torques:
            return a, None
        return a, b[self.iv_prescribed] + M[self._ix_pf] @ a_f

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
