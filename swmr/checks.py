"""Physical plausibility of a run: checks of every recorded sample.

:class:`PlausibilityMonitor` is fed each recorded sample ``(t, q, v, Evaluation)``
by :func:`swmr.simulate.simulate`. A *hard* check that fails makes the run
physically meaningless from there on: :meth:`PlausibilityMonitor.observe`
returns a :class:`~swmr.errors.PhysicallyInvalid` and the run stops. A *soft*
finding is a warning on the summary. The checks (names as in ``summary.json``):

- ``base_overturned`` (hard): the base's z axis points below the horizontal,
  i.e. its world-z component ``R[2, 2] < 0``. With the paper's angles
  (``R = Rx(roll) Ry(pitch) Rz(yaw)``, :func:`swmr.frames.euler_xyz`)
  ``R[2, 2] = cos(roll) cos(pitch)``, and pitch is reported in [-90, 90] deg,
  so this is exactly "``|roll|`` or ``|pitch|`` past 90 deg" (a pitch past 90 deg
  shows up as a roll of ~180 deg in those angles). It is taken from the
  rotation, not the angles, because the angles are singular at pitch = +-90 deg
  (roll and yaw are then undefined) while ``R[2, 2]`` is not. Value: the tilt
  of the base z axis from the vertical, ``arccos(R[2, 2])`` [deg]; fails above 90.
- ``below_ground`` (hard): the base CM or a wheel centre below the ground
  under it (``terrain.height`` at its x, y). Value: the smallest clearance
  (height above the ground) of the base CM and the four wheel centres [m];
  fails below 0.
- ``suspension_stroke`` (soft): a suspension travel beyond the stroke
  (``|s| > RobotParams.suspension_stroke``: the bump stop is in contact).
  Value: the largest ``|s|`` [m]. ``intervals`` per wheel, timed as ``wheel_lift_off``'s, and
  ``extreme`` per wheel: the travel [m] of largest ``|s|`` beyond the stroke (sign: + compressed,
  - extended), None for a wheel that stayed within it. A travel that is not finite (NaN, inf: a
  diverging state) is not on the bump stop and is left out: it neither fails this check nor
  opens an interval, so the check fails exactly when some wheel has an interval. A state that is
  not finite is reported as such: :class:`~swmr.errors.SimulationDiverged` stops the run (its
  partial table's last row may be NaN), and a hard check fails on one that is observed.
- ``joint_limits`` (hard): an arm joint outside ``ArmParams.position_limits``.
  Value: the value of the joint that came closest to (or went furthest past) its
  limits, at that moment [rad or m, as the detail says].
- ``joint_rates`` (soft): an arm joint faster than its velocity limit or loaded beyond its effort
  limit (the URDF's ``<limit velocity= effort=>`` of an arm from a file; swmr's own arms have none).
  Value: the largest of ``|rate| / velocity limit`` and ``|torque| / effort limit`` [-]; warns > 1.
- ``wheel_lift_off`` (soft): a wheel with zero tire force (in the air).
  ``intervals`` per wheel: ``[t_start, t_end]`` with ``t_start`` the first sample
  in the air and ``t_end`` the first sample back on the ground (or the last
  sample of the run); durations are ``t_end - t_start``, to one sample's
  spacing. Value: the longest interval [s]. ``until_end``: the wheels still in the air at the
  last sample (their last interval ends there); ``suspension_stroke`` and ``suspension_pull``
  have the same key.
- ``suspension_pull`` (soft): a suspension in tension, its force (``preload + k s + C sdot``
  plus any bump stop, :func:`swmr.forces.suspension_forces`) negative: the spring-damper pulls
  the base down and the wheel up instead of holding the base up. ``intervals`` per wheel, timed as
  ``wheel_lift_off``'s, and ``extreme`` per wheel: the most negative force [N], None for a wheel
  never in tension. Value: the smallest suspension force of the run [N]; warns < 0.

All checks are evaluated at the recorded samples only (every ``output_dt``),
so a failure is timed to one sample. A non-finite value fails a hard check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swmr.errors import PhysicallyInvalid
from swmr.params import WHEEL_NAMES, is_prismatic
from swmr.terrain import TerrainOutOfBounds

CHECK_NAMES = ("base_overturned", "below_ground", "suspension_stroke", "joint_limits", "joint_rates", "wheel_lift_off",
               "suspension_pull")
"""The checks, in the order of :meth:`PlausibilityMonitor.entries`."""


@dataclass
class _Check:
    """The running state of one check: the worst sample so far and the first failure.

    ``key`` orders the samples (larger is worse; a NaN is the worst and stays),
    ``worst`` is the value reported for the worst sample.
    """

    name: str
    hard: bool
    key: float | None = None
    worst: float | None = None
    _detail: tuple = ()
    first_failure_t: float | None = None
    first_failure_detail: str = ""

    def update(self, key: float, value: float, detail, *args) -> None:
        """Keep this sample as the worst if ``key`` is the largest yet; ``detail(*args)`` says
        where (called only when the summary is made: formatting costs more than the check)."""
        if self.key is not None and (key <= self.key or self.key != self.key):  # a NaN key stays
            return
        self.key, self.worst, self._detail = key, value, (detail, args)

    @property
    def worst_detail(self) -> str:
        return self._detail[0](*self._detail[1]) if self._detail else ""

    def failed(self, t: float, detail: str) -> bool:
        """Record a failure at ``t`` [s]; True when it is the first."""
        if self.first_failure_t is not None:
            return False
        self.first_failure_t, self.first_failure_detail = t, detail
        return True

    def entry(self, unit_note: str, *, empty: str = "no samples observed") -> dict:
        ok = self.first_failure_t is None
        if self.key is None:
            detail = empty
        elif ok:
            detail = f"ok: {self.worst_detail}"
        else:
            detail = (f"first failed at t = {self.first_failure_t:.6g} s: {self.first_failure_detail}; "
                      f"worst: {self.worst_detail}")
        return {
            "name": self.name, "ok": ok, "hard": self.hard, "first_failure_t": self.first_failure_t,
            "value": self.worst, "detail": f"{detail} ({unit_note})",
        }  # fmt: skip


_POINTS = ("base CM",) + tuple(f"wheel centre {w}" for w in WHEEL_NAMES)


def _tilt_detail(tilt, t):
    return f"base z axis tilted {tilt:.4g} deg from the vertical at t = {t:.6g} s"


def _clearance_detail(k, clear, t):
    return f"{_POINTS[k]} {clear:.4g} m above the ground at t = {t:.6g} s"


def _pull_detail(k, force, t):
    return f"suspension force {force:.6g} N ({WHEEL_NAMES[k]}) at t = {t:.6g} s"


def _stroke_detail(k, s, t, stroke):
    side = "compressed" if s > 0 else "extended"
    return f"|travel| {abs(s):.4g} m ({WHEEL_NAMES[k]}, {side}) at t = {t:.6g} s, stroke {stroke:.4g} m"


class WheelEpisodes:
    """Per wheel, the time intervals during which a condition held, and its extreme value in them.

    The one implementation of the interval rule of this module (``wheel_lift_off``,
    ``suspension_stroke``, ``suspension_pull``, and :func:`intervals` of a recorded table). Fed one
    sample at a time (:meth:`observe`), an interval is ``[t_start, t_end]`` [s]: ``t_start`` the
    first sample where the condition holds, ``t_end`` the first sample where it no longer does (or
    the last sample seen, for one still open); its duration ``t_end - t_start`` is to one sample.
    The extreme is the value of largest ``key`` (see :meth:`observe`) over the samples in an interval.

    Args:
        names: The channels, in the order of :meth:`observe`'s lists (the wheels FR, FL, BR, BL
            unless given).
    """

    def __init__(self, names=WHEEL_NAMES):
        self.names = tuple(names)
        self.closed = {w: [] for w in self.names}
        self.start: dict[str, float | None] = {w: None for w in self.names}
        self.extreme: dict[str, tuple[float, float] | None] = {w: None for w in self.names}  # (key, value)
        self.open = 0  # channels with an open interval
        self.t_last: float | None = None

    def observe(self, t: float, holds, values, keys) -> None:
        """The sample at ``t`` [s]: per channel (in the order of ``names``) whether the condition
        ``holds``, the ``values`` to report and their ``keys`` (larger is more extreme)."""
        for i, w in enumerate(self.names):
            if holds[i]:
                if self.start[w] is None:
                    self.start[w] = t
                    self.open += 1
                best = self.extreme[w]
                if best is None or keys[i] > best[0]:
                    self.extreme[w] = (keys[i], values[i])
            elif self.start[w] is not None:
                self.closed[w].append([self.start[w], t])
                self.start[w] = None
                self.open -= 1
        self.t_last = t

    def seen(self, t: float) -> None:
        """A sample at ``t`` [s] where the condition holds for no channel, and none is open (nothing to do)."""
        self.t_last = t

    def intervals(self) -> dict[str, list[list[float]]]:
        """Per channel, its intervals ``[t_start, t_end]`` [s], the open one last (to the last sample)."""
        out = {}
        for w in self.names:
            out[w] = [list(iv) for iv in self.closed[w]]
            if self.start[w] is not None:
                out[w].append([self.start[w], self.t_last])
        return out

    def until_end(self) -> list[str]:
        """The channels whose last interval is still open at the last sample seen (the run ended in it)."""
        return [w for w in self.names if self.start[w] is not None]

    def extremes(self) -> dict[str, float | None]:
        """Per channel, the extreme value over its intervals, None for a channel with none."""
        return {w: (None if e is None else e[1]) for w, e in self.extreme.items()}


def intervals(t: np.ndarray, flag: np.ndarray) -> list[list[float]]:
    """The intervals ``[t_start, t_end]`` [s] during which ``flag`` holds in a recorded channel, timed
    as the checks time them (the rule of :class:`WheelEpisodes`): ``t_start`` the first sample in,
    ``t_end`` the first sample out, or the last sample ``t[-1]`` for an interval open at the end.

    E.g. ``intervals(df["t"], df["tire_force_FR"] == 0.0)`` is the ``wheel_lift_off`` check's
    ``intervals["FR"]`` of that run. Only the samples where ``flag`` changes are fed to the rule (the
    others change nothing), so a long table costs a numpy pass.

    Args:
        t: Sample times [s], shape ``(n,)``.
        flag: Whether the condition holds at each sample, shape ``(n,)`` (bool, or 0/1).

    Returns:
        The intervals in time order, as Python floats; ``[]`` when ``flag`` never holds.

    Raises:
        ValueError: ``t`` and ``flag`` not 1-D of one length.
    """
    t, flag = np.asarray(t, dtype=float), np.asarray(flag)
    if t.ndim != 1 or flag.shape != t.shape:
        raise ValueError(f"intervals: t and flag must be 1-D of one length, got shapes {t.shape} and {flag.shape}")
    flag = flag.astype(bool)
    if not flag.any():
        return []
    changes = np.flatnonzero(flag[1:] != flag[:-1]) + 1
    feed = np.concatenate(([0], changes)) if flag[0] else changes
    episodes = WheelEpisodes(names=("flag",))
    for k in feed.tolist():
        episodes.observe(float(t[k]), (bool(flag[k]),), (0.0,), (0.0,))
    episodes.seen(float(t[-1]))  # the samples after the last change change nothing but the last time
    return episodes.intervals()["flag"]


# --- the checks of one ordinary sample, compiled ---------------------------------------------------


def _scan_kernel(q, v, tau, centre, ground, kind, p, gx, gy, gz, idx, limits):
    """The values of the below_ground, joint_limits, suspension_stroke and joint_rates checks of one
    sample that passes them all (numba, compiled by :func:`_compiled_scan`; plain Python here).

    The same operations, in the same order, as :meth:`PlausibilityMonitor._below_ground`,
    ``_joints``, ``_stroke`` and ``_rates`` on a finite sample; the base CM's ground from
    :func:`swmr.compiled.terrain.height_slope` (the terrain's own ``height_and_slope``, to the bit),
    or ``p[0]`` for ``kind`` -1 (a terrain that does not pack: the caller asked it).

    Args:
        q, v: The state; tau: the arm torques ``(n,)`` (``Evaluation.tau_arm``).
        centre, ground: ``Evaluation.wheel_centre`` ``(4, 3)`` and ``Evaluation.ground`` ``(4,)`` [m].
        kind, p, gx, gy, gz: The packed terrain (:class:`swmr.compiled.terrain.PackedTerrain`).
        idx: ``[iq_arm (n), iv_arm (n), iq_s (4)]``; limits: ``(4, n)`` lower, upper, velocity and
            effort limits (``inf`` where none).

    Returns:
        ``(ok, k_clear, clear, k_joint, m_joint, x_joint, k_stroke, s_stroke, worst_rate, k_rate,
        torque)``: ``ok`` False when a value is not finite or a check fails, or a limit is 0 (the
        caller then runs the checks themselves, which say what); ``k_joint`` -2 without arm joints.
        The stroke (a soft limit) is the caller's to compare with ``s_stroke``.
    """
    bad = (False, 0, 0.0, 0, 0.0, 0.0, 0, 0.0, 0.0, 0, False)
    n = tau.shape[0]
    bx, by, bz = q[0], q[1], q[2]
    if not (math.isfinite(bx) and math.isfinite(by) and math.isfinite(bz)):
        return bad
    if kind < 0:
        base_ground = p[0]
    else:
        base_ground, _, _, status = _height_slope(kind, p, gx, gy, gz, bx, by)
        if status != 0:  # off a heightmap: the wheels are on it (or the step would have stopped)
            base_ground = -math.inf
    # below_ground: the smallest clearance, the first one on a tie
    k_clear, clear = 0, bz - base_ground
    if not clear >= 0.0:
        return bad
    for i in range(4):
        h = centre[i, 2] - ground[i]
        if not (h >= 0.0 and math.isfinite(h)):
            return bad
        if h < clear:
            k_clear, clear = i + 1, h
    # joint_limits: the joint closest to its limits (-1: every margin infinite)
    k_joint, m_joint, x_joint = -2, 0.0, 0.0
    if n > 0:
        k_joint, m_joint = -1, math.inf
        for i in range(n):
            x = q[idx[i]]
            if not math.isfinite(x):
                return bad
            lo, hi = x - limits[0, i], limits[1, i] - x
            mi = min(lo, hi)  # Python's min(lo, hi)
            if not mi >= 0.0:
                return bad
            if mi < m_joint:
                k_joint, m_joint = i, mi
        x_joint = q[idx[k_joint if k_joint >= 0 else n - 1]]
    # suspension_stroke: the largest |travel|, the first one on a tie
    k_stroke, s_stroke = 0, q[idx[2 * n]]
    for i in range(4):
        s = q[idx[2 * n + i]]
        if not math.isfinite(s):
            return bad
        if abs(s) > abs(s_stroke):
            k_stroke, s_stroke = i, s
    # joint_rates: the largest ratio to its limit, the rate before the torque of a joint
    worst, k_rate, torque = 0.0, 0, False
    for i in range(n):
        r, t = abs(v[idx[n + i]]), abs(tau[i])
        if not (math.isfinite(r) and math.isfinite(t)) or limits[2, i] == 0.0 or limits[3, i] == 0.0:
            return bad
        ratio = r / limits[2, i]
        if not ratio <= worst:
            worst, k_rate, torque = ratio, i, False
        ratio = t / limits[3, i]
        if not ratio <= worst:
            worst, k_rate, torque = ratio, i, True
    if not worst <= 1.0:
        return bad
    return True, k_clear, clear, k_joint, m_joint, x_joint, k_stroke, s_stroke, worst, k_rate, torque


_height_slope = None  # swmr.compiled.terrain.height_slope, once numba is imported
_SCAN = None


def _compiled_scan():
    """:func:`_scan_kernel` compiled by numba (cached in ``__pycache__``; numba and the compiled
    terrain are imported with the first monitor, not with swmr)."""
    global _SCAN, _height_slope
    if _SCAN is None:
        import numba

        from swmr.compiled.terrain import height_slope

        _height_slope = height_slope
        _SCAN = numba.njit(cache=True)(_scan_kernel)
    return _SCAN


class PlausibilityMonitor:
    """Runs the plausibility checks on the samples of one simulation.

    Args:
        dyn: The :class:`swmr.dynamics.RobotDynamics` being integrated (terrain,
            parameters, joint indices).
        compiled: Scan an ordinary sample (every check passed, every value finite) in one
            compiled kernel (:func:`_scan_kernel`), with the same values; a sample that fails a
            check, or holds a non-finite value, goes through the checks themselves. False: every
            sample through the checks (the readable reference, the same results).
    """

    def __init__(self, dyn, *, compiled: bool = True):
        params = dyn.params
        self.terrain = dyn.terrain
        self.iq_s = np.asarray(dyn.iq_s)
        self.stroke = float(params.suspension_stroke)
        self.iq_arm = np.asarray(dyn.iq_arm)  # public order: arms as in params, proximal first
        names, lower, upper, units = [], [], [], []
        for arm in params.arms:
            for j, (lo, hi) in enumerate(arm.position_limits):
                names.append(arm.joint_names[j])
                lower.append(lo)
                upper.append(hi)
                units.append("m" if is_prismatic(arm.joint_types[j]) else "rad")
        self.joint_names, self.units = names, units
        self.iv_arm = np.asarray(dyn.iv_arm)
        inf = (math.inf,)
        self._rate_limits = [float(x) for a in params.arms for x in getattr(a, "velocity_limits", inf * a.n_joints)]
        self._effort_limits = [float(x) for a in params.arms for x in getattr(a, "effort_limits", inf * a.n_joints)]
        self._lower, self._upper = [float(x) for x in lower], [float(x) for x in upper]
        self._checks = {
            "base_overturned": _Check("base_overturned", hard=True),
            "below_ground": _Check("below_ground", hard=True),
            "suspension_stroke": _Check("suspension_stroke", hard=False),
            "joint_limits": _Check("joint_limits", hard=True),
            "joint_rates": _Check("joint_rates", hard=False),
            "wheel_lift_off": _Check("wheel_lift_off", hard=False),
            "suspension_pull": _Check("suspension_pull", hard=False),
        }
        self._beyond_stroke = WheelEpisodes()  # |s| > stroke, extreme: the travel of largest |s|
        self._tension = WheelEpisodes()  # suspension force < 0, extreme: the most negative force
        self._air = WheelEpisodes()  # zero tire force (in the air)
        self._n = 0
        self._reported = False
        # the compiled scan of an ordinary sample (compiled=False: every sample through the checks)
        self._scan = _compiled_scan() if compiled else None
        from swmr.compiled.terrain import pack_terrain

        packed = pack_terrain(self.terrain) if compiled else None
        if packed is None:
            self._terrain_args = None
            self._axis_dummy, self._grid_dummy = np.array([0.0, 1.0]), np.zeros((2, 2))  # unused grid
        else:
            self._terrain_args = (packed.kind, packed.p, packed.gx, packed.gy, packed.gz)
        n = len(names)
        self._idx = np.concatenate((self.iq_arm, self.iv_arm, self.iq_s)).astype(np.int64) if n else np.asarray(self.iq_s, np.int64)
        self._limits = np.array([self._lower, self._upper, self._rate_limits, self._effort_limits], dtype=float).reshape(4, n)

    # --- one sample -------------------------------------------------------------------------------

    def observe(self, t: float, q: np.ndarray, v: np.ndarray, ev) -> PhysicallyInvalid | None:
        """Check the sample at time ``t`` [s], state ``(q, v)``, evaluation ``ev``.

        Returns:
            A :class:`~swmr.errors.PhysicallyInvalid` (``partial`` None: the caller
            fills it) the first time a hard check fails, naming the check, the time
            and the value; else None (also for later samples once one was returned).
        """
        t, q = float(t), np.asarray(q, dtype=float)
        if self._scan is None or not self._scanned(t, q, v, ev):
            first = [
                self._overturned(t, q),
                self._below_ground(t, q, ev),
                self._joints(t, q),
            ]
            self._stroke(t, q)
            self._rates(t, np.asarray(v, dtype=float), ev)
            self._stroke_episodes(t, q)
        else:  # every travel within the stroke (the scan says so)
            first = [self._overturned(t, q)]
            if self._beyond_stroke.open:
                self._stroke_episodes(t, q)
            else:
                self._beyond_stroke.seen(t)
        self._pull(t, ev)
        self._lift_off(t, ev)
        self._n += 1
        failed = next((f for f in first if f is not None), None)
        if failed is None or self._reported:
            return None
        self._reported = True
        name, value, detail = failed
        return PhysicallyInvalid(
            f"physically invalid at t = {t:.6g} s: {name}: {detail}", check=name, time=t, value=value
        )

    def _scanned(self, t, q, v, ev) -> bool:
        """The checks below_ground, joint_limits, suspension_stroke and joint_rates of a sample that
        passes them, from the compiled scan; False (nothing done) for any other sample."""
        as_c = np.ascontiguousarray
        centre, ground = as_c(ev.wheel_centre, dtype=float), as_c(ev.ground, dtype=float)
        if self._terrain_args is None:  # a terrain of the user's: asked here, as _below_ground does
            if not (math.isfinite(q[0]) and math.isfinite(q[1])):
                return False
            try:
                base = float(self.terrain.height_and_slope(np.array([q[0]]), np.array([q[1]]))[0][0])
            except TerrainOutOfBounds:
                base = -math.inf
            terrain = (-1, np.array([base]), self._axis_dummy, self._axis_dummy, self._grid_dummy)
        else:
            terrain = self._terrain_args
        ok, k_clear, clear, k_joint, m_joint, x_joint, k_stroke, s_stroke, worst, k_rate, torque = self._scan(
            as_c(q), as_c(v, dtype=float), as_c(ev.tau_arm, dtype=float), centre, ground, *terrain, self._idx,
            self._limits,
        )
        if not (ok and abs(s_stroke) <= self.stroke):  # the stroke: a soft finding, said by _stroke
            return False
        checks = self._checks
        c = checks["below_ground"]
        if c.key is None or -clear > c.key:  # as _Check.update decides (a NaN key stays)
            c.update(-clear, clear, _clearance_detail, k_clear, clear, t)
        if k_joint != -2:
            c = checks["joint_limits"]
            if c.key is None or -m_joint > c.key:
                c.update(-m_joint, x_joint, self._joint_detail, k_joint, x_joint, m_joint, t)
            c = checks["joint_rates"]
            if c.key is None or worst > c.key:
                c.update(worst, worst, self._rate_detail, k_rate, "torque" if torque else "rate", worst, t)
        c = checks["suspension_stroke"]
        if c.key is None or abs(s_stroke) > c.key:
            c.update(abs(s_stroke), abs(s_stroke), _stroke_detail, k_stroke, s_stroke, t, self.stroke)
        return True

    def _overturned(self, t, q):
        c = self._checks["base_overturned"]
        x, y, z, w = q[3:7].tolist()
        r22 = 1.0 - 2.0 * (x * x + y * y) / (x * x + y * y + z * z + w * w)  # world z of the base z axis
        tilt = math.degrees(math.acos(min(1.0, max(-1.0, r22)))) if math.isfinite(r22) else math.nan
        c.update(tilt, tilt, _tilt_detail, tilt, t)
        if not r22 >= 0.0:
            msg = f"the base z axis is tilted {tilt:.4g} deg from the vertical (> 90 deg: the base is upside down)"
            if c.failed(t, msg):
                return c.name, tilt, msg
        return None

    def _below_ground(self, t, q, ev):
        c = self._checks["below_ground"]
        bx, by, bz = q[:3].tolist()
        try:
            # the query that gives the wheels their ground (ev.ground): the same value, and fast
            base_ground = float(self.terrain.height_and_slope(np.array([bx]), np.array([by]))[0][0])
        except TerrainOutOfBounds:  # the wheels are on the map (or the step would have stopped)
            base_ground = -math.inf
        clear = [bz - base_ground]
        clear += [zc - g for zc, g in zip(ev.wheel_centre[:, 2].tolist(), np.asarray(ev.ground).tolist())]
        k = min(range(5), key=clear.__getitem__)
        bad = [i for i, h in enumerate(clear) if not h >= 0.0]  # NaN included
        if bad:
            k = bad[0]
        c.update(-clear[k], clear[k], _clearance_detail, k, clear[k], t)
        if bad:
            msg = f"the {_POINTS[k]} is {-clear[k]:.4g} m below the ground under it"
            if c.failed(t, msg):
                return c.name, clear[k], msg
        return None

    def _joints(self, t, q):
        c = self._checks["joint_limits"]
        if not self.joint_names:
            return None
        x = q[self.iq_arm].tolist()
        k, m = -1, math.inf
        for i, (xi, lo, hi) in enumerate(zip(x, self._lower, self._upper)):
            mi = min(xi - lo, hi - xi)
            if not mi >= 0.0:  # outside (or NaN): the first such joint
                k, m = i, mi
                break
            if mi < m:
                k, m = i, mi
        c.update(-m, x[k], self._joint_detail, k, x[k], m, t)
        if not m >= 0.0:
            msg = f"joint {self._joint_where(k, x[k])}: outside by {-m:.4g} {self.units[k]}"
            if c.failed(t, msg):
                return c.name, x[k], msg
        return None

    def _rates(self, t, v, ev):
        """The arm joints' rates and torques against their velocity and effort limits."""
        if not self.joint_names:
            return
        c = self._checks["joint_rates"]
        rates, torques = np.abs(v[self.iv_arm]).tolist(), np.abs(np.asarray(ev.tau_arm)).tolist()
        worst, k, what = 0.0, 0, "rate"
        for i, (r, tau, vl, el) in enumerate(zip(rates, torques, self._rate_limits, self._effort_limits)):
            for ratio, kind in ((r / vl, "rate"), (tau / el, "torque")):
                if not ratio <= worst:  # NaN included: it stays the worst
                    worst, k, what = ratio, i, kind
                    if math.isnan(ratio):
                        break
        c.update(worst, worst, self._rate_detail, k, what, worst, t)
        if not worst <= 1.0:
            c.failed(t, self._rate_detail(k, what, worst, t))

    def _rate_detail(self, k, what, ratio, t):
        limit = (self._rate_limits if what == "rate" else self._effort_limits)[k]
        unit = ("m/s" if self.units[k] == "m" else "rad/s") if what == "rate" else ("N" if self.units[k] == "m" else "N m")
        kind = "velocity" if what == "rate" else "effort"
        return f"joint {self.joint_names[k]}: |{what}| {ratio:.4g} x its {kind} limit {limit:.6g} {unit} at t = {t:.6g} s"

    def _joint_where(self, k, x):
        unit = self.units[k]
        return f"{self.joint_names[k]} = {x:.6g} {unit}, limits [{self._lower[k]:.6g}, {self._upper[k]:.6g}] {unit}"

    def _joint_detail(self, k, x, m, t):
        side = "outside" if not m >= 0.0 else "inside"
        return f"{self._joint_where(k, x)} at t = {t:.6g} s ({side} by {abs(m):.4g} {self.units[k]})"

    def _stroke(self, t, q):
        """The largest finite ``|travel|``; it fails where :meth:`_beyond_stroke_flags` holds for a wheel."""
        c = self._checks["suspension_stroke"]
        s = q[self.iq_s].tolist()
        finite = [i for i in range(4) if math.isfinite(s[i])]
        if not finite:  # a state that is not finite: the divergence's (or a hard check's) to report
            return
        k = max(finite, key=lambda i: abs(s[i]))
        worst = abs(s[k])
        c.update(worst, worst, _stroke_detail, k, s[k], t, self.stroke)
        if worst > self.stroke:
            c.failed(t, f"suspension {WHEEL_NAMES[k]} travel {s[k]:.4g} m beyond the stroke +-{self.stroke:.4g} m (bump stop)")

    def _beyond_stroke_flags(self, s: list[float]) -> list[bool]:
        """Per wheel, on its bump stop: a finite travel ``|s| > stroke`` (NaN or inf is not; see the module docstring)."""
        return [math.isfinite(x) and abs(x) > self.stroke for x in s]

    def _stroke_episodes(self, t, q):
        s = q[self.iq_s].tolist()
        self._beyond_stroke.observe(t, self._beyond_stroke_flags(s), s, [abs(x) for x in s])

    def _pull(self, t, ev):
        c = self._checks["suspension_pull"]
        force = np.asarray(ev.suspension, dtype=float).tolist()
        k = min(range(4), key=force.__getitem__)
        c.update(-force[k], force[k], _pull_detail, k, force[k], t)
        if not force[k] < 0.0 and not self._tension.open:
            self._tension.seen(t)
            return
        self._tension.observe(t, [f < 0.0 for f in force], force, [-f for f in force])
        if force[k] < 0.0:
            c.failed(t, f"suspension {WHEEL_NAMES[k]} in tension ({force[k]:.4g} N: it pulls the base down)")

    def _lift_off(self, t, ev):
        tire = np.asarray(ev.tire).tolist()
        air = self._air
        if not air.open and 0.0 not in tire:  # every wheel on the ground, as before: nothing to do
            air.seen(t)
            return
        in_air = [f == 0.0 for f in tire]
        for i, w in enumerate(WHEEL_NAMES):
            if in_air[i] and air.start[w] is None:  # a lift-off starts
                self._checks["wheel_lift_off"].failed(t, f"wheel {w} in the air (zero tire force)")
        air.observe(t, in_air, tire, tire)

    # --- the summary ------------------------------------------------------------------------------

    def intervals(self) -> dict[str, list[list[float]]]:
        """Per wheel, ``[t_start, t_end]`` [s] of each lift-off (see the module docstring)."""
        return self._air.intervals()

    def entries(self) -> list[dict]:
        """The ``checks`` list of ``summary.json``: one dict per check (see :data:`CHECK_NAMES`)."""
        c = self._checks
        out = [
            c["base_overturned"].entry("value: largest tilt of the base z axis from the vertical [deg], fails > 90"),
            c["below_ground"].entry("value: smallest clearance of the base CM and wheel centres above the ground [m], fails < 0"),
            {**c["suspension_stroke"].entry("value: largest |suspension travel| [m], warns > stroke"),
             "intervals": self._beyond_stroke.intervals(), "extreme": self._beyond_stroke.extremes(),
             "until_end": self._beyond_stroke.until_end()},
            c["joint_limits"].entry("value: the joint value closest to or furthest past its limits [rad or m]",
                                    empty="no arm joints" if self._n else "no samples observed"),
            c["joint_rates"].entry("value: largest |rate| / velocity limit or |torque| / effort limit [-], warns > 1",
                                   empty="no arm joints" if self._n else "no samples observed"),
        ]  # fmt: skip
        out.append(self._lift_off_entry())
        out.append({**c["suspension_pull"].entry("value: smallest suspension force [N], warns < 0 (tension)"),
                    "intervals": self._tension.intervals(), "extreme": self._tension.extremes(),
                    "until_end": self._tension.until_end()})
        return out

    def _lift_off_entry(self) -> dict:
        c = self._checks["wheel_lift_off"]
        in_air = self.intervals()
        durations = [t1 - t0 for ivs in in_air.values() for t0, t1 in ivs]
        ok = not durations
        if self._n == 0:
            detail = "no samples observed"
        elif ok:
            detail = "ok: all four tires carried load at every sample"
        else:
            parts = []
            for w, ivs in in_air.items():
                if ivs:
                    total = sum(t1 - t0 for t0, t1 in ivs)
                    t0, t1 = max(ivs, key=lambda iv: iv[1] - iv[0])
                    parts.append(f"{w}: {len(ivs)} lift-off(s), {total:.4g} s in all, longest {t1 - t0:.4g} s from t = {t0:.6g} s")
            detail = f"first at t = {c.first_failure_t:.6g} s; " + "; ".join(parts)
        return {
            "name": c.name, "ok": ok, "hard": False, "first_failure_t": c.first_failure_t,
            "value": max(durations) if durations else (0.0 if self._n else None),
            "detail": f"{detail} (value: longest time in the air [s], to one sample)",
            "intervals": in_air, "until_end": self._air.until_end(),
        }  # fmt: skip
