"""The paper's closed-form base-arm interaction wrench and joint torques (EQUATIONS.md section 2).

Implements, for any number of serial arms of any number of revolute or
prismatic joints: the direct-path CM positions (7a) and angular velocities (8),
the Jacobians ``(J_Ci)_L`` and ``(J_i)_A`` (13)-(14) and their time derivatives
(derived analytically from the same direct-path sums), the accelerations
(16)-(17), the joint forces and couples f_e, n_e (18)-(19) with ``P_EE/e``,
``Q_i`` and ``D`` as in the paper, ``W_1 = [n_1; f_1]`` (5a) and the joint
torques (20). It uses numpy only: no Pinocchio algorithm (the geometry comes
from :mod:`swmr.arm_geometry`; Pinocchio's q, v, a convert through
:mod:`swmr.frames`).

Conventions (the paper's): every vector is in the inertial (world) frame.
``nu = [Rdot_C0; omega_0; qdot]`` with ``Rdot_C0`` the world velocity of the base
reference point C0 (the free-flyer origin: the base CM in swmr models) and
``omega_0`` the world angular velocity of the base; ``nudot = dnu/dt``.
f_e, n_e are the force and couple that link e-1 (the base for e = 1) exerts on
link e, the couple taken about joint e (the origin of joint e's frame, which
lies on link e). ``f_{P+1}, n_{P+1}`` is the wrench that the end effector
exerts on the environment, the couple about the tip point.

Symbols (per arm, links i, j = 1..P, stored 0-based): ``r0`` (r_0), ``l``, ``r``
(l_i, r_i, world), ``z`` (z_j), ``delta`` (1 prismatic / 0 revolute), ``Delta``
(1 - delta), ``J_L``, ``J_A``, ``Jd_L``, ``Jd_A`` (the Jacobians and their time
derivatives), ``a_C`` (Rddot_Ci), ``alpha`` (omegadot_i).

Each arm's Jacobians are stored with ``6 + P`` columns, for ``[Rdot_C0; omega_0;
this arm's qdot]``: the paper's 3 x N Jacobian of arm k is the same matrix with
zero columns for the other arms' joints (its Jq_j has "this arm's columns only").

Two points where the printed paper is not enough for prismatic joints, and what
this module does (both vanish when every joint is revolute, e.g. the paper's
robot):

1. (13) prints ``J2_i = sum_j (l_j - Delta_ij r_j - delta_j q_j z_j)x Jq_j``. Differentiating
   (7a) gives also the sliding rate ``delta_j qdot_j z_j`` of each prismatic joint j <= i,
   so column j of ``J2_i`` gets ``+ delta_j z_j``. Without it the Jacobian is wrong.
2. (2b) takes the couple n_{i+1} about the point ``C_i + r_i`` fixed to link i, while
   (7a) puts joint i+1 at ``C_i + r_i + delta_{i+1} q_{i+1} z_{i+1}`` (on link i+1).
   Taking every n_i about joint i on link i (as Pinocchio does), the lever from
   ``C_i`` to joint i+1 is ``rt_i = r_i + delta_{i+1} q_{i+1} z_{i+1}``, used in place of
   r_i in (2b), hence in ``Q_i`` and ``P_EE/e`` of (19).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from swmr.arm_geometry import ArmGeometry, arm_geometry_from_params
from swmr.errors import ParameterError
from swmr.frames import base_rotation, nu_from_v, nudot_from_a


# --- inputs -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BaseMotion:
    """Pose and motion of the base, in the paper's convention.

    Attributes:
        position: R_C0, world position of the base reference point, ``(3,)`` in [m].
        rotation: Base orientation (base -> world), ``(3, 3)``.
        nu: ``[Rdot_C0 [m/s]; omega_0 [rad/s]]``, world frame, ``(6,)``.
        nudot: ``[Rddot_C0 [m/s^2]; omegadot_0 [rad/s^2]]``, world frame, ``(6,)``.
    """

    position: np.ndarray
    rotation: np.ndarray
    nu: np.ndarray
    nudot: np.ndarray

    def __post_init__(self) -> None:
        for key, shape in (("position", (3,)), ("rotation", (3, 3)), ("nu", (6,)), ("nudot", (6,))):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != shape:
                raise ParameterError(f"base.{key}", value.shape, f"must have shape {shape}")
            object.__setattr__(self, key, value)


@dataclass(frozen=True)
class ArmMotion:
    """Joint motion of one arm and the wrench its end effector exerts on the environment.

    Attributes:
        q: Joint values, ``(P,)`` in [rad] (revolute) or [m] (prismatic).
        qdot: Joint rates, ``(P,)`` in [rad/s] or [m/s].
        qddot: Joint accelerations, ``(P,)`` in [rad/s^2] or [m/s^2].
        ee_force: f_{P+1}, force on the environment, world frame, ``(3,)`` in [N].
        ee_moment: n_{P+1}, couple on the environment about the tip, world frame, ``(3,)`` in [N m].
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    ee_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ee_moment: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        P = np.asarray(self.q).shape
        for key in ("q", "qdot", "qddot", "ee_force", "ee_moment"):
            value = np.asarray(getattr(self, key), dtype=float)
            shape = (3,) if key.startswith("ee_") else P
            if value.ndim != 1 or value.shape != shape:
                raise ParameterError(f"arm.{key}", value.shape, f"must have shape {shape}")
            object.__setattr__(self, key, value)


# --- outputs ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ArmKinematics:
    """Direct-path kinematics of one arm, world frame; i = link index (0-based).

    Attributes:
        R_C: CM positions (7a), ``(P, 3)`` [m].
        rotations: Link orientations (link i -> world), ``(P, 3, 3)``.
        omega: Angular velocities (8), ``(P, 3)`` [rad/s].
        z: Joint axes, ``(P, 3)``.
        joints: Joint positions (origin of joint i, on link i), ``(P, 3)`` [m].
        tip: End-effector point, ``(3,)`` [m].
        r0: r_0 ``(3,)``; ``l``, ``r``: l_i, r_i ``(P, 3)``; ``rt``: r_i + delta_{i+1} q_{i+1} z_{i+1} [m].
        J_L, J_A: (13), (14), ``(P, 3, 6 + P)``.
        Jd_L, Jd_A: their time derivatives, ``(P, 3, 6 + P)``.
        a_C: Rddot_Ci (16), ``(P, 3)`` [m/s^2].
        alpha: omegadot_i (17), ``(P, 3)`` [rad/s^2].
        inertias: I_i about the CM in the world frame, ``(P, 3, 3)`` [kg m^2].
    """

    R_C: np.ndarray
    rotations: np.ndarray
    omega: np.ndarray
    z: np.ndarray
    joints: np.ndarray
    tip: np.ndarray
    r0: np.ndarray
    l: np.ndarray  # noqa: E741  (the paper's symbol)
    r: np.ndarray
    rt: np.ndarray
    J_L: np.ndarray
    J_A: np.ndarray
    Jd_L: np.ndarray
    Jd_A: np.ndarray
    a_C: np.ndarray
    alpha: np.ndarray
    inertias: np.ndarray


@dataclass(frozen=True, eq=False)
class ArmWrenches:
    """Joint forces, couples and torques of one arm, eqs (18)-(20); world frame.

    Attributes:
        name: Arm name.
        f: f_e, force that link e-1 exerts on link e, ``(P, 3)`` [N]; row 0 is f_1
            (the force that the base exerts on link 1).
        n: n_e, couple that link e-1 exerts on link e about joint e, ``(P, 3)`` [N m].
        tau: Joint torques (revolute, [N m]) or forces (prismatic, [N]), ``(P,)``.
        kinematics: The :class:`ArmKinematics` they were computed from.
    """

    name: str
    f: np.ndarray
    n: np.ndarray
    tau: np.ndarray
    kinematics: ArmKinematics

    @property
    def W1(self) -> np.ndarray:
        """``W_1 = [n_1; f_1]`` (5a): wrench of the base on link 1, world frame, about joint 1, ``(6,)``."""
        return np.concatenate([self.n[0], self.f[0]])

    @property
    def wrench_on_base(self) -> np.ndarray:
        """The arm's reaction on the base, ``-W_1 = [-n_1; -f_1]``, world frame, about joint 1, ``(6,)``."""
        return -self.W1


# --- helpers ------------------------------------------------------------------------------------------


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix (15): ``skew(a) @ b == a x b``; ``a`` of shape ``(..., 3)``."""
    a = np.asarray(a)
    out = np.zeros(a.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -a[..., 2], a[..., 1]
    out[..., 1, 0], out[..., 1, 2] = a[..., 2], -a[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -a[..., 1], a[..., 0]
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (shapes broadcast); faster than ``np.cross`` on small arrays."""
    a, b = np.asarray(a), np.asarray(b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    K = skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


# --- (7a), (8), (13)-(14), (16)-(17) -------------------------------------------------------------------


def arm_kinematics(geom: ArmGeometry, base: BaseMotion, motion: ArmMotion) -> ArmKinematics:
    """Direct-path kinematics, Jacobians and their time derivatives for one arm.

    Args:
        geom: The arm's geometry.
        base: Base pose and motion (world frame).
        motion: The arm's joint values, rates and accelerations.

    Returns:
        :class:`ArmKinematics`, all in the world frame.

    Raises:
        ParameterError: ``motion`` does not have ``geom.n_joints`` joints.
    """
    P = geom.n_joints
    if motion.q.shape != (P,):
        raise ParameterError(f"{geom.name}.q", motion.q.shape, f"must have shape ({P},) for arm {geom.name!r}")
    q, qdot, qddot = motion.q, motion.qdot, motion.qddot
    delta = geom.prismatic.astype(float)  # delta_j
    Delta = 1.0 - delta  # Delta_j

    # link orientations along the chain (the only sequential part)
    R0 = base.rotation
    rotations = np.empty((P, 3, 3))
    z = np.empty((P, 3))
    R_parent = R0
    for j in range(P):
        R_joint = R_parent @ geom.placement_rotations[j]
        z[j] = R_joint @ geom.axes[j]
        rotations[j] = R_joint if delta[j] else R_joint @ _axis_rotation(geom.axes[j], q[j])
        R_parent = rotations[j]

    # body-fixed vectors in the world frame
    r0 = R0 @ geom.r0_body  # r_0
    l = np.einsum("jab,jb->ja", rotations, geom.l_body)  # noqa: E741  l_j
    r = np.einsum("jab,jb->ja", rotations, geom.r_body)  # r_j
    slide = (delta * q)[:, None] * z  # delta_j q_j z_j

    omega0 = base.nu[3:]
    omega = omega0 + np.cumsum((Delta * qdot)[:, None] * z, axis=0)  # (8)
    omega_parent = np.vstack([omega0, omega[:-1]])
    zdot = _cross(omega_parent, z)  # z_j is fixed in link j-1

    # (7a): R_Ci = R_C0 + r_0 + sum_{j<=i} [(Delta_ij r_j - l_j) + delta_j q_j z_j]
    lower = np.tril(np.ones((P, P)))  # [i, j] = 1 for j <= i
    strict = np.tril(np.ones((P, P)), -1)  # Delta_ij restricted to j <= i
    a_ij = strict[:, :, None] * r[None] + lower[:, :, None] * (slide - l)[None]  # (P, P, 3)
    R_C = base.position + r0 + a_ij.sum(axis=1)

    # d/dt of the direct-path terms: body-fixed vectors turn with their link
    rdot, ldot = _cross(omega, r), _cross(omega, l)
    slidedot = (delta * qdot)[:, None] * z + (delta * q)[:, None] * zdot
    ad_ij = strict[:, :, None] * rdot[None] + lower[:, :, None] * (slidedot - ldot)[None]
    r0dot = _cross(omega0, r0)

    # Jq_j (14): [Delta_1 z_1, ..., Delta_j z_j, 0 ...], shape (P, 3, P), and its derivative
    cols = (Delta[:, None] * z).T  # (3, P)
    colsd = (Delta[:, None] * zdot).T
    Jq = lower[:, None, :] * cols[None]
    Jqd = lower[:, None, :] * colsd[None]

    # (13): J1_i = [-r_0 + sum_j b_ij]x,  J2_i = sum_j [b_ij]x Jq_j + [delta_j z_j]_{j<=i}
    # with b_ij = l_j - Delta_ij r_j - delta_j q_j z_j = -a_ij
    b, bd = -a_ij, -ad_ij
    J1 = skew(-r0 + b.sum(axis=1))
    J1d = skew(-r0dot + bd.sum(axis=1))
    slide_cols = lower[:, None, :] * (delta[:, None] * z).T[None]  # correction 1 (module docstring)
    slide_colsd = lower[:, None, :] * (delta[:, None] * zdot).T[None]
    J2 = np.einsum("ijab,jbk->iak", skew(b), Jq) + slide_cols
    J2d = np.einsum("ijab,jbk->iak", skew(bd), Jq) + np.einsum("ijab,jbk->iak", skew(b), Jqd) + slide_colsd

    eye = np.broadcast_to(np.eye(3), (P, 3, 3))
    zero = np.zeros((P, 3, 3))
    J_L = np.concatenate([eye, J1, J2], axis=2)  # (13)
    J_A = np.concatenate([zero, eye, Jq], axis=2)  # (14)
    Jd_L = np.concatenate([zero, J1d, J2d], axis=2)
    Jd_A = np.concatenate([zero, zero, Jqd], axis=2)

    nu = np.concatenate([base.nu, qdot])
    nudot = np.concatenate([base.nudot, qddot])
    a_C = Jd_L @ nu + J_L @ nudot  # (16)
    alpha = Jd_A @ nu + J_A @ nudot  # (17)

    # joint e's origin (on link e) and the lever from C_i to joint i+1 (correction 2)
    joints = R_C + l
    rt = r.copy()
    rt[:-1] += slide[1:]
    inertias = rotations @ geom.inertias @ np.transpose(rotations, (0, 2, 1))  # R I R^T
    return ArmKinematics(
        R_C=R_C, rotations=rotations, omega=omega, z=z, joints=joints, tip=R_C[-1] + r[-1],
        r0=r0, l=l, r=r, rt=rt, J_L=J_L, J_A=J_A, Jd_L=Jd_L, Jd_A=Jd_A, a_C=a_C, alpha=alpha,
        inertias=inertias,
    )  # fmt: skip


# --- (18)-(20) -------------------------------------------------------------------------------------------


def arm_wrenches(
    geom: ArmGeometry, base: BaseMotion, motion: ArmMotion, *, gravity: np.ndarray
) -> ArmWrenches:
    """Forces, couples and torques at every joint of one arm, eqs (18)-(20).

    Args:
        geom: The arm's geometry.
        base: Base pose and motion (world frame).
        motion: Joint motion and end-effector wrench.
        gravity: g, world frame, ``(3,)`` in [m/s^2], e.g. ``(0, 0, -9.81)``.

    Returns:
        :class:`ArmWrenches` (world frame, couples about each joint).
    """
    g = np.asarray(gravity, dtype=float)
    kin = arm_kinematics(geom, base, motion)
    P = geom.n_joints
    m = geom.masses
    f_ee, n_ee = motion.ee_force, motion.ee_moment

    # (18): f_e = f_{P+1} - M_e g + sum_{i=e..P} m_i (Jd_L,i nu + J_L,i nudot)
    M_e = np.cumsum(m[::-1])[::-1]
    f = f_ee - M_e[:, None] * g + np.cumsum((m[:, None] * kin.a_C)[::-1], axis=0)[::-1]

    # (19): n_e = n_{P+1} + P_EE/e x f_{P+1} + sum_{i>=e} Q_i D
    #             + sum_{i>=e} [I_i Jd_A,i nu + I_i J_A,i nudot + (J_A,i nu) x I_i (J_A,i nu)]
    arm_i = kin.rt - kin.l  # r_i - l_i (joint i to joint i+1), with correction 2
    P_EE = np.cumsum(arm_i[::-1], axis=0)[::-1]  # P_EE/e
    D = (kin.a_C - g).reshape(3 * P)  # D (3P,)
    Q = np.zeros((P, 3, P, 3))  # Q_i, 3 x 3P, blocks k = 1..P
    upper = np.triu(np.ones((P, P)), 1)  # [i, k] = 1 for k > i
    Q += upper[:, None, :, None] * np.einsum("k,iab->iakb", m, skew(arm_i))
    Q[np.arange(P), :, np.arange(P), :] = m[:, None, None] * skew(-kin.l)
    QD = Q.reshape(P, 3, 3 * P) @ D
    Iw = np.einsum("iab,ib->ia", kin.inertias, kin.omega)
    euler = np.einsum("iab,ib->ia", kin.inertias, kin.alpha) + _cross(kin.omega, Iw)
    n = n_ee + _cross(P_EE, f_ee) + np.cumsum((QD + euler)[::-1], axis=0)[::-1]

    # (20): tau_e = n_e . z_e (revolute), f_e . z_e (prismatic)
    tau = np.where(geom.prismatic, np.einsum("ia,ia->i", f, kin.z), np.einsum("ia,ia->i", n, kin.z))
    return ArmWrenches(name=geom.name, f=f, n=n, tau=tau, kinematics=kin)


def interaction_wrenches(
    geoms: Sequence[ArmGeometry],
    base: BaseMotion,
    motions: Sequence[ArmMotion],
    *,
    gravity: np.ndarray,
) -> list[ArmWrenches]:
    """:func:`arm_wrenches` for each arm (same order as ``geoms``); ``W1`` of each is (5a)."""
    if len(geoms) != len(motions):
        raise ParameterError("motions", len(motions), f"must have one entry per arm ({len(geoms)})")
    return [arm_wrenches(gm, base, mo, gravity=gravity) for gm, mo in zip(geoms, motions)]


# --- from Pinocchio's state --------------------------------------------------------------------------------


def base_motion_from_pinocchio(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> BaseMotion:
    """:class:`BaseMotion` from a free-flyer model's ``q``, ``v``, ``a`` (via :mod:`swmr.frames`)."""
    nu = nu_from_v(q, v)
    nudot = nudot_from_a(q, v, a)
    return BaseMotion(position=np.asarray(q[:3], dtype=float), rotation=base_rotation(q), nu=nu[:6], nudot=nudot[:6])


def arm_motion_from_pinocchio(
    idx_q: np.ndarray,
    idx_v: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    *,
    ee_force: np.ndarray | None = None,
    ee_moment: np.ndarray | None = None,
) -> ArmMotion:
    """:class:`ArmMotion` from the arm's entries of ``q``, ``v``, ``a`` (1-DOF joints: ``nu`` = ``v`` there)."""
    return ArmMotion(
        q=np.asarray(q)[idx_q],
        qdot=np.asarray(v)[idx_v],
        qddot=np.asarray(a)[idx_v],
        ee_force=np.zeros(3) if ee_force is None else ee_force,
        ee_moment=np.zeros(3) if ee_moment is None else ee_moment,
    )


def robot_arm_geometries(robot) -> tuple[ArmGeometry, ...]:
    """Geometries of an swmr :class:`~swmr.model.Robot`'s arms, from its params (arm order)."""
    return tuple(arm_geometry_from_params(arm) for arm in robot.params.arms)
