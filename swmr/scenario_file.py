"""Scenarios from TOML files (see ``scenarios/paper.toml``).

Angles are in degrees and times in seconds at this edge, with the unit in the
key name (``positions_deg``, ``times_s``). Unknown keys and values of the
wrong type raise :class:`swmr.errors.ParameterError` naming the key and its
line in the file.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from swmr.errors import ParameterError
from swmr.forces import CourseKeeperParams
from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
from swmr.params import PAPER, RobotParams
from swmr.params_io import params_from_dict
from swmr.terrain import Bump, Flat, Heightmap, PaperTerrain, TrackProfile

_TOP = {"name", "duration_s", "dt_s", "output_dt_s", "prescribed_arms", "robot", "terrain", "speed", "keeper", "arms"}
_TERRAIN = {
    "flat": {"kind", "level"},
    "paper": {"kind", "right", "left", "blend"},
    "bump": {"kind", "start", "length", "bump_height", "y_min", "y_max"},
    "heightmap": {"kind", "file"},
}


class _Doc:
    """The file's text, to name the line of a key in error messages."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = text.splitlines()

    def line(self, key: str) -> int | None:
        leaf = key.split(".")[-1].split("[")[0]
        pattern = re.compile(rf"^\s*(\[\[?\s*)?[\w.\"]*\b{re.escape(leaf)}\b\s*(=|\]|\.)")
        for n, text in enumerate(self.lines, start=1):
            if pattern.match(text):
                return n
        return None

    def error(self, key: str, value: Any, requirement: str) -> ParameterError:
        line = self.line(key)
        where = f"{self.path.name}:{line}: {key}" if line else f"{self.path.name}: {key}"
        return ParameterError(where, value, requirement)


def _check_keys(doc: _Doc, table: Any, allowed: set[str], where: str) -> dict:
    if not isinstance(table, dict):
        raise doc.error(where, table, "must be a table")
    for key in table:
        if key not in allowed:
            raise doc.error(f"{where}.{key}" if where else key, table[key], f"is not a known key; known: {sorted(allowed)}")
    return table


def _number(doc: _Doc, table: dict, key: str, where: str, default: float | None = None) -> float:
    if key not in table:
        if default is None:
            raise doc.error(f"{where}.{key}" if where else key, None, "is required")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise doc.error(f"{where}.{key}" if where else key, value, "must be a finite number")
    return float(value)


def _terrain(doc: _Doc, data: dict, base_dir: Path):
    kind = data.get("kind", "paper")
    if kind not in _TERRAIN:
        raise doc.error("terrain.kind", kind, f"must be one of {sorted(_TERRAIN)}")
    _check_keys(doc, data, _TERRAIN[kind], "terrain")
    if kind == "flat":
        return Flat(_number(doc, data, "level", "terrain", 0.0))
    if kind == "bump":
        fields = {k: _number(doc, data, k, "terrain") for k in data if k != "kind"}
        return Bump(**fields)
    if kind == "heightmap":
        file = data.get("file")
        if not isinstance(file, str):
            raise doc.error("terrain.file", file, "must be a path to a .csv, .npy or .npz file")
        path = Path(file) if Path(file).is_absolute() else base_dir / file
        return Heightmap.load(path)
    sides = {}
    for side, default in (("right", TrackProfile(0.24)), ("left", TrackProfile(0.16))):
        table = _check_keys(doc, data.get(side, {}), {"rise", "flat_end", "quintic_length", "wavelength"}, f"terrain.{side}")
        sides[side] = TrackProfile(**{
            k: _number(doc, table, k, f"terrain.{side}", getattr(default, k))
            for k in ("rise", "flat_end", "quintic_length", "wavelength")
        })
    return PaperTerrain(sides["right"], sides["left"], _number(doc, data, "blend", "terrain", 2.0))


def _arms(doc: _Doc, data: Any, robot: RobotParams) -> dict[str, QuinticTrajectory]:
    if not isinstance(data, list):
        raise doc.error("arms", data, "must be an array of tables [[arms]]")
    out = {}
    for i, table in enumerate(data):
        where = f"arms[{i}]"
        _check_keys(doc, table, {"name", "times_s", "positions_deg", "positions"}, where)
        name = table.get("name")
        if name not in robot.arm_names:
            raise doc.error(f"{where}.name", name, f"must name an arm of the robot {list(robot.arm_names)}")
        times = table.get("times_s")
        if not isinstance(times, list) or not all(isinstance(t, (int, float)) and not isinstance(t, bool) for t in times):
            raise doc.error(f"{where}.times_s", times, "must be an array of numbers [s]")
        if ("positions_deg" in table) == ("positions" in table):
            raise doc.error(f"{where}.positions_deg", None, "give exactly one of positions_deg (revolute) or positions (SI)")
        key = "positions_deg" if "positions_deg" in table else "positions"
        rows = table[key]
        if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
            raise doc.error(f"{where}.{key}", rows, "must be an array of arrays (one per time)")
        scale = math.pi / 180.0 if key == "positions_deg" else 1.0
        try:
            out[name] = QuinticTrajectory(tuple(times), tuple(tuple(scale * float(x) for x in r) for r in rows))
        except (TypeError, ValueError) as err:
            raise doc.error(f"{where}.{key}", rows, f"is invalid ({err})") from None
    return out


def load_scenario(path: str | Path) -> Scenario:
    """Read a :class:`Scenario` from a TOML file.

    Raises:
        ParameterError: Naming the key (and its line) of an unknown key or a bad value.
    """
    path = Path(path)
    text = path.read_text()
    doc = _Doc(path, text)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(path.name, "TOML", f"is not valid TOML: {err}") from None
    _check_keys(doc, data, _TOP, "")
    robot_data = data.get("robot", "paper")
    if robot_data == "paper":
        robot = PAPER
    elif isinstance(robot_data, dict):
        try:
            robot = params_from_dict(robot_data, base=PAPER)
        except ParameterError as err:
            raise doc.error(f"robot.{err.field}", err.value, err.requirement) from None
    else:
        raise doc.error("robot", robot_data, "must be \"paper\" or a table of overrides")
    terrain = _terrain(doc, data.get("terrain", {"kind": "paper"}), path.parent)
    speed_table = _check_keys(doc, data.get("speed", {}), {"times_s", "speeds_m_s", "start_x"}, "speed")
    try:
        speed = SpeedProfile(
            times=tuple(speed_table.get("times_s", [0.0])),
            speeds=tuple(speed_table.get("speeds_m_s", [8.0])),
            start_x=_number(doc, speed_table, "start_x", "speed", 0.0),
        )
    except (ParameterError, TypeError) as err:
        raise doc.error("speed", speed_table, f"is invalid ({err})") from None
    keeper_table = _check_keys(doc, data.get("keeper", {}), {f.name for f in CourseKeeperParams.__dataclass_fields__.values()}, "keeper")
    try:
        keeper = CourseKeeperParams(**keeper_table)
    except ParameterError as err:
        raise doc.error(f"keeper.{err.field}", err.value, err.requirement) from None
    arms = _arms(doc, data.get("arms", []), robot)
    prescribed = data.get("prescribed_arms", True)
    if not isinstance(prescribed, bool):
        raise doc.error("prescribed_arms", prescribed, "must be true or false")
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise doc.error("name", name, "must be a string")
    try:
        return Scenario(
            name=name,
            robot=robot,
            terrain=terrain,
            maneuver=Maneuver(arms=arms, speed=speed, keeper=keeper),
            duration=_number(doc, data, "duration_s", "", 8.0),
            dt=_number(doc, data, "dt_s", "", Scenario.dt),
            output_dt=_number(doc, data, "output_dt_s", "", Scenario.output_dt),
            prescribed_arms=prescribed,
        )
    except ParameterError as err:
        raise doc.error(err.field, err.value, err.requirement) from None
