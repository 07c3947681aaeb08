"""What the robot is asked to do: arm joint trajectories, forward speed, and
the :class:`Scenario` (robot + terrain + manoeuvre + duration).

Arm trajectories are rest-to-rest quintics between waypoints: position,
velocity and acceleration are continuous everywhere (zero velocity and
acceleration at each waypoint). The speed profile blends between waypoints
with the same quintic, and its integral (the reference position) is exact.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from swmr.errors import ParameterError
from swmr.forces import CourseKeeperParams
from swmr.params import PAPER, RobotParams
from swmr.terrain import Flat, PaperTerrain, Terrain


def _check_times(name: str, times) -> np.ndarray:
    t = np.asarray(times, dtype=float)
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
        p = np.asarray(self.positions, dtype=float)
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
        v = np.asarray(self.speeds, dtype=float)
        if v.shape != t.shape or not np.all(np.isfinite(v)):
            raise ParameterError("speed.speeds", self.speeds, f"must be {t.size} finite speeds [m/s]")
        if not math.isfinite(self.start_x):
            raise ParameterError("speed.start_x", self.start_x, "must be finite [m]")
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
    """Arm trajectories (by arm name), the speed profile and the course keeper.

    Arms without a trajectory hold their home posture.
    """

    arms: dict[str, QuinticTrajectory] = field(default_factory=dict)
    speed: SpeedProfile = field(default_factory=SpeedProfile)
    keeper: CourseKeeperParams = field(default_factory=CourseKeeperParams)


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
            and resolves the 35 Hz wheel mode (|lambda| dt = 1.1).
        output_dt: Time between output samples, [s] (a multiple of dt).
        prescribed_arms: True: arm joint motion is imposed exactly, torques come
            out (hybrid dynamics). False: arms are torque-driven by a computed-
            torque law that tracks the same trajectories.
    """

    name: str = "custom"
    robot: RobotParams = PAPER
    terrain: Terrain = field(default_factory=Flat)
    maneuver: Maneuver = field(default_factory=Maneuver)
    duration: float = 2.0
    dt: float = 5e-3
    output_dt: float = 1e-2
    prescribed_arms: bool = True

    def __post_init__(self):
        for name in ("duration", "dt", "output_dt"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "must be > 0 [s]")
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
