"""Small test robots beyond the paper's: other arm counts, DOF and joint types."""

from __future__ import annotations

import dataclasses

from swmr import PAPER, ArmParams, JointType


def prismatic_arm_params():
    """PAPER with armR a revolute-prismatic-revolute arm (a telescoping boom)."""
    rpr = ArmParams(
        name="armR",
        mount=(-1.5, -0.9, 0.5),
        link_masses=(900.0, 600.0, 250.0),
        link_lengths=(0.8, 3.0, 1.2),
        joint_types=(JointType.REVOLUTE, JointType.PRISMATIC, JointType.REVOLUTE),
        joint_axes=((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        link_directions=((0, 0, 1), (1, 0, 0), (0.6, 0.0, 0.8)),
        home=(0.1, 0.3, -0.2),
    )
    return dataclasses.replace(PAPER, name="swmr_prismatic", arms=(rpr, PAPER.arms[1]))


def three_arms_params():
    """Three arms of 1, 3 and 6 DOF, one mounted tilted and turned."""
    one = ArmParams(
        name="mast", mount=(1.0, 0.0, 0.5), link_masses=(300.0,), link_lengths=(2.0,),
        joint_axes=((0, 0, 1),), link_directions=((0.0, 0.6, 0.8),),
    )
    three = dataclasses.replace(PAPER.arms[0], name="puma", mount=(-1.5, -0.9, 0.5), home=(0.3, 0.4, -0.6))
    six = ArmParams(
        name="six",
        mount=(-1.0, 1.0, 0.5),
        mount_rpy=(0.2, -0.3, 0.7),
        link_masses=(120.0, 90.0, 60.0, 30.0, 20.0, 10.0),
        link_lengths=(0.4, 1.2, 1.0, 0.3, 0.2, 0.15),
        joint_axes=((0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)),
        link_directions=((0, 0, 1), (1, 0, 0), (1, 0, 0), (1, 0, 0), (0, 0, 1), (1, 0, 0)),
        home=(0.0, -0.5, 0.9, 0.1, 0.2, 0.3),
    )
    return dataclasses.replace(PAPER, name="swmr_three_arms", arms=(one, three, six))


# --- real arms from example-robot-data on the swmr base -----------------------------------------

UR5_JOINTS = tuple(
    f"ur5_{n}_joint" for n in ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
)
PANDA_JOINTS = tuple(f"panda_joint{j}" for j in range(1, 8))


def example_robot_data_urdf(relative: str) -> str:
    """Absolute path of a URDF shipped by the example-robot-data package (robots/<relative>)."""
    import importlib.metadata

    for f in importlib.metadata.files("example-robot-data") or ():
        if str(f).endswith("example-robot-data/robots/" + relative):
            return str(f.locate())
    raise FileNotFoundError(f"example-robot-data ships no robots/{relative}")


def ur5_panda_model():
    """The swmr base (PAPER without arms) carrying a UR5 (mount tilted and turned) and a
    Panda (fingers locked); returns ``(model, (ur5_geometry, panda_geometry))``, the
    geometries read from the model's kinematic tree."""
    import numpy as np
    import pinocchio as pin

    from swmr import build_robot
    from swmr.arm_geometry import append_arm, arm_geometry_from_model

    base = build_robot(dataclasses.replace(PAPER, name="swmr_ur5_panda", arms=()))
    model = append_arm(
        base.model,
        example_robot_data_urdf("ur_description/urdf/ur5_robot.urdf"),
        placement=pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.9), np.array([1.5, -0.8, 0.5])),
        prefix="ur5_",
    )
    model = append_arm(
        model,
        example_robot_data_urdf("panda_description/urdf/panda.urdf"),
        placement=pin.SE3(np.eye(3), np.array([-1.5, 0.8, 0.5])),
        lock_joints=("panda_finger_joint1", "panda_finger_joint2"),
    )
    ur5 = arm_geometry_from_model(model, UR5_JOINTS, tip_frame="ur5_tool0", name="ur5")
    panda = arm_geometry_from_model(model, PANDA_JOINTS, tip_frame="panda_hand_tcp", name="panda")
    return model, (ur5, panda)
