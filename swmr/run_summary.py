"""The one-screen summary that ``swmr simulate`` prints, made from the summary dict alone.

The summary dict is ``summary.json`` (:meth:`swmr.result_writer.ResultWriter.summary`,
:meth:`swmr.result.Result.summary`): run facts, per-channel statistics (``channels``), the
tip-over ``stability`` section and the plausibility ``checks``. :func:`summary_text` reads
nothing else, so a result folder's summary prints the same later.

What it shows:

- heights and angles (base z, roll, pitch, yaw) as deviations from the static state. The static
  state is the run's first sample: :func:`swmr.simulate.simulate` starts every run from
  :func:`swmr.equilibrium.static_equilibrium` at t = 0 (unless the API caller gives an
  ``initial_state``; the CLI never does), and records that state as its first sample. Each of
  those rows names its static value;
- min, max, peak-to-peak (max - min) and ``rms dev`` of each channel: the RMS of the deviation
  ``x - x(t=0)`` from the static state (``rms_from_start``, summed directly by
  :class:`swmr.result_writer.ChannelStats`), in every row. The deviation rows give min and max
  from the static value too; the speed, force and moment rows give them absolute (a force's
  static load is in its min and max, its motion in peak-to-peak and ``rms dev``; the RMS of the
  absolute force would be the static load again). A summary written before ``rms_from_start``
  existed prints the RMS of ``x`` in a column labelled ``rms``;
- every value whose magnitude is below the channel's noise floor (:func:`noise_floor`) as 0;
- a warning line per wheel that left the ground, per suspension that reached its stroke (the bump
  stop), per suspension that pulled (its force in tension), from the checks of
  :mod:`swmr.checks`, and the other soft findings as they are: every failed soft check gives at
  least one warning line (its detail, when it lists no interval).
"""

from __future__ import annotations

import math
from pathlib import Path

from swmr.params import WHEEL_NAMES

RELATIVE_NOISE = 1e-9
"""The noise floor of a channel, relative to its physical scale (:func:`noise_floor`).

Rounding in float64 is 1.1e-16 of a value; the steps of a run add it up (a random walk, and the
solves amplify it by their conditioning). Measured on the paper robot at rest on flat ground for
20 s (4000 steps, ``tests.helpers.at_rest_scenario``): the base z moves by 2.2e-16 m (one ulp of its
1.285 m), a suspension force by 8e-10 N of its 66 kN (1.2e-14), and the roll, zero in exact
arithmetic (a symmetric robot), reads up to 4e-29 rad. This floor is five decades above such
noise, and three decades and more below what the summary is read for -- a 1 um height change of
a 1 m robot (1e-6), a 1 N force on a 60 kN tire (2e-5), a 1 mdeg roll (1.7e-5 rad). A channel that
is zero in exact arithmetic therefore prints 0, and a real small value does not.
"""

GRAVITY = 9.81
"""Gravity [m/s^2], only for the speed scale ``sqrt(g L)`` of :func:`quantity_scales` (the floor
needs an order of magnitude, not the robot's exact g)."""

_DEG = 180.0 / math.pi

DEVIATION_ROWS = (("base z", "base_z", 1.0, "m"), ("roll", "base_roll", _DEG, "deg"),
                  ("pitch", "base_pitch", _DEG, "deg"), ("yaw", "base_yaw", _DEG, "deg"))
"""The rows printed as deviations from the static state: (label, column, display factor, unit)."""

LISTED_INTERVALS = 3
"""At most this many intervals of one wheel are listed on its warning line (then a count)."""


def quantity_of(column: str) -> str:
    """The physical quantity of a table column, for its noise floor: ``"length"`` [m], ``"angle"``
    [rad], ``"speed"`` [m/s], ``"force"`` [N], ``"moment"`` [N m], else ``"other"``."""
    if column in ("base_roll", "base_pitch", "base_yaw", "path_heading_error") or column.startswith(
            ("slip_angle_", "steer_")) or column.endswith(("_tip_roll", "_tip_pitch", "_tip_yaw")):
        return "angle"
    if column in ("base_vx", "base_vy", "base_vz") or column.startswith("susp_rate_"):
        return "speed"
    if column.startswith(("susp_force_", "tire_force_", "tire_long_", "tire_lat_", "tire_normal_", "tire_F")) \
            or column in ("drive_FT", "drive_Ffric") or "_f1_" in column:
        return "force"
    if "_n1_" in column or column == "drive_Nn":
        return "moment"
    if column in ("base_x", "base_y", "base_z", "path_lateral_error") or column.startswith(
            ("wheel_z_", "terrain_", "susp_travel_", "tire_deflection_", "contact_x_", "contact_y_", "contact_z_")) \
            or column.endswith(("_tip_x", "_tip_y", "_tip_z")):
        return "length"
    return "other"


def _peak(stats: dict) -> float:
    p = stats.get("peak")
    return p if isinstance(p, (int, float)) and math.isfinite(p) else 0.0


def quantity_scales(channels: dict) -> dict[str, float]:
    """The physical scale of each quantity in a run, from its ``channels`` statistics:

    - length [m]: the largest height of the robot, ``|base_z|`` or ``|wheel_z_W|``: its size above
      the ground (with the ground's own height, whose rounding scales with it);
    - angle [rad]: 1 rad (a rotation's rounding is relative to a full radian, whatever the angle);
    - speed [m/s]: the largest ``|base_v*|``, at least ``sqrt(g L)`` (L the length scale: the speed
      of a fall through the robot's height, for a robot that stands still);
    - force [N]: the largest ``|force|`` of the run (the tire forces carry the weight: at rest
      their peak is at least a quarter of it);
    - moment [N m]: the largest ``|moment|``, at least the force scale times the length scale.
    """
    def largest(pred):
        return max((_peak(s) for c, s in channels.items() if pred(c)), default=0.0)

    length = largest(lambda c: c == "base_z" or c.startswith("wheel_z_"))
    force = largest(lambda c: quantity_of(c) == "force")
    return {"length": length, "angle": 1.0,
            "speed": max(largest(lambda c: c in ("base_vx", "base_vy", "base_vz")), math.sqrt(GRAVITY * length)),
            "force": force, "moment": max(largest(lambda c: quantity_of(c) == "moment"), force * length)}


def noise_floor(column: str, channels: dict, scales: dict | None = None) -> float:
    """The magnitude below which a value of ``column`` (and of its deviations) is rounding noise,
    in the column's unit: :data:`RELATIVE_NOISE` times the larger of the channel's own peak and
    the physical scale of its quantity (:func:`quantity_scales`).

    The channel's own peak bounds its rounding (a value's rounding is relative to it); the
    quantity's scale is the floor of a channel that is zero in exact arithmetic, whose own peak is
    rounding itself. A quantity without a scale (``"other"``) uses the channel's peak alone.
    """
    scales = quantity_scales(channels) if scales is None else scales
    own = _peak(channels.get(column, {}))
    return RELATIVE_NOISE * max(own, scales.get(quantity_of(column), 0.0))


def shown(x, floor: float, factor: float = 1.0) -> str:
    """``x * factor`` to 4 significant digits, ``0`` when ``|x|`` is below ``floor``, ``nan`` for
    None or NaN (a null of summary.json)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "nan"
    if abs(x) < floor or x == 0:
        return "0"
    return f"{x * factor:.4g}"


def deviation_stats(stats: dict) -> tuple[float, float | None, float | None, float] | None:
    """``(static, min - static, max - static, rms of x - static)`` of a channel, the static value its
    ``start``; None for a summary without ``start`` (written before the key existed). A value that
    is None (a NaN of a diverged run, null in summary.json) stays None."""
    if "start" not in stats or "rms_from_start" not in stats:
        return None
    start, rms = stats["start"], stats["rms_from_start"]  # None: a NaN of the run (printed nan)
    lo, hi = stats.get("min"), stats.get("max")
    if start is None:
        return None, None, None, rms
    return start, (None if lo is None else lo - start), (None if hi is None else hi - start), rms


def _error_line(est: dict | None) -> list[str]:
    """The estimated integration error (:mod:`swmr.step_size`), as one line; none without it."""
    if not est or est.get("local_position_m") is None:  # JSON null: no step observed
        return []
    return [(f"estimated error (step doubling every {est['every']} steps): {est['local_position_m']:.2g} m, "
             f"{est['local_attitude_rad']:.2g} rad per step at most; bound {est['position_m']:.2g} m, "
             f"{est['attitude_rad']:.2g} rad")]


def _engine_text(summary: dict) -> str:
    """Which engine ran (swmr.simulate's ``engine``), why not the compiled one, what its kernels' first use cost."""
    engine = summary.get("engine", "python")
    if summary.get("engine_note"):
        return f"{engine} engine ({summary['engine_note']})"
    compiled = summary.get("compile_seconds") or 0.0
    return f"{engine} engine" + (f" (its kernels' first use {compiled:.1f} s, not counted)" if compiled > 0.05 else "")


def _head(last: str) -> str:
    return f"{'min':>11}{'max':>11}{'peak-peak':>11}{last:>11}"


def channel_lines(summary: dict, arm_names) -> list[str]:
    """The channel table: the deviation rows (heights and angles from the static state), then the
    speed, suspension, tire and arm-wrench rows (min and max absolute); the last column of every
    row the RMS of ``x - x(t=0)`` (``rms dev``); every value below its noise floor as 0."""
    ch = summary["channels"]
    scales = quantity_scales(ch)
    lines = []
    dev_rows = [(r, deviation_stats(ch[r[1]])) for r in DEVIATION_ROWS if r[1] in ch]
    if dev_rows and all(d is not None for _, d in dev_rows):
        lines.append("from the static state x(t=0), where the run starts; rms dev = RMS of x - x(t=0)")
        lines.append(f"{'deviation':<30}{_head('rms dev')}")
        for (label, col, factor, unit), (static, lo, hi, rms) in dev_rows:
            floor = noise_floor(col, ch, scales)
            name = f"{label} (static {shown(static, floor, factor)} {unit})"
            p2p = None if lo is None or hi is None else hi - lo
            lines.append(f"{name:<30}" + "".join(f"{shown(x, floor, factor):>11}" for x in (lo, hi, p2p, rms))
                         + f"  {unit}")
        lines.append("")
        plain = []
    else:  # a summary without the deviation keys: the absolute values
        plain = [(label, col, factor, unit) for label, col, factor, unit in DEVIATION_ROWS[:3]]
    plain += [("forward speed", "base_vx", 1.0, "m/s")]
    plain += [(f"suspension {w}", f"susp_force_{w}", 1e-3, "kN") for w in WHEEL_NAMES]
    plain += [(f"tire {w}", f"tire_force_{w}", 1e-3, "kN") for w in WHEEL_NAMES]
    for arm in arm_names:
        plain += [(f"{arm} f1_z", f"{arm}_f1_z", 1e-3, "kN"), (f"{arm} n1_y", f"{arm}_n1_y", 1e-3, "kN m")]
    plain = [row for row in plain if row[1] in ch]
    dev = all("rms_from_start" in ch[col] for _, col, _, _ in plain)  # else a summary older than the key
    lines.append(f"{'channel (min, max absolute)':<30}{_head('rms dev' if dev else 'rms')}")
    for label, col, factor, unit in plain:
        c, floor = ch[col], noise_floor(col, ch, scales)
        lo, hi = c.get("min"), c.get("max")
        p2p = None if lo is None or hi is None else hi - lo
        last = c.get("rms_from_start") if dev else c.get("rms")
        lines.append(f"{label:<30}" + "".join(f"{shown(x, floor, factor):>11}" for x in (lo, hi, p2p, last))
                     + f"  {unit}")
    return lines


def _intervals_text(intervals: list[list[float]], open_at_end: bool) -> str:
    """``at t = 3.21 s for 0.14 s`` (one interval), or up to :data:`LISTED_INTERVALS` of them, a
    count and the time in all; ``open_at_end``: the last one lasts to the end of the run."""
    def one(t0, t1, last):
        return f"{t0:.4g} s to the end ({t1 - t0:.3g} s)" if last and open_at_end else \
            f"{t0:.4g} s for {t1 - t0:.3g} s"
    n = len(intervals)
    if n == 1:
        return f"at t = {one(*intervals[0], True)}"
    listed = ", ".join(one(t0, t1, k == n - 1) for k, (t0, t1) in enumerate(intervals[:LISTED_INTERVALS]))
    more = ", ..." if n > LISTED_INTERVALS else ""
    total = sum(t1 - t0 for t0, t1 in intervals)
    return f"at t = {listed}{more}; {n} intervals, {total:.3g} s in all"


def warning_lines(checks: list[dict]) -> list[str]:
    """One warning line per wheel that left the ground, per suspension that reached its stroke
    and per suspension that pulled (from the ``wheel_lift_off``, ``suspension_stroke`` and
    ``suspension_pull`` checks' ``intervals``), and one per other failed soft check (its detail).
    Every failed soft check gives at least one line: one whose ``intervals`` list none (not
    expected since :mod:`swmr.checks` fails them exactly when an interval opens, but a summary
    may be older or hand-made) gives ``warning: {name}: {detail}``. Durations are to one output
    sample, as the checks time them (:mod:`swmr.checks`)."""
    lines = []
    for c in checks:
        if c.get("ok", True) or c.get("hard"):
            continue
        intervals = c.get("intervals")
        extreme = c.get("extreme") or {}
        if not isinstance(intervals, dict) or not any(intervals.values()):
            lines.append(f"warning: {c['name']}: {c.get('detail', 'failed')}")
            continue
        for w, ivs in intervals.items():
            if not ivs:
                continue
            when, x = _intervals_text(ivs, w in (c.get("until_end") or ())), extreme.get(w)
            if c["name"] == "wheel_lift_off":
                lines.append(f"warning: wheel {w} left the ground {when}")
            elif c["name"] == "suspension_stroke":
                side = "" if x is None else f"; travel {x:.4g} m at most ({'compressed' if x > 0 else 'extended'})"
                lines.append(f"warning: suspension {w} reached its stroke (on its bump stop) {when}{side}")
            elif c["name"] == "suspension_pull":
                most = "" if x is None else f"; down to {1e-3 * x:.4g} kN"
                lines.append(f"warning: suspension {w} pulled (tension: pulls the base down) {when}{most}")
            else:
                lines.append(f"warning: {c['name']} {w} {when}")
    return lines


def summary_text(summary: dict, arm_names, out_dir: Path) -> str:
    """The one-screen summary of a run: facts, channel table, tip-over stability, warnings, folder
    (about 35 lines for the paper's robot)."""
    lines = [
        f"scenario {summary['scenario']}: {summary['duration']:.2f} s simulated in {summary['steps']} steps of "
        f"{1e3 * summary['dt']:.3g} ms",
        f"wall time {summary['wall_time']:.2f} s, {summary['us_per_step']:.0f} us/step, "
        f"real-time factor {summary['real_time_factor']:.1f}, {_engine_text(summary)}",
        *_error_line(summary.get("error_estimate")),
        "",
        *channel_lines(summary, arm_names),
    ]
    lines.extend(stability_lines(summary.get("stability")))
    warnings = warning_lines(summary.get("checks", []))
    if warnings:
        lines.append("")
    lines.extend(warnings)
    lines.append("")
    lines.append(f"results in {out_dir}/")
    return "\n".join(lines)


_MEASURE_LABELS = (("stab_margin", "support-moment margin", "-"), ("stab_fa", "force-angle measure", "rad N m"),
                   ("stab_mhs", "moment-height measure", "rad/s^2"))


def stability_lines(section: dict | None) -> list[str]:
    """The tip-over lines of the summary: each measure's minimum, its time and edge (positive
    stable, 0 the onset of tip-over, negative beyond), and when the measures were undefined."""
    if not section:
        return []
    lines = ["", f"{'tip-over stability':<22}{'min':>12}{'at t [s]':>12}  edge of least margin then; > 0 stable, 0 onset"]
    for col, label, unit in _MEASURE_LABELS:
        m = section.get(col) or {}
        if m.get("min") is None:
            lines.append(f"{label:<22}{'undefined':>12}")
        else:
            lines.append(f"{label:<22}{m['min']:>12.4g}{m['t']:>12.4g}  {m['edge']:<5} {unit}")
    und = section.get("undefined") or {}
    contact = section.get("wheels_in_contact") or {}
    if und.get("samples"):
        lines.append(f"fewer than 3 wheels on the ground from t = {und['first_t']:.4g} s ({und['samples']} samples): "
                     "the measures are undefined there")
    elif contact.get("min") is not None and contact["min"] < 4:
        lines.append(f"fewest wheels on the ground: {contact['min']} at t = {contact['t']:.4g} s")
    return lines


__all__ = ["DEVIATION_ROWS", "RELATIVE_NOISE", "channel_lines", "deviation_stats", "noise_floor", "quantity_of",
           "quantity_scales", "shown", "stability_lines", "summary_text", "warning_lines"]
