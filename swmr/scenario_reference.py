"""The scenario-file reference, ``docs/scenario-reference.md``: every key, table and kind of a
scenario file (:mod:`swmr.scenario_file`), with its type, unit, default and meaning, and an
example of each table that the real loader reads.

The key sets come from the loader itself: :func:`swmr.scenario_file.schema_keys` (the top
level, each terrain kind, the paper tracks, each manoeuvre kind) and the parameter classes the
``[robot]`` tables are built from (:data:`swmr.params_io.SECTIONS`,
:class:`swmr.params.RobotParams`, :class:`swmr.params.ArmParams`,
:class:`swmr.urdf_arm.ArmSpec`, :class:`swmr.forces.CourseKeeperParams`). The defaults are read
from those classes and from the signatures of :mod:`swmr.standard_maneuvers` and
:class:`swmr.iso8608.ISO8608Road`, not retyped; only the descriptions are written here.
:func:`undocumented` lists the keys the loader accepts that this module does not describe
(the test ``tests/test_scenario_reference.py`` holds it empty).

Regenerate the file with::

    python -m swmr.scenario_reference > docs/scenario-reference.md
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from swmr import standard_maneuvers
from swmr.forces import CourseKeeperParams
from swmr.iso8608 import ISO8608Road
from swmr.maneuver import Scenario, SpeedProfile
from swmr.params import PAPER, ArmParams, RobotParams
from swmr.params_io import SECTIONS
from swmr.scenario_file import schema_keys
from swmr.terrain import Bump, Flat, PaperTerrain, TrackProfile
from swmr.urdf_arm import ArmSpec
from swmr.urdf_base import BaseSpec

REQUIRED = object()
"""A key's default when the key must be given."""


class Prose(str):
    """A default told in words (``"the file's name"``), not a TOML value."""


@dataclass(frozen=True)
class KeyDoc:
    """One key of a table.

    Attributes:
        key: The key as written in the file.
        type: Its TOML type (``float``, ``array of 3 floats``, ``string``, ``table``, ...).
        unit: Its unit (``m``, ``s``, ``deg``, ``-`` for a pure number, empty for none).
        default: Its value when the key is absent: a Python value (rendered as TOML), a
            :class:`Prose` text, :data:`REQUIRED`, or ``None`` (not set: derived, see the meaning).
        meaning: What it does.
    """

    key: str
    type: str
    unit: str
    default: Any
    meaning: str


@dataclass(frozen=True)
class TableDoc:
    """One table of a scenario file (or one ``kind`` of a table).

    Attributes:
        path: Where its keys are in :func:`loader_keys` (e.g. ``terrain[bump]``, ``robot.wheel``).
        heading: The section title of the reference.
        intro: A paragraph above the key list.
        keys: Its keys.
        example: A whole scenario document (TOML) using the table, that the loader reads
            (a heightmap example names ``ground.csv`` beside it).
    """

    path: str
    heading: str
    intro: str
    keys: tuple[KeyDoc, ...]
    example: str


# --- defaults read from the code ------------------------------------------------------------------


def field_default(cls: type, name: str) -> Any:
    """The default of dataclass field ``name`` of ``cls`` (its factory called), or :data:`REQUIRED`."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
            return REQUIRED
    raise KeyError(f"{cls.__name__} has no field {name!r}")


def argument_default(func: Callable, name: str) -> Any:
    """The default of argument ``name`` of ``func``, or :data:`REQUIRED`."""
    parameter = inspect.signature(func).parameters[name]
    return REQUIRED if parameter.default is inspect.Parameter.empty else parameter.default


def init_fields(cls: type) -> list[str]:
    """The fields of dataclass ``cls`` one gives (``init=True``), in order."""
    return [f.name for f in dataclasses.fields(cls) if f.init]


def toml_value(value: Any) -> str:
    """``value`` as it would be written in a TOML file (floats to 6 significant digits)."""
    if value is REQUIRED:
        return "required"
    if value is None:
        return "not set"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(float(f"{value:.6g}"))
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if hasattr(value, "value"):  # an enum
        return toml_value(value.value)
    return str(value)


# --- the descriptions ----------------------------------------------------------------------------


def _top() -> TableDoc:
    keys = (
        KeyDoc("name", "string", "", Prose("the file's name without .toml"),
               "Scenario name; the output folder is `results/<name>`."),
        KeyDoc("duration_s", "float", "s", 8.0,
               "Simulated time, a multiple of `dt_s`. A standard manoeuvre (`[maneuver] kind`) "
               "sets its own unless given."),
        KeyDoc("dt_s", "float", "s", field_default(Scenario, "dt"),
               "Integration step (RK4); see `swmr.maneuver.Scenario.dt` for its accuracy and the "
               "largest stable step."),
        KeyDoc("output_dt_s", "float", "s", field_default(Scenario, "output_dt"),
               "Time between output samples, a multiple of `dt_s`."),
        KeyDoc("prescribed_arms", "bool", "", field_default(Scenario, "prescribed_arms"),
               "true: arm joint motion imposed exactly, torques come out (hybrid dynamics); "
               "false: arms driven by a computed-torque law tracking the same trajectories."),
        KeyDoc("robot", "string or table", "", "paper",
               "`\"paper\"` (the paper's robot, `swmr.PAPER`) or a `[robot]` table of overrides "
               "(below)."),
        KeyDoc("terrain", "table", "", Prose("the paper's terrain"),
               "The ground: `[terrain]` with a `kind` (below). Default: the paper's two-track "
               "terrain; flat ground (mu 0.8) for a standard manoeuvre."),
        KeyDoc("speed", "table", "", Prose(f"{toml_value(SpeedProfile().speeds[0])} m/s constant"),
               "`[speed]`: the speed profile of the straight manoeuvre."),
        KeyDoc("keeper", "table", "", Prose("the paper's gains"),
               "`[keeper]`: the course keeper of the straight manoeuvre (paper traction)."),
        KeyDoc("arms", "array of tables", "", Prose("arms at rest"),
               "`[[arms]]`: one joint trajectory per arm (arms not listed stay at their home posture)."),
        KeyDoc("maneuver", "table", "", "straight",
               "`[maneuver]`: the manoeuvre `kind` and its keys (below)."),
        KeyDoc("base_points", "table", "", Prose("none"),
               "`[base_points]`: named points of the base whose acceleration is recorded (below)."),
    )
    example = (
        'name = "my_run"\nduration_s = 4.0\ndt_s = 0.005\noutput_dt_s = 0.01\nprescribed_arms = true\n'
        'robot = "paper"\n'
    )
    return TableDoc("top", "Top level", "Keys outside any table. Angles are in degrees and times in "
                    "seconds at this edge, with the unit in the key's name (`duration_s`, `positions_deg`); "
                    "everything else is SI.", keys, example)


def _base_points() -> TableDoc:
    return TableDoc("base_points", "[base_points]", "Points of the base whose acceleration is recorded (a seat, "
                    "a sensor): any number of names, each a key of this table.", (
        KeyDoc("<name>", "array of 3 floats", "m", REQUIRED,
               "Position in the base frame from the base CM; the name (letters, digits, _) gives the columns "
               "`<name>_ax`, `<name>_ay`, `<name>_az` [m/s^2], the point's acceleration in the world frame."),
    ), '[base_points]\nseat = [0.3, 0.0, 0.25]\nimu = [-1.0, 0.5, 0.5]\n')


_MU = ("mu", "float", "-", field_default(Flat, "mu"),
       "Tire-road friction coefficient, 0 < mu <= 5 (the tire traction model only).")


def _terrain_tables() -> list[TableDoc]:
    kind = lambda name: KeyDoc("kind", "string", "", "paper",  # noqa: E731
                               f"`\"{name}\"`. The default kind is `\"paper\"`, or `\"flat\"` for a "
                               "standard manoeuvre.")
    flat = TableDoc("terrain[flat]", '[terrain] kind = "flat"', "A level plane.", (
        kind("flat"),
        KeyDoc("level", "float", "m", field_default(Flat, "level"), "Height of the plane."),
        KeyDoc(*_MU),
    ), '[terrain]\nkind = "flat"\nlevel = 0.0\nmu = 0.8\n')
    terrain = PaperTerrain()
    paper = TableDoc("terrain[paper]", '[terrain] kind = "paper"',
                     "The paper's Fig. 6: a profile per track (`[terrain.right]`, `[terrain.left]`, "
                     "below), blended smoothly across the middle.", (
        kind("paper"),
        KeyDoc("right", "table", "", Prose("see below"),
               "`[terrain.right]`: the track under the right wheels (y < 0)."),
        KeyDoc("left", "table", "", Prose("see below"), "`[terrain.left]`: the track under the left wheels (y > 0)."),
        KeyDoc("blend", "float", "m", terrain.blend, "Width of the quintic blend in y between the tracks, > 0."),
        KeyDoc(*_MU),
    ), '[terrain]\nkind = "paper"\nblend = 2.0\n')
    right, left = terrain.right, terrain.left

    def sides(name: str) -> Any:  # the default of both tracks, or "right / left"
        a, b = getattr(right, name), getattr(left, name)
        return a if a == b else Prose(f"`{toml_value(a)}` / `{toml_value(b)}`")

    track = TableDoc("terrain.track", "[terrain.right], [terrain.left]",
                     "One track of the paper's terrain, a function of x: flat up to `flat_end`, a quintic "
                     "rise over `quintic_length`, then a harmonic wave between 0 and `rise`. "
                     "Two defaults: right / left.", (
        KeyDoc("rise", "float", "m", sides("rise"), "Peak-to-lowest height (the paper: 0.24 right, 0.16 left)."),
        KeyDoc("flat_end", "float", "m", sides("flat_end"), "End of the flat segment."),
        KeyDoc("quintic_length", "float", "m", sides("quintic_length"), "Length of the quintic rise, > 0."),
        KeyDoc("wavelength", "float", "m", sides("wavelength"), "Wavelength of the harmonic segment, > 0."),
    ), '[terrain]\nkind = "paper"\n\n[terrain.right]\nrise = 0.24\nflat_end = 12.0\nquintic_length = 8.0\n'
       'wavelength = 16.0\n\n[terrain.left]\nrise = 0.16\n')
    bump = TableDoc("terrain[bump]", '[terrain] kind = "bump"',
                    "A smooth bump `bump_height * sin^2(pi (x - start) / length)` on flat ground.", (
        kind("bump"),
        KeyDoc("start", "float", "m", field_default(Bump, "start"), "x where the bump begins."),
        KeyDoc("length", "float", "m", field_default(Bump, "length"), "Length of the bump along x, > 0."),
        KeyDoc("bump_height", "float", "m", field_default(Bump, "bump_height"), "Height of its crest."),
        KeyDoc("y_min", "float", "m", field_default(Bump, "y_min"),
               "The bump spans `y_min <= y <= y_max` only (sharp edges in y: keep wheels away from them)."),
        KeyDoc("y_max", "float", "m", field_default(Bump, "y_max"), "See `y_min`."),
        KeyDoc(*_MU),
    ), '[terrain]\nkind = "bump"\nstart = 5.0\nlength = 1.0\nbump_height = 0.1\ny_min = -3.0\ny_max = 0.0\n')
    heightmap = TableDoc("terrain[heightmap]", '[terrain] kind = "heightmap"',
                         "A grid of heights read from a file, interpolated bilinearly.", (
        kind("heightmap"),
        KeyDoc("file", "string", "", REQUIRED,
               "Path of the grid, relative to the scenario file: `.npz` (arrays `x`, `y`, `z` and "
               "optionally a friction grid `mu`), `.npy` (a 2-D array: `a[1:, 0]` x, `a[0, 1:]` y, "
               "`a[1:, 1:]` z) or `.csv` (columns x, y, z, a full grid); see `swmr.terrain.Heightmap.load`. "
               "Its friction comes from the file (default 0.8)."),
    ), '[terrain]\nkind = "heightmap"\nfile = "ground.csv"\n')
    road = ISO8608Road.__init__
    iso_keys = (
        kind("iso8608"),
        KeyDoc("road_class", "string", "", argument_default(road, "road_class"),
               "ISO 8608 class `\"A\"` to `\"H\"`; omit it when giving `gd_n0`."),
        KeyDoc("gd_n0", "float", "m^3", argument_default(road, "gd_n0"),
               "Gd(n0), the displacement PSD at n0 = 0.1 cycles/m, instead of a class."),
        KeyDoc("waviness", "float", "-", argument_default(road, "waviness"), "w, 0 < w <= 5 (ISO 8608: 2)."),
        KeyDoc("length", "float", "m", argument_default(road, "length"), "Road length along x from `start`."),
        KeyDoc("seed", "integer", "", argument_default(road, "seed"),
               "Seed of the random generator (>= 0): the same seed gives the same road."),
        KeyDoc("dx", "float", "m", argument_default(road, "dx"), "Grid spacing along x, at most 1 / (2 n_max)."),
        KeyDoc("track", "float", "m", argument_default(road, "track"),
               "Lateral distance between the right (y = -track/2) and left tracks."),
        KeyDoc("correlation", "string", "", argument_default(road, "correlation"),
               "`\"isotropic\"` (coherent tracks), `\"correlated\"` (identical) or `\"independent\"`."),
        KeyDoc("n_min", "float", "cycles/m", argument_default(road, "n_min"), "Lowest spatial frequency generated."),
        KeyDoc("n_max", "float", "cycles/m", argument_default(road, "n_max"), "Highest spatial frequency generated."),
        KeyDoc("start", "float", "m", argument_default(road, "start"), "x of the road's first grid line."),
        KeyDoc("lead_in", "float", "m", argument_default(road, "lead_in"),
               "Length over which the profiles fade in from level 0 at `start` (0: none)."),
        KeyDoc("width", "float", "m", argument_default(road, "width"),
               "Lateral extent of the grid, centred on y = 0, > track (not set: track + 4)."),
        KeyDoc("surface", "string", "", argument_default(road, "surface"),
               "`\"tracks\"` (two profiles, blended between) or `\"2d\"` (a 2-D surface of the spectrum)."),
        KeyDoc("dy", "float", "m", argument_default(road, "dy"),
               "Largest lateral grid spacing of `surface = \"2d\"` only (not set: 0.1)."),
        KeyDoc("mu", "float", "-", argument_default(road, "mu"), _MU[4]),
    )
    iso = TableDoc("terrain[iso8608]", '[terrain] kind = "iso8608"',
                   "A random road of ISO 8608 (`swmr.iso8608.ISO8608Road`): two correlated tracks as a "
                   "heightmap.", iso_keys,
                   '[terrain]\nkind = "iso8608"\nroad_class = "C"\nlength = 60.0\nseed = 1\nstart = -5.0\n'
                   'lead_in = 10.0\n')
    return [flat, paper, track, bump, heightmap, iso]


_MANEUVERS = {  # kind -> (TOML key, argument of the builder, type, unit, meaning)
    "constant_radius": (
        "Steady-state circular driving, ISO 4138 style: a straight lead-in at `v0_m_s`, then a circle "
        "of `radius_m`, the speed ramping to `v1_m_s`.",
        (("radius_m", "radius", "float", "m", "Circle radius."),
         ("v0_m_s", "v0", "float", "m/s", "Speed on the lead-in."),
         ("v1_m_s", "v1", "float", "m/s", "Speed at the end of the ramp."),
         ("lead_in_m", "lead_in", "float", "m", "Straight before the circle."),
         ("ramp_time_s", "ramp_time", "float", "s", "Time of the speed ramp from the circle's entry."),
         ("left", "left", "bool", "", "Turn left (counter-clockwise), else right.")),
        '[maneuver]\nkind = "constant_radius"\nradius_m = 40.0\nv0_m_s = 3.0\nv1_m_s = 6.0\n'
        'ramp_time_s = 10.0\n',
    ),
    "double_lane_change": (
        "The ISO 3888-2 obstacle-avoidance lane change, entered at `speed_m_s`.",
        (("speed_m_s", "speed", "float", "m/s", "Entry speed."),
         ("lead_in_m", "lead_in", "float", "m", "Straight before lane 1 (the robot starts at x = 0)."),
         ("run_out_m", "run_out", "float", "m", "Straight after lane 5."),
         ("left", "left", "bool", "", "Change to the left (+y) first."),
         ("release_throttle", "release_throttle", "bool", "", "Coast from the entry of lane 1 (ISO 3888-2)."),
         ("width_m", "width", "float", "m", "Vehicle width for the lane layout (not set: the robot's).")),
        '[maneuver]\nkind = "double_lane_change"\nspeed_m_s = 10.0\n',
    ),
    "fishhook": (
        "NHTSA's fishhook (roll-over resistance): a steer ramp, a dwell, a reversal, a hold.",
        (("speed_m_s", "speed", "float", "m/s", "Entrance speed."),
         ("amplitude_deg", "amplitude", "float", "deg",
          "Bicycle road-wheel angle of the first turn, > 0 (not set: 6.5 x the angle of 0.3 g cornering)."),
         ("rate_deg_s", "rate", "float", "deg/s", "Road-wheel steering rate, > 0."),
         ("dwell_s", "dwell", "float", "s", "Dwell before the reversal."),
         ("hold_s", "hold", "float", "s", "Time at the reversed angle."),
         ("start_s", "start", "float", "s", "Time of the first ramp."),
         ("left_first", "left_first", "bool", "", "First turn to the left.")),
        '[maneuver]\nkind = "fishhook"\nspeed_m_s = 12.0\namplitude_deg = 5.0\nrate_deg_s = 40.0\n',
    ),
    "brake": (
        "Straight-line braking: constant speed, then the wheels lock at `brake_time_s`.",
        (("speed_m_s", "speed", "float", "m/s", "Speed before braking."),
         ("brake_time_s", "brake_time", "float", "s", "Time the wheels lock.")),
        '[maneuver]\nkind = "brake"\nspeed_m_s = 10.0\nbrake_time_s = 1.0\n',
    ),
}


def _maneuver_default(kind: str, arg: str, unit: str) -> Any:
    value = argument_default(standard_maneuvers.BUILDERS[kind], arg)
    if unit.startswith("deg") and isinstance(value, float):
        return math.degrees(value)  # the file's unit
    return value


def _maneuver_tables() -> list[TableDoc]:
    tables = [TableDoc(
        "maneuver[straight]", '[maneuver] kind = "straight"',
        "The paper's manoeuvre (the default, as without a `[maneuver]` table): driven along x by the "
        "course keeper at the `[speed]` profile, the arms following `[[arms]]`. Only `kind`.",
        (KeyDoc("kind", "string", "", "straight",
                "`\"straight\"`, `\"constant_radius\"`, `\"double_lane_change\"`, `\"fishhook\"` or "
                "`\"brake\"` (`swmr.standard_maneuvers`)."),),
        '[maneuver]\nkind = "straight"\n',
    )]
    for kind, (intro, rows, example) in _MANEUVERS.items():
        keys = [KeyDoc("kind", "string", "", "straight", f"`\"{kind}\"`.")]
        keys += [KeyDoc(key, typ, unit, _maneuver_default(kind, arg, unit), meaning)
                 for key, arg, typ, unit, meaning in rows]
        tables.append(TableDoc(
            f"maneuver[{kind}]", f'[maneuver] kind = "{kind}"',
            intro + " The robot is the paper's on tire traction (`[robot]` overrides apply; `traction` "
            "must stay `\"tire\"`), on flat ground unless `[terrain]` is given; `[speed]` and `[keeper]` "
            f"are refused. See `swmr.standard_maneuvers.{kind}` and `scenarios/{kind}.toml`.",
            tuple(keys), example,
        ))
    return tables


def _speed_keeper_arms() -> list[TableDoc]:
    speed = TableDoc("speed", "[speed]", "Forward speed of the base CM along world x (the straight "
                     "manoeuvre), blended between waypoints.", (
        KeyDoc("times_s", "array of float", "s", field_default(SpeedProfile, "times"),
               "Waypoint times, strictly increasing."),
        KeyDoc("speeds_m_s", "array of float", "m/s", field_default(SpeedProfile, "speeds"),
               "Speed at each waypoint."),
        KeyDoc("start_x", "float", "m", field_default(SpeedProfile, "start_x"),
               "Reference x of the base CM at t = 0."),
    ), '[speed]\ntimes_s = [0.0, 2.0]\nspeeds_m_s = [4.0, 8.0]\nstart_x = 0.0\n')
    meanings = {
        "enabled": ("bool", "", "false turns the three keeper forces off (free motion)."),
        "speed_frequency": ("float", "rad/s", "Natural frequency of the longitudinal loop on x_ref(t)."),
        "speed_damping": ("float", "-", "Damping ratio of the longitudinal loop."),
        "lateral_frequency": ("float", "rad/s", "Natural frequency of the lateral loop on y = 0."),
        "lateral_damping": ("float", "-", "Damping ratio of the lateral loop."),
        "heading_frequency": ("float", "rad/s", "Natural frequency of the heading loop on yaw = 0."),
        "heading_damping": ("float", "-", "Damping ratio of the heading loop."),
    }
    keeper = TableDoc("keeper", "[keeper]", "The course keeper of the paper traction (its FT, Ffric, Nn), "
                      "as closed loops of a natural frequency and a damping ratio (`swmr.forces.CourseKeeperParams`).",
                      tuple(KeyDoc(name, *meanings[name][:2], field_default(CourseKeeperParams, name),
                                   meanings[name][2]) for name in init_fields(CourseKeeperParams)),
                      '[keeper]\nenabled = true\nspeed_frequency = 3.0\nheading_damping = 1.0\n')
    arms = TableDoc("arms", "[[arms]]", "One joint trajectory per arm, a quintic through the waypoints "
                    "(rest to rest); arms not listed stay at their home posture.", (
        KeyDoc("name", "string", "", REQUIRED, "An arm of the robot (`armR`, `armL` for the paper's)."),
        KeyDoc("times_s", "array of float", "s", REQUIRED, "Waypoint times, strictly increasing."),
        KeyDoc("positions_deg", "array of arrays of float", "deg", REQUIRED,
               "Joint values at each time, one per joint (revolute joints only); or `positions`."),
        KeyDoc("positions", "array of arrays of float", "rad or m", REQUIRED,
               "Joint values in SI units instead of `positions_deg` (give exactly one)."),
    ), '[[arms]]\nname = "armR"\ntimes_s = [0.0, 1.0, 3.0]\npositions_deg = [[0, 0, 0], [0, 0, 0], [0, 30, -20]]\n')
    return [speed, keeper, arms]


_ROBOT_TOP = {
    "name": ("string", "", "Robot name (the URDF robot name)."),
    "gravity": ("float", "m/s^2", "Magnitude of gravity, along -z of the world."),
    "traction": ("string", "", "`\"paper\"` (the paper's course keeper, wheels that do not spin) or "
                 "`\"tire\"` (spinning wheels, slip forces, motors and a driver). A standard manoeuvre "
                 "uses `\"tire\"`."),
    "steering": ("string", "", "Tire traction only: `\"ackermann\"` (steered front wheels) or `\"skid\"`."),
    "base": ("table", "", "`[robot.base]`: the sprung base."),
    "wheel": ("table", "", "`[robot.wheel]`: the four wheels."),
    "suspension": ("table", "", "`[robot.suspension]`: the four suspensions."),
    "tire": ("table", "", "`[robot.tire]`: the four tires."),
    "drive": ("table", "", "`[robot.drive]`: wheel motors and steering (tire traction)."),
    "arms": ("array of tables", "", "`[[robot.arms]]`: the arms, replacing the paper's two PUMAs."),
}
_WHOLE_ROBOT = {
    "urdf": ("string", "", "A whole robot from one URDF file (path relative to the scenario file, or "
             "`package://...`): its base is everything below `base_link` that is not an arm, and each "
             "`[[robot.arms]]` gives `root` and `tip` (mounted where the file puts them). "
             "`[robot.base]` is then refused."),
    "base_link": ("string", "", "With `urdf`: the base link (not set: the file's root link)."),
    "base_locked": ("table", "rad or m", "With `urdf`: `{joint = value}` for the base's movable joints "
                    "(others locked at 0)."),
    "urdf_wheels": ("table", "", "With `urdf`: `[robot.urdf_wheels]`, the file's own suspension joints "
                    "(below); `[robot.wheel]` is then refused."),
}
_SECTION_KEYS = {
    "base": {
        "mass": ("float", "kg", "Sprung mass."),
        "size": ("array of 3 floats", "m", "Box dimensions along the base x, y, z axes (default inertia, visual)."),
        "inertia": ("3x3 array of float", "kg m^2", "Inertia about the CM, base frame (not set: a solid box of "
                    "`mass` and `size`)."),
    },
    "wheel": {
        "mass": ("float", "kg", "Unsprung mass of one wheel."),
        "radius": ("float", "m", "Tire radius."),
        "width": ("float", "m", "Tire width (inertia and visual only)."),
        "positions": ("4 arrays of 3 floats", "m", "Wheel centres relative to the base CM, base frame, at zero "
                      "suspension travel, in the order FR, FL, BR, BL."),
    },
    "suspension": {
        "stiffness": ("float", "N/m", "Spring rate k."),
        "damping": ("float", "N s/m", "Viscous damping C."),
        "preload": ("float", "N", "Force at zero travel (not set: each wheel's static corner load, so that the "
                    "robot rests at zero travel; 0: the spring's free length)."),
        "stroke": ("float", "m", "Largest travel either way before the bump stop (not set: one wheel radius)."),
        "bump_stiffness": ("float", "N/m", "Spring rate of the bump stop (not set: 10 x `stiffness`)."),
    },
    "tire": {
        "stiffness": ("float", "N/m", "Radial stiffness kt (the tire pushes, never pulls)."),
        "damping": ("float", "N s/m", "Radial damping."),
        "long_B": ("float", "-", "Magic Formula stiffness factor, longitudinal (tire traction)."),
        "long_C": ("float", "-", "Magic Formula shape factor, longitudinal, 1 <= C < 2."),
        "long_E": ("float", "-", "Magic Formula curvature factor, longitudinal, <= 1."),
        "lat_B": ("float", "-", "Magic Formula stiffness factor, lateral (slip angle in rad)."),
        "lat_C": ("float", "-", "Magic Formula shape factor, lateral, 1 <= C < 2."),
        "lat_E": ("float", "-", "Magic Formula curvature factor, lateral, <= 1."),
        "relaxation_long": ("float", "m", "Relaxation length of the slip ratio."),
        "relaxation_lat": ("float", "m", "Relaxation length of the slip angle."),
        "rolling_resistance": ("float", "-", "Rolling-resistance coefficient f_r (0: none)."),
    },
    "drive": {
        "torque_limit": ("float", "N m", "Largest torque of one wheel motor (not set: 0.8 x the static wheel "
                         "load x the wheel radius)."),
        "driven": ("array of string", "", "Wheels with a motor (of FR, FL, BR, BL)."),
        "max_steer": ("float", "rad", "Largest steering angle of a steered wheel, < pi/2."),
        "steer_frequency": ("float", "rad/s", "Natural frequency of the steering servo."),
        "steer_damping": ("float", "-", "Damping ratio of the steering servo."),
    },
}
_ARM_KEYS = {
    "name": ("string", "", "Unique arm name (letters, digits, _); the columns are `<name>_q<j>`, ..."),
    "mount": ("array of 3 floats", "m", "Position of joint 1 relative to the base CM, base frame."),
    "link_masses": ("array of float", "kg", "Mass of each link (one per joint)."),
    "link_lengths": ("array of float", "m", "Distance from joint j to joint j+1 (or to the tip)."),
    "joint_types": ("array of string", "", "`\"revolute\"` or `\"prismatic\"` per joint (not set: all revolute)."),
    "joint_axes": ("arrays of 3 floats", "-", "Axis of each joint in its parent link's frame (not set: the "
                   "PUMA pattern, z then -y)."),
    "link_directions": ("arrays of 3 floats", "-", "Unit direction from joint j to joint j+1 in link j's frame "
                        "(not set: z for link 1, x for the rest)."),
    "link_radii": ("array of float", "m", "Radius of each link's solid cylinder (not set: 5 % of its length)."),
    "link_inertias": ("3x3 arrays of float", "kg m^2", "Inertia about each link's CM in its frame (not set: the "
                      "cylinders')."),
    "link_coms": ("arrays of 3 floats", "m", "CM of each link relative to its joint, link frame (not set: the "
                  "middle of the link)."),
    "home": ("array of float", "rad or m", "Joint values of the home posture (not set: zeros)."),
    "mount_rpy": ("array of 3 floats", "rad", "Orientation of the mount relative to the base, URDF convention "
                  "`R = Rz(yaw) Ry(pitch) Rx(roll)`."),
    "joint_limits": ("arrays of 2 floats", "rad or m", "`[lower, upper]` of each joint (not set: +-4 pi for a "
                     "revolute joint, +-one link length for a prismatic one)."),
    "joint_labels": ("array of string", "", "A name per joint, by role, for the figures' legends (e.g. "
                     "`armR shoulder`); non-empty and distinct. Not set: waist, shoulder, elbow for a PUMA-like "
                     "arm (three revolute joints, the first about the mount's z, the other two parallel to each "
                     "other and perpendicular to it), else joint1, joint2, ..."),
}
_URDF_ARM_KEYS = {
    "name": ("string", "", "Arm name, unique; prefixes each link and joint of the arm (`<name>_<original>`)."),
    "urdf": ("string", "", "The URDF file (relative to the scenario file, or `package://...`); with "
             "`[robot] urdf` the robot's file (not set)."),
    "root": ("string", "", "The link bolted to the base."),
    "tip": ("string", "", "The end-effector link."),
    "mount": ("array of 3 floats", "m", "Root link origin in the base frame (with `[robot] urdf`: where the "
              "file puts it, if not set)."),
    "mount_rpy": ("array of 3 floats", "rad", "Root link orientation in the base frame, URDF convention."),
    "home": ("array of float", "rad or m", "Joint values of the chain, proximal first (not set: zeros, moved "
             "into the limits)."),
    "locked": ("array of [string, float]", "rad or m", "`[joint, value]` pairs for movable joints off the chain "
               "(others locked at 0)."),
    "sha256": ("string", "", "The file's SHA-256: when given the file must still have it (as `robot.json` "
               "records it)."),
    "joint_labels": ("array of string", "", "A name per chain joint, proximal first, for the figures' "
                     "legends; non-empty and distinct. Not set: the file's joint names."),
}
_URDF_BASE_KEYS = {
    "urdf": ("string", "", "The URDF file of the whole robot."),
    "link": ("string", "", "The base link (not set: the file's root link)."),
    "arm_roots": ("array of string", "", "Root links of the file's arms (not the base's)."),
    "locked": ("array of [string, float]", "rad or m", "`[joint, value]` for the base's movable joints."),
    "suspensions": ("array of [string, string]", "", "`[wheel, joint]`: the file's suspension joints."),
    "sha256": ("string", "", "The file's SHA-256, checked when given."),
}
_URDF_WHEELS = {
    "FR": ("string", "", "The file's prismatic suspension joint of the front-right wheel (along the base z)."),
    "FL": ("string", "", "Front-left, as FR."),
    "BR": ("string", "", "Back-right, as FR."),
    "BL": ("string", "", "Back-left, as FR."),
    "radius": ("float", "m", "Tire radius."),
    "width": ("float", "m", "Tire width (not set: 0.1 x radius)."),
}


def _robot_tables() -> list[TableDoc]:
    top = [KeyDoc(name, *_ROBOT_TOP[name][:2], _robot_default(name), _ROBOT_TOP[name][2])
           for name in init_fields(RobotParams)]
    top += [KeyDoc(name, typ, unit, None if name != "base_locked" else Prose("all at 0"), meaning)
            for name, (typ, unit, meaning) in _WHOLE_ROBOT.items()]
    tables = [TableDoc("robot", "[robot]", "Overrides of the paper's robot (`swmr.PAPER`): each table or key "
                       "given replaces that part, the rest stays the paper's (a standard manoeuvre starts from "
                       "the paper's robot on tire traction). `robot = \"paper\"` (the default) changes nothing. "
                       "Defaults below are the paper robot's.", tuple(top),
                       '[robot]\nname = "heavier"\ngravity = 9.81\ntraction = "paper"\n\n'
                       '[robot.base]\nmass = 20000.0\n')]
    examples = {
        "base": "mass = 18000.0\nsize = [6.0, 3.0, 1.0]\n"
                "inertia = [[15000.0, 0.0, 0.0], [0.0, 55500.0, 0.0], [0.0, 0.0, 67500.0]]\n",
        "wheel": "mass = 120.0\nradius = 0.55\nwidth = 0.4\n",
        "suspension": "stiffness = 6.0e5\ndamping = 1.5e4\nstroke = 0.3\nbump_stiffness = 6.0e6\n",
        "tire": "stiffness = 4.5e6\ndamping = 100.0\nlat_E = -1.0\nrolling_resistance = 0.01\n",
        "drive": 'torque_limit = 20000.0\ndriven = ["BR", "BL"]\nmax_steer = 0.5\n',
    }
    for section, cls in SECTIONS.items():
        meanings = _SECTION_KEYS[section]
        keys = tuple(KeyDoc(name, *meanings[name][:2], getattr(getattr(PAPER, section), name), meanings[name][2])
                     for name in init_fields(cls))
        header = f"[robot.{section}]"
        prefix = '[robot]\ntraction = "tire"\n\n' if section == "drive" else ""
        tables.append(TableDoc(f"robot.{section}", header, f"`swmr.params.{cls.__name__}`.", keys,
                               f"{prefix}{header}\n{examples[section]}"))
    arm_keys = tuple(KeyDoc(name, *_ARM_KEYS[name][:2], field_default(ArmParams, name)
                            if name in init_fields(ArmParams) else None, _ARM_KEYS[name][2])
                     for name in _ARM_KEYS)
    tables.append(TableDoc(
        "robot.arms", "[[robot.arms]]", "swmr's own serial arm (`swmr.params.ArmParams`): one table per arm, "
        "replacing the paper's arms (give all of them). All link frames are parallel to the mount at zero joint "
        "values.", arm_keys,
        '[robot]\n\n[[robot.arms]]\nname = "arm"\nmount = [1.0, 0.0, 0.5]\nlink_masses = [500.0, 300.0]\n'
        'link_lengths = [0.8, 2.0]\nhome = [0.0, 0.3]\n\n[[arms]]\nname = "arm"\ntimes_s = [0.0, 2.0]\n'
        'positions_deg = [[0, 17], [45, 30]]\n'))
    tables.append(TableDoc(
        "robot.arms[urdf]", "[[robot.arms]] from a URDF file", "An arm cut out of a URDF file "
        "(`swmr.urdf_arm.ArmSpec`), the subtree below `root` up to `tip`; the table has a `urdf` key (or "
        "`[robot] urdf` is given). See `scenarios/ur5_panda.toml`.",
        tuple(KeyDoc(name, *_URDF_ARM_KEYS[name][:2], field_default(ArmSpec, name), _URDF_ARM_KEYS[name][2])
              for name in init_fields(ArmSpec)),
        '[robot]\n\n[[robot.arms]]\nname = "ur5"\nurdf = "package://ur_description/urdf/ur5_robot.urdf"\n'
        'root = "base_link"\ntip = "tool0"\nmount = [0.5, -0.9, 0.5]\nmount_rpy = [0.0, 0.0, 0.0]\n'))
    tables.append(TableDoc(
        "robot.urdf_wheels", "[robot.urdf_wheels]", "With `[robot] urdf`: the wheels hang from the file's own "
        "suspension joints (each wheel is what hangs below its joint); springs and dampers from "
        "`[robot.suspension]`.",
        tuple(KeyDoc(name, typ, unit, REQUIRED if name != "width" else None, meaning)
              for name, (typ, unit, meaning) in _URDF_WHEELS.items()),
        '[robot]\nurdf = "vehicle.urdf"  # e.g. tests/urdf/vehicle.urdf\n\n'
        '[robot.urdf_wheels]\nFR = "sfr"\nFL = "sfl"\n'
        'BR = "sbr"\nBL = "sbl"\nradius = 0.1\n\n[robot.suspension]\nstiffness = 2.0e4\ndamping = 400.0\n'))
    tables.append(TableDoc(
        "robot.base[urdf]", "[robot.base] from a URDF file", "The base of a whole-robot URDF "
        "(`swmr.urdf_base.BaseSpec`) as a result's `robot.json` records it; in a scenario file, write "
        "`[robot] urdf`, `base_link`, `base_locked` instead.",
        tuple(KeyDoc(name, *_URDF_BASE_KEYS[name][:2], field_default(BaseSpec, name), _URDF_BASE_KEYS[name][2])
              for name in init_fields(BaseSpec)),
        '[robot]\narms = []\n\n[robot.base]\nurdf = "package://tiago_description/robots/tiago.urdf"\n'
        'link = "base_footprint"\n'))
    return tables


def _robot_default(name: str) -> Any:
    if name == "arms":
        return Prose("the paper's armR, armL")
    if name in SECTIONS:
        return Prose("the paper's")
    return getattr(PAPER, name)


def tables() -> list[TableDoc]:
    """Every table of the reference, in its order."""
    return [_top(), _base_points(), *_terrain_tables(), *_maneuver_tables(), *_speed_keeper_arms(), *_robot_tables()]


# --- coverage ------------------------------------------------------------------------------------


def loader_keys(schema: dict | None = None) -> set[str]:
    """Every key the loader accepts, as ``<table path>.<key>`` (paths as :attr:`TableDoc.path`).

    Args:
        schema: A :func:`swmr.scenario_file.schema_keys` dict (default: the loader's own).
    """
    schema = schema_keys() if schema is None else schema
    keys = {f"top.{k}" for k in schema["top"]}
    keys |= {f"terrain[{kind}].{k}" for kind, names in schema["terrain"].items() for k in names}
    keys |= {f"terrain.track.{k}" for k in schema["track"]}
    keys |= {f"maneuver[{kind}].{k}" for kind, names in schema["maneuver"].items() for k in {"kind", *names}}
    keys |= {f"robot.{k}" for k in init_fields(RobotParams)}
    keys |= {f"robot.{section}.{k}" for section, cls in SECTIONS.items() for k in init_fields(cls)}
    keys |= {f"robot.arms.{k}" for k in init_fields(ArmParams)}
    keys |= {f"robot.arms[urdf].{k}" for k in init_fields(ArmSpec)}
    keys |= {f"robot.base[urdf].{k}" for k in init_fields(BaseSpec)}
    keys |= {f"keeper.{k}" for k in init_fields(CourseKeeperParams)}
    return keys


def documented_keys(docs: Iterable[TableDoc] | None = None) -> set[str]:
    """Every key of the reference, as ``<table path>.<key>``."""
    docs = tables() if docs is None else docs
    out = set()
    for table in docs:
        out |= {f"{table.path}.{k.key}" for k in table.keys}
    return out


def undocumented(schema: dict | None = None) -> list[str]:
    """The keys the loader accepts (:func:`loader_keys` of ``schema``) that the reference does not
    describe, sorted; empty when the reference is complete."""
    return sorted(loader_keys(schema) - documented_keys())


# --- rendering -----------------------------------------------------------------------------------


def default_text(value: Any) -> str:
    """A default as the reference prints it: a TOML value in backticks, or words."""
    if isinstance(value, Prose):
        return str(value)
    if value is REQUIRED:
        return "*required*"
    if value is None:
        return "*not set*"
    return f"`{toml_value(value)}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _anchor(heading: str) -> str:
    """GitHub's anchor of a markdown heading: lower case, punctuation dropped, spaces to dashes."""
    kept = "".join(c for c in heading.lower() if c.isalnum() or c in " -_")
    return kept.replace(" ", "-")


def render() -> str:
    """The markdown of ``docs/scenario-reference.md``."""
    docs = tables()
    lines = [
        "# Scenario file reference",
        "",
        "<!-- Generated by `python -m swmr.scenario_reference > docs/scenario-reference.md` "
        "from the loader's schema (swmr/scenario_reference.py): do not edit by hand. -->",
        "",
        "A scenario is a TOML file (`swmr simulate <file.toml>`; `swmr.scenario_file.load_scenario`). "
        "Every key is optional unless its default says *required*; an unknown key, a value of the "
        "wrong type or out of range is refused with the file, the line and the key path. "
        "Times are in seconds and angles in degrees where the key's name says so (`_s`, `_deg`); "
        "everything else is SI. Types are TOML's: a `float` key also takes an integer. "
        "*Not set* means the key has no value by default: the meaning says what is used instead. "
        "`scenarios/` holds complete files (`paper.toml` is the paper's benchmark).",
        "",
        "Each example below is a whole scenario file (the rest at its defaults) that the loader reads; "
        "`tests/test_scenario_reference.py` loads every one and checks that every key the loader "
        "accepts is listed here.",
        "",
        "## Contents",
        "",
    ]
    lines += [f"- [{t.heading}](#{_anchor(t.heading)})" for t in docs]
    for table in docs:
        lines += ["", f"## {table.heading}", "", table.intro, "",
                  "| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
        for k in table.keys:
            lines.append(f"| `{k.key}` | {k.type} | {k.unit} | {_cell(default_text(k.default))} | {_cell(k.meaning)} |")
        lines += ["", "Example:", "", "```toml", table.example.rstrip("\n"), "```"]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Print the reference (``python -m swmr.scenario_reference > docs/scenario-reference.md``)."""
    print(render(), end="")


if __name__ == "__main__":
    main()
