"""The kinematic-tree geometry of a serial arm, as the closed form needs it.

An :class:`ArmGeometry` holds, for an arm of P joints mounted on the base, the
constant data of the paper's section 2: the mount placement (whence r_0), and
per link j the joint type (delta_j), the joint axis z_j, the placement of
joint j in link j-1's frame, the CM, mass and inertia of link j (whence l_j,
r_j, m_j, I_j), and the tip (the end-effector point, whence r_P).

Link frame j is the frame of joint j, attached to link j, with its origin at
the joint (Pinocchio's and URDF's convention). For a prismatic joint that
origin slides with link j.

It is read once, either from :class:`swmr.params.ArmParams`
(:func:`arm_geometry_from_params`) or from a Pinocchio model's kinematic tree
(:func:`arm_geometry_from_model`: joint placements, axes and body inertias
only; no dynamics algorithm is used). :func:`append_arm` mounts a URDF arm
(e.g. a UR5 or a Panda from ``example-robot-data``) on an swmr base model.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Sequence

import numpy as np

from swmr.errors import ParameterError, UnknownNameError
from swmr.params import ArmParams, JointType

if TYPE_CHECKING:  # pragma: no cover
    import pinocchio as pin


@dataclass(frozen=True, eq=False)
class ArmGeometry:
    """Constant geometry and inertia of one serial arm (P joints, P links).

    Attributes:
        name: Arm name.
        joint_names: Joint names, proximal first, shape ``(P,)``.
        prismatic: ``delta_j`` of the paper: True where joint j is prismatic, shape ``(P,)``.
        mount_rotation: Orientation of joint 1's frame in the base frame (at q_1 = 0), ``(3, 3)``.
        mount_translation: Joint 1's origin relative to the base reference point C0
            (the free-flyer origin, the base CM in swmr models), base frame, ``(3,)`` in [m].
        placement_rotations: ``E_j``: orientation of joint j's frame in link j-1's
            frame at q_j = 0, shape ``(P, 3, 3)``; ``E_1`` = ``mount_rotation``.
        placement_translations: Origin of joint j (at q_j = 0) in link j-1's frame,
            shape ``(P, 3)`` in [m]; row 0 = ``mount_translation`` (base frame).
        axes: Unit joint axis z_j in joint j's frame, shape ``(P, 3)``.
        masses: Link masses m_j, shape ``(P,)`` in [kg].
        coms: CM of link j in its frame (relative to joint j), shape ``(P, 3)`` in [m].
        inertias: Inertia of link j about its CM, link j frame, ``(P, 3, 3)`` in [kg m^2].
        tip: End-effector point in link P's frame, ``(3,)`` in [m].
    """

    name: str
    joint_names: tuple[str, ...]
    prismatic: np.ndarray
    placement_rotations: np.ndarray
    placement_translations: np.ndarray
    axes: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    tip: np.ndarray

    def __post_init__(self) -> None:
        P = len(self.joint_names)
        if P == 0:
            raise ParameterError(f"{self.name}.joint_names", self.joint_names, "must name at least one joint")
        shapes = {
            "prismatic": (P,),
            "placement_rotations": (P, 3, 3),
            "placement_translations": (P, 3),
            "axes": (P, 3),
            "masses": (P,),
            "coms": (P, 3),
            "inertias": (P, 3, 3),
            "tip": (3,),
        }
        for key, shape in shapes.items():
            value = np.array(getattr(self, key), dtype=bool if key == "prismatic" else float)
            if value.shape != shape:
                raise ParameterError(f"{self.name}.{key}", value.shape, f"must have shape {shape} (P = {P})")
            value.setflags(write=False)
            object.__setattr__(self, key, value)
        for j, m in enumerate(self.masses):
            if not m > 0.0:
                raise ParameterError(f"{self.name}.masses[{j}]", float(m), "must be > 0 [kg]")
        norms = np.linalg.norm(self.axes, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-9):
            raise ParameterError(f"{self.name}.axes", self.axes.tolist(), "must be unit vectors")

    @property
    def n_joints(self) -> int:
        """Number of joints P."""
        return len(self.joint_names)

    @property
    def mount_rotation(self) -> np.ndarray:
        """Orientation of joint 1's frame in the base frame, ``(3, 3)``."""
        return self.placement_rotations[0]

    @property
    def mount_translation(self) -> np.ndarray:
        """Joint 1's origin relative to the base reference point, base frame, ``(3,)`` [m]."""
        return self.placement_translations[0]

    @property
    def total_mass(self) -> float:
        """Sum of the link masses, [kg]."""
        return float(self.masses.sum())

    # --- the paper's body-fixed vectors (each in its own link frame) ---------------------------

    @property
    def l_body(self) -> np.ndarray:
        """l_j: from the CM of link j to joint j, link j frame, ``(P, 3)`` [m]."""
        return -self.coms

    @property
    def r_body(self) -> np.ndarray:
        """r_j: from the CM of link j to joint j+1 at q_{j+1} = 0 (to the tip for j = P),
        link j frame, ``(P, 3)`` [m]."""
        nxt = np.vstack([self.placement_translations[1:], self.tip[None, :]])
        return nxt - self.coms

    @property
    def r0_body(self) -> np.ndarray:
        """r_0: from the base reference point C0 to joint 1, base frame, ``(3,)`` [m]."""
        return self.mount_translation

    # --- constants of the closed form, computed once per geometry (read-only arrays) ------------

    @cached_property
    def delta(self) -> np.ndarray:
        """delta_j as floats (1 prismatic, 0 revolute), ``(P,)``."""
        return _frozen(self.prismatic.astype(float))

    @cached_property
    def Delta(self) -> np.ndarray:  # noqa: N802  (the paper's symbol)
        """Delta_j = 1 - delta_j (1 revolute, 0 prismatic), ``(P,)``."""
        return _frozen(1.0 - self.delta)

    @cached_property
    def any_prismatic(self) -> bool:
        """True if some joint is prismatic (else every delta_j q_j z_j term vanishes)."""
        return bool(self.prismatic.any())

    @cached_property
    def axes_in_parent(self) -> np.ndarray:
        """``E_j z_j``: joint j's axis in link j-1's frame (base frame for j = 1), ``(P, 3)``."""
        return _frozen(np.einsum("jab,jb->ja", self.placement_rotations, self.axes))

    @cached_property
    def turn_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """``(E K, E K^2)`` with ``K_j = [z_j]x`` in joint j's frame, each ``(P, 3, 3)``: by
        Rodrigues, link j's orientation in link j-1's frame at q_j is
        ``E_j exp(q_j K_j) = E_j + sin(q_j) E_j K_j + (1 - cos(q_j)) E_j K_j^2`` (revolute)."""
        K = np.zeros((self.n_joints, 3, 3))
        x, y, z = self.axes.T
        K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -z, y, -x
        K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = z, -y, x
        E = self.placement_rotations
        return _frozen(E @ K), _frozen(E @ (K @ K))

    @cached_property
    def body_vectors(self) -> np.ndarray:
        """The body-fixed vectors of the closed form, by body k = 0 (the base), 1..P (the links):
        row k is ``[l_k, r_k, E_{k+1} z_{k+1}]`` in body k's frame, with ``l_0 = 0``, ``r_0`` the
        base's (C0 to joint 1) and ``z_{P+1} = 0``; shape ``(P + 1, 3, 3)`` [m, m, -]."""
        U = np.zeros((self.n_joints + 1, 3, 3))
        U[0, 1] = self.r0_body
        U[1:, 0], U[1:, 1] = self.l_body, self.r_body
        U[:-1, 2] = self.axes_in_parent
        return _frozen(U)


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only (the cached constants are shared by every call)."""
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF roll-pitch-yaw (about fixed x, then y, then z): ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def arm_geometry_from_params(arm: ArmParams) -> ArmGeometry:
    """Geometry of an arm described by :class:`~swmr.params.ArmParams` (no model needed).

    Follows the layout that :mod:`swmr.model` writes to the URDF: joint j+1 sits at
    ``arm.joint_offset(j)`` in link j's frame, all link frames parallel at zero
    joint values, the tip ``arm.joint_offset(P-1)`` beyond joint P.
    """
    P = arm.n_joints
    rotations = np.repeat(np.eye(3)[None], P, axis=0)
    rotations[0] = _rpy_matrix(arm.mount_rpy)
    translations = np.array([arm.mount] + [arm.joint_offset(j) for j in range(P - 1)], dtype=float)
    return ArmGeometry(
        name=arm.name,
        joint_names=arm.joint_names,
        prismatic=np.array([t is JointType.PRISMATIC for t in arm.joint_types]),
        placement_rotations=rotations,
        placement_translations=translations,
        axes=np.array(arm.joint_axes, dtype=float),
        masses=np.array(arm.link_masses, dtype=float),
        coms=np.array([arm.link_com(j) for j in range(P)]),
        inertias=np.array([arm.link_inertia(j) for j in range(P)]),
        tip=arm.joint_offset(P - 1),
    )


_AXIS_OF = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_axis(joint) -> tuple[bool, np.ndarray]:
    """(is prismatic, unit axis in the joint frame) of a 1-DOF Pinocchio joint model."""
    kind = joint.shortname()
    for prefix, prismatic in (("JointModelR", False), ("JointModelP", True)):
        if kind in (prefix + "X", prefix + "Y", prefix + "Z"):
            return prismatic, np.array(_AXIS_OF[kind[-1]])
    if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float)
        return kind.startswith("JointModelP"), axis / np.linalg.norm(axis)
    raise ParameterError("joint", kind, "must be a 1-DOF revolute or prismatic joint (nq = 1)")


def arm_geometry_from_model(
    model: "pin.Model",
    joint_names: Sequence[str],
    *,
    tip_frame: str | None = None,
    name: str | None = None,
) -> ArmGeometry:
    """Geometry of a serial arm read from a Pinocchio model's kinematic tree.

    Reads ``jointPlacements``, the joint models' axes and ``inertias`` only.

    Args:
        model: Model whose joint 1 (after the universe) is the base's free flyer.
        joint_names: The arm's joints, proximal first. The first one's parent must be
            the base joint; each next one's parent must be the previous one, and the
            last one must have no child joint (the closed form is for serial chains).
        tip_frame: Frame on the last link giving the end-effector point; None puts it
            at the last joint's origin.
        name: Arm name; default the first joint's name.

    Raises:
        UnknownNameError: A joint or frame the model does not have.
        ParameterError: The joints are not a serial chain on the base, or a joint is
            not a 1-DOF revolute or prismatic joint.
    """
    names = tuple(joint_names)
    if not names:
        raise ParameterError("joint_names", names, "must name at least one joint")
    ids = []
    for n in names:
        if not model.existJointName(n):
            raise UnknownNameError(f"model has no joint {n!r}; joints are {list(model.names[1:])}")
        ids.append(int(model.getJointId(n)))
    base_id = 1
    for k, jid in enumerate(ids):
        want = base_id if k == 0 else ids[k - 1]
        if model.parents[jid] != want:
            raise ParameterError(
                f"parent of {names[k]!r}", model.names[model.parents[jid]], f"must be {model.names[want]!r}"
            )
    children = [i for i in range(1, model.njoints) if model.parents[i] == ids[-1]]
    if children:
        raise ParameterError(
            f"children of {names[-1]!r}", [model.names[i] for i in children],
            "must be none: lock them first (pinocchio.buildReducedModel)",
        )
    prismatic, axes = zip(*(_joint_axis(model.joints[jid]) for jid in ids))
    tip = np.zeros(3)
    if tip_frame is not None:
        if not model.existFrame(tip_frame):
            raise UnknownNameError(f"model has no frame {tip_frame!r}")
        frame = model.frames[model.getFrameId(tip_frame)]
        if frame.parentJoint != ids[-1]:
            raise ParameterError(f"frame {tip_frame!r}", model.names[frame.parentJoint], f"must be on {names[-1]!r}")
        tip = np.array(frame.placement.translation)
    return ArmGeometry(
        name=name or names[0],
        joint_names=names,
        prismatic=np.array(prismatic),
        placement_rotations=np.array([model.jointPlacements[j].rotation for j in ids]),
        placement_translations=np.array([model.jointPlacements[j].translation for j in ids]),
        axes=np.array(axes),
        masses=np.array([model.inertias[j].mass for j in ids]),
        coms=np.array([model.inertias[j].lever for j in ids]),
        inertias=np.array([model.inertias[j].inertia for j in ids]),
        tip=tip,
    )


def append_arm(
    base_model: "pin.Model",
    urdf_path: str,
    *,
    parent_frame: str = "base",
    placement: "pin.SE3 | None" = None,
    prefix: str = "",
    lock_joints: Sequence[str] = (),
) -> "pin.Model":
    """A new model: ``base_model`` with the arm of a URDF file mounted on one of its frames.

    Args:
        base_model: Model to mount on (not modified), e.g. an swmr robot's model.
        urdf_path: The arm's URDF (fixed base).
        parent_frame: Frame of ``base_model`` to mount on.
        placement: Pose of the arm's root in ``parent_frame``; None is the identity.
        prefix: Put before every joint and frame name of the arm (avoids clashes).
        lock_joints: Arm joints (names without the prefix) to lock at their neutral
            value first, e.g. a gripper's fingers, so that the arm is a serial chain.

    Raises:
        UnknownNameError: ``parent_frame`` or a joint to lock does not exist.
        ParameterError: The URDF cannot be read, or names clash.
    """
    import pinocchio as pin

    try:
        arm = pin.buildModelFromUrdf(str(urdf_path))
    except (RuntimeError, ValueError) as err:
        raise ParameterError("urdf_path", str(urdf_path), f"is not a readable URDF ({err})") from err
    if lock_joints:
        missing = [n for n in lock_joints if not arm.existJointName(n)]
        if missing:
            raise UnknownNameError(f"{urdf_path} has no joint(s) {missing}; joints are {list(arm.names[1:])}")
        arm = pin.buildReducedModel(arm, [arm.getJointId(n) for n in lock_joints], pin.neutral(arm))
    if prefix:
        for i in range(1, arm.njoints):
            arm.names[i] = prefix + arm.names[i]
        for frame in arm.frames:
            if frame.name != "universe":
                frame.name = prefix + frame.name
    if not base_model.existFrame(parent_frame):
        raise UnknownNameError(f"model has no frame {parent_frame!r}")
    try:
        return pin.appendModel(
            base_model, arm, base_model.getFrameId(parent_frame), placement if placement is not None else pin.SE3.Identity()
        )
    except ValueError as err:
        raise ParameterError("prefix", prefix, f"leaves names clashing with the base model ({err})") from err
