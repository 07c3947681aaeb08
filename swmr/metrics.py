"""Run metrics: the headline numbers of a design study, from any :class:`swmr.result.Result`.

:func:`run_metrics` returns a flat ``dict[str, float]`` (NaN where a metric is undefined); the
same numbers are in ``summary.json``'s ``metrics`` section (written by
:class:`swmr.result_writer.ResultWriter`, which feeds :class:`MetricsAccumulator` the blocks it
receives: the metrics are computed over the whole run without holding it, but for three
floats per sample kept for the ISO 2631-1 weighting). Wheels W in FR, FL, BR, BL; arms A by
name, joints j from 1. Samples with a NaN or inf (only the last row of a diverged run can hold
one) are left out of every metric. :func:`run_metrics` refuses a table without the tire-force
columns; the writer, which saves any table, gives NaN for the metrics of columns it lacks.

Keys, with units:

Tip-over stability (the ``stab_margin`` column, :mod:`swmr.stability`):

- ``min_stability_margin`` [-]: the smallest support-moment margin over the samples. Where one
  or two wheels carry load the margin is undefined (the support is a point or a line), and such
  a sample counts as 0: the robot is on the verge of tipping, or past it, never safely inside
  (so a run on two wheels for a while cannot show a healthy margin); samples with no wheel on
  the ground (airborne) are left out. NaN if no sample counts.
- ``min_stability_margin_t_s`` [s]: the time of that minimum (the first of equal minima).
- ``stability_undefined_time_s`` [s]: the time the margin is undefined: the number of samples
  with fewer than three wheels in contact times the sample interval.
- ``min_wheels_in_contact`` [-]: the fewest wheels carrying load at any sample.

Tire loads (the ``tire_force_W`` columns [N]: vertical, or along the terrain normal with tire traction):

- ``lowest_tire_load_N`` [N]: the smallest tire force of any wheel at any sample (0: a wheel lifted).
- ``static_tire_load_N_W`` [N]: the wheel's mean tire force over the run, taken as its static load.
- ``dlc_W`` [-]: the wheel's dynamic load coefficient, the standard deviation of its tire force over
  its static (mean) load: DLC = sigma(F) / mean(F), the coefficient of variation of the wheel load
  (Sweatman, ARRB Special Report 27, 1983; as used by Cole & Cebon, "Truck suspension design to
  minimize road damage", Proc. IMechE Part D 210, 1996: the RMS dynamic tyre force over the static
  one; the paper's own wording and equation number were not retrieved here).
- ``dlc_rms`` [-]: the largest ``dlc_W`` over the wheels (the RMS tire-load variation of the worst wheel).
- ``dlc_peak_W`` [-]: the wheel's largest deviation from its static load over that load,
  ``max |F - mean(F)| / mean(F)``; ``dlc_peak`` [-]: the largest over the wheels.
  (NaN for a wheel whose mean load is 0: it never touched.)

Lift-off:

- ``liftoff_time_s`` [s]: the time at least one wheel carries no load (``tire_force_W == 0``):
  samples with fewer than four wheels in contact times the sample interval ``(t[-1] - t[0]) / (n - 1)``.
- ``liftoff_time_s_W`` [s]: the same for each wheel alone (their sum exceeds ``liftoff_time_s`` when
  two wheels are up at once).

Suspension (the suspension joints' travel ``s = q[robot.suspension_idx_q]`` [m], positive up, 0 at the
preloaded rest position of :func:`swmr.forces.suspension_force`):

- ``peak_suspension_travel_m`` [m]: ``max |s|`` over wheels and samples; ``peak_suspension_travel_m_W`` per wheel.

Arms (the ``A_tau{j}`` [N m or N] and interaction-wrench columns ``A_f1_*`` [N], ``A_n1_*`` [N m]):

- ``peak_arm_torque_Nm`` [N m]: the largest ``|tau|`` of any arm joint (a prismatic joint's force [N]
  counts alike); ``peak_arm_torque_Nm_A_j`` per joint.
- ``peak_interaction_force_N`` [N], ``peak_interaction_moment_Nm`` [N m]: the largest Euclidean norm
  of the force and of the moment that the base exerts on an arm's first link; ``..._A`` per arm.
  (NaN for a robot without arms.)

Ride comfort, ISO 2631-1:1997 (:mod:`swmr.iso2631`), at ``point``:

- ``aw_x``, ``aw_y`` [m/s^2]: the Wd-weighted RMS of the point's acceleration along the base's x
  (forward) and y (left) axes; ``aw_z`` [m/s^2]: the Wk-weighted RMS along the base's z axis (up).
- ``aw_total`` [m/s^2]: the point vibration total value ``sqrt(aw_x^2 + aw_y^2 + aw_z^2)``
  (ISO 2631-1:1997 6.5, the vibration total value, with k = 1 on every axis: its comfort factors for
  the seat surface's translational axes, clause 8).
- The acceleration is the point's kinematic acceleration (gravity is not added: not an
  accelerometer's specific force), in the world frame ``a_p = a_o + alpha x r + omega x (omega x r)``,
  given by its components on the base's axes, which move with the rider as ISO 2631-1's
  basicentric axes do. With Pinocchio's local free-flyer convention (:mod:`swmr.frames`) those
  components are ``B_a_p = a_lin + w x v_lin + a_ang x r + w x (w x r)``, ``v = [v_lin; w]``,
  ``a = [a_lin; a_ang]`` the base part of ``v`` and ``a``, ``r`` the point in base coordinates.
- The record is weighted in the frequency domain at its own sample rate (100 Hz by default: the
  band up to 50 Hz, which holds the peaks of Wk and Wd; Table 3's 63 and 80 Hz bands, weighted 0.19
  and below, are outside it; see :mod:`swmr.iso2631`). A record whose
  samples are not uniformly spaced (to 1e-9 relative) is first interpolated linearly onto a
  uniform grid of as many samples. NaN with fewer than 2 samples.
- ``aw_band_hz`` [Hz]: the top of the weighted band, the record's Nyquist frequency ``fs / 2``
  (50 Hz at the default output rate; a coarser ``output_dt`` weights less of Wk's band, which
  peaks at 4-8 Hz and extends to 80 Hz in Table 3). Its bottom is the record's ``1 / T``.
"""

from __future__ import annotations

import math

import numpy as np

from swmr.errors import ParameterError
from swmr.params import WHEEL_NAMES


def _point(point) -> np.ndarray:
    if point is None:
        return np.zeros(3)
    try:
        r = np.asarray(point, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("point", point, "must be 3 coordinates in the base frame [m]") from None
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise ParameterError("point", point, "must be 3 finite coordinates in the base frame [m]")
    return r


class _Moments:
    """Count, mean and sum of squared deviations per column, combined over blocks (Chan et al. 1979)."""

    def __init__(self, width: int):
        self.n, self.mean, self.m2 = 0, np.zeros(width), np.zeros(width)

    def update(self, x: np.ndarray) -> None:
        nb = len(x)
        if not nb:
            return
        mb = x.mean(axis=0)
        m2b = ((x - mb) ** 2).sum(axis=0)
        n = self.n + nb
        delta = mb - self.mean
        self.mean = self.mean + delta * (nb / n)
        self.m2 = self.m2 + m2b + delta**2 * (self.n * nb / n)
        self.n = n


class MetricsAccumulator:
    """The run metrics (see the module docstring), fed block by block.

    Args:
        params: The robot's parameters (:class:`swmr.params.RobotParams`).
        point: The point of the ISO 2631-1 weighting, base-frame coordinates [m]; None: the base
            frame's origin (the base CM).
    """

    def __init__(self, params, *, point=None):
        from swmr.model import build_robot

        self.r = _point(point)
        robot = build_robot(params)
        self._iq_s = robot.suspension_idx_q
        self._arms = [(a.name, a.n_joints) for a in params.arms]
        self.n = 0
        self._t0 = self._t1 = None
        self._t: list[np.ndarray] = []
        self._acc: list[np.ndarray] = []
        self._margin = (math.inf, math.nan)
        self._undefined = 0
        self._margin_seen = False
        self._min_contact = math.inf
        self._lowest = math.inf
        self._tires_seen = False
        self._loads = _Moments(4)
        self._lo, self._hi = np.full(4, math.inf), np.full(4, -math.inf)
        self._any_up = 0
        self._up = np.zeros(4, dtype=np.int64)
        self._travel = np.zeros(4)
        self._tau: dict[str, float] = {}
        self._force: dict[str, float] = {}
        self._moment: dict[str, float] = {}

    def update(self, t, q, v, a, columns, table) -> None:
        """Add samples: ``t (n,)`` [s], ``q (n, nq)``, ``v, a (n, nv)`` and the float rows ``table``
        ``(n, len(columns))`` of the data-contract table (text columns as codes)."""
        t, q, v, a = (np.asarray(x, dtype=float) for x in (t, q, v, a))
        table = np.asarray(table, dtype=float)
        columns = list(columns)
        if not len(t):
            return
        col = {c: k for k, c in enumerate(columns)}
        need = [col[c] for c in columns if c not in ("stab_fa", "stab_mhs", "stab_margin", "stab_edge")]
        ok = (np.isfinite(t) & np.isfinite(q).all(axis=1) & np.isfinite(v).all(axis=1) & np.isfinite(a).all(axis=1)
              & np.isfinite(table[:, need]).all(axis=1))
        if not ok.all():
            t, q, v, a, table = t[ok], q[ok], v[ok], a[ok], table[ok]
            if not len(t):
                return
        if self._t0 is None:
            self._t0 = float(t[0])
        self._t1 = float(t[-1])
        self.n += len(t)
        # stability
        if "stab_margin" in col:
            self._margin_seen = True
            raw = table[:, col["stab_margin"]]
            m = raw
            tire_cols = [col.get(f"tire_force_{w}") for w in WHEEL_NAMES]
            if None not in tire_cols:  # on one or two wheels: no positive margin (see the module)
                n_down = (table[:, tire_cols] > 0.0).sum(axis=1)
                m = np.where(np.isnan(raw) & ((n_down == 1) | (n_down == 2)), 0.0, raw)
            good = ~np.isnan(m)
            if good.any():
                k = int(np.flatnonzero(good)[np.argmin(m[good])])
                if m[k] < self._margin[0]:
                    self._margin = (float(m[k]), float(t[k]))
            self._undefined += int(np.isnan(raw).sum())
        tire_cols = [f"tire_force_{w}" for w in WHEEL_NAMES]
        if all(c in col for c in tire_cols):  # a table without them (not the data contract): NaN metrics
            self._tires_seen = True
            tires = table[:, [col[c] for c in tire_cols]]
            contact = (tires > 0.0).sum(axis=1)
            self._min_contact = min(self._min_contact, float(contact.min()))
            self._lowest = min(self._lowest, float(tires.min()))
            self._loads.update(tires)
            self._lo, self._hi = np.minimum(self._lo, tires.min(axis=0)), np.maximum(self._hi, tires.max(axis=0))
            self._any_up += int((contact < 4).sum())
            self._up += (tires <= 0.0).sum(axis=0)
        self._travel = np.maximum(self._travel, np.abs(q[:, self._iq_s]).max(axis=0))
        for arm, nj in self._arms:
            for j in range(1, nj + 1):
                key, c = f"{arm}_{j}", f"{arm}_tau{j}"
                if c in col:
                    self._tau[key] = max(self._tau.get(key, 0.0), float(np.abs(table[:, col[c]]).max()))
            fc, nc = [f"{arm}_f1_{c}" for c in "xyz"], [f"{arm}_n1_{c}" for c in "xyz"]
            if all(c in col for c in fc + nc):
                f, n = table[:, [col[c] for c in fc]], table[:, [col[c] for c in nc]]
                self._force[arm] = max(self._force.get(arm, 0.0), float(np.sqrt((f**2).sum(axis=1)).max()))
                self._moment[arm] = max(self._moment.get(arm, 0.0), float(np.sqrt((n**2).sum(axis=1)).max()))
        # the point's acceleration, base axes
        vl, w, al, alpha = v[:, 0:3], v[:, 3:6], a[:, 0:3], a[:, 3:6]
        r = np.broadcast_to(self.r, vl.shape)
        acc = al + np.cross(w, vl) + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
        self._t.append(t.copy())
        self._acc.append(acc)

    def values(self) -> dict[str, float]:
        """The metrics of the samples given so far (see the module docstring)."""
        nan = math.nan
        out: dict[str, float] = {}
        n = self.n
        dt = (self._t1 - self._t0) / (n - 1) if n >= 2 else nan
        out["min_stability_margin"] = self._margin[0] if math.isfinite(self._margin[0]) else nan
        out["min_stability_margin_t_s"] = self._margin[1] if math.isfinite(self._margin[0]) else nan
        out["stability_undefined_time_s"] = self._undefined * dt if self._margin_seen else nan
        tires = n and self._tires_seen
        out["min_wheels_in_contact"] = self._min_contact if tires else nan
        out["lowest_tire_load_N"] = self._lowest if tires else nan
        mean = self._loads.mean if tires else np.full(4, nan)
        std = np.sqrt(self._loads.m2 / n) if tires else np.full(4, nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            dlc = np.where(mean > 0, std / mean, nan)
            peak = np.where(mean > 0, np.maximum(self._hi - mean, mean - self._lo) / mean, nan)
        for i, wname in enumerate(WHEEL_NAMES):
            out[f"static_tire_load_N_{wname}"] = float(mean[i])
            out[f"dlc_{wname}"] = float(dlc[i])
            out[f"dlc_peak_{wname}"] = float(peak[i])
        out["dlc_rms"] = float(np.nanmax(dlc)) if np.isfinite(dlc).any() else nan
        out["dlc_peak"] = float(np.nanmax(peak)) if np.isfinite(peak).any() else nan
        out["liftoff_time_s"] = self._any_up * dt if tires else nan
        for i, wname in enumerate(WHEEL_NAMES):
            out[f"liftoff_time_s_{wname}"] = float(self._up[i]) * dt if tires else nan
        out["peak_suspension_travel_m"] = float(self._travel.max()) if n else nan
        for i, wname in enumerate(WHEEL_NAMES):
            out[f"peak_suspension_travel_m_{wname}"] = float(self._travel[i]) if n else nan
        out["peak_arm_torque_Nm"] = max(self._tau.values()) if self._tau else nan
        for key, x in self._tau.items():
            out[f"peak_arm_torque_Nm_{key}"] = x
        out["peak_interaction_force_N"] = max(self._force.values()) if self._force else nan
        out["peak_interaction_moment_Nm"] = max(self._moment.values()) if self._moment else nan
        for arm in self._force:
            out[f"peak_interaction_force_N_{arm}"] = self._force[arm]
            out[f"peak_interaction_moment_Nm_{arm}"] = self._moment[arm]
        out.update(self._comfort())
        return {k: float(x) for k, x in out.items()}

    def _comfort(self) -> dict[str, float]:
        from swmr.iso2631 import weighted_rms

        keys = ("aw_x", "aw_y", "aw_z", "aw_total")
        if self.n < 2:
            return {**dict.fromkeys(keys, math.nan), "aw_band_hz": math.nan}
        t = np.concatenate(self._t)
        acc = np.concatenate(self._acc)
        n = len(t)
        grid = np.linspace(t[0], t[-1], n)
        if np.max(np.abs(t - grid)) > 1e-9 * max(abs(t[-1] - t[0]), 1e-300):
            acc = np.column_stack([np.interp(grid, t, acc[:, k]) for k in range(3)])
        fs = (n - 1) / (t[-1] - t[0])
        aw = [weighted_rms(acc[:, 0], fs, "Wd"), weighted_rms(acc[:, 1], fs, "Wd"), weighted_rms(acc[:, 2], fs, "Wk")]
        return {**dict(zip(keys, [*aw, math.sqrt(sum(x * x for x in aw))])), "aw_band_hz": fs / 2}


def run_metrics(result, *, point=None) -> dict[str, float]:
    """The run metrics of ``result`` (:class:`swmr.result.Result`); keys and units in the module docstring.

    Args:
        result: Any Result (from :func:`swmr.simulate.simulate` or :meth:`swmr.result.Result.load`).
        point: The ISO 2631-1 point, base-frame coordinates [m] (default: the base CM, the base frame's origin).

    Returns:
        ``{name: float}``, NaN where a metric is undefined.

    Raises:
        ParameterError: If ``point`` is not 3 finite numbers, or the table lacks a data-contract column.
    """
    from swmr import result_writer

    acc = MetricsAccumulator(result.params, point=point)
    columns = [str(c) for c in result.df.columns]
    missing = [c for c in (*(f"tire_force_{w}" for w in WHEEL_NAMES),) if c not in columns]
    if missing:
        raise ParameterError("result.df", missing, "are data-contract columns the metrics need")
    table = result_writer.float_table(result.df)
    block = result_writer.BLOCK  # the writer's blocks: summary.json's metrics are these to the bit
    for i in range(0, len(result.t), block):
        rows = slice(i, i + block)
        acc.update(result.t[rows], result.q[rows], result.v[rows], result.a[rows], columns, table[rows])
    return acc.values()


__all__ = ["MetricsAccumulator", "run_metrics"]
