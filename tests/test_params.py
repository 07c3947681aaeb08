"""Parameters: the paper's values, and every invalid value is refused by name."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

import swmr
from swmr import PAPER, ArmParams, ParameterError, with_value


def test_paper_total_mass():
    """18,000 + 4 x 100 + 2 x (2,000 + 1,830 + 688) kg, the paper's figures."""
    # sum of a handful of exactly representable numbers: exact, 1e-9 is the bound
    assert math.isclose(PAPER.total_mass, 27_436.0, rel_tol=1e-9)
    assert math.isclose(PAPER.sprung_mass, 27_036.0, rel_tol=1e-9)


def test_paper_values():
    """The values the paper gives (section 3.2) are the ones PAPER holds."""
    assert PAPER.base.mass == 18_000.0
    assert PAPER.wheel.mass == 100.0
    assert PAPER.suspension.stiffness == 45e4 and PAPER.suspension.damping == 15e3
    assert PAPER.tire.stiffness == 45e5
    assert PAPER.arm_names == ("armR", "armL")
    for arm in PAPER.arms:
        assert arm.link_masses == (2_000.0, 1_830.0, 688.0)
        assert arm.link_lengths == (1.0, 5.2, 1.8)
    # arms mirrored about the x axis, so the sprung CM is on the x axis
    assert PAPER.arms[0].mount[1] == -PAPER.arms[1].mount[1]


BAD = [
    ("base.mass", -18_000.0, "base.mass"),
    ("base.mass", 0.0, "base.mass"),
    ("base.size[1]", 0.0, "base.size[1]"),
    ("wheel.mass", -1.0, "wheel.mass"),
    ("wheel.radius", 0.0, "wheel.radius"),
    ("wheel.positions[2]", (1.0, 2.0), "wheel.positions[2]"),
    ("wheel.positions", ((1.0, 2.0, 3.0),) * 3, "wheel.positions"),
    ("suspension.stiffness", 0.0, "suspension.stiffness"),
    ("suspension.stiffness", -45e4, "suspension.stiffness"),
    ("suspension.damping", -1.0, "suspension.damping"),
    ("tire.stiffness", -45e5, "tire.stiffness"),
    ("tire.damping", -1.0, "tire.damping"),
    ("arms[1].link_masses[2]", -688.0, "arms[1].link_masses[2]"),
    ("arms[0].link_masses[0]", 0.0, "arms[0].link_masses[0]"),
    ("arms[1].link_lengths[1]", -5.2, "arms[1].link_lengths[1]"),
    ("arms[0].link_lengths", (1.0, 5.2), "arms[0].link_lengths"),
    ("arms[0].home", (0.0, 0.0), "arms[0].home"),
    ("arms[1].link_radii[0]", 0.0, "arms[1].link_radii[0]"),
    ("arms[0].joint_axes[1]", (0.0, 0.0, 0.0), "arms[0].joint_axes[1]"),
    ("arms[0].joint_types[2]", "spherical", "arms[0].joint_types[2]"),
    ("arms[1].name", "armR", "arms[1].name"),
    ("arms[0].link_inertias", ((((1, 0, 0), (0, 1, 0), (0, 0, 5)),) * 3), "arms[0].link_inertias[0]"),
    ("gravity", -9.81, "gravity"),
]


@pytest.mark.parametrize("path, value, named", BAD, ids=[f"{p}={v!r}" for p, v, _ in BAD])
def test_invalid_value_names_field(path, value, named):
    """Each invalid value raises ValueError whose message names the field."""
    with pytest.raises(ValueError) as info:
        with_value(PAPER, path, value)
    assert isinstance(info.value, ParameterError)
    assert str(info.value).startswith(named + " "), str(info.value)


FLOAT_FIELDS = [
    "base.mass",
    "base.size[0]",
    "wheel.mass",
    "wheel.radius",
    "wheel.positions[3][0]",
    "suspension.stiffness",
    "suspension.damping",
    "suspension.preload",
    "tire.stiffness",
    "tire.damping",
    "arms[0].mount[2]",
    "arms[1].link_masses[2]",
    "arms[1].link_lengths[0]",
    "arms[0].home[1]",
    "gravity",
]


@given(field=st.sampled_from(FLOAT_FIELDS), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_nan_and_inf_are_refused_by_name(field, bad):
    """NaN or inf in any numeric field is refused, naming that field."""
    with pytest.raises(ParameterError) as info:
        with_value(PAPER, field, bad)
    assert str(info.value).startswith(field + " ")
    assert "finite" in str(info.value)


def test_direct_construction_names_field():
    """Built directly, an arm names its own field."""
    with pytest.raises(ParameterError, match=r"^link_masses\[2\] = -688.0 must be > 0 \[kg\]"):
        ArmParams(name="a", mount=(0, 0, 0), link_masses=(1, 1, -688.0), link_lengths=(1, 1, 1))


def test_duplicate_arm_names():
    """Two arms with one name are refused."""
    with pytest.raises(ParameterError, match=r"arms\[1\].name"):
        dataclasses.replace(PAPER, arms=(PAPER.arms[0], PAPER.arms[0]))


def test_unknown_path():
    with pytest.raises(ParameterError, match="is not a parameter"):
        with_value(PAPER, "base.colour", 1.0)


def test_with_value_changes_only_that_field():
    p = with_value(PAPER, "arms[1].link_masses[2]", 700.0)
    assert p.arms[1].link_masses == (2_000.0, 1_830.0, 700.0)
    assert p.arms[0] == PAPER.arms[0] and p.base == PAPER.base
    assert isinstance(p, swmr.RobotParams)
