"""Robot parameters -> URDF (through yourdfpy's object model) -> Pinocchio model.

The URDF holds the base as its root link; Pinocchio puts it on a free-flyer
joint (``root_joint``), so the base frame's origin is the base CM. Each wheel
hangs from the base on a prismatic joint ``susp_<W>`` along the base z axis;
each arm hangs from a fixed ``<arm>_mount`` link on joints ``<arm>_q1`` ...

With ``traction = "tire"`` each wheel also spins: ``base -> susp_<W> -> hub_<W>
(massless) -> spin_<W> (continuous, about the axle y) -> wheel_<W>``; with Ackermann
steering the front wheels hang from a steer joint first: ``base -> steer_<W>
(revolute about the base z axis, at the wheel centre) -> susp_<W> -> ...``. With the
paper's traction the model is the paper's: no spin joints, no steer joints.

Layout of Pinocchio's state for the robot: ``q = [p (3), quaternion xyzw (4),
joint values in model order]``, ``v = [base linear velocity (3, base frame),
base angular velocity (3, base frame), joint rates]``. Never assume the order
of the joints: use :attr:`Robot.wheels` and :attr:`Robot.arms`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import yourdfpy
from lxml import etree

from swmr.errors import ParameterError, UnknownNameError
from swmr.params import (
    PAPER,
    WHEEL_NAMES,
    ArmParams,
    BaseParams,
    JointType,
    RobotParams,
)

_BIG = 1e6  # joint effort/velocity limits written to the URDF: none are enforced by swmr


@dataclass(frozen=True)
class JointRef:
    """Where one 1-DOF joint lives in the Pinocchio model.

    Attributes:
        name: Joint name, e.g. ``susp_FR`` or ``armL_q2``.
        joint_id: Index in ``model.joints``.
        idx_q: Index of its value in ``q``.
        idx_v: Index of its rate in ``v``.
    """

    name: str
    joint_id: int
    idx_q: int
    idx_v: int


@dataclass(frozen=True)
class WheelRef:
    """The joints of a wheel and the frame at the wheel centre.

    Attributes:
        name: Wheel name (FR, FL, BR, BL).
        joint: Its suspension joint ``susp_<W>`` (prismatic along the base z axis).
        frame_id: Body frame of the wheel (``wheel_<W>``), origin at the wheel centre.
        spin: Its spin joint ``spin_<W>`` (continuous, about the axle: the wheel frame's y
            axis), with ``traction = "tire"``; else None. A continuous joint has two entries
            in ``q`` (cos, sin of the angle) and one in ``v``: ``idx_q`` is the first.
        steer: Its steer joint ``steer_<W>`` (revolute about the base z axis, between the base
            and the suspension), on the front wheels with Ackermann steering; else None.
    """

    name: str
    joint: JointRef
    frame_id: int
    spin: JointRef | None = None
    steer: JointRef | None = None


@dataclass(frozen=True)
class ArmRef:
    """An arm's joints and frames in the model.

    Attributes:
        name: Arm name.
        joints: Its joints, proximal first.
        mount_frame_id: Frame at joint 1 fixed to the base (the mount).
        tip_frame_id: Frame at the tip of the last link.
    """

    name: str
    joints: tuple[JointRef, ...]
    mount_frame_id: int
    tip_frame_id: int

    @property
    def idx_q(self) -> np.ndarray:
        """Indices of the arm's joint values in ``q``."""
        return np.array([j.idx_q for j in self.joints])

    @property
    def idx_v(self) -> np.ndarray:
        """Indices of the arm's joint rates in ``v``."""
        return np.array([j.idx_v for j in self.joints])


@dataclass(frozen=True, eq=False)
class Robot:
    """A built robot: parameters, URDF and Pinocchio model, with named look-ups.

    Attributes:
        params: The parameters it was built from.
        model: Pinocchio model, free-flyer root joint ``root_joint``.
        urdf_xml: The URDF text the model was built from.
        total_mass: Sum of all body masses in the model, [kg].
        wheels: Wheel look-ups by name (FR, FL, BR, BL).
        arms: Arm look-ups by name, in the order of ``params.arms``.
    """

    params: RobotParams
    model: pin.Model
    urdf_xml: str
    total_mass: float
    wheels: dict[str, WheelRef]
    arms: dict[str, ArmRef]

    @property
    def base_frame_id(self) -> int:
        """Frame of the base body (origin at the base CM)."""
        return self.model.getFrameId("base", pin.BODY)

    def joint(self, name: str) -> JointRef:
        """Look up any 1-DOF joint by name."""
        joints = [j for w in self.wheels.values() for j in (w.steer, w.joint, w.spin) if j is not None]
        joints += [j for a in self.arms.values() for j in a.joints]
        for j in joints:
            if j.name == name:
                return j
        raise UnknownNameError(f"no joint named {name!r}; joints are {[j.name for j in joints]}")

    @property
    def spin_idx_v(self) -> np.ndarray:
        """Indices in ``v`` of the wheel spin rates, order FR, FL, BR, BL (empty without spin joints)."""
        return np.array([self.wheels[w].spin.idx_v for w in WHEEL_NAMES if self.wheels[w].spin is not None], int)

    @property
    def steer_idx_v(self) -> np.ndarray:
        """Indices in ``v`` of the steer rates, in wheel order; empty if none."""
        return np.array([self.wheels[w].steer.idx_v for w in WHEEL_NAMES if self.wheels[w].steer is not None], int)

    @property
    def steer_idx_q(self) -> np.ndarray:
        """Indices in ``q`` of the steer angles, in wheel order; empty if none."""
        return np.array([self.wheels[w].steer.idx_q for w in WHEEL_NAMES if self.wheels[w].steer is not None], int)

    @property
    def suspension_idx_q(self) -> np.ndarray:
        """Indices in ``q`` of the suspension travels, order FR, FL, BR, BL."""
        return np.array([self.wheels[w].joint.idx_q for w in WHEEL_NAMES])

    @property
    def suspension_idx_v(self) -> np.ndarray:
        """Indices in ``v`` of the suspension rates, order FR, FL, BR, BL."""
        return np.array([self.wheels[w].joint.idx_v for w in WHEEL_NAMES])

    @property
    def arm_idx_q(self) -> np.ndarray:
        """Indices in ``q`` of all arm joints, arms in order, proximal first."""
        return np.concatenate([a.idx_q for a in self.arms.values()]) if self.arms else np.zeros(0, int)

    @property
    def arm_idx_v(self) -> np.ndarray:
        """Indices in ``v`` of all arm joints, arms in order, proximal first."""
        return np.concatenate([a.idx_v for a in self.arms.values()]) if self.arms else np.zeros(0, int)

    def home_configuration(self, base_position=(0.0, 0.0, 0.0)) -> np.ndarray:
        """``q`` with the base level at ``base_position`` [m], zero suspension travel, arms at home."""
        q = pin.neutral(self.model)
        q[:3] = base_position
        for arm in self.params.arms:
            ref = self.arms[arm.name]
            q[ref.idx_q] = arm.home
        return q


# --- URDF through yourdfpy ------------------------------------------------------------------------


def _origin(xyz=(0.0, 0.0, 0.0), rotation: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = xyz
    return T


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    d = np.asarray(direction, dtype=float)
    c = float(z @ d)
    if c > 1.0 - 1e-12:
        return np.eye(3)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(z, d)
    axis /= np.linalg.norm(axis)
    return pin.AngleAxis(float(np.arccos(c)), axis).matrix()


def _material(name: str, rgba) -> yourdfpy.Material:
    return yourdfpy.Material(name=name, color=yourdfpy.Color(rgba=np.array(rgba, dtype=float)))


def _link(name, mass=None, com=(0.0, 0.0, 0.0), inertia=None, visuals=()) -> yourdfpy.Link:
    inertial = None
    if mass is not None:
        inertial = yourdfpy.Inertial(origin=_origin(com), mass=float(mass), inertia=np.asarray(inertia))
    return yourdfpy.Link(name=name, inertial=inertial, visuals=list(visuals))


def _visual(name, geometry: yourdfpy.Geometry, origin: np.ndarray, material: str) -> yourdfpy.Visual:
    return yourdfpy.Visual(
        name=name, origin=origin, geometry=geometry, material=yourdfpy.Material(name=material)
    )


def _limit(lower: float, upper: float) -> yourdfpy.Limit:
    return yourdfpy.Limit(effort=_BIG, velocity=_BIG, lower=lower, upper=upper)


def _arm_urdf(arm: ArmParams) -> tuple[list[yourdfpy.Link], list[yourdfpy.Joint]]:
    links = [_link(f"{arm.name}_mount")]
    joints = [
        yourdfpy.Joint(
            name=f"{arm.name}_mount_fixed",
            type="fixed",
            parent="base",
            child=f"{arm.name}_mount",
            origin=_origin(arm.mount, pin.rpy.rpyToMatrix(np.array(arm.mount_rpy))),
        )
    ]
    parent = f"{arm.name}_mount"
    offset = np.zeros(3)
    for j in range(arm.n_joints):
        link_name = f"{arm.name}_link{j + 1}"
        seg = arm.joint_offset(j)
        geometry = yourdfpy.Geometry(
            cylinder=yourdfpy.Cylinder(radius=arm.radii[j], length=arm.link_lengths[j])
        )
        visual = _visual(
            f"{link_name}_visual",
            geometry,
            _origin(0.5 * seg, _rotation_z_to(seg / np.linalg.norm(seg))),
            "arm" if j % 2 == 0 else "arm_alt",
        )
        links.append(
            _link(link_name, arm.link_masses[j], arm.link_com(j), arm.link_inertia(j), [visual])
        )
        is_prismatic = arm.joint_types[j] is JointType.PRISMATIC
        lim = arm.position_limits[j]
        joints.append(
            yourdfpy.Joint(
                name=arm.joint_names[j],
                type="prismatic" if is_prismatic else "revolute",
                parent=parent,
                child=link_name,
                origin=_origin(offset),
                axis=np.array(arm.joint_axes[j]),
                limit=_limit(*lim),
            )
        )
        parent, offset = link_name, seg
    links.append(_link(f"{arm.name}_tip"))
    joints.append(
        yourdfpy.Joint(
            name=f"{arm.name}_tip_fixed", type="fixed", parent=parent, child=f"{arm.name}_tip", origin=_origin(offset)
        )
    )
    return links, joints


def urdf_robot(params: RobotParams) -> yourdfpy.Robot:
    """The robot as a yourdfpy object model (no free-flyer: the base is the root link)."""
    base = params.base
    if isinstance(base, BaseParams):
        base_visual = _visual(
            "base_visual", yourdfpy.Geometry(box=yourdfpy.Box(size=np.array(base.size))), _origin(), "base"
        )
        links = [_link("base", base.mass, (0.0, 0.0, 0.0), base.inertia_matrix, [base_visual])]
        joints = []
    else:  # the rigid part of a whole-robot URDF, its base link at -CM of a massless "base" at the CM
        links, joints = base.urdf_parts(parent="base")
        links = [_link("base"), *links]
    wheel = params.wheel
    # the cylinder's axis (its z) turned onto the axle (the base y axis)
    axle = pin.rpy.rpyToMatrix(np.array([np.pi / 2, 0.0, 0.0]))
    spinning = params.traction == "tire"
    for name, position in zip(WHEEL_NAMES, wheel.positions):
        visuals = [_visual(
            f"wheel_{name}_visual",
            yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=wheel.radius, length=wheel.width)),
            _origin(rotation=axle),
            "tire",
        )]
        if spinning:  # a spoke on the outer face, so that the viewer shows the wheel turning
            side = 1.0 if position[1] >= 0.0 else -1.0
            visuals.append(_visual(
                f"wheel_{name}_spoke",
                yourdfpy.Geometry(box=yourdfpy.Box(size=np.array([1.6 * wheel.radius, 0.02, 0.12 * wheel.radius]))),
                _origin((0.0, side * 0.5 * wheel.width, 0.0)),
                "arm_alt",
            ))
        links.append(_link(f"wheel_{name}", wheel.mass, (0.0, 0.0, 0.0), wheel.inertia_matrix, visuals))
        parent, origin = "base", _origin(position)
        if name in params.steered_wheels:  # steer joint about the base z axis, at the wheel centre
            links.append(_link(f"steer_{name}"))
            joints.append(yourdfpy.Joint(
                name=f"steer_{name}", type="revolute", parent=parent, child=f"steer_{name}", origin=origin,
                axis=np.array([0.0, 0.0, 1.0]), limit=_limit(-params.drive.max_steer, params.drive.max_steer),
            ))
            parent, origin = f"steer_{name}", _origin()
        slider_child = f"hub_{name}" if spinning else f"wheel_{name}"
        joints.append(
            yourdfpy.Joint(
                name=f"susp_{name}",
                type="prismatic",
                parent=parent,
                child=slider_child,
                origin=origin,
                axis=np.array([0.0, 0.0, 1.0]),
                limit=_limit(-_BIG, _BIG),
            )
        )
        if spinning:  # the massless hub slides; the wheel spins on it about its axle (y)
            links.append(_link(f"hub_{name}"))
            joints.append(yourdfpy.Joint(
                name=f"spin_{name}", type="continuous", parent=f"hub_{name}", child=f"wheel_{name}",
                origin=_origin(), axis=np.array([0.0, 1.0, 0.0]),
                limit=yourdfpy.Limit(effort=_BIG, velocity=_BIG),
            ))
    for arm in params.arms:
        arm_links, arm_joints = _arm_urdf(arm) if isinstance(arm, ArmParams) else arm.urdf_parts(parent="base")
        links += arm_links
        joints += arm_joints
    for kind, names in (("link", [link.name for link in links]), ("joint", [joint.name for joint in joints])):
        seen: set[str] = set()
        for name in names:
            if name in seen:  # e.g. arm "wheel" with a link "FR": its "wheel_FR" is one of swmr's wheels
                raise ParameterError(
                    "arms", name, f"is the name of two {kind}s of the robot (an arm's name joined to a link or joint "
                    "of its file, or a base link, meets another part's name): rename the arm",
                )
            seen.add(name)
    materials = [
        _material("base", (0.85, 0.55, 0.10, 1.0)),
        _material("tire", (0.15, 0.15, 0.15, 1.0)),
        _material("arm", (0.20, 0.40, 0.80, 1.0)),
        _material("arm_alt", (0.60, 0.75, 0.95, 1.0)),
    ]
    return yourdfpy.Robot(name=params.name, links=links, joints=joints, materials=materials)


def urdf_string(params: RobotParams = PAPER) -> str:
    """The URDF text of the robot described by ``params``."""
    urdf = yourdfpy.URDF(robot=urdf_robot(params), build_scene_graph=False, load_meshes=False)
    tree = urdf.write_xml()
    return etree.tostring(tree, xml_declaration=True, pretty_print=True, encoding="UTF-8").decode()


def write_urdf(params: RobotParams, path: str | os.PathLike) -> Path:
    """Write the URDF of ``params`` to ``path``, complete or not at all; returns the path.

    The text goes to a temporary file beside ``path`` that is renamed over it once
    written and flushed, so a full disk or a kill never leaves half a URDF.
    """
    from swmr.result_files import write_text_atomically

    return write_text_atomically(path, urdf_string(params))


# --- Pinocchio ------------------------------------------------------------------------------------


def model_from_urdf(urdf_xml: str) -> pin.Model:
    """Pinocchio model of a URDF text with a free-flyer root joint, gravity along -z."""
    try:
        return pin.buildModelFromXML(urdf_xml, pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as err:
        raise ParameterError("urdf", urdf_xml[:60] + "...", f"is not a valid URDF ({err})") from err


def _joint_ref(model: pin.Model, name: str) -> JointRef:
    jid = model.getJointId(name)
    if jid >= model.njoints:
        raise UnknownNameError(f"model has no joint {name!r}")
    return JointRef(name, int(jid), int(model.idx_qs[jid]), int(model.idx_vs[jid]))


def _arm_ref(model: pin.Model, arm) -> ArmRef:
    """The look-ups of an arm: swmr's own (links ``<arm>_mount`` ... ``<arm>_tip``) or a URDF arm's
    (its root and tip links, prefixed with the arm's name)."""
    mount, tip = (f"{arm.name}_mount", f"{arm.name}_tip") if isinstance(arm, ArmParams) else (arm.mount_link, arm.tip_link)
    for link in (mount, tip):
        if not model.existFrame(link, pin.BODY):
            raise UnknownNameError(f"arm {arm.name!r}: the model has no link {link!r}")
    return ArmRef(arm.name, tuple(_joint_ref(model, n) for n in arm.joint_names),
                  int(model.getFrameId(mount, pin.BODY)), int(model.getFrameId(tip, pin.BODY)))


def build_robot(params: RobotParams = PAPER) -> Robot:
    """Build the URDF and the Pinocchio model of ``params``.

    Args:
        params: Robot parameters; default the paper's benchmark.

    Returns:
        A :class:`Robot` with named look-ups of wheels, arms and frames.
    """
    xml = urdf_string(params)
    model = model_from_urdf(xml)
    model.gravity.linear = np.array([0.0, 0.0, -params.gravity])
    spinning = params.traction == "tire"
    wheels = {
        w: WheelRef(
            w, _joint_ref(model, f"susp_{w}"), int(model.getFrameId(f"wheel_{w}", pin.BODY)),
            spin=_joint_ref(model, f"spin_{w}") if spinning else None,
            steer=_joint_ref(model, f"steer_{w}") if w in params.steered_wheels else None,
        )
        for w in WHEEL_NAMES
    }
    arms = {a.name: _arm_ref(model, a) for a in params.arms}
    total = float(sum(inert.mass for inert in model.inertias))
    return Robot(params=params, model=model, urdf_xml=xml, total_mass=total, wheels=wheels, arms=arms)
