"""The tilt-table test: the standard static rollover test, on the model with its compliance.

A tilt table tilts the robot slowly about a horizontal axis until it starts to tip over. Here
the robot stands at a fixed pose (arms held), the table is tilted by ``theta`` in steps, and at
every tilt the static equilibrium is solved with the suspension and tire compliance; the tilt
at which the uphill wheels' tire forces reach 0 is found by bisection, and so is the tilt at
which each stability measure of :mod:`swmr.stability` (``stab_fa``, ``stab_mhs``,
``stab_margin``) reaches 0. The rigid-body estimate is ``atan(d / h)``: ``d`` the horizontal
distance from the CM to the downhill edge along the downhill direction (half the track in
roll, half the wheelbase in pitch, for a centred CM), ``h`` the CM height above the ground at
rest (the static stability factor ``SSF = d / h``).

Which model, and why. swmr's tire forces are vertical (world z) point forces at the ground
point below each wheel centre, without friction; the course keeper's FT / Ffric act at the same
points and play the ground's traction and lateral friction (:mod:`swmr.forces`).

- Tilting the ground under upright gravity would put the robot on a slope whose reactions are
  vertical lines through the wheel centres (not through the real contact patches on the
  slope): the tipping axis would sit at the height of the wheel centres instead of on the
  ground, and the robot would tip at ``atan(d / (h - r))``, some 9 deg late on the paper
  robot. That is an artefact of the vertical point contact on a slope, not a tilt table.
- So the table is the world frame here: the ground is level (:class:`~swmr.terrain.Flat` at
  0), the tire forces are normal to the table at the true contact points (below the wheel
  centres, since the table is level), and it is gravity that tilts:
  ``g = |g| (sin(theta) u - cos(theta) e_z)``, ``u`` the horizontal downhill direction, set in
  ``pin.Model.gravity`` of a private copy of the model. The along-table component of gravity is
  held by the course keeper (FT and Ffric, equal shares at the contact points), which is the
  table's friction: enough of it, as on a real tilt table (:data:`TABLE_FRICTION`; its PD law lets the robot shift by
  ``|g| sin(theta) / omega^2`` to build the force, which on level ground changes nothing). The
  heading moment Nn holds the yaw that an along-table force off the wheels' centroid would
  cause. These support forces act in the table's plane at the contact points: they have no
  moment about any edge of the support polygon, as a friction force at the contact patch.

The unknowns are the base position (x, y, z), roll, pitch, yaw and the four suspension travels
(ten), the residual the ten free accelerations at rest, solved by Newton's method with a
finite-difference Jacobian (as :func:`swmr.equilibrium.static_equilibrium`, which holds x, y and
yaw and so cannot carry a lateral gravity), continued from one tilt to the next. At
``theta = 0`` it is that function's equilibrium.

The measures are evaluated in the gravity frame: the table-frame state rotated about the tilt
axis by ``theta``, so that gravity is ``-|g| e_z`` there, with the unmodified robot (rotating the
robot and its ground together changes no measure). The state is at rest, so the net non-support
wrench is gravity at the system CM, plus the heading moment Nn (the keeper's FT / Ffric are
support, at the contact points).

Beyond the tipping tilt no static equilibrium exists (the uphill wheels lift and the robot
rotates about the downhill edge): the equilibrium branch ends there. Bisection on "an uphill wheel
still carries load" brackets that end; inside the bracket the uphill force's secant places its zero
(the force is smooth there, while Newton's finite differences straddle the tire's kink in the
last ~1e-3 deg). A measure that reaches 0 on the branch is located by bisection on its sign; a
measure still positive at the branch's end is continued past it along its secant over the
branch's last 0.02 deg, and the tilt where that line reaches 0 is reported (marked
``"extrapolated"``): a consistent measure reaches 0 where the branch ends, an inconsistent one is
reported late. A wheel that unloads before the onset (the far corner of a diagonal tilt) leaves
the robot on three wheels; Newton's method follows it there, and its lift-off tilt is reported.

What the compliance does, in this model (the hand statics of tests/test_tilt_table.py): the body
rolls towards the downhill side (about 4 deg at the onset on the paper robot), and since the
wheels roll with it (the suspension slides along the base z axis) and each contact point lies
below its wheel centre, the CM moves towards the downhill contacts by its height above the
downhill wheel centre times sin(roll); the springs unloaded by cos(theta) lift the CM; and the
friction, pulling each wheel along the rolled base's -z, jacks the suspensions. Together they
bring the onset 2.3 deg (roll) and 1.9 deg (pitch) below the rigid estimate on the paper robot.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from swmr.errors import EquilibriumNotFound, ParameterError
from swmr.frames import euler_xyz, rotation_from_euler_xyz
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.stability.measures import MEASURE_COLUMNS, stability_row

DIRECTIONS = {"roll": -90.0, "pitch": 0.0}
"""Named tilt directions: azimuth of the downhill direction in the robot frame [deg], from +x
towards +y. ``roll``: the right side (-y: FR, BR) downhill; ``pitch``: the front (+x: FR, FL)
downhill."""

MEASURES = MEASURE_COLUMNS
"""The stability measures whose zero crossing is found (columns of :func:`swmr.stability.stability_row`)."""

ANGLE_TOL_DEG = 1e-4
"""Bisection stops when the bracket is this narrow [deg] (1e-4 deg moves the CM by 3e-6 m over a
1.7 m height: far below any difference the tests look at)."""

_EDGE_WHEELS = {"FR-FL": ("FR", "FL"), "FL-BL": ("FL", "BL"), "BL-BR": ("BL", "BR"), "BR-FR": ("BR", "FR")}


@dataclass(frozen=True)
class TiltResult:
    """The outcome of :func:`tilt_table`.

    Attributes:
        direction: ``"roll"``, ``"pitch"`` or ``"<azimuth> deg"``.
        downhill_azimuth_deg: Azimuth of the downhill direction in the robot frame, from +x
            towards +y, [deg].
        edge: The downhill edge (the tip-over axis), named as in :mod:`swmr.stability`.
        uphill_wheels: The two wheels off that edge.
        angles_deg: Tilts at which the equilibrium was solved, increasing, ``(n,)`` [deg]
            (the sweep and the bisections' points).
        tire_forces: Tire forces at those tilts, ``(n, 4)`` [N], wheels FR, FL, BR, BL.
        measures: ``{"stab_fa", "stab_mhs", "stab_margin"}`` -> ``(n,)`` values at those tilts.
        stab_edge: Critical edge of the measures at each tilt, ``(n,)`` of str.
        base_roll_deg, base_pitch_deg: Base orientation relative to the table, ``(n,)`` [deg].
        tire_zero_deg: Tilt at which the uphill wheels' tire forces reach 0 (the last of the two),
            [deg]; NaN if the robot still stands at ``max_deg``.
        measure_zero_deg: Measure -> tilt at which it reaches 0, [deg] (NaN if it cannot be
            located: no tipping up to ``max_deg``, or the measure undefined on the branch).
        measure_zero_how: Measure -> ``"bisection"`` (reached 0 on the branch) or
            ``"extrapolated"`` (still positive at the branch's end; see the module) or ``""``.
        lift_off_deg: Wheel -> tilt at which its tire force reaches 0 before the onset (the robot
            then stands on three wheels; e.g. the far corner of a diagonal tilt), [deg], by
            bisection; only the wheels that lift before the onset.
        com_height: CM height above the ground at rest (tilt 0), [m].
        edge_distance: Horizontal distance from the CM at rest to the downhill edge, along the
            downhill direction, [m].
        rigid_deg: Rigid-body estimate ``atan(edge_distance / com_height)``, [deg].
    """

    direction: str
    downhill_azimuth_deg: float
    edge: str
    uphill_wheels: tuple[str, str]
    angles_deg: np.ndarray
    tire_forces: np.ndarray
    measures: dict[str, np.ndarray]
    stab_edge: np.ndarray
    base_roll_deg: np.ndarray
    base_pitch_deg: np.ndarray
    tire_zero_deg: float
    measure_zero_deg: dict[str, float]
    measure_zero_how: dict[str, str]
    lift_off_deg: dict[str, float]
    com_height: float
    edge_distance: float
    rigid_deg: float

    def table(self):
        """The tilts as a :class:`pandas.DataFrame`: ``tilt_deg``, ``tire_force_<wheel>`` [N],
        the three measures, ``stab_edge``, ``base_roll_deg``, ``base_pitch_deg``."""
        import pandas as pd

        cols = {"tilt_deg": self.angles_deg}
        cols.update({f"tire_force_{w}": self.tire_forces[:, i] for i, w in enumerate(WHEEL_NAMES)})
        cols.update({m: self.measures[m] for m in MEASURES})
        cols.update(stab_edge=self.stab_edge, base_roll_deg=self.base_roll_deg, base_pitch_deg=self.base_pitch_deg)
        return pd.DataFrame(cols)

    def summary(self) -> dict:
        """The angles as a JSON-ready dict (NaN as None)."""
        def num(x):
            return None if not math.isfinite(x) else float(x)

        return {
            "direction": self.direction,
            "downhill_azimuth_deg": self.downhill_azimuth_deg,
            "edge": self.edge,
            "uphill_wheels": list(self.uphill_wheels),
            "tire_zero_deg": num(self.tire_zero_deg),
            "measure_zero_deg": {m: num(v) for m, v in self.measure_zero_deg.items()},
            "measure_zero_how": dict(self.measure_zero_how),
            "lift_off_deg": {w: num(v) for w, v in self.lift_off_deg.items()},
            "com_height_m": self.com_height,
            "edge_distance_m": self.edge_distance,
            "rigid_deg": self.rigid_deg,
        }


def parse_direction(direction) -> tuple[str, float]:
    """``(label, downhill azimuth [deg])`` of ``"roll"``, ``"pitch"`` or a finite number of degrees.

    Raises:
        ParameterError: For anything else.
    """
    if isinstance(direction, str):
        key = direction.strip().lower()
        if key in DIRECTIONS:
            return key, DIRECTIONS[key]
        try:
            value = float(key)
        except ValueError:
            raise ParameterError("direction", direction, "must be 'roll', 'pitch' or an azimuth in degrees") from None
    elif isinstance(direction, (int, float)) and not isinstance(direction, bool):
        value = float(direction)
    else:
        raise ParameterError("direction", direction, "must be 'roll', 'pitch' or an azimuth in degrees")
    if not math.isfinite(value):
        raise ParameterError("direction", direction, "must be a finite azimuth [deg]")
    return f"{value:g} deg", value


def _arm_pose(params: RobotParams, arm_pose: Mapping[str, Sequence[float]] | None) -> dict[str, tuple]:
    """Joint values of every arm [rad or m]: ``arm_pose``'s, else the arm's home."""
    pose = {a.name: tuple(a.home) for a in params.arms}
    if arm_pose is None:
        return pose
    if not isinstance(arm_pose, Mapping):
        raise ParameterError("arm_pose", arm_pose, "must map arm names to joint values [rad or m]")
    for name, values in arm_pose.items():
        if name not in pose:
            raise ParameterError(f"arm_pose.{name}", values, f"is not an arm of the robot {sorted(pose)}")
        try:
            vals = tuple(float(v) for v in values)
        except (TypeError, ValueError):
            raise ParameterError(f"arm_pose.{name}", values, "must be a sequence of joint values [rad or m]") from None
        n = params.arm(name).n_joints
        if len(vals) != n or not all(math.isfinite(v) for v in vals):
            raise ParameterError(f"arm_pose.{name}", values, f"must be {n} finite joint values [rad or m]")
        pose[name] = vals
    return pose


def _check_range(step_deg: float, max_deg: float) -> tuple[float, float]:
    for name, value in (("step_deg", step_deg), ("max_deg", max_deg)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(name, value, "must be a finite number [deg]")
    if not 0.0 < max_deg < 90.0:
        raise ParameterError("max_deg", max_deg, "must be in (0, 90) [deg]")
    if not 0.0 < step_deg <= max_deg:
        raise ParameterError("step_deg", step_deg, f"must be in (0, max_deg = {max_deg}] [deg]")
    return float(step_deg), float(max_deg)


def _downhill_edge(points_xy: np.ndarray, com_xy: np.ndarray, u: np.ndarray) -> tuple[str, float]:
    """The edge of the wheels' polygon that the ray from ``com_xy`` along ``u`` crosses, and
    the ray's length to it [m]. ``points_xy``: contact points (4, 2) in WHEEL_NAMES order."""
    xy = dict(zip(WHEEL_NAMES, points_xy))
    best = ("", math.inf)
    for name, (a, b) in _EDGE_WHEELS.items():
        p, e = xy[a], xy[b] - xy[a]
        # com + t u = p + s e, t > 0, 0 <= s <= 1
        A = np.column_stack([u, -e])
        if abs(np.linalg.det(A)) < 1e-12:
            continue
        t, s = np.linalg.solve(A, p - com_xy)
        if t > 0.0 and -1e-12 <= s <= 1.0 + 1e-12 and t < best[1]:
            best = (name, float(t))
    if not best[0]:
        raise EquilibriumNotFound(f"the CM {com_xy.tolist()} m is not inside the wheels' polygon", residual=0.0)
    return best


TABLE_FRICTION = 1e12
"""Friction coefficient of the table's deck [-]: the wheels never slide (a tilt table has wheel stops
or a high-friction deck, so that it measures tipping, not sliding); the course keeper's per-wheel
cap of ``mu x load`` (:mod:`swmr.dynamics`) binds only on a wheel within 1e-7 N of lifting off
(a share of ~1e5 N over 1e12), so the wheels share the table's friction equally up to the tip.
With a road's 0.8 the paper robot would slide at atan(0.8) = 38.7 deg, before it tips."""


class _Table:
    """The robot on the tilt table: state from unknowns, equilibrium, forces, measures."""

    def __init__(self, robot, params: RobotParams, pose: dict[str, tuple], azimuth_deg: float):
        from swmr.dynamics import RobotDynamics
        from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
        from swmr.terrain import Flat

        self.robot = robot  # the caller's, gravity upright: for the measures
        self.table_robot = dataclasses.replace(robot, model=robot.model.copy())  # gravity tilted here
        arms = {name: QuinticTrajectory.hold(values) for name, values in pose.items()}
        scenario = Scenario(name="tilt_table", robot=params, terrain=Flat(0.0, mu=TABLE_FRICTION),
                            maneuver=Maneuver(arms=arms, speed=SpeedProfile.constant(0.0)))
        self.dyn = RobotDynamics(self.table_robot, scenario)
        self.g = params.gravity
        a = math.radians(azimuth_deg)
        self.u = np.array([math.cos(a), math.sin(a), 0.0])  # downhill, table frame
        self.axis = np.cross([0.0, 0.0, 1.0], self.u)  # rotating the table frame about it by theta makes g vertical
        self.pose = pose

    def gravity(self, theta: float) -> np.ndarray:
        """Gravity in the table frame at tilt ``theta`` [rad], [m/s^2]."""
        return self.g * (math.sin(theta) * self.u - math.cos(theta) * np.array([0.0, 0.0, 1.0]))

    def to_gravity_frame(self, theta: float) -> np.ndarray:
        """Rotation table frame -> gravity frame (gravity along -z there)."""
        return pin.AngleAxis(theta, self.axis).matrix()

    def state(self, x: np.ndarray):
        q = self.table_robot.home_configuration(tuple(x[:3]))
        q[3:7] = pin.Quaternion(rotation_from_euler_xyz(*x[3:6])).coeffs()
        q[self.dyn.iq_s] = x[6:10]
        for name, values in self.pose.items():
            q[self.table_robot.arms[name].idx_q] = values
        return q, np.zeros(self.table_robot.model.nv)

    def residual(self, x):
        q, v = self.state(x)
        return self.dyn.acceleration(0.0, q, v)[self.dyn.iv_free]

    def start(self) -> np.ndarray:
        """Unknowns of the base level, wheels at their static sink (Newton's start at tilt 0)."""
        p = self.table_robot.params
        sink = p.total_mass * p.gravity / (4 * p.tire.stiffness)
        z0 = p.wheel.radius - float(np.mean(np.array(p.wheel.positions)[:, 2])) - sink
        return np.array([0.0, 0.0, z0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    def solve(self, theta: float, x0: np.ndarray, tol: float = 1e-9):
        """Equilibrium unknowns at tilt ``theta`` [rad] from ``x0``, or None if Newton fails.

        ``tol`` [m/s^2, rad/s^2] on the free accelerations, as in static_equilibrium."""
        self.table_robot.model.gravity.linear = self.gravity(theta)
        x = np.array(x0, dtype=float)
        r = self.residual(x)
        self.last_residual = float(np.max(np.abs(r)))
        for _ in range(30):
            if not np.all(np.isfinite(r)):
                return None
            J = np.empty((len(r), len(x)))
            for k in range(len(x)):
                dx = np.zeros_like(x)
                dx[k] = 1e-7
                J[:, k] = (self.residual(x + dx) - self.residual(x - dx)) / 2e-7
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            x = x + step
            r = self.residual(x)
            self.last_residual = float(np.max(np.abs(r)))
            if np.max(np.abs(r)) < tol and np.max(np.abs(step)) < 1e-12 * (1.0 + np.max(np.abs(x))):
                return x
        return None

    def point(self, theta: float, x: np.ndarray) -> dict:
        """Tire forces, measures and base angles of the equilibrium ``x`` at tilt ``theta`` [rad]."""
        self.table_robot.model.gravity.linear = self.gravity(theta)
        q, v = self.state(x)
        ev = self.dyn.evaluate(0.0, q, v)
        roll, pitch, _ = euler_xyz(rotation_from_euler_xyz(*x[3:6]))
        out = {"theta": theta, "x": x, "tire": ev.tire.copy(), "roll": roll, "pitch": pitch,
               "contact": np.column_stack([ev.wheel_centre[:, :2], ev.ground])}
        R = self.to_gravity_frame(theta)
        qg = q.copy()
        qg[:3] = R @ q[:3]
        qg[3:7] = pin.Quaternion(R @ pin.Quaternion(q[3:7]).matrix()).coeffs()
        contact = out["contact"] @ R.T
        nn = ev.drive[2]  # the heading moment, about the table's z axis
        values = stability_row(self.robot, qg, v, ev.a, contact, ev.tire,
                               external_moment=tuple(R @ np.array([0.0, 0.0, nn])))
        out.update({m: float(values[m]) for m in MEASURES}, stab_edge=str(values["stab_edge"]))
        return out


def tilt_table(robot_or_params, *, direction="roll", arm_pose=None, step_deg: float = 1.0,
               max_deg: float = 80.0) -> TiltResult:
    """Tilt the table under the robot until it tips (see the module for the model).

    Args:
        robot_or_params: A :class:`swmr.model.Robot` (not modified) or :class:`~swmr.params.RobotParams`.
        direction: ``"roll"`` (right side downhill), ``"pitch"`` (front downhill) or the azimuth of
            the downhill direction in the robot frame [deg], from +x towards +y.
        arm_pose: ``{arm name: joint values [rad or m]}``; arms not named (or all, with None) at home.
        step_deg: Tilt step of the sweep [deg], before the bisections.
        max_deg: Largest tilt tried [deg], in (0, 90).

    Returns:
        A :class:`TiltResult`.

    Raises:
        ParameterError: A bad direction, arm pose, step or range (the message names it).
        EquilibriumNotFound: No rest at tilt 0, or the CM outside the wheels' polygon.
    """
    from swmr.model import Robot, build_robot

    if isinstance(robot_or_params, Robot):
        robot = robot_or_params
    elif isinstance(robot_or_params, RobotParams):
        robot = build_robot(robot_or_params)
    else:
        raise ParameterError("robot_or_params", type(robot_or_params).__name__, "must be a Robot or a RobotParams")
    params = robot.params
    label, azimuth = parse_direction(direction)
    step_deg, max_deg = _check_range(step_deg, max_deg)
    table = _Table(robot, params, _arm_pose(params, arm_pose), azimuth)

    x = table.solve(0.0, table.start())
    if x is None:
        worst = table.last_residual
        raise EquilibriumNotFound(f"tilt table: no static equilibrium at tilt 0 (level table): Newton's method "
                                  f"stopped at a residual of {worst:.3g} m/s^2", residual=worst)
    rest = table.point(0.0, x)
    if np.any(rest["tire"] <= 0.0):
        raise EquilibriumNotFound(f"tilt table: at tilt 0 the robot does not rest on four wheels (tire forces "
                                  f"{np.round(rest['tire'], 1).tolist()} N)", residual=0.0)
    q, _ = table.state(x)
    com = pin.centerOfMass(table.table_robot.model, table.dyn.data, q)
    com_height = float(com[2])  # the table's ground is at z = 0
    edge, distance = _downhill_edge(rest["contact"][:, :2], com[:2], table.u[:2])
    uphill = tuple(w for w in WHEEL_NAMES if w not in _EDGE_WHEELS[edge])
    up_idx = [WHEEL_NAMES.index(w) for w in uphill]

    def standing(p) -> bool:  # an uphill wheel still carries load
        return p is not None and bool(np.max(p["tire"][up_idx]) > 0.0)

    points = [rest]
    good, bad = rest, None
    n = math.floor(max_deg / step_deg + 1e-9)
    for k in range(1, n + 1):
        theta = math.radians(k * step_deg)
        xk = table.solve(theta, good["x"])
        p = table.point(theta, xk) if xk is not None else None
        if not standing(p):
            bad = theta
            break
        points.append(p)
        good = p
    tire_zero = math.nan
    if bad is not None:  # bisection on "an uphill wheel still loaded"
        lo, hi = good, bad
        while math.degrees(hi - lo["theta"]) > ANGLE_TOL_DEG:
            mid = 0.5 * (lo["theta"] + hi)
            xm = table.solve(mid, lo["x"])
            p = table.point(mid, xm) if xm is not None else None
            if standing(p):
                points.append(p)
                lo = p
            else:
                hi = mid
        points.sort(key=lambda p: p["theta"])
        # within the last bracket, the secant of the uphill force (smooth, nearly linear there)
        # places the crossing: Newton's finite differences straddle the tire's kink within ~1e-7 m
        # of lift-off, so the bisection's last steps may stop short
        tire_zero = _secant_zero(points, lambda p: float(np.max(p["tire"][up_idx])))
        if not lo["theta"] <= math.radians(tire_zero) <= hi + math.radians(0.01):
            tire_zero = math.degrees(0.5 * (lo["theta"] + hi))

    zero, how = {m: math.nan for m in MEASURES}, {m: "" for m in MEASURES}
    if bad is not None:
        points.sort(key=lambda p: p["theta"])
        for m in MEASURES:
            zero[m], how[m] = _measure_zero(table, points, m)
    points.sort(key=lambda p: p["theta"])
    lift_off = _lift_offs(table, points)
    points.sort(key=lambda p: p["theta"])
    return TiltResult(
        direction=label, downhill_azimuth_deg=azimuth, edge=edge, uphill_wheels=uphill,  # type: ignore[arg-type]
        angles_deg=np.degrees([p["theta"] for p in points]),
        tire_forces=np.array([p["tire"] for p in points]),
        measures={m: np.array([p[m] for p in points]) for m in MEASURES},
        stab_edge=np.array([p["stab_edge"] for p in points], dtype=object),
        base_roll_deg=np.degrees([p["roll"] for p in points]),
        base_pitch_deg=np.degrees([p["pitch"] for p in points]),
        tire_zero_deg=tire_zero, measure_zero_deg=zero, measure_zero_how=how, lift_off_deg=lift_off,
        com_height=com_height, edge_distance=distance, rigid_deg=math.degrees(math.atan2(distance, com_height)),
    )


def _lift_offs(table: _Table, points: list[dict]) -> dict[str, float]:
    """Wheel -> tilt [deg] at which its tire force reaches 0 on the branch ``points`` (sorted), by
    bisection on that wheel's force between the branch points that bracket it."""
    out = {}
    for i, w in enumerate(WHEEL_NAMES):
        for a, b in itertools.pairwise(points):
            if a["tire"][i] > 0.0 >= b["tire"][i]:
                lo, hi = a, b["theta"]
                while math.degrees(hi - lo["theta"]) > ANGLE_TOL_DEG:
                    mid = 0.5 * (lo["theta"] + hi)
                    xm = table.solve(mid, lo["x"])
                    p = table.point(mid, xm) if xm is not None else None
                    if p is not None and p["tire"][i] > 0.0:
                        lo = p
                    else:
                        hi = mid
                out[w] = math.degrees(0.5 * (lo["theta"] + hi))
                break
    return out


def _measure_zero(table: _Table, points: list[dict], m: str) -> tuple[float, str]:
    """Tilt [deg] where measure ``m`` reaches 0 along the equilibrium branch ``points`` (sorted),
    and how it was found (see the module); NaN if the measure is undefined on the branch."""
    values = [p[m] for p in points]
    if not all(math.isfinite(v) for v in values):
        return math.nan, ""
    for a, b in itertools.pairwise(points):
        if a[m] > 0.0 >= b[m]:  # reached 0 on the branch: bisection between equilibria
            lo, hi = a, b
            while math.degrees(hi["theta"] - lo["theta"]) > ANGLE_TOL_DEG:
                mid = 0.5 * (lo["theta"] + hi["theta"])
                xm = table.solve(mid, lo["x"])
                if xm is None:
                    return math.nan, ""
                p = table.point(mid, xm)
                if p[m] > 0.0:
                    lo = p
                else:
                    hi = p
            return math.degrees(0.5 * (lo["theta"] + hi["theta"])), "bisection"
    if values[0] <= 0.0:
        return 0.0, "bisection"
    return _secant_zero(points, lambda p: p[m]), "extrapolated"


def _secant_zero(points: list[dict], value) -> float:
    """Tilt [deg] where the secant of ``value(point)`` over the last >= 0.02 deg of the branch
    ``points`` (sorted) reaches 0; NaN if it does not fall there. 0.02 deg: long enough that the
    equilibria's residual (1e-9 of g) does not reach the slope, short enough that curvature does not."""
    b = points[-1]
    a = next((p for p in reversed(points) if math.degrees(b["theta"] - p["theta"]) >= 0.02), points[-2])
    slope = (value(b) - value(a)) / (b["theta"] - a["theta"])
    if not slope < 0.0:
        return math.nan
    return math.degrees(b["theta"] - value(b) / slope)


def plot_tilt(result: TiltResult, path) -> Path:
    """Tire forces [kN] and the measures (each divided by its value at tilt 0) against the tilt
    [deg], with the tire-force crossing and the rigid estimate marked; a PNG at ``path``."""
    from swmr.plots import new_figure, save_figure  # its own canvas: the user's pyplot backend is left alone

    path = Path(path)
    t = result.angles_deg
    fig = new_figure(8, 7)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for i, w in enumerate(WHEEL_NAMES):
        style = "--" if w in result.uphill_wheels else "-"
        ax1.plot(t, result.tire_forces[:, i] / 1e3, style, label=f"tire {w}" + (" (uphill)" if style == "--" else ""))
    ax1.set_ylabel("tire force [kN]")
    ax1.set_title(f"tilt table, {result.direction} (downhill edge {result.edge})")
    for m in MEASURES:
        v = result.measures[m]
        if np.isfinite(v[0]) and v[0] != 0.0:
            zero = result.measure_zero_deg[m]
            ax2.plot(t, v / v[0], label=f"{m} (0 at {zero:.3f} deg)" if math.isfinite(zero) else m)
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_ylabel("measure / its value at tilt 0 [-]")
    ax2.set_xlabel("tilt [deg]")
    for ax in (ax1, ax2):
        if math.isfinite(result.tire_zero_deg):
            ax.axvline(result.tire_zero_deg, color="r", lw=0.8, label=f"uphill tires 0: {result.tire_zero_deg:.3f} deg")
        ax.axvline(result.rigid_deg, color="gray", ls=":", label=f"rigid atan(d/h): {result.rigid_deg:.3f} deg")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return save_figure(fig, path, dpi=110)
