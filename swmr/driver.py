"""The driver of a robot on tire traction: a wheel-torque speed controller and a path follower.

Frames: world (z up). The driver sees the base CM's position ``(x, y)`` and heading ``yaw``
(the angle of the base x axis in the world x-y plane, ``atan2(R[1, 0], R[0, 0])``), the speed
of the base CM along that heading and the yaw rate about world z (:class:`DriverInputs`). It
is evaluated once per integration step, at the step start, and its command is held over the
step (zero-order hold); after the step :meth:`Driver.advance` integrates its PI error.

Speed (every steering kind). With ``e = v_ref - forward_speed`` and ``v_ref``, ``a_ref`` from
the :class:`swmr.maneuver.SpeedProfile`, each driven wheel gets

    T = clip(R m / n (a_ref + kp e + ki I), -T_max, T_max)        [N m]

``R`` the wheel radius [m], ``m`` the robot's total mass [kg], ``n`` the number of driven wheels,
``I`` the integral of ``e`` [m], ``T_max`` = :attr:`swmr.params.RobotParams.wheel_torque_limit`.
Anti-windup (conditional integration): ``I`` does not change over a step whose unclipped torque
is beyond the limit in the direction of the error. From ``coast_time`` on the drive torque is 0
(throttle released) and ``I`` is frozen; from ``brake_time`` on the wheels are locked
(``DriveCommand.locked``) and the torque is 0.

Path following: pure pursuit (R. C. Coulter, "Implementation of the Pure Pursuit Path Tracking
Algorithm", Carnegie Mellon University, CMU-RI-TR-92-01, 1992). The reference point is the rear
axle centre ``p``; it is projected on the path (arc length ``s``), the goal point ``g`` is the
path point at ``s + Ld``, ``Ld = max(lookahead_min, lookahead_time |v|)``, and the arc through
``p`` tangent to the heading and through ``g`` has the curvature

    kappa = 2 sin(alpha) / ``|g - p|``,      alpha = angle from the heading to g - p

(Coulter's eq. for the arc, ``kappa = 2 x / l^2``, with ``x = l sin(alpha)`` the goal's lateral
offset in the vehicle frame). A point on a circle of radius R sees kappa = 1/R exactly when the
goal lies on the circle.

- ``ackermann``: the bicycle (front axle centre) angle ``delta = atan(L kappa)``, ``L`` the
  wheelbase, clipped so that the inner wheel stays within ``+-drive.max_steer``
  (``|delta| <= atan(L tan(m) / (L + t/2 tan(m)))``, ``m = max_steer``, ``t`` the track); each
  front wheel turns by :func:`ackermann_angles` (Ackermann geometry: both front axles point at
  one turning centre on the rear axle line).
- ``skid``: no steer joints; a yaw-rate command ``r_cmd = v kappa`` and a yaw moment
  ``M = yaw_rate_gain m (t/2)^2 (r_cmd - r)`` [N m] (``t`` the track) added as opposite torques
  on the two sides: a driven wheel on side ``sigma`` (+1 left, -1 right) gets
  ``T - sigma M R / (n t / 2)`` (more forward force on the right turns the robot left), then the
  clip. With both sides driven alike the longitudinal forces ``T / R`` then give exactly the
  moment ``M`` about the base. The yaw term acts while coasting too (it steers).

A :class:`SteeringProgram` (open-loop, e.g. the fishhook) replaces the path follower: its
bicycle angle is the command (clipped to ``+-max_steer``; with skid steering it becomes
``r_cmd = v tan(delta) / L``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swmr import validate
from swmr.errors import ParameterError
from swmr.params import WHEEL_NAMES, RobotParams

MAX_PATH_POINTS = 1_000_000
"""Most vertices of a sampled path (16 MB; projecting a point on it costs ~10 ms)."""

_LEFT = np.array([-1.0, 1.0, -1.0, 1.0])
"""Side of each wheel FR, FL, BR, BL: +1 left (y > 0 in the base frame), -1 right."""


def wrap_angle(angle):
    """Angle(s) wrapped to [-pi, pi) [rad]."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def _optional_time(name: str, value) -> float | None:
    if value is None:
        return None
    return validate.finite(name, value, "[s]")


# --- the reference path -------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferencePath:
    """A path in the world x-y plane: a polyline, curves densely sampled.

    Before its first and after its last point the path goes on along its first and last
    segment (a straight line), so that :meth:`project` and :meth:`point_at` are defined
    everywhere. A path that crosses itself is ambiguous near the crossing (the nearest
    segment is taken); laps that lie on top of each other (a circle driven twice) are not.

    Attributes:
        points: The vertices ``((x, y), ...)``, at least two, consecutive points distinct, [m].
    """

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        p = validate.float_array("path.points", self.points, "[m]")
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
            raise ParameterError("path.points", _shape(self.points), "must be at least 2 points (x, y) [m]")
        if not np.all(np.isfinite(p)):
            bad = int(np.argwhere(~np.isfinite(p))[0, 0])
            raise ParameterError(f"path.points[{bad}]", tuple(p[bad]), "must be finite [m]")
        d = np.diff(p, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        if np.any(seg <= 0.0):
            k = int(np.argmax(seg <= 0.0))
            raise ParameterError(f"path.points[{k + 1}]", tuple(p[k + 1]), f"must differ from path.points[{k}]")
        object.__setattr__(self, "points", tuple((float(a), float(b)) for a, b in p))
        object.__setattr__(self, "_p", p)
        object.__setattr__(self, "_d", d)
        object.__setattr__(self, "_seg", seg)
        object.__setattr__(self, "_u", d / seg[:, None])
        object.__setattr__(self, "_s", np.concatenate(([0.0], np.cumsum(seg))))
        object.__setattr__(self, "_heading", np.arctan2(d[:, 1], d[:, 0]))

    # construction

    @classmethod
    def straight(cls, length: float, start=(0.0, 0.0), heading: float = 0.0) -> "ReferencePath":
        """A straight line of ``length`` [m] from ``start`` (x, y) [m] along ``heading`` [rad]."""
        length = validate.positive("path.length", length, "[m]")
        heading = validate.finite("path.heading", heading, "[rad]")
        x0, y0 = _point("path.start", start)
        return cls(((x0, y0), (x0 + length * math.cos(heading), y0 + length * math.sin(heading))))

    @classmethod
    def lead_in_circle(
        cls, radius: float, lead_in: float, *, turns: float = 1.0, left: bool = True,
        start=(0.0, 0.0), spacing: float = 0.25,
    ) -> "ReferencePath":
        """A straight lead-in along +x from ``start``, then a circle tangent to it.

        Args:
            radius: Circle radius [m].
            lead_in: Length of the straight before the circle [m] (> 0).
            turns: Laps of the circle (> 0); laps lie on top of each other.
            left: True: counter-clockwise (a left turn, centre at +y); False: clockwise.
            start: Start point (x, y) [m].
            spacing: Arc length between the circle's samples [m]; the chord deviates from
                the arc by at most ``spacing^2 / (8 radius)``.
        """
        radius = validate.positive("path.radius", radius, "[m]")
        lead_in = validate.positive("path.lead_in", lead_in, "[m]")
        turns = validate.positive("path.turns", turns, "[-]")
        left = validate.boolean("path.left", left)
        spacing = validate.positive("path.spacing", spacing, "[m]")
        x0, y0 = _point("path.start", start)
        n = max(8, math.ceil(2.0 * math.pi * radius * turns / spacing))
        if n > MAX_PATH_POINTS:
            raise ParameterError(
                "path.turns", turns, f"of a circle of radius {radius:g} m sampled every {spacing:g} m is {n:.3g} points, "
                f"more than {MAX_PATH_POINTS:.3g} (swmr.driver.MAX_PATH_POINTS)",
            )
        theta = np.linspace(0.0, 2.0 * math.pi * turns, n + 1)
        side = 1.0 if left else -1.0
        cx, cy = x0 + lead_in, y0 + side * radius
        xs = cx + radius * np.sin(theta)
        ys = cy - side * radius * np.cos(theta)
        pts = [(x0, y0)] + list(zip(xs.tolist(), ys.tolist()))
        return cls(tuple(pts))

    # queries

    @property
    def length(self) -> float:
        """Length of the polyline [m]."""
        return float(self._s[-1])

    def project(self, x: float, y: float) -> tuple[float, float, float]:
        """The nearest point of the path to ``(x, y)`` [m].

        Returns:
            ``(s, lateral_error, path_heading)``: the arc length of the nearest point [m]
            (< 0 before the start, > length past the end), the signed distance [m], positive
            when ``(x, y)`` is left of the path (the path's direction seen from above), and the
            path's heading there [rad].
        """
        rel = np.array([x, y]) - self._p[:-1]
        t = np.einsum("ij,ij->i", rel, self._d) / (self._seg * self._seg)
        lo = np.zeros_like(t)
        hi = np.ones_like(t)
        lo[0] = -np.inf  # the first and last segments extend beyond the path's ends
        hi[-1] = np.inf
        t = np.clip(t, lo, hi)
        foot = self._p[:-1] + t[:, None] * self._d
        dist2 = np.sum((np.array([x, y]) - foot) ** 2, axis=1)
        k = int(np.argmin(dist2))
        u = self._u[k]
        r = np.array([x, y]) - foot[k]
        lateral = float(u[0] * r[1] - u[1] * r[0])
        return float(self._s[k] + t[k] * self._seg[k]), lateral, float(self._heading[k])

    def _segment(self, s: float) -> int:
        return int(np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, self._seg.size - 1))

    def point_at(self, s: float) -> np.ndarray:
        """The path point at arc length ``s`` [m] (on the end lines beyond the ends), ``(2,)`` [m]."""
        k = self._segment(s)
        return self._p[k] + (s - self._s[k]) * self._u[k]

    def heading_at(self, s: float) -> float:
        """The path's heading at arc length ``s`` [m], [rad] (the segment's; its start's at a vertex)."""
        return float(self._heading[self._segment(s)])


def _point(name: str, value) -> tuple[float, float]:
    p = validate.float_array(name, value, "[m]")
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ParameterError(name, value, "must be a finite point (x, y) [m]")
    return float(p[0]), float(p[1])


def _shape(value) -> object:
    """The array shape of ``value`` (float_array has already refused ragged input)."""
    return np.asarray(value, dtype=float).shape


# --- open-loop steering ------------------------------------------------------------------------


@dataclass(frozen=True)
class SteeringProgram:
    """An open-loop steering angle: linear interpolation between waypoints, held outside.

    Attributes:
        times: Waypoint times, strictly increasing, [s].
        angles: Bicycle (front axle centre) road-wheel angle at each time, [rad], + = left.
    """

    times: tuple[float, ...]
    angles: tuple[float, ...]

    def __post_init__(self) -> None:
        t = validate.float_array("steering_program.times", self.times, "[s]")
        a = validate.float_array("steering_program.angles", self.angles, "[rad]")
        if t.ndim != 1 or t.size < 1:
            raise ParameterError("steering_program.times", self.times, "must be a non-empty list of times [s]")
        if not np.all(np.isfinite(t)):
            raise ParameterError("steering_program.times", self.times, "must be finite [s]")
        if np.any(np.diff(t) <= 0.0):
            raise ParameterError("steering_program.times", self.times, "must be strictly increasing [s]")
        if a.shape != t.shape:
            raise ParameterError("steering_program.angles", self.angles, f"must be {t.size} angles (one per time) [rad]")
        if not np.all(np.isfinite(a)) or np.any(np.abs(a) >= math.pi / 2):
            raise ParameterError("steering_program.angles", self.angles, "must be finite and within (-pi/2, pi/2) [rad]")
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "angles", tuple(a.tolist()))
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_a", a)

    def __call__(self, t: float) -> float:
        """The angle at time ``t`` [s], [rad]."""
        return float(np.interp(t, self._t, self._a))

    @classmethod
    def fishhook(
        cls, start: float, amplitude: float, rate: float, *, dwell: float = 0.25, hold: float = 3.0,
        left_first: bool = True,
    ) -> "SteeringProgram":
        """The NHTSA fishhook steering input (Fishhook Maneuver Test Procedure, NHTSA NCAP
        rollover resistance, Federal Register 68 FR 59250, Oct. 14, 2003): a ramp at ``rate``
        to ``amplitude``, a ``dwell`` there, a ramp at the same rate to ``-amplitude``, that
        angle held for ``hold``, then a ramp back to 0.

        NHTSA's Fishhook 1b ends the dwell when the roll rate falls below 1.5 deg/s; this is
        the open-loop form with a fixed dwell.

        Args:
            start: Time of the start of the first ramp [s].
            amplitude: Angle of the first turn, > 0 [rad] (bicycle road-wheel angle).
            rate: Road-wheel steering rate of the ramps, > 0 [rad/s].
            dwell: Time at ``amplitude`` before the reversal, >= 0 [s].
            hold: Time at ``-amplitude`` after the reversal, >= 0 [s].
            left_first: First turn to the left (+) or to the right.
        """
        start = validate.non_negative("fishhook.start", start, "[s]")
        amplitude = validate.positive("fishhook.amplitude", amplitude, "[rad]")
        rate = validate.positive("fishhook.rate", rate, "[rad/s]")
        dwell = validate.non_negative("fishhook.dwell", dwell, "[s]")
        hold = validate.non_negative("fishhook.hold", hold, "[s]")
        sign = 1.0 if validate.boolean("fishhook.left_first", left_first) else -1.0
        ramp = amplitude / rate
        times, angles = [start, start + ramp], [0.0, sign * amplitude]
        if dwell > 0.0:
            times.append(times[-1] + dwell)
            angles.append(sign * amplitude)
        times.append(times[-1] + 2.0 * ramp)
        angles.append(-sign * amplitude)
        if hold > 0.0:
            times.append(times[-1] + hold)
            angles.append(-sign * amplitude)
        times.append(times[-1] + ramp)
        angles.append(0.0)
        if not (math.isfinite(times[-1]) and all(b > a for a, b in zip(times, times[1:]))):
            raise ParameterError(
                "fishhook.rate", rate, f"gives ramps of {ramp:.3g} s from t = {start:g} s: the program's times "
                "must be finite and strictly increasing (raise the rate)",
            )
        return cls(tuple(times), tuple(angles))

    @property
    def end(self) -> float:
        """Time of the last waypoint [s]."""
        return float(self._t[-1])


# --- parameters, inputs, command -----------------------------------------------------------------


@dataclass(frozen=True)
class DriverParams:
    """Gains and the task of the driver (module docstring: the laws).

    The defaults make the paper's robot (27.4 t, wheel radius 0.5 m) track a speed profile
    with a time constant of about ``1 / speed_kp`` (the PI is a first-order loop on the
    speed error, with a well damped pole pair: ``kp^2 > 4 ki``), and a path at 5-20 m/s.

    Attributes:
        path: The path to follow; None: the line y = 0 along +x.
        steering_program: Open-loop steering; None: the path follower steers.
        lookahead_min: Shortest pure-pursuit lookahead distance [m].
        lookahead_time: Lookahead distance per unit speed [s]: ``Ld = max(min, time |v|)``.
        speed_kp: Proportional gain of the speed loop [1/s].
        speed_ki: Integral gain of the speed loop [1/s^2].
        yaw_rate_gain: Skid steering: yaw moment per yaw-rate error, per ``m (t/2)^2`` [1/s].
        coast_time: Time from which the drive torque is 0 (throttle released) [s]; None: never.
        brake_time: Time from which the wheels are locked [s]; None: never.
    """

    path: ReferencePath | None = None
    steering_program: SteeringProgram | None = None
    lookahead_min: float = 4.0  # [m]
    lookahead_time: float = 0.8  # [s]
    speed_kp: float = 1.5  # [1/s]
    speed_ki: float = 0.3  # [1/s^2]
    yaw_rate_gain: float = 5.0  # [1/s]
    coast_time: float | None = None
    brake_time: float | None = None

    def __post_init__(self) -> None:
        if self.path is not None and not isinstance(self.path, ReferencePath):
            raise ParameterError("driver.path", self.path, "must be a ReferencePath or None")
        if self.steering_program is not None and not isinstance(self.steering_program, SteeringProgram):
            raise ParameterError("driver.steering_program", self.steering_program, "must be a SteeringProgram or None")
        object.__setattr__(self, "lookahead_min", validate.positive("driver.lookahead_min", self.lookahead_min, "[m]"))
        object.__setattr__(
            self, "lookahead_time", validate.non_negative("driver.lookahead_time", self.lookahead_time, "[s]")
        )
        object.__setattr__(self, "speed_kp", validate.non_negative("driver.speed_kp", self.speed_kp, "[1/s]"))
        object.__setattr__(self, "speed_ki", validate.non_negative("driver.speed_ki", self.speed_ki, "[1/s^2]"))
        object.__setattr__(
            self, "yaw_rate_gain", validate.non_negative("driver.yaw_rate_gain", self.yaw_rate_gain, "[1/s]")
        )
        object.__setattr__(self, "coast_time", _optional_time("driver.coast_time", self.coast_time))
        object.__setattr__(self, "brake_time", _optional_time("driver.brake_time", self.brake_time))

    @property
    def reference_path(self) -> ReferencePath:
        """``path``, or the line y = 0 along +x."""
        return self.path if self.path is not None else _X_AXIS


_X_AXIS = ReferencePath(((0.0, 0.0), (1.0, 0.0)))
"""The default path: the x axis (a two-point path extends along its ends)."""


@dataclass(frozen=True)
class DriverInputs:
    """What the driver measures at the start of a step.

    Attributes:
        t: Time [s].
        x, y: Base CM position, world [m].
        yaw: Heading of the base x axis in the world x-y plane [rad].
        forward_speed: Base CM velocity along the heading (horizontal) [m/s].
        yaw_rate: Base angular velocity about world z [rad/s].
    """

    t: float
    x: float
    y: float
    yaw: float
    forward_speed: float
    yaw_rate: float

    def __post_init__(self) -> None:
        for name in ("t", "x", "y", "yaw", "forward_speed", "yaw_rate"):
            object.__setattr__(self, name, validate.number(f"inputs.{name}", getattr(self, name)))


@dataclass(frozen=True)
class DriveCommand:
    """What the driver commands for one step (held over it).

    Attributes:
        wheel_torque: Motor torque per wheel FR, FL, BR, BL about its axle, [N m], + drives
            the robot forward; 0 on undriven wheels and on locked wheels.
        steer_angle: Bicycle (front axle centre) steering angle [rad], + = left.
        steer_angles: Steering angle per wheel FR, FL, BR, BL [rad] (Ackermann; 0 unsteered).
        locked: True: the wheels are locked (braking).
    """

    wheel_torque: np.ndarray = field(default_factory=lambda: np.zeros(4))
    steer_angle: float = 0.0
    steer_angles: np.ndarray = field(default_factory=lambda: np.zeros(4))
    locked: bool = False


def ackermann_angles(delta: float, wheelbase: float, track: float) -> tuple[float, float]:
    """Road-wheel angles of the front wheels for the bicycle angle ``delta`` (Ackermann geometry).

    The turning centre lies on the rear axle line at ``R = L / tan(delta)`` left of the rear
    axle centre; each front wheel's axle points at it: ``tan(d_W) = L / (R - y_W)``, ``y_W =
    -+ t/2`` (FR right, FL left), i.e. ``d_W = atan2(L tan(delta), L - y_W tan(delta))`` (regular
    through delta = 0). For a left turn (delta > 0) the inner wheel is FL: ``d_FL > delta > d_FR``.

    Args:
        delta: Bicycle angle at the front axle centre [rad], ``|delta| < pi/2``, + = left.
        wheelbase: Front to rear axle L [m], > 0.
        track: Between the front wheels t [m], > 0.

    Returns:
        ``(d_FR, d_FL)`` [rad].
    """
    delta = validate.finite("delta", delta, "[rad]")
    if abs(delta) >= math.pi / 2:
        raise ParameterError("delta", delta, "must be within (-pi/2, pi/2) [rad]")
    L = validate.positive("wheelbase", wheelbase, "[m]")
    half = 0.5 * validate.positive("track", track, "[m]")
    tan_d = math.tan(delta)
    return math.atan2(L * tan_d, L + half * tan_d), math.atan2(L * tan_d, L - half * tan_d)


def max_bicycle_angle(robot: RobotParams) -> float:
    """Largest bicycle steering angle [rad] of ``robot``: with Ackermann steering the one whose
    inner wheel turns by ``drive.max_steer`` (``atan(L tan(m) / (L + t/2 tan(m)))``, wheelbase L,
    track t); with skid steering ``drive.max_steer`` itself."""
    m = robot.drive.max_steer
    if robot.steering == "skid":
        return m
    pos = np.array(robot.wheel.positions)
    L = float(0.5 * (pos[0, 0] + pos[1, 0]) - 0.5 * (pos[2, 0] + pos[3, 0]))
    t = float(pos[1, 1] - pos[0, 1])
    return math.atan(L * math.tan(m) / (L + 0.5 * t * math.tan(m)))


# --- the driver ----------------------------------------------------------------------------------


class Driver:
    """The speed controller and path follower (module docstring: the laws).

    :meth:`command` is a pure function of its inputs and the integrator state; call it once
    per step at the step start, hold the command over the step, then call :meth:`advance`
    with the same inputs and the step length.

    Args:
        params: Gains and task.
        robot: The robot (``traction = "tire"`` expected; its wheels, mass and drive).
        speed: The speed profile (``v_ref``, ``a_ref`` at ``t``).
    """

    def __init__(self, params: DriverParams, robot: RobotParams, speed) -> None:
        from swmr.maneuver import SpeedProfile  # maneuver imports this module

        if not isinstance(params, DriverParams):
            raise ParameterError("driver", params, "must be a DriverParams")
        if not isinstance(robot, RobotParams):
            raise ParameterError("robot", robot, "must be a RobotParams")
        if not isinstance(speed, SpeedProfile):
            raise ParameterError("speed", speed, "must be a SpeedProfile")
        self.params, self.robot, self.speed = params, robot, speed
        self.path = params.reference_path
        pos = np.array(robot.wheel.positions)  # base frame, FR, FL, BR, BL
        self.wheelbase = float(0.5 * (pos[0, 0] + pos[1, 0]) - 0.5 * (pos[2, 0] + pos[3, 0]))
        self.track = float(pos[1, 1] - pos[0, 1])
        if self.wheelbase <= 0 or self.track <= 0:
            raise ParameterError(
                "robot.wheel.positions", robot.wheel.positions,
                "must put FR/FL ahead of BR/BL and FL/BL left of FR/BR for the driver",
            )
        self.rear_axle = 0.5 * (pos[2, :2] + pos[3, :2])  # base frame (x, y) [m]
        self.driven = np.array([w in robot.drive.driven for w in WHEEL_NAMES], dtype=float)
        n = max(int(self.driven.sum()), 1)
        self.torque_per_accel = robot.wheel.radius * robot.total_mass / n  # [N m / (m/s^2)]
        self.torque_limit = robot.wheel_torque_limit
        self.skid = robot.steering == "skid"
        self.steered = np.array([w in robot.steered_wheels for w in WHEEL_NAMES])
        self.reset()

    def reset(self) -> None:
        """Zero the integrator (the start of a run)."""
        self.integral = 0.0  # [m]

    # the laws

    def _speed_torque(self, inputs: DriverInputs) -> tuple[float, float]:
        """Unclipped per-wheel speed torque [N m] and the speed error [m/s]."""
        _, v_ref, a_ref = self.speed(inputs.t)
        e = v_ref - inputs.forward_speed
        p = self.params
        return self.torque_per_accel * (a_ref + p.speed_kp * e + p.speed_ki * self.integral), e

    def _coasting(self, t: float) -> bool:
        p = self.params
        return (p.coast_time is not None and t >= p.coast_time) or self._locked(t)

    def _locked(self, t: float) -> bool:
        return self.params.brake_time is not None and t >= self.params.brake_time

    def curvature(self, inputs: DriverInputs) -> float:
        """Pure-pursuit curvature of the arc from the rear axle centre to the goal point [1/m]."""
        c, s_ = math.cos(inputs.yaw), math.sin(inputs.yaw)
        px = inputs.x + c * self.rear_axle[0] - s_ * self.rear_axle[1]
        py = inputs.y + s_ * self.rear_axle[0] + c * self.rear_axle[1]
        s, _, _ = self.path.project(px, py)
        ld = max(self.params.lookahead_min, self.params.lookahead_time * abs(inputs.forward_speed))
        gx, gy = self.path.point_at(s + ld)
        dx, dy = gx - px, gy - py
        dist = math.hypot(dx, dy)
        if dist == 0.0:
            return 0.0
        lateral = -s_ * dx + c * dy  # goal offset to the left, vehicle frame [m]
        return 2.0 * lateral / (dist * dist)  # = 2 sin(alpha) / dist

    @property
    def max_bicycle_angle(self) -> float:
        """Largest bicycle angle [rad] (:func:`max_bicycle_angle` of the robot)."""
        return max_bicycle_angle(self.robot)

    def steer_angle(self, inputs: DriverInputs) -> float:
        """Bicycle steering angle [rad] (the program's, or pure pursuit), clipped to
        :attr:`max_bicycle_angle` (every steered wheel within ``drive.max_steer``)."""
        prog = self.params.steering_program
        delta = prog(inputs.t) if prog is not None else math.atan(self.wheelbase * self.curvature(inputs))
        m = self.max_bicycle_angle
        return min(max(delta, -m), m)

    def command(self, inputs: DriverInputs) -> DriveCommand:
        """The command for the step starting at ``inputs.t``."""
        if not isinstance(inputs, DriverInputs):
            raise ParameterError("inputs", inputs, "must be a DriverInputs")
        locked = self._locked(inputs.t)
        delta = self.steer_angle(inputs)
        angles = np.zeros(4)
        torque = np.zeros(4)
        if not self._coasting(inputs.t):
            torque = np.full(4, self._speed_torque(inputs)[0])
        if self.skid:
            delta_cmd = delta
            if not locked:
                r_cmd = inputs.forward_speed * math.tan(delta_cmd) / self.wheelbase
                half = 0.5 * self.track
                moment = self.params.yaw_rate_gain * self.robot.total_mass * half * half * (r_cmd - inputs.yaw_rate)
                n = max(self.driven.sum(), 1.0)
                # more forward force on the right (y < 0) turns the robot left (a positive moment)
                torque = torque - _LEFT * moment * self.robot.wheel.radius / (n * half)
            delta = 0.0  # no steer joints
        elif self.steered.any():
            d_fr, d_fl = ackermann_angles(delta, self.wheelbase, self.track)
            angles[0], angles[1] = d_fr, d_fl
        torque = np.clip(torque, -self.torque_limit, self.torque_limit) * self.driven
        return DriveCommand(wheel_torque=torque, steer_angle=float(delta), steer_angles=angles, locked=locked)

    def advance(self, h: float, inputs: DriverInputs) -> None:
        """Integrate the speed error over a step of ``h`` [s] from ``inputs`` (explicit Euler:
        the error at the step start, as the command held over the step saw it), unless the
        throttle is released, the wheels are locked, or the torque is saturated in the
        direction of the error (anti-windup)."""
        h = validate.non_negative("h", h, "[s]")
        if self._coasting(inputs.t):
            return
        u, e = self._speed_torque(inputs)
        if (u > self.torque_limit and e > 0.0) or (u < -self.torque_limit and e < 0.0):
            return
        self.integral += h * e

    def path_errors(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """Lateral error [m] (+ = left of the path) and heading error ``yaw - path heading``
        wrapped to [-pi, pi) [rad] of the point ``(x, y)`` [m] heading ``yaw`` [rad]."""
        _, lateral, heading = self.path.project(x, y)
        return lateral, float(wrap_angle(yaw - heading))
