"""The manoeuvre's references in numba: the arms' quintic trajectories, the speed profile and
the course keeper, with the formulas of :mod:`swmr.maneuver` and :mod:`swmr.forces`."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def quintic(ts, ps, t):
    """Position, rate and acceleration at ``t`` [s] of one joint's rest-to-rest quintic through
    waypoints ``ps`` at times ``ts`` (:class:`swmr.maneuver.QuinticTrajectory`, one column);
    held still before the first and after the last waypoint."""
    n = ts.size
    if t <= ts[0] or n == 1:
        return ps[0], 0.0, 0.0
    if t >= ts[n - 1]:
        return ps[n - 1], 0.0, 0.0
    k = np.searchsorted(ts, t, side="right") - 1
    T = ts[k + 1] - ts[k]
    u = (t - ts[k]) / T
    dp = ps[k + 1] - ps[k]
    s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    sd = 30.0 * u * u * (1.0 - u) ** 2 / T
    sdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
    return ps[k] + s * dp, sd * dp, sdd * dp


@numba.njit(cache=True)
def speed_reference(ts, vs, start_x, t):
    """Reference x [m], speed [m/s] and acceleration [m/s^2] at ``t`` [s] of the speed profile
    through ``vs`` at times ``ts`` (:class:`swmr.maneuver.SpeedProfile`)."""
    if t <= ts[0]:
        return start_x + vs[0] * t, vs[0], 0.0
    x = start_x + vs[0] * ts[0]
    for k in range(ts.size - 1):
        T, dv = ts[k + 1] - ts[k], vs[k + 1] - vs[k]
        u = min((t - ts[k]) / T, 1.0)
        x += T * (vs[k] * u + dv * (2.5 * u**4 - 3.0 * u**5 + u**6))
        if u < 1.0:
            s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
            return x, vs[k] + s * dv, dv * 30.0 * u * u * (1.0 - u) ** 2 / T
    return x + vs[ts.size - 1] * (t - ts[ts.size - 1]), vs[ts.size - 1], 0.0


@numba.njit(cache=True)
def course_keeper(gains, x_ref, v_ref, a_ref, px, py, vwx, vwy, yaw, yaw_rate):
    """``(FT, Ffric, Nn)`` [N, N, N m] of :class:`swmr.forces.CourseKeeper`.

    ``gains``: ``[mass, yaw_inertia, speed_frequency, speed_damping, lateral_frequency,
    lateral_damping, heading_frequency, heading_damping]`` ([kg], [kg m^2], [rad/s], [-]);
    the base CM at (px, py) [m] moving at (vwx, vwy) [m/s] (world), heading ``yaw`` [rad],
    turning at ``yaw_rate`` [rad/s].
    """
    mass, inertia = gains[0], gains[1]
    c, s = math.cos(yaw), math.sin(yaw)
    along = c * vwx + s * vwy
    across = -s * vwx + c * vwy
    w, z = gains[2], gains[3]
    ft = mass * (a_ref + 2 * z * w * (v_ref - along) + w * w * (x_ref - px))
    w, z = gains[4], gains[5]
    ffric = mass * (-2 * z * w * across - w * w * py)
    w, z = gains[6], gains[7]
    nn = inertia * (-2 * z * w * yaw_rate - w * w * yaw)
    return ft, ffric, nn


def pack_trajectories(columns) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint trajectories as flat arrays for :func:`quintic`.

    Args:
        columns: Per joint, ``(trajectory, column)``: a :class:`swmr.maneuver.QuinticTrajectory`
            and the joint's column in it.

    Returns:
        ``(times, positions, offsets, counts)``: joint ``m``'s waypoints are
        ``times[offsets[m]:offsets[m] + counts[m]]`` [s] and the same slice of ``positions``.
    """
    times, positions, offsets, counts = [], [], [], []
    for traj, col in columns:
        offsets.append(len(times))
        counts.append(len(traj.times))
        times.extend(traj.times)
        positions.extend(row[col] for row in traj.positions)
    return (np.array(times, dtype=float), np.array(positions, dtype=float),
            np.array(offsets, dtype=np.int64), np.array(counts, dtype=np.int64))
