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


# --- strict numbers: every numeric field, found by walking the dataclasses ------------------------

import numpy as np  # noqa: E402

from swmr.params import JointType, RobotParams  # noqa: E402

STRINGY = [True, "1.0", b"1"]


def _full_arm(arm: ArmParams) -> ArmParams:
    """``arm`` with every optional field given explicitly (so the walk reaches all of them)."""
    n = arm.n_joints
    return dataclasses.replace(
        arm,
        joint_types=arm.joint_types,
        joint_axes=arm.joint_axes,
        link_directions=arm.link_directions,
        link_inertias=tuple(tuple(map(tuple, arm.link_inertia(j))) for j in range(n)),
        link_coms=tuple(tuple(arm.link_com(j)) for j in range(n)),
        joint_limits=arm.position_limits,
        joint_labels=arm.labels,
    )


FULL = dataclasses.replace(
    PAPER,
    base=dataclasses.replace(PAPER.base, inertia=tuple(map(tuple, PAPER.base.inertia_matrix))),
    suspension=dataclasses.replace(PAPER.suspension, preload=60_000.0, stroke=0.5, bump_stiffness=45e5),
    arms=(_full_arm(PAPER.arms[0]),),
    drive=dataclasses.replace(PAPER.drive, torque_limit=20_000.0),
)
"""PAPER with one arm and no optional field left None."""


def numeric_paths(obj, prefix: str = "") -> list[str]:
    """Paths (``arms[0].link_inertias[1][2][0]``) of every number in a tree of dataclasses and tuples.

    A None is an error: it would hide a field from the walk (give it a value in FULL)."""
    if dataclasses.is_dataclass(obj):
        out = []
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            assert value is not None, f"{prefix}{f.name} is None: give it a value in FULL"
            out += numeric_paths(value, f"{prefix}.{f.name}" if prefix else f.name)
        return out
    if isinstance(obj, tuple):
        return [p for i, x in enumerate(obj) for p in numeric_paths(x, f"{prefix}[{i}]")]
    if isinstance(obj, (str, JointType)):
        return []
    assert isinstance(obj, float), (prefix, obj)
    return [prefix]


ROBOT_PATHS = numeric_paths(FULL)


def test_the_walk_finds_every_numeric_field():
    """A field added to a params class is covered automatically; today's count as a floor."""
    assert len(ROBOT_PATHS) >= 13 + 15 + 5 + 2 + 78 + 1
    assert "arms[0].link_inertias[2][1][1]" in ROBOT_PATHS and "suspension.bump_stiffness" in ROBOT_PATHS


@pytest.mark.parametrize("bad", STRINGY, ids=["bool", "str", "bytes"])
@pytest.mark.parametrize("path", ROBOT_PATHS)
def test_bool_str_and_bytes_numbers_are_refused_by_name(path, bad):
    """True, "1.0" and b"1" are not numbers, at any depth of the robot (float() would take them)."""
    with pytest.raises(ParameterError) as info:
        with_value(FULL, path, bad)
    assert str(info.value).startswith(path + " "), str(info.value)
    assert "must be a number" in str(info.value) or "must be a sequence" in str(info.value)


def test_numpy_scalars_are_numbers_but_numpy_bools_are_not():
    assert with_value(PAPER, "base.mass", np.float32(17_000.0)).base.mass == 17_000.0
    assert with_value(PAPER, "wheel.mass", np.int64(90)).wheel.mass == 90.0
    assert type(with_value(PAPER, "wheel.mass", np.int64(90)).wheel.mass) is float
    with pytest.raises(ParameterError, match=r"^base.mass = True must be a number \[kg\], not a bool"):
        with_value(PAPER, "base.mass", np.bool_(True))
    with pytest.raises(ParameterError, match=r"^gravity = .* must be a number"):
        with_value(PAPER, "gravity", 9.81 + 0j)


def test_names_and_kinds_are_not_numbers():
    with pytest.raises(ParameterError, match=r"^name = 3 must be a non-empty string"):
        with_value(PAPER, "name", 3)
    with pytest.raises(ParameterError, match=r"^base.size = '123' must be a sequence of 3 numbers"):
        with_value(PAPER, "base.size", "123")
    assert isinstance(with_value(PAPER, "gravity", 10), RobotParams)  # an int is a number


# --- ... and in the scenario: terrain, manoeuvre, course keeper, Scenario's own fields --------------

import re  # noqa: E402

from swmr.maneuver import Scenario  # noqa: E402
from swmr.standard_maneuvers import double_lane_change, fishhook  # noqa: E402
from swmr.terrain import Bump, Flat, Heightmap  # noqa: E402


def scenario_paths(obj, prefix: str = "", owner: str = "") -> list[tuple[str, str]]:
    """``(path, the field's own name in its class)`` of every number in a scenario tree
    (dataclasses, dicts of trajectories, tuples), the robot left out (walked above)."""
    if dataclasses.is_dataclass(obj):
        out = []
        for f in dataclasses.fields(obj):
            if f.name == "robot":
                continue
            path = f"{prefix}.{f.name}" if prefix else f.name
            out += scenario_paths(getattr(obj, f.name), path, f.name)
        return out
    if isinstance(obj, dict):
        return [p for k, x in obj.items() for p in scenario_paths(x, f"{prefix}.{k}", "")]
    if isinstance(obj, tuple):
        return [p for i, x in enumerate(obj) for p in scenario_paths(x, f"{prefix}[{i}]", f"{owner}[{i}]")]
    if isinstance(obj, (str, bool)) or obj is None:
        return []
    assert isinstance(obj, float), (prefix, obj)
    return [(prefix, owner)]


def _replaced(obj, parts: list, value):
    """``obj`` with the item at ``parts`` (field names, dict keys, tuple indices) set to ``value``."""
    if not parts:
        return value
    head, rest = parts[0], parts[1:]
    if isinstance(obj, dict):
        return {**obj, head: _replaced(obj[head], rest, value)}
    if isinstance(obj, tuple):
        items = list(obj)
        items[head] = _replaced(items[head], rest, value)
        return tuple(items)
    return dataclasses.replace(obj, **{head: _replaced(getattr(obj, head), rest, value)})


def _parts(path: str) -> list:
    return [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", path)]


SCENARIOS = {
    "paper": Scenario.paper(),
    "bump": Scenario(terrain=Bump(start=5.0, length=1.0, bump_height=0.3, y_min=-3.0, y_max=3.0)),
    "flat": Scenario(terrain=Flat(0.5)),
    "fishhook": fishhook(),
    "lane change": double_lane_change(),
}
SCENARIO_PATHS = [(k, p, own) for k, sc in SCENARIOS.items() for p, own in scenario_paths(sc)]


def test_the_scenario_walk_reaches_terrain_manoeuvre_and_keeper():
    paths = {p for _, p, _ in SCENARIO_PATHS}
    for p in ("duration", "dt", "output_dt", "terrain.right.wavelength", "terrain.blend", "terrain.y_max",
              "terrain.level", "maneuver.speed.start_x", "maneuver.keeper.heading_damping",
              "maneuver.arms.armL.positions[1][2]", "maneuver.speed.times[0]"):
        assert p in paths, p


@pytest.mark.parametrize("bad", STRINGY, ids=["bool", "str", "bytes"])
@pytest.mark.parametrize("which, path, own", SCENARIO_PATHS, ids=[f"{k}:{p}" for k, p, _ in SCENARIO_PATHS])
def test_bool_str_and_bytes_are_refused_in_every_scenario_field(which, path, own, bad):
    """Every number of terrain, manoeuvre, keeper and Scenario, set to True, "1.0" or b"1" through
    the dataclass constructors, is refused naming that field."""
    with pytest.raises(ParameterError) as info:
        _replaced(SCENARIOS[which], _parts(path), bad)
    assert re.match(rf"^(\w+\.)*{re.escape(own)} = ", str(info.value)), (own, str(info.value))


@pytest.mark.parametrize("field, value", [("prescribed_arms", 1), ("prescribed_arms", "true")])
def test_booleans_must_be_booleans(field, value):
    with pytest.raises(ParameterError, match=rf"^{field} = .* must be True or False"):
        Scenario(**{field: value})
    from swmr.forces import CourseKeeperParams

    with pytest.raises(ParameterError, match=r"^enabled = .* must be True or False"):
        CourseKeeperParams(enabled=value)


@pytest.mark.parametrize(
    "axis, named",
    [
        (np.array([True, False, True]), r"heightmap.x = 'array of dtype bool'"),
        (np.array(["0", "1", "2"]), r"heightmap.x = 'array of dtype <U1'"),
        (np.array([0.0, 1.0, 2.0], dtype=object), r"heightmap.x = 'array of dtype object'"),
        ([0.0, True, 2.0], r"heightmap.x\[1\] = True must be a number"),
        ([0.0, "1", 2.0], r"heightmap.x\[1\] = '1' must be a number"),
        (np.array([0, 1, 2]) + 0j, r"heightmap.x = 'array of dtype complex128'"),
    ],
)
def test_heightmap_arrays_must_hold_numbers(axis, named):
    with pytest.raises(ParameterError, match=named):
        Heightmap(axis, [0.0, 1.0], np.zeros((3, 2)))
    assert Heightmap(np.arange(3, dtype=np.int16), [0.0, 1.0], np.zeros((3, 2), np.float32)).z.dtype == float


def test_a_new_link_length_gives_its_own_default_radius_and_inertia():
    """The default link radius (no link_radii given; the paper's arms give theirs) is 5 % of the
    link's length, derived from the current lengths: a with_value or replace() of a length changes
    the radius and the cylinder inertia with it (it used to keep the old radius). By hand:
    I_perp = m (3 r^2 + L^2) / 12 and I_axis = m r^2 / 2 about the CM."""
    plain = ArmParams(name="arm", mount=(1.0, 0.0, 0.5), link_masses=(500.0, 300.0), link_lengths=(0.8, 2.0))
    robot = dataclasses.replace(PAPER, arms=(plain,))
    arm = with_value(robot, "arms[0].link_lengths[1]", 6.0).arms[0]
    assert arm.link_radii is None and arm.radii == (0.05 * 0.8, 0.05 * 6.0)
    m, r, L = 300.0, 0.3, 6.0
    inertia = arm.link_inertia(1)  # link 2 lies along its x: the perpendicular axes are y and z
    assert inertia[1, 1] == pytest.approx(m * (3 * r**2 + L**2) / 12, rel=1e-14)  # rounding only
    assert inertia[0, 0] == pytest.approx(m * r**2 / 2, rel=1e-14)
    assert dataclasses.replace(plain, link_lengths=(0.8, 6.0)).radii == arm.radii
    assert dataclasses.replace(PAPER.arms[0], link_lengths=(1.0, 6.0, 2.0)).radii == PAPER.arms[0].radii  # given: kept
    with pytest.raises(ParameterError, match=r"arms\[0\]\.link_radii\[1\].*not set: give the whole list"):
        with_value(robot, "arms[0].link_radii[1]", 0.2)
