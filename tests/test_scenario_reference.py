"""docs/scenario-reference.md (issue 15, Deliver 5): generated from the loader's schema, complete,
its examples read by the real loader."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swmr import scenario_reference as ref
from swmr.errors import ParameterError
from swmr.forces import CourseKeeperParams
from swmr.maneuver import SpeedProfile
from swmr.params import PAPER
from swmr.scenario_file import scenario_from_document, schema_keys
from swmr.standard_maneuvers import fishhook
from swmr.terrain import PaperTerrain
from swmr.urdf_arm import ArmSpec
from swmr.urdf_base import BaseSpec

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
TABLES = ref.tables()

LOCATION = {  # table path -> where its keys are in a parsed document
    "top": (), "speed": ("speed",), "keeper": ("keeper",), "arms": ("arms", 0), "terrain.track": ("terrain", "right"),
    "robot": ("robot",), "robot.arms": ("robot", "arms", 0), "robot.arms[urdf]": ("robot", "arms", 0),
    "robot.urdf_wheels": ("robot", "urdf_wheels"), "robot.base[urdf]": ("robot", "base"),
    **{f"robot.{s}": ("robot", s) for s in ("base", "wheel", "suspension", "tire", "drive")},
}
WHOLE_ROBOT_KEYS = {"urdf", "base_link", "base_locked", "urdf_wheels"}
"""[robot] keys the loader takes out before the robot's parameter classes see the table."""


def location(table: ref.TableDoc) -> tuple:
    if table.path.startswith(("terrain[", "maneuver[")):
        return (table.path.split("[")[0],)
    return LOCATION[table.path]


def load_example(table: ref.TableDoc, folder: Path):
    """The example of ``table`` through the real loader, as if read from ``folder/example.toml``, with
    the files the examples name beside it (a heightmap grid, the test vehicle's URDF)."""
    x, y = np.linspace(-10.0, 60.0, 8), np.linspace(-5.0, 5.0, 3)
    rows = [f"{a},{b},{0.01 * a}" for a in x for b in y]
    (folder / "ground.csv").write_text("x,y,z\n" + "\n".join(rows) + "\n")
    shutil.copy(ROOT / "tests" / "urdf" / "vehicle.urdf", folder / "vehicle.urdf")
    text = table.example
    return scenario_from_document(tomllib.loads(text), folder / "example.toml", text)


def test_the_committed_reference_is_the_generators_output():
    """Regenerate with ``python -m swmr.scenario_reference > docs/scenario-reference.md``."""
    assert (ROOT / "docs" / "scenario-reference.md").read_text() == ref.render()


def test_every_key_the_loader_accepts_is_documented():
    assert ref.undocumented() == []


def test_an_undocumented_key_fails_the_check():
    """A key added to a copy of the loader's schema (the loader itself unchanged) is reported, in each
    kind of table; so is a robot parameter that is not described."""
    for where in ("top", "track", ("terrain", "flat"), ("maneuver", "brake")):
        schema = copy.deepcopy(schema_keys())
        table = schema[where] if isinstance(where, str) else schema[where[0]][where[1]]
        table.add("fake_key")
        path = {"top": "top", "track": "terrain.track"}[where] if isinstance(where, str) else f"{where[0]}[{where[1]}]"
        assert ref.undocumented(schema) == [f"{path}.fake_key"]
    schema = copy.deepcopy(schema_keys())
    schema["terrain"]["moon"] = {"kind", "gravity"}  # a new terrain kind
    assert ref.undocumented(schema) == ["terrain[moon].gravity", "terrain[moon].kind"]
    assert schema_keys() == copy.deepcopy(schema_keys())  # the loader's own schema untouched


FIXED_KEY_TABLES = [t for t in TABLES if t.path != "base_points"]
"""The tables with a fixed set of keys ([base_points] takes any name)."""


@pytest.mark.parametrize("table", FIXED_KEY_TABLES, ids=[t.path for t in FIXED_KEY_TABLES])
def test_each_table_lists_exactly_the_keys_the_loader_accepts(table, tmp_path):
    """Asked with an unknown key in the table, the real loader names the keys it knows: the reference
    lists those and no others (the tables schema_keys() does not cover, [speed], [[arms]],
    [robot.urdf_wheels], included)."""
    documented = {k.key for k in table.keys}
    data = tomllib.loads(table.example)
    node = data
    for part in location(table):
        node = node[part]
    node["not_a_key_zz"] = 1.0
    with pytest.raises(ParameterError) as err:
        shutil.copy(ROOT / "tests" / "urdf" / "vehicle.urdf", tmp_path / "vehicle.urdf")
        scenario_from_document(data, tmp_path / "example.toml")
    listed = re.search(r"[\[(]([^\[\]()]*)[\])]$", str(err.value))
    assert listed, str(err.value)
    known = set(re.findall(r"\w+", listed.group(1)))
    if table.path == "robot":
        known |= WHOLE_ROBOT_KEYS
    if table.path in ("robot.arms[urdf]", "robot.base[urdf]"):  # the loader lists derived fields too
        known -= {f.name for f in dataclasses.fields(ArmSpec if "arms" in table.path else BaseSpec) if not f.init}
    assert documented == known


@pytest.mark.parametrize("table", TABLES, ids=[t.path for t in TABLES])
def test_each_example_loads_with_the_real_loader(table, tmp_path):
    scenario = load_example(table, tmp_path)
    assert scenario.duration > 0


def test_the_defaults_are_the_loaders():
    """An empty file through the loader has the defaults the reference prints (the few the loader
    sets itself, not read from a dataclass: duration 8 s, the paper's robot and terrain)."""
    scenario = scenario_from_document({}, Path("run.toml"))
    top = {k.key: k.default for k in TABLES[0].keys}
    assert scenario.name == "run"
    assert scenario.duration == top["duration_s"] == 8.0
    assert (scenario.dt, scenario.output_dt, scenario.prescribed_arms) == (
        top["dt_s"], top["output_dt_s"], top["prescribed_arms"])
    assert scenario.robot == PAPER and top["robot"] == "paper"
    assert scenario.terrain == PaperTerrain()
    assert scenario.maneuver.speed == SpeedProfile() and scenario.maneuver.keeper == CourseKeeperParams()
    suspension = next(t for t in TABLES if t.path == "robot.suspension")
    assert {k.key: k.default for k in suspension.keys}["stiffness"] == PAPER.suspension.stiffness == 45e4


def test_the_fishhook_angles_are_in_the_files_degrees():
    documented = {k.key: k.default for k in next(t for t in TABLES if t.path == "maneuver[fishhook]").keys}
    rate = inspect.signature(fishhook).parameters["rate"].default  # [rad/s]
    assert documented["rate_deg_s"] == pytest.approx(np.degrees(rate), rel=1e-15)  # the same conversion
    assert documented["amplitude_deg"] is None  # derived from the robot


def test_the_reference_is_linked():
    assert "docs/scenario-reference.md" in (ROOT / "README.md").read_text()
    head = (ROOT / "scenarios" / "paper.toml").read_text().split("\n\n", 1)[0]
    assert "docs/scenario-reference.md" in head


@pytest.mark.slow
def test_the_module_prints_the_reference():
    out = subprocess.run([sys.executable, "-m", "swmr.scenario_reference"], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout
    assert out == ref.render()
