"""Model B: the paper's analytical base model (EQUATIONS.md section 3), integrated on its own.

The base is one rigid body of mass ``m0`` (the base alone) described by the
paper's coordinates: CM position ``X, Y, Z`` (world) and the Euler angles
``phi, theta, psi`` (roll, pitch, yaw; ``R = Rx(phi) Ry(theta) Rz(psi)``). The
arms are not bodies of this model: they enter only through the closed-form
interaction wrench of :mod:`swmr.closed_form` (eqs 18-19), evaluated along the
prescribed arm motion. The wheels are point masses moving vertically only.

Equations, and the choices this module makes where the paper leaves room:

- (21b), small angles: the rotation of the base is the paper's matrix with
  ``cos(phi) = cos(theta) = 1`` (yaw exact). It places the suspension corners,
  the joint-1 anchors and the contact points, and maps world moments to the
  base frame (21a: ``b = R^T B``).
- (22)-(23), small angles: ``omega_0 = [c(psi) phidot + s(psi) thetadot,
  -s(psi) phidot + c(psi) thetadot, psidot]`` (base frame) and its derivative,
  exactly the forms the paper substitutes into (26) to get (27).
- (24) Newton in the world frame with ``m0`` alone: suspension forces (vertical,
  at each corner), ``FT``/``Ffric`` of the course keeper (the law of
  :class:`swmr.forces.CourseKeeper`, same gains as model A, applied at the
  contact points below the corners), ``m0 g`` and ``Farms = sum_k -f_1^(k)``.
- (25): the closed form gives ``f_1`` directly in the world frame, so the
  rotation (25) is the identity here; the paper's offsets ``phi0, theta0,
  psi0`` (orientation of the frame of ``f_1`` relative to the base frame) are
  zero in this reading.
- (26) Euler in the base frame, ``I0 omegadot + omega x I0 omega = N``; N
  collects the suspension forces at the corners, FT/Ffric at the contact
  points (the paper's NT, Nfric), Nn about world z, and the arms' reactions
  ``-n_1`` and ``-f_1`` at each joint 1.
- The wrench (18)-(19) depends on the base acceleration ``nudot``; it is affine
  in it. Each evaluation collects ``W_1 = W_0 + A nudot`` (seven closed-form
  calls per arm: nudot = 0 and the six unit vectors; exact since affine) and
  solves (24) and (26) together as one 6x6 linear system.
- The arms' own kinematics (section 2) use the exact rotation of the same
  Euler angles: the closed form has no small-angle assumption.
- (28) wheels, vertical only. The printed paper writes
  ``m_t Zddot_w = K_t (U - Z_w + Z_w0) - m_t g`` and omits the suspension force
  on the wheel; that is a typo (the wheel would fall free of its suspension).
  This module implements ``m_t Zddot_w = F_tire - F_susp - m_t g`` with
  ``F_susp = preload + k s + C sdot`` (plus the bump stop beyond the stroke: the law
  of :func:`swmr.forces.suspension_force`, as in A and C), ``s = Z_w - Z_corner`` (the
  travel, up), the same preload as model A, and the unilateral tire of :func:`swmr.forces.tire_force`
  (``Z_w0`` is the tire radius; U is the ground under the corner).

What B leaves out compared with model A (and hence where they differ): terms
of second order in roll and pitch (21b, 22, 23); the wheels' horizontal
motion and mass (400 kg that the course keeper does not have to push in B;
in A the wheels slide along the tilted base z axis); the suspension force
acting along world z instead of the base z axis; the wheel inertias.

Integrated with a fixed-step classical RK4 (the state is Euclidean) at the
scenario's ``dt``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from swmr.arm_geometry import arm_geometry_from_params
from swmr.channels import channels_of_table
from swmr.closed_form import ArmMotion, BaseMotion, arm_kinematics, arm_wrenches, skew
from swmr.errors import EquilibriumNotFound, SimulationDiverged
from swmr.forces import CourseKeeper, suspension_force, suspension_preload, tire_force
from swmr.frames import a_from_nudot, rotation_from_euler_xyz
from swmr.maneuver import Scenario
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.result import Result

_E3 = np.array([0.0, 0.0, 1.0])

STATE_NAMES = (
    ("base_x", "base_y", "base_z", "base_roll", "base_pitch", "base_yaw")
    + ("base_vx", "base_vy", "base_vz", "base_roll_rate", "base_pitch_rate", "base_yaw_rate")
    + tuple(f"wheel_z_{w}" for w in WHEEL_NAMES)
    + tuple(f"wheel_vz_{w}" for w in WHEEL_NAMES)
)
"""Names of the 20 entries of model B's state ``y``, [m, rad, m/s, rad/s]."""


def small_angle_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """The paper's (21b): ``Rx(phi) Ry(theta) Rz(psi)`` with cos(phi) = cos(theta) = 1, ``(3, 3)``."""
    sf, st = math.sin(phi), math.sin(theta)
    c, s = math.cos(psi), math.sin(psi)
    return np.array([
        [c, -s, st],
        [s + sf * st * c, c - sf * st * s, -sf],
        [sf * s - st * c, sf * c + st * s, 1.0],
    ])  # fmt: skip


def euler_rate_matrix(psi: float, psidot: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(22) with small roll and pitch, and its time derivative (23):
    ``omega_0 = E [phidot, thetadot, psidot]`` (base frame); returns ``(E, Edot)``."""
    c, s = math.cos(psi), math.sin(psi)
    E = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    Ed = psidot * np.array([[-s, c, 0.0], [-c, -s, 0.0], [0.0, 0.0, 0.0]])
    return E, Ed


def wrench_affine(geom, base: BaseMotion, motion: ArmMotion, *, gravity: np.ndarray):
    """The closed-form wrench (18)-(19) as an affine function of the base acceleration.

    ``f_1 = W0.f[0] + A_f nudot_base`` and ``n_1 = W0.n[0] + A_n nudot_base``, with
    ``W0`` the closed form at ``base.nudot = 0`` and the coefficients read off the
    same equations: ``a_C,i`` depends on ``nudot_base`` through ``J_L,i[:, :6]``,
    ``omegadot_i`` through ``J_A,i[:, :6]``, so (18) gives ``A_f = sum_i m_i J_L,i``
    and (19) ``A_n = sum_i (sum_k Q_ik J_L,k + I_i J_A,i)`` (first six columns).

    Args:
        geom: The arm's :class:`~swmr.arm_geometry.ArmGeometry`.
        base: Base pose and velocity; its ``nudot`` is ignored.
        motion: The arm's joint motion.
        gravity: g, world frame, ``(3,)`` [m/s^2].

    Returns:
        ``(W0, A_f, A_n)``: :class:`~swmr.closed_form.ArmWrenches` at zero base
        acceleration, and two ``(3, 6)`` arrays, [kg] and [kg m] (world frame,
        n about joint 1), acting on ``nudot_base = [Rddot_C0; omegadot_0]``.
    """
    base0 = BaseMotion(base.position, base.rotation, base.nu, np.zeros(6))
    W0 = arm_wrenches(geom, base0, motion, gravity=gravity)
    kin = W0.kinematics
    m = geom.masses
    JL, JA = kin.J_L[:, :, :6], kin.J_A[:, :, :6]
    A_f = np.einsum("i,iab->ab", m, JL)
    arm_i = kin.rt - kin.l  # joint i to joint i+1 (the closed form's lever, correction 2)
    A_n = np.einsum("iab,ibc->ac", kin.inertias, JA)
    P = geom.n_joints
    for i in range(P):
        A_n += m[i] * skew(-kin.l[i]) @ JL[i]  # Q_ii
        for k in range(i + 1, P):
            A_n += m[k] * skew(arm_i[i]) @ JL[k]  # Q_ik, k > i
    return W0, A_f, A_n


class AnalyticalModel:
    """The paper's base model of ``scenario.robot`` on ``scenario.terrain``.

    State ``y`` (20,): ``[X, Y, Z, phi, theta, psi]`` [m, rad], their rates,
    wheel-centre heights ``Z_w`` (FR, FL, BR, BL) [m] and their rates.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.params: RobotParams = scenario.robot
        p = self.params
        self.m0 = p.base.mass
        self.I0 = p.base.inertia_matrix
        self.mt = p.wheel.mass
        self.g = p.gravity
        self.gvec = np.array([0.0, 0.0, -p.gravity])
        self.r_w = np.array(p.wheel.positions)
        self.geoms = [arm_geometry_from_params(a) for a in p.arms]
        self.trajectories = [scenario.arm_trajectory(a.name) for a in p.arms]
        self.terrain = scenario.terrain
        self.speed = scenario.maneuver.speed
        home = [np.array(a.home, dtype=float) for a in p.arms]
        self.preload = suspension_preload(p, self._sprung_com_xy(home))
        self.keeper = CourseKeeper(scenario.maneuver.keeper, p.total_mass, self._yaw_inertia(home))

    # --- constants from the parameters --------------------------------------------------------

    def _home_kinematics(self, home):
        base = BaseMotion(np.zeros(3), np.eye(3), np.zeros(6), np.zeros(6))
        zero = [np.zeros_like(h) for h in home]
        return [arm_kinematics(gm, base, ArmMotion(h, z, z)) for gm, h, z in zip(self.geoms, home, zero)]

    def _sprung_com_xy(self, home) -> np.ndarray:
        """Horizontal CM of base + arms at home, base frame (base CM at the origin), [m]."""
        moment = np.zeros(3)
        for gm, kin in zip(self.geoms, self._home_kinematics(home)):
            moment += gm.masses @ kin.R_C
        return (moment / self.params.sprung_mass)[:2]

    def _yaw_inertia(self, home) -> float:
        """Inertia of the whole robot about the vertical through the base CM at home, [kg m^2]."""
        izz = self.I0[2, 2] + 4 * self.params.wheel.inertia_matrix[2, 2]
        izz += self.mt * float(np.sum(self.r_w[:, 0] ** 2 + self.r_w[:, 1] ** 2))
        for gm, kin in zip(self.geoms, self._home_kinematics(home)):
            izz += float(np.sum(kin.inertias[:, 2, 2]))
            izz += float(gm.masses @ (kin.R_C[:, 0] ** 2 + kin.R_C[:, 1] ** 2))
        return izz

    # --- the model ----------------------------------------------------------------------------

    def arm_motions(self, t: float) -> list[ArmMotion]:
        """Prescribed joint values, rates and accelerations of each arm at ``t`` [s]."""
        return [ArmMotion(*traj(t)) for traj in self.trajectories]

    def evaluate(self, t: float, y: np.ndarray, *, outputs: bool = False):
        """Derivative ``dy/dt`` at time ``t`` [s]; with ``outputs``, also a dict of forces."""
        pos, e, vel, ed = y[0:3], y[3:6], y[6:9], y[9:12]
        zw, zwd = y[12:16], y[16:20]
        phi, theta, psi = e
        Rs = small_angle_rotation(phi, theta, psi)  # (21b)
        Rb = rotation_from_euler_xyz(phi, theta, psi)  # the arms' kinematics (section 2)
        E, Ed = euler_rate_matrix(psi, ed[2])  # (22), (23)
        w_b = E @ ed
        w_w = Rb @ w_b

        # corners (wheel attachments at zero travel), their velocities, the wheels
        arm_r = self.r_w @ Rs.T  # (4, 3) world offsets from the CM
        corner = pos + arm_r
        corner_vel = vel + np.cross(w_b, self.r_w) @ Rs.T
        travel = zw - corner[:, 2]
        travel_rate = zwd - corner_vel[:, 2]
        susp = suspension_force(self.params, travel, travel_rate, self.preload)
        ground, gx, gy = self.terrain.height_and_slope(corner[:, 0], corner[:, 1])
        penetration = ground + self.params.wheel.radius - zw
        rate = gx * corner_vel[:, 0] + gy * corner_vel[:, 1] - zwd
        tire = tire_force(self.params, penetration, rate)

        # course keeper: FT, Ffric at the contact points, Nn about world z
        x_ref, v_ref, a_ref = self.speed(t)
        ft, ffric, nn = self.keeper(x_ref, v_ref, a_ref, pos, vel, psi, ed[2])
        contact = tire > 0.0
        n_contact = int(np.count_nonzero(contact))
        if not n_contact:  # nothing to push on: not applied, not reported
            ft = ffric = 0.0
        drive = np.zeros((4, 3))
        if n_contact:
            c, s = math.cos(psi), math.sin(psi)
            drive[contact, 0] = (ft * c - ffric * s) / n_contact
            drive[contact, 1] = (ft * s + ffric * c) / n_contact
        contact_pt = np.column_stack([corner[:, :2], ground])

        F_ext = susp.sum() * _E3 - self.m0 * self.g * _E3 + drive.sum(axis=0)  # (24) without the arms
        N_ext = np.cross(arm_r, susp[:, None] * _E3).sum(axis=0)
        N_ext += np.cross(contact_pt - pos, drive).sum(axis=0) + nn * _E3

        # the arms: W_1 = W0 + A nudot_base (affine), nudot_base = T x + u0
        motions = self.arm_motions(t)
        nu = np.concatenate([vel, w_w])
        f0 = np.zeros(3)
        n0 = np.zeros(3)
        Af = np.zeros((3, 6))
        An = np.zeros((3, 6))
        for gm, mo in zip(self.geoms, motions):
            W0, dfdu, dndu = wrench_affine(gm, BaseMotion(pos, Rb, nu, np.zeros(6)), mo, gravity=self.gvec)
            lever = skew(W0.kinematics.joints[0] - pos)
            f0 += W0.f[0]
            n0 += W0.n[0] + lever @ W0.f[0]
            Af += dfdu
            An += dndu + lever @ dfdu
        T = np.zeros((6, 6))
        T[:3, :3] = np.eye(3)
        T[3:, 3:] = Rb @ E
        u0 = np.concatenate([np.zeros(3), Rb @ (Ed @ ed)])

        # (24) and (26) with the arms' reaction -W_1: one linear system in x = [Xdd, Ydd, Zdd, euler dd]
        L = np.zeros((6, 6))
        rhs = np.zeros(6)
        L[:3, :3] = self.m0 * np.eye(3)
        L[:3] += Af @ T
        rhs[:3] = F_ext - f0 - Af @ u0
        L[3:, 3:] = self.I0 @ E
        L[3:] += Rs.T @ An @ T
        rhs[3:] = Rs.T @ (N_ext - n0 - An @ u0) - self.I0 @ (Ed @ ed) - np.cross(w_b, self.I0 @ w_b)
        x = np.linalg.solve(L, rhs)

        zwdd = (tire - susp) / self.mt - self.g  # (28), with the suspension force (the paper's typo fixed)
        dy = np.concatenate([vel, ed, x, zwd, zwdd])
        if not outputs:
            return dy
        nudot = T @ x + u0
        arms = [
            arm_wrenches(gm, BaseMotion(pos, Rb, nu, nudot), mo, gravity=self.gvec)
            for gm, mo in zip(self.geoms, motions)
        ]
        out = {
            "Rb": Rb, "w_b": w_b, "nudot": nudot, "travel": travel, "travel_rate": travel_rate,
            "susp": susp, "tire": tire, "ground": ground, "drive": (ft, ffric, nn), "arms": arms,
            "motions": motions,
        }
        return dy, out

    # --- initial state ------------------------------------------------------------------------

    def equilibrium(self, t: float = 0.0, *, tol: float = 1e-10, max_iterations: int = 30) -> np.ndarray:
        """B's own static equilibrium at ``t`` (moving at the reference speed): Z, roll,
        pitch and the wheel heights such that their accelerations vanish (Newton).

        Args:
            t: Time [s] of the reference position and speed.
            tol: Largest accepted remaining acceleration, [m/s^2 or rad/s^2].
            max_iterations: Newton steps before giving up.

        Returns:
            The state ``y``, shape ``(20,)`` (see :data:`STATE_NAMES`).

        Raises:
            EquilibriumNotFound: If the accelerations do not fall below ``tol`` (the
                message gives the residual and the offending state entry).
        """
        x_ref, v_ref, _ = self.speed(t)
        p = self.params
        ground = float(np.mean(self.terrain.height(x_ref + self.r_w[:, 0], self.r_w[:, 1])))
        sink = p.total_mass * p.gravity / (4 * p.tire.stiffness)
        z0 = ground + p.wheel.radius - float(np.mean(self.r_w[:, 2])) - sink
        u = np.concatenate([[z0, 0.0, 0.0], z0 + self.r_w[:, 2]])
        names = ("base_vz", "base_roll_rate", "base_pitch_rate") + tuple(f"wheel_vz_{w}" for w in WHEEL_NAMES)

        def state(u):
            y = np.zeros(20)
            y[0], y[2], y[3], y[4] = x_ref, u[0], u[1], u[2]
            y[6] = v_ref
            y[12:16] = u[3:7]
            return y

        def residual(u):
            dy = self.evaluate(t, state(u))
            return np.concatenate([dy[8:11], dy[16:20]])

        def fail(r, why):
            worst = int(np.argmax(np.where(np.isfinite(r), np.abs(r), np.inf)))
            return EquilibriumNotFound(
                f"model B's static equilibrium at t = {t:g} s {why}: residual {np.max(np.abs(r)):.3g} "
                f"(largest in the derivative of {names[worst]}: {r[worst]:.3g}), tolerance {tol:g}; "
                f"last iterate base z = {u[0]:.6g} m, ground under the base {ground:.6g} m",
                residual=float(np.max(np.abs(r))),
            )

        r = residual(u)
        for _ in range(max_iterations):
            if not np.all(np.isfinite(r)):
                raise fail(r, "gives non-finite accelerations")
            if np.max(np.abs(r)) < tol:
                return state(u)
            J = np.empty((7, 7))
            for k in range(7):
                du = np.zeros(7)
                du[k] = 1e-7
                J[:, k] = (residual(u + du) - residual(u - du)) / 2e-7
            try:
                step = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                raise fail(r, "has a singular Jacobian (a wheel without ground or suspension?)") from None
            u = u + step
            r = residual(u)
        if np.all(np.isfinite(r)) and np.max(np.abs(r)) < tol:
            return state(u)
        raise fail(r, f"did not converge in {max_iterations} Newton steps")


def _rk4(f, t, y, h):
    k1 = f(t, y)
    k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = f(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def simulate_analytical(
    scenario: Scenario | None = None, *, duration: float | None = None, dt: float | None = None
) -> Result:
    """Integrate the paper's analytical model (model B) over ``scenario``.

    Starts from B's own static equilibrium at t = 0 (base at ``x_ref(0)``, moving at
    the reference speed). The table has every data-contract column: the base's
    Euler angles are B's coordinates, the arms' wrench and torques are the closed
    form's along the solved base motion. ``Result.q/v/a`` are in Pinocchio's layout
    of the same robot (suspension travel = ``Z_w - Z_corner``).

    Args:
        scenario: What to simulate; default :meth:`Scenario.paper`.
        duration: Overrides ``scenario.duration``, [s].
        dt: Overrides ``scenario.dt`` (fixed RK4 step), [s].

    Raises:
        EquilibriumNotFound: If B has no static equilibrium at t = 0.
        SimulationDiverged: If the state becomes non-finite; its ``partial``
            attribute holds the result up to the last good sample.
        ParameterError: For a robot on tire traction (model B has the paper's traction only).
    """
    import pinocchio as pin

    from swmr.errors import ParameterError

    if scenario is not None:
        from swmr.params import ArmParams

        for i, arm in enumerate(scenario.robot.arms):
            if not isinstance(arm, ArmParams):
                raise ParameterError(
                    f"robot.arms[{i}]", arm.name,
                    "must be an ArmParams for model B: the paper's analytical model is written for swmr's own arms",
                )
    if scenario is not None and scenario.robot.traction != "paper":
        raise ParameterError(
            "robot.traction", scenario.robot.traction,
            "must be \"paper\" for model B: the paper's analytical model has no spinning wheels nor tire slip",
        )

    from swmr.model import build_robot

    scenario = scenario if scenario is not None else Scenario.paper()
    changes = {k: v for k, v in (("duration", duration), ("dt", dt)) if v is not None}
    if "dt" in changes:
        changes["output_dt"] = max(1, round(scenario.output_dt / changes["dt"])) * changes["dt"]
    scenario = scenario.replace(**changes) if changes else scenario
    model = AnalyticalModel(scenario)
    robot = build_robot(scenario.robot)  # Pinocchio layout of Result.q/v/a only
    h = scenario.dt
    n_steps = int(round(scenario.duration / h))
    every = int(round(scenario.output_dt / h))
    y = model.equilibrium(0.0)
    rows, ts, qs, vs, accs = [], [], [], [], []
    wall0 = time.perf_counter()

    def result(steps: int, status: str) -> Result:
        wall = time.perf_counter() - wall0
        info = {
            "status": status, "steps": steps, "dt": h, "output_dt": scenario.output_dt, "wall_time": wall,
            "real_time_factor": steps * h / wall if wall > 0 else math.inf, "model": "analytical (paper 21-28)",
            # B has no suspension coordinate of its own: the travels in q, v are derived from the wheel
            # and corner heights, and their accelerations in a approximately (rotation terms left out)
            "note": "a[suspension] approximate: wheel minus base heave acceleration",
        }
        t, q, v, a, df = np.array(ts), np.array(qs), np.array(vs), np.array(accs), pd.DataFrame(rows)
        if rows:  # the derived channels (travel, tip poses, base accelerations, ...) from B's q, v, a
            df = df.assign(**channels_of_table(robot, q, v, a, df))
        return Result(
            t=t, q=q, v=v, a=a, df=df,
            params=scenario.robot, scenario_name=scenario.name, info=info,
        )

    for k in range(n_steps + 1):
        t = k * h
        if k % every == 0:
            dy, out = model.evaluate(t, y, outputs=True)
            row, q, v, a = _record(model, robot, t, y, dy, out, pin)
            rows.append(row), ts.append(t), qs.append(q), vs.append(v), accs.append(a)
        if k == n_steps:
            break
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is caught just below
            y_new = _rk4(model.evaluate, t, y, h)
        if not np.all(np.isfinite(y_new)):
            bad = int(np.flatnonzero(~np.isfinite(y_new))[0])
            dy, out = model.evaluate(t, y, outputs=True)
            _, q_good, v_good, _ = _record(model, robot, t, y, dy, out, pin)
            partial = result(k, "diverged")
            raise SimulationDiverged(
                f"the analytical model diverged at t = {t + h:.6g} s: {STATE_NAMES[bad]} = {y_new[bad]}; "
                f"the last good state is at t = {t:.6g} s (base z = {y[2]:.6g} m); {len(partial)} samples kept",
                time=t + h, channel=STATE_NAMES[bad], last_good_q=q_good, last_good_v=v_good, partial=partial,
            )
        y = y_new
    return result(n_steps, "ok")


def _record(model: AnalyticalModel, robot, t, y, dy, out, pin):
    """One data-contract row and the Pinocchio-layout (q, v, a) of B's state."""
    pos, e, vel = y[0:3], y[3:6], y[6:9]
    row = {
        "t": t, "base_x": pos[0], "base_y": pos[1], "base_z": pos[2],
        "base_roll": e[0], "base_pitch": e[1], "base_yaw": e[2],
        "base_vx": vel[0], "base_vy": vel[1], "base_vz": vel[2],
    }
    for i, w in enumerate(WHEEL_NAMES):
        row[f"wheel_z_{w}"] = y[12 + i]
        row[f"terrain_{w}"] = out["ground"][i]
        row[f"susp_force_{w}"] = out["susp"][i]
        row[f"tire_force_{w}"] = out["tire"][i]
    for arm, wr, mo in zip(model.params.arms, out["arms"], out["motions"]):
        for j in range(arm.n_joints):
            row[f"{arm.name}_q{j + 1}"] = mo.q[j]
            row[f"{arm.name}_tau{j + 1}"] = wr.tau[j]
        for c, val in zip(("f1_x", "f1_y", "f1_z", "n1_x", "n1_y", "n1_z"), np.concatenate([wr.f[0], wr.n[0]])):
            row[f"{arm.name}_{c}"] = val
    row["drive_FT"], row["drive_Ffric"], row["drive_Nn"] = out["drive"]

    Rb = out["Rb"]
    nq, nv = robot.model.nq, robot.model.nv
    q, v, nudot = np.zeros(nq), np.zeros(nv), np.zeros(nv)
    q[0:3] = pos
    q[3:7] = pin.Quaternion(Rb).coeffs()
    v[0:3], v[3:6] = Rb.T @ vel, out["w_b"]
    nudot[0:6] = out["nudot"]
    q[robot.suspension_idx_q] = out["travel"]
    v[robot.suspension_idx_v] = out["travel_rate"]
    # suspension acceleration, approximately: wheel minus base heave (rotation terms left out)
    nudot[robot.suspension_idx_v] = dy[16:20] - dy[8]
    for mo, ref in zip(out["motions"], robot.arms.values()):
        q[ref.idx_q], v[ref.idx_v], nudot[ref.idx_v] = mo.q, mo.qdot, mo.qddot
    return row, q, v, a_from_nudot(q, v, nudot)
