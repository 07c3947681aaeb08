"""The one-screen summary of `swmr simulate` (swmr.run_summary): the noise floor, the deviations from
the static state, and the warning lines (lift-off, bump stop, tension) against the recorded table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER, WHEEL_NAMES
from swmr.errors import PhysicallyInvalid
from swmr.result_writer import BLOCK, ChannelStats
from swmr.run_summary import (
    RELATIVE_NOISE,
    noise_floor,
    shown,
    summary_text,
    warning_lines,
)
from swmr.scenario_file import load_scenario
from swmr.simulate import simulate

DEG = 180.0 / math.pi


def _channel(values) -> dict:
    """summary.json's statistics of one channel, by numpy over all its samples."""
    x = np.asarray(values, dtype=float)
    return {"peak": float(np.abs(x).max()), "rms": float(np.sqrt(np.mean(x * x))), "min": float(x.min()),
            "max": float(x.max()), "start": float(x[0]), "mean": float(x.mean()),
            "rms_from_start": float(np.sqrt(np.mean((x - x[0]) ** 2)))}


def _summary(channels: dict, checks=()) -> dict:
    """A summary dict with the run facts summary_text reads, and ``channels``."""
    return {"scenario": "hand", "duration": 1.0, "steps": 200, "dt": 0.005, "wall_time": 0.1, "us_per_step": 50.0,
            "real_time_factor": 10.0, "engine": "compiled", "channels": channels, "checks": list(checks)}


def _hand_channels(roll, susp_fr) -> dict:
    """A robot 1.2 m high, 60 kN per tire, moving at 2 m/s; ``roll`` [rad] and ``susp_force_FR`` [N] given."""
    ch = {"base_z": _channel([1.2, 1.2001]), "base_roll": _channel(roll), "base_pitch": _channel([0.0, 0.01]),
          "base_yaw": _channel([0.0, 0.0]), "base_vx": _channel([2.0, 2.0])}
    for w in WHEEL_NAMES:
        ch[f"susp_force_{w}"] = _channel(susp_fr if w == "FR" else [6e4, 6.1e4])
        ch[f"tire_force_{w}"] = _channel([6e4, 6.2e4])
    return ch


def _row(text: str, label: str) -> list[str]:
    """The cells of the table row that starts with ``label``."""
    line = next(ln for ln in text.splitlines() if ln.startswith(label))
    return line[30:].split()


def test_rounding_noise_prints_0_and_a_real_small_value_prints():
    """A roll of -7.2e-29 rad (rounding: zero in exact arithmetic) prints 0 in every column, static value
    included; a roll of 1e-7 rad (5.7e-6 deg, 100x the floor of 1e-9 rad) prints. Forces the same: a
    suspension force of -3e-20 N among 60 kN ones is 0, a real 0.5 N is not (floor 1e-9 x 62 kN)."""
    noise = [-7.2e-29, 3e-30, -1e-31]
    text = summary_text(_summary(_hand_channels(noise, [6e4, 6.1e4])), [], "out")
    assert "e-29" not in text and "e-30" not in text
    assert _row(text, "roll (static 0 deg)") == ["0", "0", "0", "0", "deg"]
    real = [0.0, 1e-7, -1e-7]
    text = summary_text(_summary(_hand_channels(real, [6e4, 6.1e4])), [], "out")
    cells = _row(text, "roll (static 0 deg)")
    assert cells[:3] == [f"{-1e-7 * DEG:.4g}", f"{1e-7 * DEG:.4g}", f"{2e-7 * DEG:.4g}"]
    assert cells[3] == f"{math.sqrt(2e-14 / 3) * DEG:.4g}"  # RMS of the deviation from the static 0
    ch = _hand_channels(real, [0.0, -3e-20, 0.5])
    assert noise_floor("susp_force_FR", ch) == pytest.approx(RELATIVE_NOISE * 6.2e4)  # the largest force
    text = summary_text(_summary(ch), [], "out")
    assert _row(text, "suspension FR") == ["0", "0.0005", "0.0005", f"{0.5e-3 / math.sqrt(3):.4g}", "kN"]
    ch = _hand_channels(real, [0.0, -3e-20, 0.0])
    assert _row(summary_text(_summary(ch), [], "out"), "suspension FR") == ["0", "0", "0", "0", "kN"]


def test_noise_floor_of_a_channel_zero_everywhere_is_its_quantity_scale():
    """A speed channel that is rounding alone (base_vy ~ 1e-17 m/s) gets the floor of its quantity
    (the largest speed, at least sqrt(g L)), not of its own peak; an angle that of 1 rad."""
    ch = _hand_channels([0.0, 1e-3], [6e4, 6.1e4])
    ch["base_vy"] = _channel([1e-17, -2e-17])
    assert noise_floor("base_vy", ch) == pytest.approx(RELATIVE_NOISE * 2.0 * math.sqrt(9.81 * 1.2001) / 2.0)
    assert noise_floor("base_yaw", ch) == RELATIVE_NOISE  # 1 rad
    assert shown(-2e-17, noise_floor("base_vy", ch)) == "0" and shown(None, 1.0) == "nan"


def test_channel_stats_streamed_in_blocks_equal_numpy():
    """ChannelStats over 2.5 blocks of rows: min, max, RMS as before; start, mean and the RMS of the
    deviation from the first row equal numpy's over the whole column (to 1e-12 relative: sums of 5000
    terms); a constant column has an RMS deviation of exactly 0 (not sqrt(eps) |x| by cancellation)."""
    rng = np.random.default_rng(15)
    n = int(2.5 * BLOCK)
    data = np.column_stack([1.3 + 1e-3 * rng.standard_normal(n), np.full(n, 1.2850473800000001)])
    stats = ChannelStats()
    for i in range(0, n, BLOCK):
        stats.update(["a", "b"], data[i:i + BLOCK])
    a, b = stats.channels()["a"], stats.channels()["b"]
    x = data[:, 0]
    assert a["start"] == x[0] and a["min"] == x.min() and a["max"] == x.max()
    assert a["mean"] == pytest.approx(x.mean(), rel=1e-12)
    assert a["rms_from_start"] == pytest.approx(np.sqrt(np.mean((x - x[0]) ** 2)), rel=1e-12)
    assert a["rms"] == pytest.approx(np.sqrt(np.mean(x * x)), rel=1e-12)
    assert b["rms_from_start"] == 0.0 and b["mean"] == b["start"] == data[0, 1]


@pytest.fixture(scope="module")
def paper_2s():
    return simulate(swmr.Scenario.paper(), duration=2.0)


@pytest.mark.slow
def test_deviations_are_from_an_independent_static_solve(paper_2s):
    """The static values of the summary are the equilibrium, solved again here on its own (a fresh
    model, tolerance 1e-11 instead of the run's 1e-9 m/s^2): equal to 1e-9 m and 1e-9 rad (an
    acceleration residual of 1e-9 m/s^2 over the stiffness per mass of the stance, ~1e2 s^-2, is a
    position error of ~1e-11 m). The rows print min - static, max - static and the RMS of
    x - static of the table, computed here by numpy; the paper's summary fits one screen."""
    from swmr.dynamics import RobotDynamics
    from swmr.equilibrium import static_equilibrium
    from swmr.frames import euler_xyz

    res = paper_2s
    summary = res.summary()
    ch = summary["channels"]
    dyn = RobotDynamics(swmr.build_robot(PAPER), swmr.Scenario.paper())
    q, _ = static_equilibrium(dyn, 0.0, tol=1e-11)
    roll, pitch, yaw = euler_xyz(pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix())  # (w, x, y, z)
    static = {"base_z": q[2], "base_roll": roll, "base_pitch": pitch, "base_yaw": yaw}
    for col, value in static.items():
        assert ch[col]["start"] == pytest.approx(value, abs=1e-9), col
    text = summary_text(summary, PAPER.arm_names, "out")
    print(text)
    assert len(text.splitlines()) <= 40
    for label, col, factor, unit in (("base z", "base_z", 1.0, "m"), ("pitch", "base_pitch", DEG, "deg")):
        x = res.df[col].to_numpy()
        s = static[col]
        floor = noise_floor(col, ch)
        line = next(ln for ln in text.splitlines() if ln.startswith(f"{label} (static "))
        assert f"(static {shown(s, floor, factor)} {unit})" in line
        cells = line[30:].split()
        assert cells[:3] == [shown(x.min() - s, floor, factor), shown(x.max() - s, floor, factor),
                             shown(x.max() - x.min(), floor, factor)]
        # the RMS of x - static by numpy, from the independent static value: 4 digits agree
        assert float(cells[3]) == pytest.approx(np.sqrt(np.mean((x - s) ** 2)) * factor, rel=5e-4)
    assert "roll (static 0 deg)" in text  # zero in exact arithmetic (symmetric robot at rest): 1e-30 rad


def _runs(t, flag):
    """``[t_start, t_end]`` of each run of True in ``flag``: from its first sample to the first sample
    after it (or the last sample), as the checks time them -- computed here from the table."""
    out, start = [], None
    for ti, f in zip(t.tolist(), flag.tolist()):
        if f and start is None:
            start = ti
        elif not f and start is not None:
            out.append([start, ti])
            start = None
    if start is not None:
        out.append([start, float(t[-1])])
    return out


@pytest.fixture(scope="module")
def tipover():
    with pytest.raises(PhysicallyInvalid) as info:
        simulate(load_scenario(Path(__file__).parents[1] / "scenarios" / "tipover.toml"))
    return info.value.partial


@pytest.mark.slow
def test_lift_off_and_tension_warnings_on_the_bump_scenario(tipover):
    """scenarios/tipover.toml (the bump under the left track, the arms swung downhill): a warning line
    per wheel that left the ground, its first interval's time and duration and the count and total, as
    the table's tire_force_W == 0 intervals give them; the same for the suspensions in tension
    (susp_force_W < 0, the wheels hanging from the base). All four wheels lift off (measured: BR first
    at 6.29 s for 0.27 s, then BL 6.58 s and FL 6.63 s to the overturn at 7.74 s)."""
    res = tipover
    t = res.df["t"].to_numpy()
    text = summary_text(res.summary(), res.params.arm_names, "out")
    print(text)
    lines = text.splitlines()
    assert len(lines) <= 45  # 12 warning lines on top of the table
    checks = {c["name"]: c for c in res.info["checks"]}
    for what, check, column, cond in (("wheel {w} left the ground", "wheel_lift_off", "tire_force_{w}", lambda x: x == 0),
                                      ("suspension {w} pulled", "suspension_pull", "susp_force_{w}", lambda x: x < 0)):
        for w in WHEEL_NAMES:
            runs = _runs(t, cond(res.df[column.format(w=w)].to_numpy()))
            assert checks[check]["intervals"][w] == runs, (check, w)  # the same sample times, exactly
            line = [ln for ln in lines if ln.startswith(f"warning: {what.format(w=w)} ")]
            assert len(line) == (1 if runs else 0), (what, w)
            if not runs:
                continue
            t0, t1 = runs[0]
            assert line[0].split(" at t = ")[1].startswith(f"{t0:.4g} s ")
            assert f"({t1 - t0:.3g} s)" in line[0] or f"for {t1 - t0:.3g} s" in line[0]
            if len(runs) > 1:
                total = sum(b - a for a, b in runs)
                assert f"; {len(runs)} intervals, {total:.3g} s in all" in line[0]
    assert _runs(t, res.df["tire_force_BR"].to_numpy() == 0)[0] == pytest.approx([6.29, 6.56], abs=1e-9)


@pytest.mark.slow
def test_stroke_warning_when_a_short_stroke_puts_the_suspensions_on_their_bump_stops():
    """The paper's run with a 4 cm stroke (its travel reaches 4.6 cm; the default is 0.5 m): a warning
    line for each suspension whose table travel |susp_travel_W| exceeds it, the intervals as the
    table's, the largest travel and its side; none for BR, which stays within it."""
    stroke = 0.04
    params = swmr.with_value(PAPER, "suspension.stroke", stroke)
    res = simulate(swmr.Scenario.paper().replace(robot=params))
    t = res.df["t"].to_numpy()
    summary = res.summary()
    text = summary_text(summary, params.arm_names, "out")
    print(text)
    check = next(c for c in summary["checks"] if c["name"] == "suspension_stroke")
    lines = [ln for ln in text.splitlines() if ln.startswith("warning: suspension ") and "stroke" in ln]
    on_stop = []
    for w in WHEEL_NAMES:
        s = res.df[f"susp_travel_{w}"].to_numpy()
        runs = _runs(t, np.abs(s) > stroke)
        assert check["intervals"][w] == runs, w  # the same sample times, exactly
        mine = [ln for ln in lines if ln.startswith(f"warning: suspension {w} reached its stroke (on its bump stop) ")]
        assert len(mine) == (1 if runs else 0), w
        if runs:
            on_stop.append(w)
            k = int(np.argmax(np.abs(s) * (np.abs(s) > stroke)))
            side = "compressed" if s[k] > 0 else "extended"
            assert mine[0].split(" at t = ")[1].startswith(f"{runs[0][0]:.4g} s ")
            assert mine[0].endswith(f"; travel {s[k]:.4g} m at most ({side})")
    assert on_stop == ["FR", "FL", "BL"]


def test_warning_lines_from_a_summary_dict():
    """From summary.json's checks alone: the first few intervals and a count, the open last interval
    'to the end', other soft findings by their detail, passed checks silent."""
    checks = [
        {"name": "wheel_lift_off", "ok": False, "hard": False, "intervals": {
            "FR": [[3.21, 3.35], [4.0, 4.06]], "FL": [], "BR": [[1.0, 1.1]] * 5, "BL": [[7.5, 8.0]]},
         "until_end": ["BL"], "detail": "..."},
        {"name": "joint_rates", "ok": False, "hard": False, "detail": "joint armR_q2: |rate| 1.2 x ..."},
        {"name": "suspension_pull", "ok": True, "hard": False, "intervals": {w: [] for w in WHEEL_NAMES}},
    ]
    assert warning_lines(checks) == [
        "warning: wheel FR left the ground at t = 3.21 s for 0.14 s, 4 s for 0.06 s; 2 intervals, 0.2 s in all",
        "warning: wheel BR left the ground at t = 1 s for 0.1 s, 1 s for 0.1 s, 1 s for 0.1 s, ...; 5 intervals, "
        "0.5 s in all",
        "warning: wheel BL left the ground at t = 7.5 s to the end (0.5 s)",
        "warning: joint_rates: joint armR_q2: |rate| 1.2 x ...",
    ]


def test_failed_soft_check_without_intervals_still_warns():
    """A failed soft check whose intervals are all empty (a summary older than the checks' rule,
    or hand-made) prints its detail, as every other failed soft check; a passed one prints nothing."""
    empty = {w: [] for w in WHEEL_NAMES}
    checks = [{"name": "suspension_stroke", "ok": False, "hard": False, "intervals": empty, "extreme": {},
               "until_end": [], "detail": "first failed at t = 1.5 s: suspension FR travel 0.6 m beyond ..."},
              {"name": "wheel_lift_off", "ok": True, "hard": False, "intervals": empty, "detail": "ok"}]
    assert warning_lines(checks) == [
        "warning: suspension_stroke: first failed at t = 1.5 s: suspension FR travel 0.6 m beyond ..."]


def test_every_row_ends_with_the_rms_of_the_deviation_from_the_static_start():
    """The last column of every row, forces included, is the RMS of x - x(t=0) (rms_from_start),
    not the RMS of x: a suspension force of 60, 61, 62 kN prints min 60, max 62 (absolute),
    peak-peak 2 and rms dev sqrt((0 + 1 + 4) / 3) = 1.291 kN (its RMS, 61 kN, would be the static
    load again); the speed 2 m/s constant has rms dev 0. Both headers say rms dev; a summary
    without rms_from_start (older) prints the RMS of x under the label rms."""
    ch = _hand_channels([0.0, 1e-3], [6e4, 6.1e4, 6.2e4])
    text = summary_text(_summary(ch), [], "out")
    assert _row(text, "suspension FR") == ["60", "62", "2", f"{math.sqrt(5 / 3):.4g}", "kN"]
    assert _row(text, "forward speed") == ["2", "2", "0", "0", "m/s"]
    heads = [ln for ln in text.splitlines() if ln.startswith(("deviation ", "channel "))]
    assert len(heads) == 2 and all(h.split()[-1] == "dev" and h.split()[-2] == "rms" for h in heads)
    assert "rms dev = RMS of x - x(t=0)" in text
    assert max(len(ln) for ln in text.splitlines()) <= 80
    for c in ch.values():
        del c["rms_from_start"]
    text = summary_text(_summary(ch), [], "out")
    assert _row(text, "suspension FR") == ["60", "62", "2", f"{math.sqrt((3600 + 3721 + 3844) / 3):.4g}", "kN"]
    assert next(ln for ln in text.splitlines() if ln.startswith("channel ")).split()[-1] == "rms"


def test_a_nan_channel_prints_nan_in_the_deviation_table():
    """A diverged run's NaN (null in summary.json) in base_z keeps the deviation table (nan cells),
    rather than falling back to absolute values for every row."""
    ch = _hand_channels([0.0, 1e-3], [6e4, 6.1e4])
    ch["base_z"].update(min=None, max=None, rms_from_start=None, peak=None)
    text = summary_text(_summary(ch), [], "out")
    assert _row(text, "base z (static 1.2 m)") == ["nan", "nan", "nan", "nan", "m"]
