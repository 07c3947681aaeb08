"""Model C: the same robot and the same force laws in MuJoCo, a second engine (an independent
integrator and multibody code, not independent physics).

The MJCF is generated from the same :class:`~swmr.params.RobotParams` as the
Pinocchio model (:func:`mjcf_string`; never kept by hand): a free joint for the
base (inertial frame at the base CM), a slide joint along the base z axis for
each wheel, a hinge (or slide) joint per arm joint with the same link masses,
CMs and inertias, and a motor on every arm joint. Contacts are disabled: the
ground acts only through the force laws.

Arms from URDF files (:class:`swmr.urdf_arm.ArmSpec`) are built from the Pinocchio
model of the same robot (its joint placements, axes and link inertias, the links on
fixed joints merged as Pinocchio merges them), so that both engines see one set of
numbers. Model C takes only the inertias: no meshes are loaded or needed for the
cross-check (its geoms are visual capsules, no contact, no inertia); the viewer shows
the meshes from the robot's URDF.

The force laws are those of model A (:mod:`swmr.forces`, :mod:`swmr.dynamics`),
recomputed from MuJoCo's own kinematics in a passive callback
(``mujoco.set_mjcb_passive``), so that MuJoCo's RK4 re-evaluates them at every
stage (forces written to ``xfrc_applied`` would be frozen over a step):

- suspension: ``-F_s`` in each slide joint (``qfrc_passive``), the law of
  :func:`swmr.forces.suspension_force` (bump stops beyond the stroke included);
- tire (vertical) and course keeper FT, Ffric (shared by the wheels in contact,
  each share at most mu times its wheel's load, as in model A): world forces at the
  contact point below each wheel centre, through ``mj_applyFT``;
- heading moment Nn: a pure moment about world z on the base.

The arm motion is prescribed by computed torque in the control callback (called
at every RK4 stage after the passive forces): with MuJoCo's own mass matrix
``M`` (``mj_fullM``) and ``f = qfrc_passive - qfrc_bias``, the free
accelerations solve ``M_ff a_f = f_f - M_fp a_p`` and the motors apply
``tau_p = M_pf a_f + M_pp a_p - f_p``, where ``a_p`` is the reference
acceleration plus a stiff PD correction of the (integration-level) drift.

With ``traction = "tire"`` model C follows THE MODEL LAW of :mod:`swmr.tire` from
MuJoCo's own kinematics (:meth:`MujocoRobot._tire_passive`): per wheel the contact
point on the terrain under the disc, the velocity of the wheel's material point there,
the normal force, the slip forces from the slip states and the rolling-resistance
moment, applied to the wheel body at the contact point (``mj_applyFT``); the wheel
motors' torques (the driver's command, held over the step) act on the spin dofs. The
slip states ``z = [kappa (4), tan slip angle (4)]`` are MuJoCo activations
(user-dynamics actuators with zero gain): ``act_dot`` comes from ``mjcb_act_dyn``
(:meth:`MujocoRobot.act_dyn`), so MuJoCo's RK4 integrates them with ``qpos`` and
``qvel``. The steer joints (the servo's acceleration law) and, once locked, the spin
joints (acceleration 0) are prescribed with the arms in the computed torque. The
driver (:class:`swmr.driver.Driver`) is evaluated once per step before ``mj_step`` from
the step-start state and advanced after it, as in model A.

Interaction wrench: from MuJoCo's ``cfrc_int`` after ``mj_rnePostConstraint``
(the force of the parent on the body, ``[torque; force]`` about the subtree CM
of the kinematic tree's root, world axes), moved to the arm's joint-1 anchor.

State conventions (the mapping lives in :func:`qpos_qvel_from_pinocchio` and
:func:`pinocchio_from_qpos_qvel`): MuJoCo's free joint has ``qpos = [p; quat
w,x,y,z]`` and ``qvel = [world linear velocity; body-frame angular velocity]``;
Pinocchio's has the quaternion x,y,z,w and both velocity parts in the base frame.
"""

from __future__ import annotations

import logging
import math
import time
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd

from swmr.channels import channels_of_table
from swmr.errors import SimulationDiverged, SwmrError
from swmr.forces import CourseKeeper, suspension_force, suspension_preload, tire_force
from swmr.frames import a_from_nudot, euler_xyz
from swmr.maneuver import Scenario
from swmr.params import WHEEL_NAMES, JointType, RobotParams
from swmr.result import Result

log = logging.getLogger(__name__)

SLIP_STATES = ("slip_kappa", "slip_tana")
"""Names of the slip-state actuators, ``<state>_<W>``: slip ratio and tan(slip angle) per wheel."""


class MujocoNotInstalled(SwmrError, ImportError):
    """The optional dependency ``mujoco`` is missing."""


def _mujoco():
    """Import MuJoCo lazily, with a message that says how to get it."""
    try:
        import mujoco
    except ImportError as err:
        raise MujocoNotInstalled(
            "model C needs MuJoCo, an optional dependency: pip install 'swmr[mujoco]' "
            f"(import failed: {err})"
        ) from err
    return mujoco


# --- MJCF from the parameters -----------------------------------------------------------------


def _f(values) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(values))


def _fullinertia(I: np.ndarray) -> str:
    """MJCF ``fullinertia`` order: ixx iyy izz ixy ixz iyz."""
    return _f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def _quat_wxyz_from_rpy(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes x, y, z: ``Rz Ry Rx``) as a unit quaternion w, x, y, z."""
    r, p, y = (0.5 * float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])  # fmt: skip


def mjcf_string(params: RobotParams, *, dt: float = 5e-3, robot=None) -> str:
    """MJCF text of the robot described by ``params``.

    Bodies: ``base`` (free joint ``root``), ``wheel_<W>`` (slide joint ``susp_<W>``
    along the base z axis, body origin at the wheel centre at zero travel),
    ``<arm>_link<j>`` (joint ``<arm>_q<j>`` at the body origin, inertial at the
    link CM), one motor per arm joint named like the joint. Geoms are visual only
    (no contact, no inertia).

    With ``traction = "tire"`` the wheel body carries, in this order (MuJoCo applies a
    body's joints one after the other, each in the frame the previous ones leave):
    ``steer_<W>`` (hinge about the base z axis, steered wheels only), ``susp_<W>``
    (slide along z), ``spin_<W>`` (hinge about the body y axis, the axle), the
    kinematics of Pinocchio's ``steer -> susp -> hub -> spin`` chain without the
    massless hub. Motors ``steer_<W>`` and ``spin_<W>`` (computed torque of the
    steering servo and of a locked wheel), and the slip states as 8 activations:
    actuators ``slip_kappa_<W>``, ``slip_tana_<W>`` with user dynamics and zero gain
    (no force; their ``act_dot`` comes from ``mjcb_act_dyn``, MuJoCo's RK4 integrates them).

    Arms that are not :class:`~swmr.params.ArmParams` (an :class:`swmr.urdf_arm.ArmSpec`, an
    arm from a URDF) are built from the Pinocchio model (:func:`_generic_arm`): per joint a body
    at the joint's placement, the joint's axis and the link inertia as Pinocchio holds it
    (fixed links merged). Rigid masses fixed to the base (an arm's root link) are merged into
    the base by Pinocchio: the base inertial is then the model's too.

    Args:
        params: Robot parameters.
        dt: MuJoCo time step, [s]; the integrator is RK4.
        robot: The built robot (:func:`swmr.model.build_robot` of ``params``), needed only for
            arms that are not ArmParams; built here if None.
    """
    return _mjcf_string(params, dt=dt, robot=robot)


def _mjcf_string(params: RobotParams, *, dt: float = 5e-3, robot=None, generic: bool = False) -> str:
    """:func:`mjcf_string`; ``generic=True`` builds every arm (ArmParams too) through the
    Pinocchio model, as an ArmSpec is (a test switch: both paths must give the same MuJoCo model)."""
    from swmr.params import ArmParams

    generic_arms = [generic or not isinstance(a, ArmParams) for a in params.arms]
    if any(generic_arms) and robot is None:
        from swmr.model import build_robot

        robot = build_robot(params)
    root = ET.Element("mujoco", model=params.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    option = ET.SubElement(
        root, "option", timestep=repr(float(dt)), integrator="RK4", gravity=_f([0.0, 0.0, -params.gravity])
    )
    # autoreset off: a blow-up must reach simulate_mujoco's check, not silently restart at qpos0
    ET.SubElement(option, "flag", contact="disable", autoreset="disable")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", group="1")
    ET.SubElement(default, "joint", damping="0", armature="0", frictionloss="0")
    world = ET.SubElement(root, "worldbody")

    base = ET.SubElement(world, "body", name="base", pos="0 0 0")
    ET.SubElement(base, "freejoint", name="root")
    if any(generic_arms) and not _same_inertia(robot.model.inertias[1], params.base):
        # an arm's root link (and any link fixed to it) merged into the base by Pinocchio
        _inertial(base, robot.model.inertias[1])
    else:
        ET.SubElement(base, "inertial", pos="0 0 0", mass=repr(params.base.mass),
                      fullinertia=_fullinertia(params.base.inertia_matrix))
    ET.SubElement(base, "geom", type="box", size=_f(0.5 * np.array(params.base.size)), rgba="0.85 0.55 0.1 1")

    wheel = params.wheel
    spinning = params.traction == "tire"
    actuator = ET.SubElement(root, "actuator")
    for name, position in zip(WHEEL_NAMES, wheel.positions):
        body = ET.SubElement(base, "body", name=f"wheel_{name}", pos=_f(position))
        # MuJoCo applies a body's joints in order, each about the frame left by the ones
        # before: steer (base z) -> slide (still base z) -> spin (the steered axle, y)
        if name in params.steered_wheels:
            ET.SubElement(body, "joint", name=f"steer_{name}", type="hinge", axis="0 0 1")
        ET.SubElement(body, "joint", name=f"susp_{name}", type="slide", axis="0 0 1")
        if spinning:
            ET.SubElement(body, "joint", name=f"spin_{name}", type="hinge", axis="0 1 0")
        ET.SubElement(body, "inertial", pos="0 0 0", mass=repr(wheel.mass),
                      fullinertia=_fullinertia(wheel.inertia_matrix))
        ET.SubElement(body, "geom", type="cylinder", size=_f([wheel.radius, 0.5 * wheel.width]),
                      euler=_f([math.pi / 2, 0.0, 0.0]), rgba="0.15 0.15 0.15 1")
        if spinning:  # the URDF's spoke, so that MuJoCo's own viewer shows the spin too
            side = 1.0 if position[1] >= 0.0 else -1.0
            ET.SubElement(body, "geom", name=f"wheel_{name}_spoke", type="box",
                          size=_f([0.8 * wheel.radius, 0.01, 0.06 * wheel.radius]),
                          pos=_f([0.0, side * 0.5 * wheel.width, 0.0]), rgba="0.6 0.75 0.95 1")
    for arm, from_model in zip(params.arms, generic_arms):
        if from_model:
            _generic_arm(base, actuator, robot, arm.name)
            continue
        parent = base
        pos = np.asarray(arm.mount, dtype=float)
        quat = _quat_wxyz_from_rpy(arm.mount_rpy)
        for j in range(arm.n_joints):
            attrs = {"name": f"{arm.name}_link{j + 1}", "pos": _f(pos)}
            if j == 0:
                attrs["quat"] = _f(quat)
            body = ET.SubElement(parent, "body", **attrs)
            kind = "slide" if arm.joint_types[j] is JointType.PRISMATIC else "hinge"
            ET.SubElement(body, "joint", name=arm.joint_names[j], type=kind, axis=_f(arm.joint_axes[j]))
            ET.SubElement(body, "inertial", pos=_f(arm.link_com(j)), mass=repr(arm.link_masses[j]),
                          fullinertia=_fullinertia(arm.link_inertia(j)))
            seg = arm.joint_offset(j)
            ET.SubElement(body, "geom", type="capsule", fromto=_f([0, 0, 0, *seg]),
                          size=repr(arm.radii[j]), rgba="0.2 0.4 0.8 1")
            ET.SubElement(actuator, "motor", name=arm.joint_names[j], joint=arm.joint_names[j], gear="1")
            parent, pos = body, seg
    for name in params.steered_wheels:  # computed torque of the steering servo
        ET.SubElement(actuator, "motor", name=f"steer_{name}", joint=f"steer_{name}", gear="1")
    if spinning:
        for name in WHEEL_NAMES:  # computed torque of a locked wheel (the drive torque is passive)
            ET.SubElement(actuator, "motor", name=f"spin_{name}", joint=f"spin_{name}", gear="1")
        for kind in SLIP_STATES:  # the slip states: activations with zero force, act_dot by callback
            for name in WHEEL_NAMES:
                ET.SubElement(actuator, "general", name=f"{kind}_{name}", joint=f"spin_{name}", dyntype="user",
                              gaintype="fixed", gainprm="0", biastype="none", ctrllimited="false")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def _same_inertia(inertia, base) -> bool:
    """Whether Pinocchio's base inertia is the params' base (mass, CM at the origin, inertia)."""
    return (
        float(inertia.mass) == float(base.mass)
        and not np.any(np.asarray(inertia.lever))
        and np.array_equal(np.asarray(inertia.inertia), np.asarray(base.inertia_matrix, dtype=float))
    )


def _inertial(body: ET.Element, inertia) -> None:
    """An ``inertial`` element from a Pinocchio inertia: mass, CM (the lever, in the body frame),
    rotational inertia about the CM in the body axes."""
    ET.SubElement(body, "inertial", pos=_f(inertia.lever), mass=repr(float(inertia.mass)),
                  fullinertia=_fullinertia(np.asarray(inertia.inertia)))


def _joint_axis(model, jid: int) -> tuple[str, np.ndarray]:
    """MuJoCo joint type (``hinge`` or ``slide``) and axis (in the joint frame) of the 1-DOF
    Pinocchio joint ``jid``, from its motion subspace: RX/RY/RZ, RevoluteUnaligned, the unbounded
    revolute joints, PX/PY/PZ, PrismaticUnaligned."""
    import pinocchio as pin

    jm = model.joints[jid]
    if jm.nv != 1:
        raise SwmrError(f"joint {model.names[jid]!r} ({jm.shortname()}) has {jm.nv} dofs: model C takes 1-dof arm joints")
    jd = jm.createData()
    jm.calc(jd, pin.neutral(model))
    S = np.asarray(jd.S).reshape(6)  # [linear; angular]
    lin, ang = S[:3], S[3:]
    if not np.any(lin) and np.any(ang):
        return "hinge", ang / np.linalg.norm(ang)
    if not np.any(ang) and np.any(lin):
        return "slide", lin / np.linalg.norm(lin)
    raise SwmrError(f"joint {model.names[jid]!r} ({jm.shortname()}) is neither revolute nor prismatic")


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(R, dtype=float))
    return np.array([q.w, q.x, q.y, q.z])


def _generic_arm(base: ET.Element, actuator: ET.Element, robot, name: str) -> None:
    """An arm's bodies, joints, inertials and motors from the Pinocchio model of ``robot``.

    Per joint ``j`` (model order, proximal first) a body ``<arm>_link<j+1>`` whose frame is the
    joint frame: placed at ``model.jointPlacements[jid]`` in its parent joint's frame (for the
    first joint the base's, the free flyer's frame, which is MuJoCo's base body frame), the joint
    named like Pinocchio's with its axis, and the inertial of ``model.inertias[jid]`` (the link
    with every link fixed to it). Geoms (visual only): a capsule to the next joint (the tip frame
    for the last).
    """
    model = robot.model
    ref = robot.arms[name]
    ids = [j.joint_id for j in ref.joints]
    bodies = {int(model.parents[ids[0]]): base}
    parent = base
    for j, jid in enumerate(ids):
        pid = int(model.parents[jid])
        if pid not in bodies:
            raise SwmrError(f"arm {name!r}: joint {model.names[jid]!r} does not hang from the arm's previous joint")
        placement = model.jointPlacements[jid]
        parent = bodies[pid]
        body = ET.SubElement(parent, "body", name=f"{name}_link{j + 1}", pos=_f(placement.translation),
                             quat=_f(_quat_wxyz(placement.rotation)))
        kind, axis = _joint_axis(model, jid)
        joint_name = ref.joints[j].name
        ET.SubElement(body, "joint", name=joint_name, type=kind, axis=_f(axis))
        _inertial(body, model.inertias[jid])
        if j + 1 < len(ids):
            seg = np.asarray(model.jointPlacements[ids[j + 1]].translation)
        else:
            frame = model.frames[ref.tip_frame_id]
            seg = np.asarray(frame.placement.translation) if int(frame.parentJoint) == jid else np.zeros(3)
        if np.linalg.norm(seg) > 1e-6:
            ET.SubElement(body, "geom", type="capsule", fromto=_f([0, 0, 0, *seg]), size="0.04",
                          rgba="0.2 0.4 0.8 1")
        else:
            ET.SubElement(body, "geom", type="sphere", size="0.04", rgba="0.2 0.4 0.8 1")
        ET.SubElement(actuator, "motor", name=joint_name, joint=joint_name, gear="1")
        bodies[jid] = body


def write_mjcf(params: RobotParams, path, *, dt: float = 5e-3, robot=None):
    """Write the MJCF of model C (:func:`mjcf_string`) to ``path``, complete or not at all; returns
    the path (a :class:`pathlib.Path`).

    The file is the cross-check model's bodies, joints, inertias and motors only: the ground acts
    through swmr's force laws, installed as MuJoCo callbacks by :class:`MujocoRobot` (contacts are
    disabled), so MuJoCo alone simulates the robot falling through the floor. A comment at the top
    says so. Written to a temporary file beside ``path``, flushed, then renamed over it.
    """

    from swmr.result_files import write_text_atomically

    text = (
        f"<!-- MJCF of swmr's model C for the robot {params.name!r} (swmr.crosscheck.mujoco.mjcf_string).\n"
        "     Bodies, joints, inertias and motors only: the suspension, tire and course-keeper forces are\n"
        "     swmr's force laws, applied by MuJoCo callbacks (swmr.crosscheck.mujoco.MujocoRobot);\n"
        "     contacts are disabled, so this file alone has no ground. -->\n"
        + mjcf_string(params, dt=dt, robot=robot) + "\n"
    )
    return write_text_atomically(path, text)


# --- the model and its force laws -------------------------------------------------------------


class MujocoRobot:
    """The MuJoCo model of a scenario's robot, with the swmr force laws installed.

    Args:
        scenario: Robot, terrain, manoeuvre; ``scenario.dt`` is MuJoCo's time step.
        kp, kd: Gains of the drift correction of the prescribed arm motion,
            [1/s^2] and [1/s] (a critically damped 20 rad/s loop, as model A's
            torque-driven arms). The feed-forward does the tracking (errors ~1e-9 rad
            at 5 ms); a stiff loop (kp = 1e4) would react to the RK4 stages' own
            O(h^2) excursions and add ~0.1% to the wrenches for nothing.
        robot: The built robot of ``scenario.robot`` (:func:`swmr.model.build_robot`), for arms
            that are not ArmParams (see :func:`mjcf_string`); built when needed if None.
    """

    def __init__(self, scenario: Scenario, *, kp: float = 400.0, kd: float = 40.0, robot=None):
        mj = self.mj = _mujoco()
        self.scenario = scenario
        self.params = params = scenario.robot
        try:
            self.model = mj.MjModel.from_xml_string(mjcf_string(params, dt=scenario.dt, robot=robot))
        except ValueError as err:
            raise SwmrError(f"MuJoCo rejected the generated MJCF of {params.name!r}: {err}") from err
        m = self.model
        self.data = mj.MjData(m)
        self.kp, self.kd = kp, kd
        body = lambda n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        joint = lambda n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        self.base_body = body("base")
        self.wheel_body = np.array([body(f"wheel_{w}") for w in WHEEL_NAMES])
        j_s = [joint(f"susp_{w}") for w in WHEEL_NAMES]
        self.qadr_s = m.jnt_qposadr[j_s]
        self.dadr_s = m.jnt_dofadr[j_s]
        names = [n for a in params.arms for n in a.joint_names]
        j_a = [joint(n) for n in names]
        self.arm_joint_ids = np.array(j_a, dtype=int)
        self.qadr_a = m.jnt_qposadr[j_a] if names else np.zeros(0, int)
        self.dadr_a = m.jnt_dofadr[j_a] if names else np.zeros(0, int)
        self.act_a = np.array([mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, n) for n in names], dtype=int)
        self.arm_link1 = {a.name: body(f"{a.name}_link1") for a in params.arms}
        self.arm_joint1 = {a.name: joint(a.joint_names[0]) for a in params.arms}
        # tire traction: spin joints (all wheels), steer joints (the steered wheels, in wheel order)
        self.tire_traction = params.traction == "tire"
        self.steered = [i for i, w in enumerate(WHEEL_NAMES) if w in params.steered_wheels]
        j_st = [joint(f"steer_{WHEEL_NAMES[i]}") for i in self.steered]
        j_sp = [joint(f"spin_{w}") for w in WHEEL_NAMES] if self.tire_traction else []
        self.qadr_steer, self.dadr_steer = np.array(m.jnt_qposadr[j_st], int), np.array(m.jnt_dofadr[j_st], int)
        self.qadr_spin, self.dadr_spin = np.array(m.jnt_qposadr[j_sp], int), np.array(m.jnt_dofadr[j_sp], int)
        actuator = lambda n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
        self.act_steer = np.array([actuator(f"steer_{WHEEL_NAMES[i]}") for i in self.steered], int)
        self.act_spin = np.array([actuator(f"spin_{w}") for w in WHEEL_NAMES] if self.tire_traction else [], int)
        slip_ids = [actuator(f"{k}_{w}") for k in SLIP_STATES for w in WHEEL_NAMES] if self.tire_traction else []
        self.slip_actuator0 = slip_ids[0] if slip_ids else -1
        self.adr_slip = np.array(m.actuator_actadr[slip_ids], int)  # z = d.act[adr_slip]: kappa (4), tana (4)
        self._slip_rates = np.zeros(len(slip_ids))
        self.locked = False  # wheels locked (braking): spin prescribed at rest
        self._partition(locked=False)
        self.driver = self.command = None
        if self.tire_traction:
            from swmr.driver import DriveCommand, Driver, DriverParams

            self.driver = Driver(scenario.maneuver.driver or DriverParams(), params, scenario.maneuver.speed)
            self.command = DriveCommand(wheel_torque=np.zeros(4), steer_angle=0.0, steer_angles=np.zeros(4),
                                        locked=False)

        self.r_w = np.array(params.wheel.positions)
        self.radius = params.wheel.radius
        self.terrain = scenario.terrain
        self.speed = scenario.maneuver.speed
        self.trajectories = [scenario.arm_trajectory(a.name) for a in params.arms]
        self.preload, yaw_inertia = self._home_properties()
        self.keeper = CourseKeeper(scenario.maneuver.keeper, float(np.sum(m.body_mass)), yaw_inertia)
        self._M = np.zeros((m.nv, m.nv))
        self._qfrc = np.zeros(m.nv)
        self.last: dict = {}

    def _partition(self, *, locked: bool) -> None:
        """Split the dofs into free and prescribed (arms, steer joints; spin joints when ``locked``)."""
        m = self.model
        parts = [self.dadr_a, self.dadr_steer] + ([self.dadr_spin] if locked else [])
        self.prescribed = np.concatenate(parts).astype(int)
        self.act_p = np.concatenate([self.act_a, self.act_steer] + ([self.act_spin] if locked else [])).astype(int)
        self.free = np.array(sorted(set(range(m.nv)) - set(self.prescribed.tolist())), dtype=int)
        self._ix_ff = np.ix_(self.free, self.free)
        self._ix_fp = np.ix_(self.free, self.prescribed)
        self._ix_pf = np.ix_(self.prescribed, self.free)
        self._ix_pp = np.ix_(self.prescribed, self.prescribed)

    def _home_properties(self) -> tuple[np.ndarray, float]:
        """Suspension preloads [N] (from MuJoCo's own CM of the sprung mass at home) and
        the yaw inertia of the whole robot about the base z axis [kg m^2] (mass matrix)."""
        mj, m = self.mj, self.model
        d = mj.MjData(m)
        d.qpos[:] = m.qpos0
        for arm in self.params.arms:
            for j, name in enumerate(arm.joint_names):
                d.qpos[m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name)]] = arm.home[j]
        mj.mj_forward(m, d)
        total = float(np.sum(m.body_mass))
        wheels = self.params.wheel.mass * self.r_w.sum(axis=0)
        com = (total * d.subtree_com[self.base_body] - wheels) / self.params.sprung_mass
        M = np.zeros((m.nv, m.nv))
        _full_mass(mj, m, d, M)
        return suspension_preload(self.params, com[:2]), float(M[5, 5])

    def arm_reference(self, t: float):
        """Arm joint values, rates, accelerations at ``t`` [s], joints of all arms in order."""
        if not self.trajectories:
            z = np.zeros(0)
            return z, z, z
        parts = [traj(t) for traj in self.trajectories]
        return tuple(np.concatenate([p[k] for p in parts]) for k in range(3))

    # --- callbacks ----------------------------------------------------------------------------

    def passive(self, m, d) -> None:
        """Suspension, tire and course-keeper forces at the current stage, into ``qfrc_passive``."""
        if self.tire_traction:
            self._tire_passive(m, d)
            return
        mj = self.mj
        t = d.time
        R = d.xmat[self.base_body].reshape(3, 3)
        p = d.xpos[self.base_body]
        s, sd = d.qpos[self.qadr_s], d.qvel[self.dadr_s]
        centre = d.xpos[self.wheel_body]
        vel = np.empty((4, 3))
        res = np.zeros(6)
        for i, b in enumerate(self.wheel_body):
            mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, int(b), res, 0)
            vel[i] = res[3:]
        ground, gx, gy = self.terrain.height_and_slope(centre[:, 0], centre[:, 1])
        penetration = ground + self.radius - centre[:, 2]
        rate = gx * vel[:, 0] + gy * vel[:, 1] - vel[:, 2]
        tire = tire_force(self.params, penetration, rate)
        susp = suspension_force(self.params, s, sd, self.preload)

        x_ref, v_ref, a_ref = self.speed(t)
        yaw = math.atan2(-R[0, 1], R[0, 0])
        w_world = R @ d.qvel[3:6]
        ft, ffric, nn = self.keeper(x_ref, v_ref, a_ref, p, d.qvel[0:3], yaw, w_world[2])

        force = np.zeros((4, 3))
        force[:, 2] = tire
        contact = tire > 0.0
        n_contact = int(np.count_nonzero(contact))
        if not n_contact:  # nothing to push on: not applied, not reported
            ft = ffric = 0.0
        if n_contact and (ft or ffric):
            c, sn = math.cos(yaw), math.sin(yaw)
            force[contact, 0] += (ft * c - ffric * sn) / n_contact
            force[contact, 1] += (ft * sn + ffric * c) / n_contact
            # a wheel's share is at most mu x its load (model A's cap); then report what acts
            mu = np.asarray(self.terrain.friction(centre[:, 0], centre[:, 1]), dtype=float)
            share = np.hypot(force[:, 0], force[:, 1])
            capped = contact & (share > mu * tire)
            if capped.any():
                force[capped, :2] *= (mu[capped] * tire[capped] / share[capped])[:, None]
                fx, fy = force[:, 0].sum(), force[:, 1].sum()
                ft, ffric = c * fx + sn * fy, -sn * fx + c * fy
        qfrc = self._qfrc
        qfrc[:] = 0.0
        zero = np.zeros(3)
        for i, b in enumerate(self.wheel_body):
            point = np.array([centre[i, 0], centre[i, 1], ground[i]])
            mj.mj_applyFT(m, d, force[i], zero, point, int(b), qfrc)
        mj.mj_applyFT(m, d, zero, np.array([0.0, 0.0, nn]), p.copy(), self.base_body, qfrc)
        qfrc[self.dadr_s] -= susp
        d.qfrc_passive[:] += qfrc
        self.last = {
            "t": t, "centre": centre.copy(), "ground": ground, "susp": susp, "tire": tire,
            "drive": (ft, ffric, nn),
        }

    def _tire_passive(self, m, d) -> None:
        """Tire traction (THE MODEL LAW of :mod:`swmr.tire`, from MuJoCo's kinematics): slip and
        normal forces at each wheel's contact point, the rolling-resistance moment about its axle,
        the held wheel-motor torques on the spin joints, the suspension forces; keeps the slip
        rates for :meth:`act_dyn`."""
        from swmr import tire as tire_law

        mj = self.mj
        n = len(WHEEL_NAMES)
        centre = d.xpos[self.wheel_body].copy()
        contact, normal, heading, lateral, axle = (np.empty((n, 3)) for _ in range(5))
        pen, pen_rate, vx, vsx, vsy = (np.empty(n) for _ in range(5))
        res = np.zeros(6)
        for i, b in enumerate(self.wheel_body):
            a = d.xmat[b].reshape(3, 3)[:, 1]
            mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, int(b), res, 0)  # [w; v at the centre], world
            w, v_c = res[:3].copy(), res[3:].copy()
            ct = tire_law.contact_point(self.terrain, centre[i], a, self.radius)
            v_p = v_c + np.cross(w, ct.point - centre[i])
            contact[i], normal[i], heading[i], lateral[i], axle[i] = ct.point, ct.normal, ct.heading, ct.lateral, a
            pen[i], pen_rate[i] = ct.penetration, -float(ct.normal @ v_p)
            vx[i], vsx[i], vsy[i] = float(ct.heading @ v_c), float(ct.heading @ v_p), float(ct.lateral @ v_p)
        tire = self.params.tire
        fz = np.where(pen > 0.0, np.maximum(tire.stiffness * pen + tire.damping * pen_rate, 0.0), 0.0)
        fz = np.where(np.isnan(pen + pen_rate), np.nan, fz)  # a NaN stays NaN
        mu = np.asarray(self.terrain.friction(contact[:, 0], contact[:, 1]), dtype=float)
        z = d.act[self.adr_slip]
        kappa, tana = z[:n], z[n:]
        f_long, f_lat = (np.asarray(f, dtype=float) for f in tire_law.slip_forces(kappa, tana, fz, mu, tire))
        spin_rate = d.qvel[self.dadr_spin].copy()
        loaded = np.linalg.norm(contact - centre, axis=1)
        m_rr = np.asarray(tire_law.rolling_resistance_moment(fz, loaded, spin_rate, tire), dtype=float)
        force = f_long[:, None] * heading + f_lat[:, None] * lateral + fz[:, None] * normal
        dk, da = tire_law.slip_rates(kappa, tana, vx, vsx, vsy, tire)
        self._slip_rates[:] = np.concatenate((dk, da))

        qfrc = self._qfrc
        qfrc[:] = 0.0
        for i, b in enumerate(self.wheel_body):
            mj.mj_applyFT(m, d, force[i], m_rr[i] * axle[i], contact[i], int(b), qfrc)
        susp = suspension_force(self.params, d.qpos[self.qadr_s], d.qvel[self.dadr_s], self.preload)
        qfrc[self.dadr_s] -= susp
        if not self.locked:  # a locked wheel's spin is prescribed: its torque comes out of the solve
            qfrc[self.dadr_spin] += self.command.wheel_torque
        d.qfrc_passive[:] += qfrc
        ground = np.asarray(self.terrain.height(centre[:, 0], centre[:, 1]), dtype=float)
        self.last = {
            "t": d.time, "centre": centre, "ground": ground, "susp": susp, "tire": fz, "drive": (0.0, 0.0, 0.0),
            "contact": contact, "force": force, "long": f_long, "lat": f_lat, "z": z.copy(), "spin_rate": spin_rate,
        }

    def act_dyn(self, m, d, actuator: int) -> float:
        """``act_dot`` of a slip-state actuator: the rate :meth:`passive` computed at this stage."""
        return float(self._slip_rates[actuator - self.slip_actuator0])

    def prescribed_acceleration(self, d) -> np.ndarray:
        """Accelerations of the prescribed dofs (``self.prescribed`` order): the arm reference with
        its drift correction, the steering servo ``wn^2 (d_cmd - d) - 2 zeta wn d_dot`` (command held
        over the step), 0 for locked spins."""
        qa, va, aa = self.arm_reference(d.time)
        parts = [aa + self.kd * (va - d.qvel[self.dadr_a]) + self.kp * (qa - d.qpos[self.qadr_a])]
        if len(self.dadr_steer):
            drive = self.params.drive
            wn, zeta = drive.steer_frequency, drive.steer_damping
            target = np.asarray(self.command.steer_angles, dtype=float)[self.steered]
            parts.append(wn**2 * (target - d.qpos[self.qadr_steer]) - 2.0 * zeta * wn * d.qvel[self.dadr_steer])
        if self.locked:
            parts.append(np.zeros(len(self.dadr_spin)))
        return np.concatenate(parts)

    def control(self, m, d) -> None:
        """Computed torque of the prescribed motion (arms; steer joints and locked spins with tire
        traction), from MuJoCo's M and bias forces."""
        if not len(self.prescribed):
            return
        mj = self.mj
        a_p = self.prescribed_acceleration(d)
        M = self._M
        _full_mass(mj, m, d, M)
        f = d.qfrc_passive - d.qfrc_bias
        a_f = np.linalg.solve(M[self._ix_ff], f[self.free] - M[self._ix_fp] @ a_p)
        tau = M[self._ix_pf] @ a_f + M[self._ix_pp] @ a_p - f[self.prescribed]
        d.ctrl[self.act_p] = tau
        n_arm = len(self.dadr_a)
        self.last["tau"] = tau[:n_arm].copy()
        if len(self.dadr_a):
            qa = self.arm_reference(d.time)[0]
            self.last["tracking"] = qa - d.qpos[self.qadr_a]

    # --- the driver (tire traction) -----------------------------------------------------------

    def driver_inputs(self, d, t: float):
        """What the driver sees at MuJoCo's state and time ``t`` [s]: base CM x, y, yaw (of the base x axis),
        forward speed (CM velocity along the heading) and yaw rate (world z)."""
        from swmr.driver import DriverInputs

        R = _rotation_wxyz(d.qpos[3:7])
        yaw = math.atan2(R[1, 0], R[0, 0])
        v = d.qvel[0:3]
        omega_z = float(R[2] @ d.qvel[3:6])
        return DriverInputs(t=float(t), x=float(d.qpos[0]), y=float(d.qpos[1]), yaw=yaw,
                            forward_speed=math.cos(yaw) * v[0] + math.sin(yaw) * v[1], yaw_rate=omega_z)

    def apply_command(self, command, d) -> None:
        """Hold ``command`` over the next step; a first ``locked`` one sets the spin rates to 0
        and prescribes them at rest from then on."""
        self.command = command
        if command.locked and not self.locked:
            self.locked = True
            self._partition(locked=True)
        if self.locked:
            d.qvel[self.dadr_spin] = 0.0

    # --- state mapping ------------------------------------------------------------------------

    def qpos_qvel_from_pinocchio(self, robot, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo ``(qpos, qvel)`` of a Pinocchio state of the same robot (:func:`swmr.build_robot`)."""
        m = self.model
        qpos, qvel = np.zeros(m.nq), np.zeros(m.nv)
        x, y, z, w = q[3:7]
        qpos[0:3] = q[0:3]
        qpos[3:7] = (w, x, y, z)
        R = _rotation_wxyz(qpos[3:7])
        qvel[0:3] = R @ v[0:3]  # world velocity of the base origin (the CM)
        qvel[3:6] = v[3:6]  # body-frame angular velocity, as in Pinocchio
        qpos[self.qadr_s] = q[robot.suspension_idx_q]
        qvel[self.dadr_s] = v[robot.suspension_idx_v]
        qpos[self.qadr_a] = q[robot.arm_idx_q]
        two = _unbounded_arm_joints(robot)  # continuous joints: q = (cos, sin); MuJoCo's hinge: the angle
        if two.any():
            iq = robot.arm_idx_q[two]
            qpos[self.qadr_a[two]] = np.arctan2(q[iq + 1], q[iq])
        qvel[self.dadr_a] = v[robot.arm_idx_v]
        qpos[self.qadr_steer] = q[robot.steer_idx_q]
        qvel[self.dadr_steer] = v[robot.steer_idx_v]
        if self.tire_traction:  # Pinocchio's continuous joint: q = (cos, sin); MuJoCo's hinge: the angle
            iq = np.array([robot.wheels[w].spin.idx_q for w in WHEEL_NAMES])
            qpos[self.qadr_spin] = np.arctan2(q[iq + 1], q[iq])
            qvel[self.dadr_spin] = v[robot.spin_idx_v]
        return qpos, qvel

    def pinocchio_from_qpos_qvel(self, robot, qpos, qvel, qacc):
        """Pinocchio ``(q, v, a)`` of MuJoCo's state and acceleration (inverse of the above)."""
        nq, nv = robot.model.nq, robot.model.nv
        q, v, nudot = np.zeros(nq), np.zeros(nv), np.zeros(nv)
        w, x, y, z = qpos[3:7]
        q[0:3], q[3:7] = qpos[0:3], (x, y, z, w)
        R = _rotation_wxyz(qpos[3:7])
        v[0:3], v[3:6] = R.T @ qvel[0:3], qvel[3:6]
        nudot[0:3], nudot[3:6] = qacc[0:3], R @ qacc[3:6]
        for iq, iv, qa, da in (
            (robot.suspension_idx_q, robot.suspension_idx_v, self.qadr_s, self.dadr_s),
            (robot.arm_idx_q, robot.arm_idx_v, self.qadr_a, self.dadr_a),
            (robot.steer_idx_q, robot.steer_idx_v, self.qadr_steer, self.dadr_steer),
        ):
            q[iq], v[iv], nudot[iv] = qpos[qa], qvel[da], qacc[da]
        two = _unbounded_arm_joints(robot)
        if two.any():
            iq, angle = robot.arm_idx_q[two], qpos[self.qadr_a[two]]
            q[iq], q[iq + 1] = np.cos(angle), np.sin(angle)
        if self.tire_traction:
            iq, iv = np.array([robot.wheels[w].spin.idx_q for w in WHEEL_NAMES]), robot.spin_idx_v
            angle = qpos[self.qadr_spin]
            q[iq], q[iq + 1] = np.cos(angle), np.sin(angle)
            v[iv], nudot[iv] = qvel[self.dadr_spin], qacc[self.dadr_spin]
        return q, v, a_from_nudot(q, v, nudot)

    def arm_base_wrenches(self) -> dict[str, np.ndarray]:
        """Force and moment of the base on each arm's first link, world frame, moment about
        the joint-1 anchor: ``{arm: [f_x, f_y, f_z, n_x, n_y, n_z]}`` in [N], [N m].

        From ``cfrc_int`` (call :meth:`forward` first): MuJoCo gives ``[torque; force]``
        about ``subtree_com`` of the tree's root body, world axes.
        """
        mj, m, d = self.mj, self.model, self.data
        mj.mj_rnePostConstraint(m, d)
        out = {}
        for name, b in self.arm_link1.items():
            torque, force = d.cfrc_int[b, :3], d.cfrc_int[b, 3:]
            c = d.subtree_com[m.body_rootid[b]]
            anchor = d.xanchor[self.arm_joint1[name]]
            out[name] = np.concatenate([force, torque + np.cross(c - anchor, force)])
        return out


def _unbounded_arm_joints(robot) -> np.ndarray:
    """Which arm joints (all arms, in order) are continuous: two entries (cos, sin) in Pinocchio's q."""
    return np.array([robot.model.nqs[j.joint_id] == 2 for a in robot.arms.values() for j in a.joints], dtype=bool)


def _full_mass(mj, m, d, M: np.ndarray) -> None:
    """Dense mass matrix into ``M``; ``mj_fullM`` changed signature in MuJoCo 4 (``m, d, dst``)."""
    if hasattr(d, "qM"):
        mj.mj_fullM(m, M, d.qM)  # MuJoCo 3.x
    else:
        mj.mj_fullM(m, d, M)


def _rotation_wxyz(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


class _Callbacks:
    """Installs the robot's passive and control callbacks, restores the previous ones."""

    def __init__(self, robot: MujocoRobot):
        self.robot = robot

    def __enter__(self):
        mj = self.robot.mj
        self.saved = (mj.get_mjcb_passive(), mj.get_mjcb_control(), mj.get_mjcb_act_dyn())
        mj.set_mjcb_passive(self.robot.passive)
        mj.set_mjcb_control(self.robot.control)
        mj.set_mjcb_act_dyn(self.robot.act_dyn)
        return self

    def __exit__(self, *exc):
        mj = self.robot.mj
        mj.set_mjcb_passive(self.saved[0])
        mj.set_mjcb_control(self.saved[1])
        mj.set_mjcb_act_dyn(self.saved[2])
        return False


# --- the simulation ---------------------------------------------------------------------------


def simulate_mujoco(
    scenario: Scenario | None = None,
    *,
    duration: float | None = None,
    dt: float | None = None,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
) -> Result:
    """Simulate ``scenario`` with MuJoCo (model C) and return a :class:`Result`.

    Starts from model A's static equilibrium (:func:`swmr.simulate.static_equilibrium`),
    or from ``initial_state`` (Pinocchio ``(q, v)``), mapped to MuJoCo's
    ``qpos``/``qvel``. The table has every data-contract column; ``Result.q/v/a``
    are in Pinocchio's layout. ``info`` holds ``max_tracking_error`` [rad or m],
    the largest arm deviation from the prescribed motion at the output samples.

    Args:
        scenario: What to simulate; default :meth:`Scenario.paper`.
        duration: Overrides ``scenario.duration``, [s].
        dt: Overrides ``scenario.dt`` (MuJoCo's time step), [s].
        initial_state: Pinocchio ``(q, v)`` to start from.

    Raises:
        MujocoNotInstalled: Without the ``[mujoco]`` extra.
        SimulationDiverged: If the state becomes non-finite (or MuJoCo flags it as
            bad); its ``partial`` attribute holds the result up to then.
    """
    from swmr.dynamics import RobotDynamics
    from swmr.model import build_robot
    from swmr.simulate import check_step, static_equilibrium

    scenario = _with_overrides(scenario if scenario is not None else Scenario.paper(), duration, dt)
    check_step(scenario.robot, scenario.dt)
    robot = build_robot(scenario.robot)
    mjr = MujocoRobot(scenario, robot=robot)
    mj, m, d = mjr.mj, mjr.model, mjr.data
    if initial_state is None:
        initial_state = static_equilibrium(RobotDynamics(robot, scenario), 0.0)
    q0, v0 = initial_state
    mj.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(robot, np.asarray(q0), np.asarray(v0))
    d.time = 0.0

    h = scenario.dt
    n_steps = int(round(scenario.duration / h))
    every = int(round(scenario.output_dt / h))
    rows, ts, qs, vs, accs = [], [], [], [], []
    worst_tracking = 0.0
    wall0 = time.perf_counter()

    def result(steps: int, status: str) -> Result:
        wall = time.perf_counter() - wall0
        info = {
            "status": status, "steps": steps, "dt": h, "output_dt": scenario.output_dt, "wall_time": wall,
            "real_time_factor": steps * h / wall if wall > 0 else math.inf, "engine": f"mujoco {mj.__version__}",
            "integrator": "mujoco RK4", "max_tracking_error": worst_tracking,
        }
        t, q, v, a, df = np.array(ts), np.array(qs), np.array(vs), np.array(accs), pd.DataFrame(rows)
        if rows:  # the derived channels (travel, tip poses, base accelerations, ...) from C's own q, v, a
            df = df.assign(**channels_of_table(robot, q, v, a, df))
        return Result(t=t, q=q, v=v, a=a, df=df, params=scenario.robot, scenario_name=scenario.name, info=info)

    warnings = _bad_state_warnings(mj, d)
    with _Callbacks(mjr):
        for k in range(n_steps + 1):
            t = k * h
            if mjr.driver is not None:  # once per step, from the step-start state; held over the step
                inputs = mjr.driver_inputs(d, t)
                mjr.apply_command(mjr.driver.command(inputs), d)
            if k % every == 0:
                mj.mj_forward(m, d)
                q, v, a = mjr.pinocchio_from_qpos_qvel(robot, d.qpos, d.qvel, d.qacc)
                rows.append(_row(mjr, t, d))
                worst_tracking = max(worst_tracking, float(np.max(np.abs(mjr.last.get("tracking", [0.0])))))
                ts.append(t), qs.append(q), vs.append(v), accs.append(a)
            if k == n_steps:
                break
            qpos, qvel = d.qpos.copy(), d.qvel.copy()
            with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is caught just below
                mj.mj_step(m, d)
            if mjr.driver is not None:
                mjr.driver.advance(h, inputs)
            bad = _first_bad(mjr, d, warnings)
            if bad is not None:
                q_good, v_good, _ = mjr.pinocchio_from_qpos_qvel(robot, qpos, qvel, np.zeros(m.nv))
                partial = result(k, "diverged")
                raise SimulationDiverged(
                    f"MuJoCo simulation diverged at t = {t + h:.6g} s: {bad}; the last good state is at "
                    f"t = {t:.6g} s (base z = {qpos[2]:.6g} m); {len(partial)} samples kept",
                    time=t + h, channel=bad, last_good_q=q_good, last_good_v=v_good, partial=partial,
                )
    return result(n_steps, "ok")


_BAD_STATE = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


def _bad_state_warnings(mj, d) -> tuple[int, ...]:
    """How often MuJoCo has flagged a non-finite or huge (> 1e10) qpos, qvel or qacc so far."""
    return tuple(int(d.warning[getattr(mj.mjtWarning, name)].number) for name in _BAD_STATE)


def _first_bad(mjr: MujocoRobot, d, warnings_before: tuple[int, ...]) -> str | None:
    """The first non-finite qpos/qvel entry (with its joint), or MuJoCo's own warning; None if all is well."""
    mj, m = mjr.mj, mjr.model
    for name, values, adr in (("qpos", d.qpos, m.jnt_qposadr), ("qvel", d.qvel, m.jnt_dofadr)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            joint = int(np.searchsorted(adr, bad[0], side="right")) - 1
            return f"{name}[{bad[0]}] ({mj.mj_id2name(m, mj.mjtObj.mjOBJ_JOINT, joint)}) = {values[bad[0]]}"
    for name, before, after in zip(_BAD_STATE, warnings_before, _bad_state_warnings(mj, d)):
        if after > before:
            return f"MuJoCo's {name} (a {name[-4:].lower()} entry non-finite or above 1e10)"
    return None


def _with_overrides(scenario: Scenario, duration, dt) -> Scenario:
    """``scenario`` with ``duration``/``dt`` replaced, as :func:`swmr.simulate.simulate` does."""
    changes = {k: v for k, v in (("duration", duration), ("dt", dt)) if v is not None}
    if "dt" in changes:
        ratio = max(1, round(scenario.output_dt / changes["dt"]))
        changes["output_dt"] = ratio * changes["dt"]
    return scenario.replace(**changes) if changes else scenario


def _row(mjr: MujocoRobot, t: float, d) -> dict:
    """One data-contract row from MuJoCo's data after ``mj_forward``."""
    R = d.xmat[mjr.base_body].reshape(3, 3)
    rpy = euler_xyz(R)
    p, vw = d.xpos[mjr.base_body], d.qvel[0:3]
    last = mjr.last
    row = {
        "t": t, "base_x": p[0], "base_y": p[1], "base_z": p[2],
        "base_roll": rpy[0], "base_pitch": rpy[1], "base_yaw": rpy[2],
        "base_vx": vw[0], "base_vy": vw[1], "base_vz": vw[2],
    }
    for i, w in enumerate(WHEEL_NAMES):
        row[f"wheel_z_{w}"] = last["centre"][i, 2]
        row[f"terrain_{w}"] = last["ground"][i]
        row[f"susp_force_{w}"] = last["susp"][i]
        row[f"tire_force_{w}"] = last["tire"][i]
    wrenches = mjr.arm_base_wrenches()
    k = 0
    tau = last.get("tau", np.zeros(0))
    for arm in mjr.params.arms:
        for j in range(arm.n_joints):
            row[f"{arm.name}_q{j + 1}"] = d.qpos[mjr.qadr_a[k + j]]
            row[f"{arm.name}_tau{j + 1}"] = tau[k + j]
        k += arm.n_joints
        for c, val in zip(("f1_x", "f1_y", "f1_z", "n1_x", "n1_y", "n1_z"), wrenches[arm.name]):
            row[f"{arm.name}_{c}"] = val
    row["drive_FT"], row["drive_Ffric"], row["drive_Nn"] = last["drive"]
    if mjr.tire_traction:
        row.update(_tire_columns(mjr, d, R))
    return row


def _tire_columns(mjr: MujocoRobot, d, R: np.ndarray) -> dict:
    """The tire-traction columns of the data contract (per wheel, and the path errors)."""
    last = mjr.last
    out = {}
    steer = np.zeros(4)
    steer[mjr.steered] = d.qpos[mjr.qadr_steer]
    z = last["z"]
    for i, w in enumerate(WHEEL_NAMES):
        out[f"wheel_speed_{w}"] = last["spin_rate"][i]
        out[f"slip_ratio_{w}"] = z[i]
        out[f"slip_angle_{w}"] = math.atan(z[4 + i])
        out[f"tire_long_{w}"] = last["long"][i]
        out[f"tire_lat_{w}"] = last["lat"][i]
        out[f"tire_normal_{w}"] = last["tire"][i]
        for k, c in enumerate("xyz"):
            out[f"tire_F{c}_{w}"] = last["force"][i, k]
        for k, c in enumerate("xyz"):
            out[f"contact_{c}_{w}"] = last["contact"][i, k]
        out[f"steer_{w}"] = steer[i]
    yaw = math.atan2(R[1, 0], R[0, 0])
    lateral, heading = mjr.driver.path_errors(float(d.qpos[0]), float(d.qpos[1]), yaw)
    out["path_lateral_error"], out["path_heading_error"] = lateral, heading
    return out
