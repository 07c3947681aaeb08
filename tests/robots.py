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
