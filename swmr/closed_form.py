"""The paper's closed-form base-arm interaction wrench and joint torques (EQUATIONS.md section 2).

Implements, for any number of serial arms of any number of revolute or
prismatic joints: the direct-path CM positions (7a) and angular velocities (8),
the Jacobians ``(J_Ci)_L`` and ``(J_i)_A`` (13)-(14) and their time derivatives
(derived analytically from the same direct-path sums), the accelerations
(16)-(17), the joint forces and couples f_e, n_e (18)-(19) with ``P_EE/e``,
``Q_i`` and ``D`` as in the paper, ``W_1 = [n_1; f_1]`` (5a) and the joint
torques (20). The accelerations are the direct-path sums' second derivatives,
equal to (16)-(17)'s ``Jd nu + J nudot``: the wrench never forms the Jacobian
matrices, which :class:`ArmKinematics` builds when one is read. It uses numpy
only: no Pinocchio algorithm (the geometry comes from :mod:`swmr.arm_geometry`;
Pinocchio's q, v, a convert through
:mod:`swmr.frames`).

These numpy functions are the readable reference, and the definition. For a control loop,
:class:`WrenchEvaluator` evaluates the same sums in a compiled kernel
(:mod:`swmr.compiled.wrench`) in a few microseconds per state instead of hundreds;
``tests/test_closed_form_compiled.py`` holds it equal to them to 1e-12.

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
from functools import cached_property, partial
from typing import Callable, Sequence

import numpy as np

from swmr.arm_geometry import ArmGeometry, arm_geometry_from_model, arm_geometry_from_params
from swmr.errors import ParameterError
from swmr.frames import base_rotation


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
        a_C: Rddot_Ci (16), ``(P, 3)`` [m/s^2].
        alpha: omegadot_i (17), ``(P, 3)`` [rad/s^2].
        inertias: I_i about the CM in the world frame, ``(P, 3, 3)`` [kg m^2].
        J_L, J_A: (13), (14), ``(P, 3, 6 + P)`` (properties, computed on first access).
        Jd_L, Jd_A: their time derivatives, ``(P, 3, 6 + P)`` (likewise).

    ``a_C`` and ``alpha`` equal ``Jd_L nu + J_L nudot`` and ``Jd_A nu + J_A nudot`` (16)-(17)
    but are summed directly (see :func:`arm_kinematics`), so that the wrench (18)-(20) never
    builds the Jacobians; ``_jacobians`` computes them, once, when one is asked for.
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
    a_C: np.ndarray
    alpha: np.ndarray
    inertias: np.ndarray
    _jacobians: Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(repr=False)

    @cached_property
    def _jacobian_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self._jacobians()

    @property
    def J_L(self) -> np.ndarray:  # noqa: N802
        """(13): ``Rdot_Ci = J_L,i nu``, ``(P, 3, 6 + P)``."""
        return self._jacobian_matrices[0]

    @property
    def J_A(self) -> np.ndarray:  # noqa: N802
        """(14): ``omega_i = J_A,i nu``, ``(P, 3, 6 + P)``."""
        return self._jacobian_matrices[1]

    @property
    def Jd_L(self) -> np.ndarray:  # noqa: N802
        """d/dt J_L, ``(P, 3, 6 + P)``."""
        return self._jacobian_matrices[2]

    @property
    def Jd_A(self) -> np.ndarray:  # noqa: N802
        """d/dt J_A, ``(P, 3, 6 + P)``."""
        return self._jacobian_matrices[3]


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


_ROLL1, _ROLL2 = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (shapes broadcast); faster than ``np.cross`` on small arrays.

    Component k is ``a[k+1] b[k+2] - a[k+2] b[k+1]`` (indices mod 3), the same products as np.cross.
    """
    a, b = np.asarray(a), np.asarray(b)
    return a.take(_ROLL1, -1) * b.take(_ROLL2, -1) - a.take(_ROLL2, -1) * b.take(_ROLL1, -1)


def _suffix_sum(x: np.ndarray) -> np.ndarray:
    """``out[e] = sum_{i >= e} x[i]`` along axis 0 (the sums over outboard links of (18)-(19))."""
    return np.cumsum(x[::-1], axis=0)[::-1]


# --- (7a), (8), (13)-(14), (16)-(17) -------------------------------------------------------------------


def arm_kinematics(geom: ArmGeometry, base: BaseMotion, motion: ArmMotion) -> ArmKinematics:
    """Direct-path kinematics, accelerations and (on demand) Jacobians for one arm.

    The positions (7a), angular velocities (8) and accelerations (16)-(17) are the
    direct-path sums over j <= i, taken as cumulative sums over the chain. (16)-(17)
    are summed term by term, ``Rddot_Ci = Rddot_C0 + sum_j d^2/dt^2 (each term of 7a)``,
    which is ``Jd_L nu + J_L nudot`` without forming the ``(P, 3, 6 + P)`` matrices:
    those are built from the same sums, as (13)-(14) print them, only when the result's
    ``J_L``, ``J_A``, ``Jd_L`` or ``Jd_A`` is read.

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
    delta, Delta = geom.delta, geom.Delta  # delta_j, Delta_j
    R0, omega0, omegadot0 = base.rotation, base.nu[3:], base.nudot[3:]

    # link orientations along the chain (the only sequential part): R_j = R_{j-1} E_j exp(Delta_j q_j [z_j]x)
    EK, EK2 = geom.turn_terms  # Rodrigues: E exp(t [z]x) = E + sin(t) E [z]x + (1 - cos(t)) E [z]x^2
    angle = (Delta * q)[:, None, None]  # prismatic joints do not turn
    turns = geom.placement_rotations + np.sin(angle) * EK + (1.0 - np.cos(angle)) * EK2
    frames = np.empty((P + 1, 3, 3))  # [R_0 (base), R_1, ..., R_P]
    frames[0] = R0
    for j in range(P):
        frames[j + 1] = frames[j] @ turns[j]
    rotations = frames[1:]

    # every body-fixed vector in the world frame at once: body k = 0 (base), 1..P (links) carries
    # [l_k, r_k, z_{k+1}] (l_0 = 0, r_0 = C0 to joint 1, z_{P+1} = 0; z_j is fixed in link j-1)
    V = geom.body_vectors @ frames.transpose(0, 2, 1)  # (P + 1, 3, 3): row k = R_k u for each u
    r0, l, r, z = V[0, 1], V[1:, 0], V[1:, 1], V[:-1, 2]  # noqa: E741  r_0, l_j, r_j, z_j

    # (8): omega_i = omega_0 + sum_{j<=i} Delta_j qdot_j z_j; rows [omega_0, omega_1, ..., omega_P]
    w = np.cumsum(np.vstack([omega0, (Delta * qdot)[:, None] * z]), axis=0)
    omega = w[1:]
    Vdot = _cross(w[:, None], V)  # a vector u fixed in body k has udot = omega_k x u
    zdot = Vdot[:-1, 2]
    # (17): omegadot_i = omegadot_0 + sum_{j<=i} Delta_j (qddot_j z_j + qdot_j zdot_j)
    wd = np.cumsum(np.vstack([omegadot0, Delta[:, None] * (qddot[:, None] * z + qdot[:, None] * zdot)]), axis=0)
    alpha = wd[1:]
    Vddot = _cross(wd[:, None], V) + _cross(w[:, None], Vdot)  # u'' = omegadot_k x u + omega_k x udot

    # (7a): R_Ci = R_C0 + r_0 + sum_{j<=i} [(Delta_ij r_j - l_j) + delta_j q_j z_j], walked joint by
    # joint: joint j+1 = joint j + (r_j - l_j) + delta_{j+1} q_{j+1} z_{j+1} from joint 0 := C0, then
    # R_Cj = joint j - l_j; the last step (r_P - l_P) ends at the tip.
    # (16): Rddot_Ci = the same sums of second derivatives, with
    # (delta_j q_j z_j)'' = delta_j (qddot_j z_j + 2 qdot_j zdot_j + q_j zddot_j)
    step = V[:, 1] - V[:, 0]
    step_dd = Vddot[:, 1] - Vddot[:, 0]
    rt = r.copy()  # the lever from C_i to joint i+1 (correction 2): r_i + delta_{i+1} q_{i+1} z_{i+1}
    if geom.any_prismatic:
        slide = (delta * q)[:, None] * z  # delta_j q_j z_j
        step[:-1] += slide
        step_dd[:-1] += delta[:, None] * (qddot[:, None] * z + 2.0 * qdot[:, None] * zdot + q[:, None] * Vddot[:-1, 2])
        rt[:-1] += slide[1:]
    points = base.position + np.cumsum(step, axis=0)  # joints 1..P (origin of joint e, on link e), tip
    joints = points[:-1]
    R_C = joints - l
    a_C = base.nudot[:3] + np.cumsum(step_dd, axis=0)[:-1] - Vddot[1:, 0]

    inertias = rotations @ geom.inertias @ rotations.transpose(0, 2, 1)  # R I R^T
    return ArmKinematics(
        R_C=R_C, rotations=rotations, omega=omega, z=z, joints=joints, tip=points[-1],
        r0=r0, l=l, r=r, rt=rt, a_C=a_C, alpha=alpha, inertias=inertias,
        _jacobians=partial(_jacobians, geom, q, qdot, omega0, r0, l, r, z, zdot, omega),
    )  # fmt: skip


def _jacobians(geom, q, qdot, omega0, r0, l, r, z, zdot, omega):  # noqa: E741
    """``(J_L, J_A, Jd_L, Jd_A)`` (13)-(14) and their time derivatives, each ``(P, 3, 6 + P)``,
    from the direct-path vectors of :func:`arm_kinematics` (world frame)."""
    P = geom.n_joints
    delta, Delta = geom.delta, geom.Delta
    slide = (delta * q)[:, None] * z  # delta_j q_j z_j

    # (7a)'s terms a_ij = Delta_ij r_j - l_j + delta_j q_j z_j (j <= i), and their rates:
    # body-fixed vectors turn with their link
    lower = np.tril(np.ones((P, P)))  # [i, j] = 1 for j <= i
    strict = np.tril(np.ones((P, P)), -1)  # Delta_ij restricted to j <= i
    a_ij = strict[:, :, None] * r[None] + lower[:, :, None] * (slide - l)[None]  # (P, P, 3)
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
    return J_L, J_A, Jd_L, Jd_A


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
    m = geom.masses
    f_ee, n_ee = motion.ee_force, motion.ee_moment

    # (18): f_e = f_{P+1} - M_e g + sum_{i=e..P} m_i (Jd_L,i nu + J_L,i nudot) = f_{P+1} + sum_{i>=e} m_i D_i
    # with Jd_L,i nu + J_L,i nudot = a_Ci and M_e = sum_{i>=e} m_i, D_i = a_Ci - g as in (19)
    mD = m[:, None] * (kin.a_C - g)  # m_i D_i
    f = f_ee + _suffix_sum(mD)

    # (19): n_e = n_{P+1} + P_EE/e x f_{P+1} + sum_{i>=e} Q_i D
    #             + sum_{i>=e} [I_i Jd_A,i nu + I_i J_A,i nudot + (J_A,i nu) x I_i (J_A,i nu)]
    # with J_A nu = omega, Jd_A nu + J_A nudot = alpha, D = [D_1; ...; D_P], D_k = a_Ck - g,
    # Q_i = [0 ... 0, m_i [-l_i]x, m_{i+1} [r_i - l_i]x, ..., m_P [r_i - l_i]x] (blocks k = 1..P) and
    # P_EE/e = sum_{i>=e} (r_i - l_i). Grouping the (r_i - l_i) x terms of link i:
    # (r_i - l_i) x (f_{P+1} + sum_{k>i} m_k D_k) = (r_i - l_i) x f_{i+1} by (18), so
    # n_e = n_{P+1} + sum_{i>=e} [(r_i - l_i) x f_{i+1} + (-l_i) x m_i D_i + I_i alpha_i + omega_i x I_i omega_i]
    arm_i = kin.rt - kin.l  # r_i - l_i (joint i to joint i+1), with correction 2
    f_next = np.vstack([f[1:], f_ee])  # f_{i+1}
    I_omega_alpha = kin.inertias @ np.stack([kin.omega, kin.alpha], axis=-1)  # [I_i omega_i, I_i alpha_i]
    euler = I_omega_alpha[:, :, 1] + _cross(kin.omega, I_omega_alpha[:, :, 0])
    n = n_ee + _suffix_sum(_cross(arm_i, f_next) + _cross(-kin.l, mD) + euler)

    # (20): tau_e = n_e . z_e (revolute), f_e . z_e (prismatic)
    tau = (np.where(geom.prismatic[:, None], f, n) * kin.z).sum(axis=1)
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
    """:class:`BaseMotion` from a free-flyer model's ``q``, ``v``, ``a`` (via :mod:`swmr.frames`).

    The base part of :func:`~swmr.frames.nu_from_v` and :func:`~swmr.frames.nudot_from_a`, with
    the same operations on one base rotation: ``[R v_lin; R v_ang]`` and
    ``[R (a_lin + v_ang x v_lin); R a_ang]``.
    """
    q, v, a = (np.asarray(x, dtype=float) for x in (q, v, a))
    R = base_rotation(q)
    nu = np.concatenate([R @ v[0:3], R @ v[3:6]])
    nudot = np.concatenate([R @ (a[0:3] + _cross(v[3:6], v[0:3])), R @ a[3:6]])
    return BaseMotion(position=q[:3], rotation=R, nu=nu, nudot=nudot)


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
    """Geometries of an swmr :class:`~swmr.model.Robot`'s arms (arm order): from the params of
    swmr's own arms, from the Pinocchio model for an arm from a URDF file."""
    from swmr.params import ArmParams

    return tuple(
        arm_geometry_from_params(arm) if isinstance(arm, ArmParams)
        else arm_geometry_from_model(robot.model, arm.joint_names, tip_frame=arm.tip_link, name=arm.name)
        for arm in robot.params.arms
    )


# --- at control rates: the same closed form, compiled ------------------------------------------------------


_F64 = np.dtype(np.float64)


def _real_array(name: str, x) -> np.ndarray:
    """``x`` as a C-contiguous float64 array (itself if it is one), refusing complex or non-numbers."""
    x = np.asarray(x)
    if x.dtype != _F64:
        if x.dtype.kind not in "fiu":
            raise ParameterError(name, f"{x.dtype} array", "must hold real numbers")
        x = x.astype(_F64)
    return np.ascontiguousarray(x)


class JointWrenches:
    """Every arm's joint wrenches from :class:`WrenchEvaluator`, world frame; rows are the arms'
    joints, arm after arm, proximal first (``WrenchEvaluator.rows[name]`` is one arm's slice).

    Attributes:
        f: f_e, force that link e-1 (the base for e = 1) exerts on link e, ``(J, 3)`` [N].
        n: n_e, couple that link e-1 exerts on link e about joint e, ``(J, 3)`` [N m].
        tau: Joint torques [N m] (revolute) or forces [N] (prismatic), ``(J,)``, eq (20).
        W1: Per arm ``W_1 = [n_1; f_1]`` (5a), the wrench of the base on link 1 about joint 1,
            ``(n_arms, 6)`` [N m, N]; the arm's reaction on the base is ``-W1``.
        table: All of them in one array ``(J + n_arms, 7)``: rows ``[f, n, tau]`` per joint,
            then ``[W_1, 0]`` per arm; the attributes above are views of it.
    """

    __slots__ = ("_J", "table")

    def __init__(self, table: np.ndarray, n_joints: int) -> None:
        self.table = table
        self._J = n_joints

    @property
    def f(self) -> np.ndarray:
        return self.table[: self._J, 0:3]

    @property
    def n(self) -> np.ndarray:
        return self.table[: self._J, 3:6]

    @property
    def tau(self) -> np.ndarray:
        return self.table[: self._J, 6]

    @property
    def W1(self) -> np.ndarray:  # noqa: N802  (the paper's symbol)
        return self.table[self._J :, 0:6]

    def __repr__(self) -> str:
        return f"JointWrenches({self._J} joints, {self.table.shape[0] - self._J} arms)"


class WrenchEvaluator:
    """The closed-form wrench (7a)-(20) of every arm, compiled, for a control loop.

    The same equations as :func:`interaction_wrenches` (the readable numpy reference, which
    stays the definition), as one numba kernel (:mod:`swmr.compiled.wrench`) over the arms'
    geometry packed once here: a few microseconds per state for the paper robot, against
    hundreds for the reference (``benchmarks/bench_wrench.py``). They agree to rounding
    (``tests/test_closed_form_compiled.py``: 1e-12 of the wrench's scale).

    Example::

        wrench = WrenchEvaluator(robot)   # once: packs the geometry, compiles or loads the kernel
        w = wrench(q, v, a)               # per control step
        w.W1[0]                           # [n_1, f_1] of the first arm [N m, N], world frame

    Args:
        robot: An swmr :class:`~swmr.model.Robot` (arms from its params), or a Pinocchio model
            with a free-flyer root joint when ``geometries`` is given.
        geometries: The arms' :class:`~swmr.arm_geometry.ArmGeometry`, for a model that swmr
            did not build (e.g. :func:`swmr.arm_geometry.append_arm`).

    Attributes:
        names: Arm names, in row order.
        rows: Arm name -> its slice of the rows of :class:`JointWrenches` ``f``, ``n``, ``tau``.
        geometries: The arms' geometries.
        nq, nv: The model's sizes.

    Raises:
        ParameterError: The model's root joint is not a free flyer, or there is no arm.
        UnknownNameError: An arm joint that the model does not have.
    """

    def __init__(self, robot, geometries: Sequence[ArmGeometry] | None = None) -> None:
        from swmr.compiled import wrench as kernels
        from swmr.verify.wrench import locate_arms

        if geometries is None:
            model, geometries = robot.model, robot_arm_geometries(robot)
        else:
            model = robot.model if hasattr(robot, "model") else robot
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer" \
                or model.idx_qs[1] != 0 or model.idx_vs[1] != 0:
            raise ParameterError("model", model.name, "must have a free-flyer root joint at q[0:7], v[0:6]")
        if len(geometries) == 0:
            raise ParameterError("geometries", (), "must hold at least one arm (the robot has none)")
        arms = locate_arms(model, geometries)
        self.geometries = tuple(geometries)
        self.names = tuple(g.name for g in self.geometries)
        self.nq, self.nv = int(model.nq), int(model.nv)
        self._model = model
        self._kernel, self._motion_kernel = kernels.wrenches_from_pinocchio, kernels.wrenches_from_motion
        self._geo, self._ints = kernels.pack_geometry(
            self.geometries, [x.idx_q for x in arms], [x.idx_v for x in arms], np.array(model.gravity.linear)
        )
        self._n_joints = self._geo.shape[0]
        self._ee_shape = (len(self.geometries), 6)
        self._q_shape, self._v_shape = (self.nq,), (self.nv,)
        self._no_ee = np.zeros(self._ee_shape)
        self._no_ee.setflags(write=False)
        starts = np.cumsum([0] + [g.n_joints for g in self.geometries])
        self.rows = {g.name: slice(int(s), int(e)) for g, s, e in zip(self.geometries, starts[:-1], starts[1:])}

    def __call__(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, ee: np.ndarray | None = None) -> JointWrenches:
        """Every arm's joint wrenches at Pinocchio's state.

        Args:
            q: Configuration ``(nq,)``: base position [m], quaternion (x, y, z, w), joints [rad or m].
            v: Velocity ``(nv,)``: base part in the base frame [m/s, rad/s], joint rates.
            a: Acceleration ``dv/dt`` ``(nv,)`` [m/s^2, rad/s^2].
            ee: ``(n_arms, 6)``: per arm ``[f_{P+1} [N], n_{P+1} [N m]]``, the wrench that its end
                effector exerts on the environment, world frame, couple about the tip; None = zero.

        Returns:
            :class:`JointWrenches` (new arrays at every call).

        Raises:
            ParameterError: An argument of the wrong shape, or a non-finite entry that the closed
                form reads (named by array, index and joint).
        """
        if ee is None:
            ee = self._no_ee
        try:  # fast path: float64 C-contiguous arrays of the right shapes (the kernel's one signature)
            if q.shape != self._q_shape or v.shape != self._v_shape or a.shape != self._v_shape \
                    or ee.shape != self._ee_shape:
                raise TypeError
            out = self._kernel(q, v, a, ee, self._geo, self._ints)
        except (AttributeError, TypeError):  # not arrays, or of another dtype or layout: convert, check
            q, v, a, ee = _real_array("q", q), _real_array("v", v), _real_array("a", a), _real_array("ee", ee)
            if q.shape != self._q_shape or v.shape != self._v_shape or a.shape != self._v_shape \
                    or ee.shape != self._ee_shape:
                self._refuse_shapes(q, v, a, ee)
            out = self._kernel(q, v, a, ee, self._geo, self._ints)
        if out.shape[0] == 0:
            self._refuse_non_finite(q, v, a, ee)
        return self._result(out)

    def from_motions(self, base: BaseMotion, motions: Sequence[ArmMotion]) -> JointWrenches:
        """The same wrenches from the paper's :class:`BaseMotion` and one :class:`ArmMotion` per
        arm (end-effector wrenches from the motions), as :func:`interaction_wrenches` takes them.

        Raises:
            ParameterError: Not one motion per arm, or an arm's motion of the wrong joint count.
        """
        if len(motions) != len(self.geometries):
            raise ParameterError("motions", len(motions), f"must have one entry per arm ({len(self.geometries)})")
        for geom, mo in zip(self.geometries, motions):
            if mo.q.shape != (geom.n_joints,):
                raise ParameterError(
                    f"{geom.name}.q", mo.q.shape, f"must have shape ({geom.n_joints},) for arm {geom.name!r}"
                )
        qj, qdj, qddj = (np.concatenate([getattr(mo, k) for mo in motions]) for k in ("q", "qdot", "qddot"))
        ee = np.array([np.concatenate([mo.ee_force, mo.ee_moment]) for mo in motions])
        out = self._motion_kernel(
            np.ascontiguousarray(base.rotation), base.nudot, np.ascontiguousarray(base.nu[3:]),
            qj, qdj, qddj, ee, self._geo, self._ints,
        )  # fmt: skip
        return self._result(out)

    def _result(self, out: np.ndarray) -> JointWrenches:
        return JointWrenches(out, self._n_joints)

    def _refuse_shapes(self, q, v, a, ee) -> None:
        expected = {"q": self._q_shape, "v": self._v_shape, "a": self._v_shape, "ee": self._ee_shape}
        for name, x in (("q", q), ("v", v), ("a", a), ("ee", ee)):
            if x.shape != expected[name]:
                what = " ([f_ee, n_ee] per arm)" if name == "ee" else ""
                raise ParameterError(name, x.shape, f"must have shape {expected[name]}{what}")

    def _refuse_non_finite(self, q, v, a, ee) -> None:
        from swmr.verify.wrench import entry_joint_name

        read = {"q": np.r_[0:7, self._ints[:, 0]], "v": np.r_[0:6, self._ints[:, 1]], "a": np.r_[0:6, self._ints[:, 1]]}
        for name, x in (("q", q), ("v", v), ("a", a)):
            for i in read[name]:
                if not np.isfinite(x[i]):
                    joint = entry_joint_name(self._model, int(i), velocity=name != "q")
                    raise ParameterError(f"{name}[{i}]", float(x[i]), f"must be finite ({name} of {joint})")
        k, i = (int(b) for b in np.argwhere(~np.isfinite(ee))[0])
        raise ParameterError(f"ee[{k}, {i}]", float(ee[k, i]), f"must be finite (arm {self.names[k]!r})")
