"""Scenarios from TOML files (see ``scenarios/paper.toml``).

Angles are in degrees and times in seconds at this edge, with the unit in the
key name (``positions_deg``, ``times_s``). Unknown keys, values of the wrong
TOML type (a string or a boolean where a number belongs, a number where a
boolean belongs) and values the parameters refuse raise
:class:`swmr.errors.ParameterError` naming the file, the line and the key path
of the file, e.g. ``s.toml:27: terrain.left.wavelength = -16.0 must be > 0 [m]``.

``[maneuver] kind`` picks the manoeuvre: ``"straight"`` (the default: the paper's, from the
``[speed]``, ``[keeper]`` and ``[arms]`` tables) or one of :mod:`swmr.standard_maneuvers`
(``constant_radius``, ``double_lane_change``, ``fishhook``, ``brake``) with its keys (see
``scenarios/<kind>.toml``). ``[robot]`` takes ``traction``, ``steering``, ``[robot.drive]`` and
``[robot.tire]`` like every other field of :class:`swmr.params.RobotParams`; ``[terrain]`` takes
``mu``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
from pathlib import Path
from typing import Any, Callable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from swmr import limits, standard_maneuvers
from swmr.errors import InputFileError, ParameterError
from swmr.forces import CourseKeeperParams
from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
from swmr.params import PAPER, RobotParams, is_prismatic
from swmr.params_io import params_from_dict
from swmr.terrain import Bump, Flat, Heightmap, PaperTerrain, TrackProfile

_TOP = {
    "name", "duration_s", "dt_s", "output_dt_s", "prescribed_arms", "robot", "terrain", "speed", "keeper", "arms",
    "maneuver", "base_points",
}

_TERRAIN = {
    "flat": {"kind", "level", "mu"},
    "paper": {"kind", "right", "left", "blend", "mu"},
    "bump": {"kind", "start", "length", "bump_height", "y_min", "y_max", "mu"},
    "heightmap": {"kind", "file"},
    "iso8608": {
        "kind", "road_class", "gd_n0", "waviness", "length", "seed", "dx", "track", "correlation", "n_min", "n_max",
        "start", "lead_in", "width", "surface", "dy", "mu",
    },
}
"""Terrain kind -> its keys; ``mu`` is the tire-road friction coefficient (a heightmap's comes
from its file, npz key ``mu``)."""
_MANEUVER = {
    "straight": {},
    "constant_radius": {
        "radius_m": "radius", "v0_m_s": "v0", "v1_m_s": "v1", "lead_in_m": "lead_in", "ramp_time_s": "ramp_time",
        "left": "left",
    },
    "double_lane_change": {
        "speed_m_s": "speed", "lead_in_m": "lead_in", "run_out_m": "run_out", "left": "left",
        "release_throttle": "release_throttle", "width_m": "width",
    },
    "fishhook": {
        "speed_m_s": "speed", "amplitude_deg": "amplitude", "rate_deg_s": "rate", "dwell_s": "dwell",
        "hold_s": "hold", "start_s": "start", "left_first": "left_first",
    },
    "brake": {"speed_m_s": "speed", "brake_time_s": "brake_time"},
}
"""``[maneuver] kind`` -> its keys (TOML key -> argument of the function in
:mod:`swmr.standard_maneuvers`). ``straight`` is the paper's manoeuvre read from the
``[speed]``, ``[keeper]`` and ``[arms]`` tables, as without a ``[maneuver]`` table."""
_DEGREES = {"amplitude_deg", "rate_deg_s"}
_TRACK = ("rise", "flat_end", "quintic_length", "wavelength")
_SCENARIO_KEYS = {"duration": "duration_s", "dt": "dt_s", "output_dt": "output_dt_s"}
"""Scenario field -> TOML key, to name the key of the file in errors."""
_SPEED_KEYS = {"speed.times": "speed.times_s", "speed.speeds": "speed.speeds_m_s"}
_TOKENS = re.compile(
    r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}]',
    re.S,
)
"""Strings (multi-line first), comments and brackets: the brackets outside strings and comments nest."""

_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*')"""
_DOTTED = rf"{_KEY_PART}(?:\s*\.\s*{_KEY_PART})*"
_HEADER = re.compile(rf"^\s*(\[\[?)\s*({_DOTTED})\s*\]\]?\s*(?:#.*)?$")
_KEY_LINE = re.compile(rf"^\s*({_DOTTED})\s*=(.*)$")
_STRING = re.compile(r'"(?:\\.|[^"\\])*"|\'[^\']*\'')


def _key_parts(dotted: str) -> list[str]:
    return [p.strip("\"'") for p in re.findall(_KEY_PART, dotted)]


def _open_brackets(value: str) -> int:
    """Net count of ``[``/``{`` left open by a (part of a) value, strings and comment removed."""
    value = _STRING.sub('""', value).split("#", 1)[0]
    return value.count("[") + value.count("{") - value.count("]") - value.count("}")


def _parent(key: str) -> str:
    """``a.b[2]`` -> ``a.b`` -> ``a`` -> ``""``."""
    return re.sub(r"(\[\d+\]|\.?[^.\[\]]+)$", "", key)


class _Doc:
    """The file's text, to name the line of a key in error messages.

    Indexes every key by its full path (``terrain.left.rise``, ``arms[1].times_s``):
    table headers set the path of the keys below them, and each ``[[arms]]``
    starts the next element of the array of tables.
    """

    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = text.splitlines()
        self.index: dict[str, int] = {}
        table: list[str] = []
        arrays: dict[str, int] = {}  # array-of-tables path -> index of its last element
        depth, in_string = 0, None
        for n, line in enumerate(self.lines, start=1):
            if in_string is not None:  # inside a multi-line string
                if line.count(in_string) % 2 == 1:
                    in_string = None
                continue
            if depth > 0:  # inside a multi-line array or inline table
                depth += _open_brackets(line)
                continue
            header = _HEADER.match(line)
            if header:
                table = []
                parts = _key_parts(header.group(2))
                for k, part in enumerate(parts):
                    table.append(part)
                    plain = ".".join(table)
                    if header.group(1) == "[[" and k == len(parts) - 1:
                        arrays[plain] = arrays.get(plain, -1) + 1
                    if plain in arrays:
                        table[-1] = f"{part}[{arrays[plain]}]"
                    self._add(table, n)
                continue
            key = _KEY_LINE.match(line)
            if key:
                value = key.group(2)
                for quotes in ('"""', "'''"):
                    if value.count(quotes) % 2 == 1:
                        in_string = quotes
                if in_string is None:
                    depth = _open_brackets(value)
                self._add(table + _key_parts(key.group(1)), n)

    def _add(self, path: list[str], n: int) -> None:
        for k in range(1, len(path) + 1):
            key = ".".join(path[:k])
            self.index.setdefault(key, n)
            self.index.setdefault(re.sub(r"\[\d+\]$", "", key), n)

    def line(self, key: str) -> int | None:
        """Line of ``key`` (a full path), else of the nearest enclosing key or table given."""
        while key:
            if key in self.index:
                return self.index[key]
            key = _parent(key)
        return None

    def error(self, key: str, value: Any, requirement: str) -> ParameterError:
        line = self.line(key)
        where = f"{self.path.name}:{line}: {key}" if line else f"{self.path.name}: {key}"
        return ParameterError(where, value, requirement)

    def build(self, where: str, make: Callable[[], Any], keys: dict[str, str] | None = None):
        """``make()``, its ParameterError re-raised at ``where.<field>`` (fields renamed by ``keys``)."""
        try:
            return make()
        except ParameterError as err:
            field = (keys or {}).get(err.field, err.field)
            raise self.error(f"{where}.{field}" if where else field, err.value, err.requirement) from None


def _path(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_keys(doc: _Doc, table: Any, allowed: set[str], where: str) -> dict:
    if not isinstance(table, dict):
        raise doc.error(where, table, "must be a table")
    for key in table:
        if key not in allowed:
            raise doc.error(_path(where, key), table[key], f"is not a known key; known: {sorted(allowed)}")
    return table


def _number(doc: _Doc, table: dict, key: str, where: str, default: float | None = None) -> float:
    if key not in table:
        if default is None:
            raise doc.error(_path(where, key), None, "is required")
        return default
    value = table[key]
    if not _is_number(value):
        raise doc.error(_path(where, key), value, "must be a finite number")
    return float(value)


def _numbers(doc: _Doc, table: dict, key: str, where: str, default: tuple[float, ...], unit: str) -> tuple[float, ...]:
    if key not in table:
        return default
    value = table[key]
    if not isinstance(value, list) or not all(_is_number(x) for x in value):
        raise doc.error(_path(where, key), value, f"must be an array of finite numbers {unit}")
    return tuple(float(x) for x in value)


def _boolean(doc: _Doc, table: dict, key: str, where: str, default: bool) -> bool:
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise doc.error(_path(where, key), value, "must be true or false")
    return value


def _terrain(doc: _Doc, data: Any, base_dir: Path, default_kind: str = "paper"):
    if not isinstance(data, dict):
        raise doc.error("terrain", data, "must be a table")
    kind = data.get("kind", default_kind)
    if not isinstance(kind, str) or kind not in _TERRAIN:
        raise doc.error("terrain.kind", kind, f"must be one of {sorted(_TERRAIN)}")
    _check_keys(doc, data, _TERRAIN[kind], "terrain")
    mu = {"mu": _number(doc, data, "mu", "terrain")} if "mu" in data else {}
    if kind == "flat":
        level = _number(doc, data, "level", "terrain", 0.0)
        return doc.build("terrain", lambda: Flat(level, **mu))
    if kind == "bump":
        fields = {k: _number(doc, data, k, "terrain") for k in data if k != "kind"}
        return doc.build("terrain", lambda: Bump(**fields))
    if kind == "heightmap":
        return _heightmap(doc, data.get("file"), base_dir)
    if kind == "iso8608":
        return _iso8608(doc, data)
    sides = {}
    for side, default in (("right", TrackProfile(0.24)), ("left", TrackProfile(0.16))):
        where = f"terrain.{side}"
        table = _check_keys(doc, data.get(side, {}), set(_TRACK), where)
        values = {k: _number(doc, table, k, where, getattr(default, k)) for k in _TRACK}
        sides[side] = doc.build(where, lambda: TrackProfile(**values))
    blend = _number(doc, data, "blend", "terrain", 2.0)
    return doc.build("terrain", lambda: PaperTerrain(sides["right"], sides["left"], blend, **mu))


def _iso8608(doc: _Doc, data: dict):
    """``[terrain] kind = "iso8608"``: :class:`swmr.iso8608.ISO8608Road`, its arguments by name
    (``road_class`` a string, or ``gd_n0`` [m^3] instead; ``seed`` an integer; ``correlation`` and
    ``surface`` strings)."""
    from swmr.iso8608 import ISO8608Road

    args: dict[str, Any] = {}
    for key in ("road_class", "correlation", "surface"):
        if key in data:
            if not isinstance(data[key], str):
                raise doc.error(f"terrain.{key}", data[key], "must be a string")
            args[key] = data[key]
    if "seed" in data:
        seed = data["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise doc.error("terrain.seed", seed, "must be an integer >= 0")
        args["seed"] = seed
    for key in _TERRAIN["iso8608"] - {"kind", "road_class", "correlation", "surface", "seed"}:
        if key in data:
            args[key] = _number(doc, data, key, "terrain")
    if "gd_n0" in args and "road_class" not in args:
        args["road_class"] = None
    return doc.build("terrain", lambda: ISO8608Road(**args))


def _heightmap(doc: _Doc, file: Any, base_dir: Path) -> Heightmap:
    if not isinstance(file, str):
        raise doc.error("terrain.file", file, "must be a path to a .csv, .npy or .npz file")
    path = Path(file) if Path(file).is_absolute() else base_dir / file
    try:
        exists = "\0" not in file and path.exists()
    except OSError:
        exists = False
    if not exists:
        raise doc.error("terrain.file", file, f"names no file: {path} does not exist")
    try:
        return Heightmap.load(path)
    except (ParameterError, OSError) as err:
        raise doc.error("terrain.file", file, f"is not a valid heightmap: {err}") from None


def _arms(doc: _Doc, data: Any, robot: RobotParams) -> tuple[dict[str, QuinticTrajectory], dict[str, str]]:
    """Trajectories by arm name, and the key path of each one's positions (for later errors)."""
    if not isinstance(data, list):
        raise doc.error("arms", data, "must be an array of tables [[arms]]")
    out, keys = {}, {}
    for i, table in enumerate(data):
        where = f"arms[{i}]"
        _check_keys(doc, table, {"name", "times_s", "positions_deg", "positions"}, where)
        name = table.get("name")
        if name not in robot.arm_names:
            raise doc.error(f"{where}.name", name, f"must name an arm of the robot {list(robot.arm_names)}")
        if name in keys:
            raise doc.error(f"{where}.name", name, f"is given twice (also {keys[name].split('.')[0]})")
        times = table.get("times_s")
        if not isinstance(times, list) or not all(_is_number(t) for t in times):
            raise doc.error(f"{where}.times_s", times, "must be an array of finite numbers [s]")
        if ("positions_deg" in table) == ("positions" in table):
            raise doc.error(f"{where}.positions_deg", None, "give exactly one of positions_deg (revolute) or positions (SI)")
        key = "positions_deg" if "positions_deg" in table else "positions"
        rows = table[key]
        if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
            raise doc.error(f"{where}.{key}", rows, "must be an array of arrays (one per time)")
        arm = robot.arm(name)
        for r, row in enumerate(rows):
            if not all(_is_number(x) for x in row):
                raise doc.error(f"{where}.{key}[{r}]", row, "must be an array of finite numbers")
            if len(row) != arm.n_joints:
                raise doc.error(f"{where}.{key}[{r}]", row, f"must have {arm.n_joints} values (one per joint of {name})")
        prismatic = [j + 1 for j, t in enumerate(arm.joint_types) if is_prismatic(t)]
        if key == "positions_deg" and prismatic:
            raise doc.error(
                f"{where}.positions_deg", rows,
                f"cannot be used for arm {name!r}: its joint(s) {prismatic} are prismatic; "
                "use positions in SI units ([rad] for revolute, [m] for prismatic joints)",
            )
        scale = math.pi / 180.0 if key == "positions_deg" else 1.0
        positions = tuple(tuple(scale * float(x) for x in r) for r in rows)
        out[name] = doc.build(where, lambda: QuinticTrajectory(tuple(times), positions), {"times": "times_s", "positions": key})
        keys[name] = f"{where}.{key}"
    return out, keys


def _urdf_paths(doc: _Doc, data: dict) -> dict:
    """``data`` with each ``[[robot.arms]]`` table's ``urdf`` path made absolute: a relative one is
    relative to the scenario file's folder."""
    arms = data.get("arms")
    if not isinstance(arms, list):
        return data
    out = []
    for i, arm in enumerate(arms):
        if isinstance(arm, dict) and "urdf" in arm:
            if not isinstance(arm["urdf"], str) or not arm["urdf"]:
                raise doc.error(f"robot.arms[{i}].urdf", arm["urdf"], "must be the path of a URDF file (a string)")
            if not arm["urdf"].startswith("package://"):  # package:// is found like a mesh
                arm = {**arm, "urdf": str((doc.path.parent / arm["urdf"]).resolve())}
        out.append(arm)
    return {**data, "arms": out}


def _whole_robot(doc: _Doc, data: dict) -> dict:
    """``[robot] urdf = ...``: the base from the file (:class:`swmr.urdf_base.BaseSpec`, below
    ``base_link``, its movable joints at ``base_locked = {joint = value}`` or 0; with
    ``[robot.urdf_wheels]`` (``FR = "joint"``, ..., ``radius``, ``width``) the wheels hang from the
    file's suspension joints, their positions and mass from the file) and its
    ``[[robot.arms]]`` (``root``, ``tip``; ``urdf`` the robot's and ``mount`` where the file puts the
    root, unless given), as ``base`` and ``arms`` entries."""
    from swmr.urdf_base import BaseSpec

    data = dict(data)
    urdf = data.pop("urdf")
    link = data.pop("base_link", None)
    locked = data.pop("base_locked", {})
    wheels = data.pop("urdf_wheels", None)  # (a): the file's suspension joints and wheels
    suspensions, radius, width = (), None, None
    if wheels is not None:
        if not isinstance(wheels, dict):
            raise doc.error("robot.urdf_wheels", wheels, "must be a table: FR = \"joint\", ..., radius, width")
        if "wheel" in data:
            raise doc.error("robot.wheel", data["wheel"], "cannot be given with robot.urdf_wheels: the wheels come from the file")
        unknown = sorted(set(wheels) - {"FR", "FL", "BR", "BL", "radius", "width"})
        if unknown:
            raise doc.error(f"robot.urdf_wheels.{unknown[0]}", wheels[unknown[0]], "is not a key (FR, FL, BR, BL, radius, width)")
        for w in ("FR", "FL", "BR", "BL"):
            if not isinstance(wheels.get(w), str):
                raise doc.error(f"robot.urdf_wheels.{w}", wheels.get(w), "must name the wheel's suspension joint of the file")
        suspensions = tuple((w, wheels[w]) for w in ("FR", "FL", "BR", "BL"))
        radius = _number(doc, wheels, "radius", "robot.urdf_wheels")
        width = _number(doc, wheels, "width", "robot.urdf_wheels", 0.1 * radius)
    if "base" in data:
        raise doc.error("robot.base", data["base"], "cannot be given with robot.urdf: the base comes from the file "
                                                    "(robot.base_link, robot.base_locked)")
    if not isinstance(locked, dict):
        raise doc.error("robot.base_locked", locked, "must be a table of joint = value [rad or m]")
    if not isinstance(urdf, str) or not urdf:
        raise doc.error("robot.urdf", urdf, "must be the path of a URDF file (a string)")
    if link is not None and not isinstance(link, str):
        raise doc.error("robot.base_link", link, "must be a link name (a string)")
    if not urdf.startswith("package://"):
        urdf = str((doc.path.parent / urdf).resolve())
    arms = data.get("arms", [])
    if not isinstance(arms, list) or not all(isinstance(a, dict) for a in arms):
        raise doc.error("robot.arms", arms, "must be [[robot.arms]] tables")
    roots = [a.get("root") for a in arms]
    try:
        base = BaseSpec(urdf=urdf, link=link, arm_roots=tuple(r for r in roots if isinstance(r, str)),
                        locked=tuple(locked.items()), suspensions=suspensions)
        if suspensions:
            wheel = base.wheel_params(radius=radius, width=width)
            data["wheel"] = {"mass": wheel.mass, "radius": wheel.radius, "width": wheel.width,
                             "positions": [list(p) for p in wheel.positions]}
    except InputFileError:
        raise
    except ParameterError as err:
        raise doc.error(f"robot.{err.field}", err.value, err.requirement) from None
    out = []
    for i, arm in enumerate(arms):
        arm = {"urdf": base.urdf, **arm}
        if "mount" not in arm and isinstance(arm.get("root"), str):
            mount, rpy = base.mount_of(arm["root"])
            arm = {**arm, "mount": list(mount), "mount_rpy": arm.get("mount_rpy", list(rpy))}
        out.append(arm)
    data["arms"] = out
    data["base"] = {"urdf": base.urdf, "link": base.link, "arm_roots": list(base.arm_roots),
                    "locked": [list(p) for p in base.locked], "suspensions": [list(p) for p in base.suspensions],
                    "sha256": base.sha256}
    return data


def _robot(doc: _Doc, data: Any, base: RobotParams = PAPER) -> RobotParams:
    if data == "paper":
        return base
    if not isinstance(data, dict):
        raise doc.error("robot", data, "must be \"paper\" or a table of overrides")
    if "urdf" in data:
        data = _whole_robot(doc, data)
    data = _urdf_paths(doc, data)
    try:
        return params_from_dict(data, base=base)
    except InputFileError:
        raise  # a URDF file at fault: its message names it
    except ParameterError as err:
        field = err.field if err.field.startswith("robot.") else f"robot.{err.field}"
        raise doc.error(field, err.value, err.requirement) from None


def _bracket_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` outside strings and comments: a cheap scan, before parsing."""
    depth = deepest = 0
    for m in _TOKENS.finditer(text):
        c = m.group()
        if c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
    return deepest


def _document_depth(data: Any) -> int:
    """Deepest nesting of tables and arrays in a parsed document (iterative: no recursion)."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list)):
            depth += 1
            deepest = max(deepest, depth)
            if depth > limits.MAX_TOML_DEPTH:
                break
            stack.extend((x, depth) for x in (item.values() if isinstance(item, dict) else item))
    return deepest


def read_toml(path: str | Path, what: str = "a scenario file") -> tuple[str, dict]:
    """The text and the parsed document of the TOML file ``path``, checked before parsing.

    Refused, naming the file: anything but a regular file (a directory, a FIFO,
    ``/dev/zero``), more than :data:`swmr.limits.MAX_SCENARIO_BYTES`, a byte-order mark,
    text that is not UTF-8, tables or arrays nested deeper than
    :data:`swmr.limits.MAX_TOML_DEPTH`, and invalid TOML.

    Raises:
        ParameterError: As above.
        FileNotFoundError: If ``path`` does not exist.
    """
    path = Path(path)
    raw = limits.read_bounded(path, limits.MAX_SCENARIO_BYTES, what, "swmr.limits.MAX_SCENARIO_BYTES")
    if raw.startswith(b"\xef\xbb\xbf"):
        raise InputFileError(path, "starts with a UTF-8 byte-order mark (BOM): save it as UTF-8 without BOM")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputFileError(path, "is UTF-16 text (it starts with its byte-order mark): save it as UTF-8")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise InputFileError(
            f"{path}:{line}", f"is not UTF-8 text ({err.reason} at byte {err.start}: {raw[err.start: err.start + 4]!r})"
        ) from None
    too_deep = (
        f"nests tables and arrays deeper than {limits.MAX_TOML_DEPTH} levels (swmr.limits.MAX_TOML_DEPTH)"
    )
    depth = _bracket_depth(text)
    if depth > limits.MAX_TOML_DEPTH:
        raise InputFileError(path, f"{too_deep}: {depth} brackets deep")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputFileError(path.name, f"is not valid TOML: {err}") from None
    except RecursionError:
        raise InputFileError(path, too_deep) from None
    depth = _document_depth(data)
    if depth > limits.MAX_TOML_DEPTH:
        raise InputFileError(path, too_deep)
    return text, data


def load_terrain(path: str | Path):
    """The terrain of a scenario file alone (its ``[terrain]``; the robot is not read, so a file whose
    URDF paths were relative to another folder, e.g. the copy saved in a result folder, still gives it).

    The default is the paper's terrain, or flat ground for a standard manoeuvre (``[maneuver] kind``).
    """
    path = Path(path)
    text, data = read_toml(path)
    doc = _Doc(path, text)
    standard = isinstance(data.get("maneuver"), dict) and data["maneuver"].get("kind", "straight") != "straight"
    if "terrain" not in data and standard:
        from swmr.terrain import Flat

        return Flat()
    return _terrain(doc, data.get("terrain", {"kind": "paper"}), path.parent, "flat" if standard else "paper")


def _base_points(doc: _Doc, data: dict) -> dict[str, tuple[float, float, float]]:
    """The ``[base_points]`` table: name = [x, y, z], a point fixed to the base, in the base frame
    from the base CM [m] (:attr:`swmr.maneuver.Scenario.base_points`; the names are checked there)."""
    table = data.get("base_points", {})
    if not isinstance(table, dict):
        raise doc.error("base_points", table, "must be a table: name = [x, y, z] in the base frame [m]")
    points = {}
    for name, value in table.items():
        if not isinstance(value, list) or len(value) != 3 or not all(_is_number(x) for x in value):
            raise doc.error(f"base_points.{name}", value, "must be an array of 3 finite numbers [x, y, z] in the "
                            "base frame, from the base CM [m]")
        points[name] = tuple(float(x) for x in value)
    return points


def schema_keys() -> dict[str, Any]:
    """The keys a scenario file's tables allow (a fresh copy: changing it changes no loader).

    Returns:
        ``{"top": {key}, "terrain": {kind: {key}}, "track": {key}, "maneuver": {kind: {key}}}``:
        the top-level keys (``base_points`` is a table of the user's names, ``name = [x, y, z]`` [m]
        in the base frame), the ``[terrain]`` keys of each ``kind``, those of its ``left`` /
        ``right`` tracks (kind ``paper``), and the ``[maneuver]`` keys of each ``kind`` (without
        ``kind`` itself; ``straight`` has none: its manoeuvre is in ``[speed]``, ``[keeper]``, ``[arms]``).
    """
    return {"top": set(_TOP), "terrain": {k: set(v) for k, v in _TERRAIN.items()}, "track": set(_TRACK),
            "maneuver": {k: set(v) for k, v in _MANEUVER.items()}}


def load_scenario(path: str | Path) -> Scenario:
    """Read a :class:`Scenario` from a TOML file.

    Raises:
        ParameterError: Naming the key (and its line) of an unknown key or a bad value,
            or the file if it cannot be read as TOML (see :func:`read_toml`).
        FileNotFoundError: If ``path`` does not exist.
    """
    path = Path(path)
    text, data = read_toml(path)
    return scenario_from_document(data, path, text)


def scenario_from_document(data: dict, path: str | Path, text: str = "") -> Scenario:
    """The :class:`Scenario` of a parsed scenario document ``data``, checked as :func:`load_scenario`
    checks a file (the same messages): as if it had been read from ``path`` (files it names are
    relative to ``path``'s folder; ``text``, the file's text if any, gives the messages their lines).

    Raises:
        ParameterError: Naming the key of an unknown key or a bad value.
    """
    path = Path(path)
    doc = _Doc(path, text)
    _check_keys(doc, data, _TOP, "")
    kind = _maneuver_kind(doc, data.get("maneuver", {"kind": "straight"}))
    if kind != "straight":
        return _standard(doc, data, kind, path)
    robot = _robot(doc, data.get("robot", "paper"))
    terrain = _terrain(doc, data.get("terrain", {"kind": "paper"}), path.parent)

    speed_table = _check_keys(doc, data.get("speed", {}), {"times_s", "speeds_m_s", "start_x"}, "speed")
    times = _numbers(doc, speed_table, "times_s", "speed", (0.0,), "[s]")
    speeds = _numbers(doc, speed_table, "speeds_m_s", "speed", (8.0,), "[m/s]")
    start_x = _number(doc, speed_table, "start_x", "speed", 0.0)
    speed = doc.build("", lambda: SpeedProfile(times=times, speeds=speeds, start_x=start_x), _SPEED_KEYS)

    keeper_table = _check_keys(doc, data.get("keeper", {}), {f.name for f in dataclasses.fields(CourseKeeperParams)}, "keeper")
    gains = {}
    for f in dataclasses.fields(CourseKeeperParams):
        if f.name in keeper_table:
            read = _boolean if isinstance(f.default, bool) else _number
            gains[f.name] = read(doc, keeper_table, f.name, "keeper", f.default)
    keeper = doc.build("keeper", lambda: CourseKeeperParams(**gains))

    arms, arm_keys = _arms(doc, data.get("arms", []), robot)
    prescribed = _boolean(doc, data, "prescribed_arms", "", True)
    base_points = _base_points(doc, data)
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise doc.error("name", name, "must be a string")
    times = {key: _number(doc, data, key, "", default) for key, default in (
        ("duration_s", 8.0), ("dt_s", Scenario.dt), ("output_dt_s", Scenario.output_dt),
    )}
    keys = dict(_SCENARIO_KEYS, **{f"maneuver.arms.{arm}": key for arm, key in arm_keys.items()})
    keys.update({f"maneuver.arms.{arm}.times": key.split(".")[0] + ".times_s" for arm, key in arm_keys.items()})
    keys["maneuver.speed.times"] = "speed.times_s"
    return doc.build("", lambda: Scenario(
        name=name,
        robot=robot,
        terrain=terrain,
        maneuver=Maneuver(arms=arms, speed=speed, keeper=keeper),
        duration=times["duration_s"],
        dt=times["dt_s"],
        output_dt=times["output_dt_s"],
        prescribed_arms=prescribed,
        base_points=base_points,
    ), keys)


def _maneuver_kind(doc: _Doc, table: Any) -> str:
    if not isinstance(table, dict):
        raise doc.error("maneuver", table, "must be a table")
    kind = table.get("kind", "straight")
    if not isinstance(kind, str) or kind not in _MANEUVER:
        raise doc.error("maneuver.kind", kind, f"must be one of {list(_MANEUVER)}")
    _check_keys(doc, table, {"kind"} | set(_MANEUVER[kind]), "maneuver")
    return kind


def _standard(doc: _Doc, data: dict, kind: str, path: Path) -> Scenario:
    """A scenario of :mod:`swmr.standard_maneuvers` (``[maneuver] kind`` other than straight).

    The robot is the paper's on tire traction, with the ``[robot]`` overrides; the terrain
    flat (``mu`` 0.8) unless ``[terrain]`` is given (its kind then defaults to flat); the
    duration the manoeuvre's unless ``duration_s`` is given. ``[speed]`` and ``[keeper]``
    belong to the straight manoeuvre and are refused here.
    """
    for key in ("speed", "keeper"):
        if key in data:
            raise doc.error(key, data[key], f"is not used by [maneuver] kind = {kind!r} (it sets its own speed)")
    table = data["maneuver"]
    keys = _MANEUVER[kind]
    args: dict[str, Any] = {}
    for key, arg in keys.items():
        if key not in table:
            continue
        if key in ("left", "left_first", "release_throttle"):
            args[arg] = _boolean(doc, table, key, "maneuver", True)
            continue
        value = _number(doc, table, key, "maneuver")
        if key in _DEGREES:
            if value <= 0:
                raise doc.error(f"maneuver.{key}", table[key], "must be > 0 [deg]" if key == "amplitude_deg" else "must be > 0 [deg/s]")
            value = math.radians(value)
        args[arg] = value
    robot = _robot(doc, data.get("robot", "paper"), base=standard_maneuvers.tire_robot())
    if robot.traction != "tire":
        raise doc.error("robot.traction", robot.traction, f"must be \"tire\" for [maneuver] kind = {kind!r}")
    terrain = _terrain(doc, data["terrain"], path.parent, "flat") if "terrain" in data else None
    arms, arm_keys = _arms(doc, data.get("arms", []), robot)
    prescribed = _boolean(doc, data, "prescribed_arms", "", True)
    base_points = _base_points(doc, data)
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise doc.error("name", name, "must be a string")
    times = {
        key: _number(doc, data, key, "", default)
        for key, default in (("dt_s", Scenario.dt), ("output_dt_s", Scenario.output_dt))
    }
    duration = _number(doc, data, "duration_s", "") if "duration_s" in data else None
    mu = getattr(terrain, "mu", 0.8) if terrain is not None else 0.8
    where = {arg: f"maneuver.{key}" for key, arg in keys.items()}
    where.update({f"fishhook.{arg}": f"maneuver.{key}" for key, arg in keys.items()})
    where.update({"fishhook.start": "maneuver.start_s", "dt": "dt_s", "output_dt": "output_dt_s", "duration": "duration_s"})
    where.update({f"maneuver.arms.{arm}": key for arm, key in arm_keys.items()})
    where.update({f"maneuver.arms.{arm}.times": key.split(".")[0] + ".times_s" for arm, key in arm_keys.items()})

    def make() -> Scenario:
        sc = standard_maneuvers.BUILDERS[kind](
            **args, robot=robot, mu=mu, arms=arms, duration=duration, dt=times["dt_s"], output_dt=times["output_dt_s"],
        )
        changes: dict[str, Any] = {"name": name, "prescribed_arms": prescribed, "base_points": base_points}
        if terrain is not None:
            changes["terrain"] = terrain
        return sc.replace(**changes)

    try:
        return make()
    except ParameterError as err:
        field = where.get(err.field)
        if field is None:
            field = err.field if err.field.startswith(("robot", "maneuver", "name", "terrain", "base_points")) else f"maneuver.{err.field}"
        key = field.split(".", 1)[-1]
        value = table[key] if key in _DEGREES and key in table else err.value  # in the file's unit
        raise doc.error(field, value, err.requirement) from None
