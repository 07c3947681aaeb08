"""What the robot is asked to do: arm joint trajectories, forward speed, and
the :class:`Scenario` (robot + terrain + manoeuvre + duration).

Arm trajectories are rest-to-rest quintics between waypoints: position,
velocity and acceleration are continuous everywhere (zero velocity and
acceleration at each waypoint). The speed profile blends between waypoints
with the same quintic, and its integral (the reference position) is exact.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from swmr import limits, validate
from swmr.driver import DriverParams
from swmr.errors import ParameterError
from swmr.forces import CourseKeeperParams
from swmr.params import PAPER, RobotParams
from swmr.terrain import Flat, PaperTerrain, Terrain

log = logging.getLogger(__name__)


def _check_times(name: str, times) -> np.ndarray:
    t = validate.float_array(name, times, "[s]")
    if t.ndim != 1 or t.size < 1:
        raise ParameterError(name, times, "must be a non-empty list of times [s]")
    if not np.all(np.isfinite(t)):
        raise ParameterError(name, times, "must be finite [s]")
    if np.any(np.diff(t) <= 0):
        raise ParameterError(name, times, "must be strictly increasing [s]")
    return t


@dataclass(frozen=True)
class QuinticTrajectory:
    """Rest-to-rest quintic interpolation of joint values through waypoints.

    Attributes:
        times: Waypoint times, strictly increasing, shape ``(n,)``, [s].
        positions: Joint values at the waypoints, shape ``(n, n_joints)``, [rad] or [m].
            Before the first and after the last waypoint the joints hold still.
    """

    times: tuple[float, ...]
    positions: tuple[tuple[float, ...], ...]

    def __post_init__(self):
        t = _check_times("times", self.times)
        p = validate.float_array("positions", self.positions)
        if p.ndim != 2 or p.shape[0] != t.size:
            raise ParameterError("positions", self.positions, f"must have {t.size} rows (one per time)")
        if not np.all(np.isfinite(p)):
            raise ParameterError("positions", self.positions, "must be finite")
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "positions", tuple(tuple(r) for r in p.tolist()))
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_p", p)

    @classmethod
    def hold(cls, values) -> "QuinticTrajectory":
        """Joints held at ``values`` for all time."""
        return cls(times=(0.0,), positions=(tuple(values),))

    @property
    def n_joints(self) -> int:
        return self._p.shape[1]

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at time ``t`` [s], each ``(n_joints,)``."""
        ts, ps = self._t, self._p
        if t <= ts[0] or ts.size == 1:
            return ps[0].copy(), np.zeros(self.n_joints), np.zeros(self.n_joints)
        if t >= ts[-1]:
            return ps[-1].copy(), np.zeros(self.n_joints), np.zeros(self.n_joints)
        k = int(np.searchsorted(ts, t, side="right")) - 1
        T = ts[k + 1] - ts[k]
        u = (t - ts[k]) / T
        dp = ps[k + 1] - ps[k]
        s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        sd = 30.0 * u * u * (1.0 - u) ** 2 / T
        sdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        return ps[k] + s * dp, sd * dp, sdd * dp

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at many times [s], each ``(len(times), n_joints)``."""
        t = np.asarray(times, dtype=float)
        ts, ps = self._t, self._p
        if ts.size == 1:
            n = (t.size, self.n_joints)
            return np.broadcast_to(ps[0], n).copy(), np.zeros(n), np.zeros(n)
        k = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 2)
        T = (ts[k + 1] - ts[k])[:, None]
        u = np.clip((t[:, None] - ts[k][:, None]) / T, 0.0, 1.0)
        dp = ps[k + 1] - ps[k]
        s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        sd = 30.0 * u * u * (1.0 - u) ** 2 / T
        sdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        return ps[k] + s * dp, sd * dp, sdd * dp


@dataclass(frozen=True)
class SpeedProfile:
    """Forward speed of the base CM along world x, blended between waypoints.

    Attributes:
        times: Waypoint times, strictly increasing, [s].
        speeds: Speed at each waypoint, [m/s].
        start_x: Reference x of the base CM at t = 0, [m].
    """

    times: tuple[float, ...] = (0.0,)
    speeds: tuple[float, ...] = (8.0,)
    start_x: float = 0.0

    def __post_init__(self):
        t = _check_times("speed.times", self.times)
        v = validate.float_array("speed.speeds", self.speeds, "[m/s]")
        if v.shape != t.shape or not np.all(np.isfinite(v)):
            raise ParameterError("speed.speeds", self.speeds, f"must be {t.size} finite speeds [m/s]")
        object.__setattr__(self, "start_x", validate.finite("speed.start_x", self.start_x, "[m]"))
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "speeds", tuple(v.tolist()))

    @classmethod
    def constant(cls, speed: float, start_x: float = 0.0) -> "SpeedProfile":
        return cls(times=(0.0,), speeds=(speed,), start_x=start_x)

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Reference position [m], speed [m/s] and acceleration [m/s^2] at ``t`` [s]."""
        ts, vs = self.times, self.speeds
        if t <= ts[0]:
            return self.start_x + vs[0] * t, vs[0], 0.0
        x = self.start_x + vs[0] * ts[0]
        for k in range(len(ts) - 1):
            T, dv = ts[k + 1] - ts[k], vs[k + 1] - vs[k]
            u = min((t - ts[k]) / T, 1.0)
            # integral over [0, u T] of v_k + dv (10u^3 - 15u^4 + 6u^5)
            x += T * (vs[k] * u + dv * (2.5 * u**4 - 3.0 * u**5 + u**6))
            if u < 1.0:
                s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
                return x, vs[k] + s * dv, dv * 30.0 * u * u * (1.0 - u) ** 2 / T
        return x + vs[-1] * (t - ts[-1]), vs[-1], 0.0


@dataclass(frozen=True)
class Maneuver:
    """Arm trajectories (by arm name), the speed profile, the course keeper and the driver.

    Arms without a trajectory hold their home posture. ``keeper`` drives a robot on the
    paper's traction; ``driver`` (:class:`swmr.driver.DriverParams`) one on tire traction
    (None: ``DriverParams()``, the line y = 0 at the speed profile). A paper-traction robot
    ignores ``driver``.
    """

    arms: dict[str, QuinticTrajectory] = field(default_factory=dict)
    speed: SpeedProfile = field(default_factory=SpeedProfile)
    keeper: CourseKeeperParams = field(default_factory=CourseKeeperParams)
    driver: DriverParams | None = None

    def __post_init__(self):
        if not isinstance(self.arms, dict):
            raise ParameterError("arms", self.arms, "must be a dict of arm name -> QuinticTrajectory")
        for name, traj in self.arms.items():
            if not isinstance(name, str):
                raise ParameterError("arms", name, "keys must be arm names (strings)")
            if not isinstance(traj, QuinticTrajectory):
                raise ParameterError(f"arms.{name}", traj, "must be a QuinticTrajectory")
        for key, cls in (("speed", SpeedProfile), ("keeper", CourseKeeperParams)):
            if not isinstance(getattr(self, key), cls):
                raise ParameterError(key, getattr(self, key), f"must be a {cls.__name__}")
        if self.driver is not None and not isinstance(self.driver, DriverParams):
            raise ParameterError("driver", self.driver, "must be a DriverParams (swmr.driver) or None")

    @property
    def driver_params(self) -> DriverParams:
        """``driver``, or the default driver (the line y = 0 at the speed profile)."""
        return self.driver if self.driver is not None else DriverParams()


def _paper_maneuver(robot: RobotParams) -> Maneuver:
    # assumption: the paper's Fig. 7 shows joints 2 and 3 rising; we take a rest-to-rest lift of the
    # shoulder by 30 deg and the elbow by 40 deg between t = 2 s and t = 6 s, waist held at home.
    arms = {}
    for arm in robot.arms:
        home = np.array(arm.home)
        lifted = home + np.array([0.0, math.radians(30.0), math.radians(40.0)])
        arms[arm.name] = QuinticTrajectory(
            times=(2.0, 6.0), positions=(tuple(home), tuple(lifted))
        )
    return Maneuver(arms=arms, speed=SpeedProfile.constant(8.0))  # paper: constant 8 m/s


@dataclass(frozen=True)
class Scenario:
    """Everything a simulation needs.

    Attributes:
        name: Used for the output folder.
        robot: Robot parameters.
        terrain: Ground surface.
        maneuver: Arm motion, speed and course keeper.
        duration: Simulated time, [s].
        dt: Integration step, [s]. The default 5 ms changes base height and angles
            of the paper manoeuvre by < 1e-8 m / rad against a step 10x smaller,
            and resolves the 35 Hz wheel mode (``|lambda| dt`` = 1.1). The largest step admitted
            comes from RK4's stability region for the stiffest mode
            (:func:`swmr.step_size.max_stable_step`: 8.97 ms for the paper robot, set by
            its bump stops).
        output_dt: Time between output samples, [s] (a multiple of dt).
        prescribed_arms: True: arm joint motion is imposed exactly, torques come
            out (hybrid dynamics). False: arms are torque-driven by a computed-
            torque law that tracks the same trajectories.
        base_points: Named points fixed to the base (e.g. a seat or a sensor): name -> its
            position ``(x, y, z)`` in the base frame from the base CM, [m]. Each adds the columns
            ``<name>_ax, <name>_ay, <name>_az``, its acceleration in the world [m/s^2]; a name
            must be an identifier whose columns clash with no other column of the table.
    """

    name: str = "custom"
    robot: RobotParams = PAPER
    terrain: Terrain = field(default_factory=Flat)
    maneuver: Maneuver = field(default_factory=Maneuver)
    duration: float = 2.0
    dt: float = 5e-3
    output_dt: float = 1e-2
    prescribed_arms: bool = True
    base_points: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    def __post_init__(self):
        _check_name(self.name)
        for key, cls in (("robot", RobotParams), ("maneuver", Maneuver)):
            if not isinstance(getattr(self, key), cls):
                raise ParameterError(key, getattr(self, key), f"must be a {cls.__name__}")
        if not isinstance(self.terrain, Terrain):
            raise ParameterError("terrain", self.terrain, "must be a terrain (swmr.terrain.Terrain)")
        object.__setattr__(self, "prescribed_arms", validate.boolean("prescribed_arms", self.prescribed_arms))
        object.__setattr__(self, "base_points", _checked_base_points(self.base_points, self.robot))
        for name in ("duration", "dt", "output_dt"):
            value = validate.number(name, getattr(self, name), "[s]")
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(name, getattr(self, name), "must be > 0 [s]")
            object.__setattr__(self, name, value)
        _check_step_count(self)
        ratio = self.output_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ParameterError("output_dt", self.output_dt, f"must be a multiple of dt = {self.dt} [s]")
        steps = self.duration / self.dt
        if abs(steps - round(steps)) > 1e-9 * max(steps, 1.0):
            raise ParameterError("duration", self.duration, f"must be a multiple of dt = {self.dt} [s]")
        known = set(self.robot.arm_names)
        for arm, traj in self.maneuver.arms.items():
            if arm not in known:
                raise ParameterError(f"maneuver.arms.{arm}", arm, f"is not an arm of the robot {sorted(known)}")
            n = self.robot.arm(arm).n_joints
            if traj.n_joints != n:
                raise ParameterError(f"maneuver.arms.{arm}", traj.n_joints, f"must give {n} joint values")
        _check_resolution(self)

    @classmethod
    def paper(cls) -> "Scenario":
        """The paper's benchmark manoeuvre (EQUATIONS.md section 1)."""
        return cls(
            name="paper",
            robot=PAPER,
            terrain=PaperTerrain(),
            maneuver=_paper_maneuver(PAPER),
            duration=8.0,  # assumption: long enough to cross the quintic and two waves
        )

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def arm_trajectory(self, arm: str) -> QuinticTrajectory:
        """The trajectory of ``arm``: the manoeuvre's, or holding its home posture."""
        if arm in self.maneuver.arms:
            return self.maneuver.arms[arm]
        return QuinticTrajectory.hold(self.robot.arm(arm).home)


# --- what a run can hold and what a step can resolve ----------------------------------------------


def _check_name(name) -> None:
    """Refuse a name that is not one safe path component (it names ``results/<name>/``)."""
    if not isinstance(name, str):
        raise ParameterError("name", name, "must be a string")
    problem = (
        "must not be empty" if not name else
        f"must be at most {limits.MAX_NAME_LENGTH} characters (swmr.limits.MAX_NAME_LENGTH)"
        if len(name) > limits.MAX_NAME_LENGTH or len(name.encode("utf-8", "replace")) > 255 else
        "must not contain '/' or '\\' (it names one folder)" if "/" in name or "\\" in name else
        "must not be '.' or '..'" if name in (".", "..") else
        "must not contain control characters (NUL, newline, ...)" if any(ord(c) < 32 or ord(c) == 127 for c in name) else
        "must not start with '-' (it would read as a command-line option)" if name.startswith("-") else
        "must not start with '.' (a hidden folder; swmr's temporary folders start with '.')"
        if name.startswith(".") else
        "must not start or end with white space" if name != name.strip() else
        None
    )
    if problem is not None:
        raise ParameterError("name", name, problem + ": the name is used as one folder under results/")


def _checked_base_points(points, robot: RobotParams) -> dict[str, tuple[float, float, float]]:
    """``points`` as a new dict name -> 3 floats [m], refused unless each name is an identifier
    whose columns ``<name>_ax/_ay/_az`` clash with no column of ``robot``'s table and each
    position is 3 finite numbers."""
    from swmr.result import contract_columns  # the table's columns (swmr.result imports this module's users)

    if not isinstance(points, dict):
        raise ParameterError("base_points", points, "must be a dict: name -> (x, y, z) in the base frame [m]")
    taken = contract_columns(robot.arm_names, [a.n_joints for a in robot.arms], robot.traction)
    out = {}
    for name, position in points.items():
        where = f"base_points.{name}"
        if not isinstance(name, str) or not name.isidentifier():
            raise ParameterError("base_points", name, "has a name that is not an identifier (letters, digits, _)")
        clash = [c for c in (f"{name}_ax", f"{name}_ay", f"{name}_az") if c in taken]
        if clash:
            raise ParameterError(where, name, f"names the column {clash[0]}, which the table already has")
        if isinstance(position, (str, bytes)) or not hasattr(position, "__len__") or len(position) != 3:
            raise ParameterError(where, position, "must be 3 numbers (x, y, z) in the base frame [m]")
        out[name] = tuple(validate.finite(f"{where}[{i}]", x, "[m]") for i, x in enumerate(position))
    return out


def _check_step_count(sc: "Scenario") -> None:
    """Refuse a dt below :data:`swmr.limits.MIN_DT`, more steps than :data:`swmr.limits.MAX_STEPS`
    and more output than :data:`swmr.limits.OUTPUT_MEMORY_BUDGET`, with the numbers."""
    if sc.dt < limits.MIN_DT:
        raise ParameterError(
            "dt", sc.dt, f"must be >= {limits.MIN_DT:g} s (swmr.limits.MIN_DT: below it RK4's error is round-off)"
        )
    steps = sc.duration / sc.dt
    if steps > limits.MAX_STEPS:
        hours = steps * limits.REFERENCE_STEP_TIME / 3600
        raise ParameterError(
            "duration", sc.duration,
            f"at dt = {sc.dt:g} s is {steps:.3g} steps, more than {limits.MAX_STEPS:.3g} (swmr.limits.MAX_STEPS: "
            f"{limits.MAX_RUN_WALL_TIME / 3600:g} h at {1e6 * limits.REFERENCE_STEP_TIME:g} us/step; this run would "
            f"take about {hours:.3g} h); shorten the duration or lengthen dt",
        )
    joints = sum(arm.n_joints for arm in sc.robot.arms)
    tire = sc.robot.traction == "tire"
    spin, steer = (4, len(sc.robot.steered_wheels)) if tire else (0, 0)
    row = limits.output_row_floats(11 + 2 * spin + steer + joints, 10 + spin + steer + joints, joints,
                                   len(sc.robot.arms), tire)
    samples = sc.duration / sc.output_dt + 1
    need = samples * row * 8 * limits.OUTPUT_COPIES
    if need > limits.OUTPUT_MEMORY_BUDGET:
        most = limits.OUTPUT_MEMORY_BUDGET / (row * 8 * limits.OUTPUT_COPIES)
        raise ParameterError(
            "output_dt", sc.output_dt,
            f"gives {samples:.3g} output samples of {row} values over {sc.duration:g} s, about {need / 1e9:.3g} GB "
            f"held in memory; at most {most:.3g} samples fit in {limits.OUTPUT_MEMORY_BUDGET / 1e9:g} GB "
            "(swmr.limits.OUTPUT_MEMORY_BUDGET): lengthen output_dt or shorten the duration",
        )


def _resolution(what: str, value, phrase: str, steps: float, needs, minimum: float, limit: str, warn: float) -> None:
    """Refuse below ``minimum`` steps, warn below ``warn``; ``phrase`` says what lasts ``steps``
    steps, ``needs(n)`` how to make it ``n`` steps, ``limit`` names the limit."""
    if steps < minimum:
        raise ParameterError(
            what, value, f"{phrase} only {steps:.3g} steps, fewer than {minimum:g} ({limit}): "
            f"the step cannot resolve it; {needs(minimum)}",
        )
    if steps < warn:
        log.warning(
            "%s = %r %s only %.3g steps (fewer than %g): resolved coarsely; %s", what, value, phrase, steps, warn, needs(warn)
        )


def _check_resolution(sc: "Scenario") -> None:
    """Terrain features a wheel crosses, and trajectory segments, that last too few steps."""
    top_speed = max(abs(v) for v in sc.maneuver.speed.speeds)
    travel = top_speed * sc.dt  # [m] a step at the top speed
    features = getattr(sc.terrain, "features", None)
    if travel > 0 and features is not None:
        for name, length in features():
            _resolution(
                f"terrain.{name}", length, "is crossed in", length / travel,
                lambda n, length=length: f"at the top speed {top_speed:g} m/s and dt = {sc.dt:g} s a step travels "
                f"{travel:.3g} m: make it at least {n * travel:.3g} m long, or dt at most {length / (n * top_speed):.3g} s",
                limits.MIN_FEATURE_STEPS, "swmr.limits.MIN_FEATURE_STEPS", limits.WARN_FEATURE_STEPS,
            )
    segments = [(f"maneuver.arms.{arm}.times", traj.times) for arm, traj in sc.maneuver.arms.items()]
    segments.append(("maneuver.speed.times", sc.maneuver.speed.times))
    for name, times in segments:
        if len(times) < 2:
            continue
        k = int(np.argmin(np.diff(times)))
        shortest = times[k + 1] - times[k]
        _resolution(
            name, list(times), "has a segment of", shortest / sc.dt,
            lambda n, k=k, shortest=shortest: f"its segment from {times[k]:g} s to {times[k + 1]:g} s lasts "
            f"{shortest:.3g} s at dt = {sc.dt:g} s: make it at least {n * sc.dt:.3g} s, or dt at most {shortest / n:.3g} s",
            limits.MIN_SEGMENT_STEPS, "swmr.limits.MIN_SEGMENT_STEPS", limits.WARN_SEGMENT_STEPS,
        )
