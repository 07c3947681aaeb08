"""Physical plausibility checks (swmr.checks): each check fails and passes on hand-made states."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER, WHEEL_NAMES
from swmr.checks import CHECK_NAMES, PlausibilityMonitor, WheelEpisodes, intervals
from swmr.dynamics import RobotDynamics
from swmr.errors import PhysicallyInvalid
from swmr.frames import euler_xyz, rotation_from_euler_xyz
from swmr.terrain import Bump, Flat
from tests.helpers import at_rest_scenario


@pytest.fixture(scope="module")
def flat_dyn():
    """The paper robot on Flat(0.0), keeper off."""
    robot = swmr.build_robot(PAPER)
    return RobotDynamics(robot, at_rest_scenario(PAPER, terrain=Flat(0.0)))


def _state(dyn, *, z=5.0, x=0.0, R=None, travel=None, arm=None):
    """(q, v): the base at (x, 0, z) [m] with rotation R, suspension travels, arm joint values (public order)."""
    q = dyn.robot.home_configuration((x, 0.0, z))
    if R is not None:
        q[3:7] = pin.Quaternion(np.asarray(R)).coeffs()
    if travel is not None:
        q[dyn.iq_s] = travel
    if arm is not None:
        q[dyn.iq_arm] = arm
    return q, np.zeros(dyn.model.nv)


def _observe(mon, dyn, t, q, v, **ev_changes):
    ev = dyn.evaluate(t, q, v)
    return mon.observe(t, q, v, dataclasses.replace(ev, **ev_changes) if ev_changes else ev)


def _entry(mon, name):
    return next(e for e in mon.entries() if e["name"] == name)


def test_overturned_base_fails_at_the_first_sample_past_90_deg(flat_dyn):
    """A base rolled 0, 45, 89, 100 deg about x (high above the ground) passes until 89 deg and
    fails base_overturned at the 100 deg sample, with its tilt as the value."""
    mon = PlausibilityMonitor(flat_dyn)
    for t, deg in ((0.0, 0.0), (0.1, 45.0), (0.2, 89.0)):
        assert _observe(mon, flat_dyn, t, *_state(flat_dyn, R=rotation_from_euler_xyz(math.radians(deg), 0, 0))) is None
    assert _entry(mon, "base_overturned")["ok"]
    assert _entry(mon, "base_overturned")["value"] == pytest.approx(89.0, abs=1e-9)  # tilt = roll here
    err = _observe(mon, flat_dyn, 0.3, *_state(flat_dyn, R=rotation_from_euler_xyz(math.radians(100), 0, 0)))
    assert isinstance(err, PhysicallyInvalid)
    assert (err.check, err.time, err.partial) == ("base_overturned", 0.3, None)
    assert err.value == pytest.approx(100.0, abs=1e-9)  # rounding of the quaternion only
    assert "base_overturned" in str(err) and "t = 0.3 s" in str(err)
    e = _entry(mon, "base_overturned")
    assert (e["ok"], e["hard"], e["first_failure_t"]) == (False, True, 0.3)


def test_a_pitch_past_90_deg_is_an_overturn_though_the_euler_pitch_is_not(flat_dyn):
    """Pitched 100 deg about y, the paper's angles read pitch 80 deg and roll 180 deg (pitch is
    kept in [-90, 90]); the check, on the base z axis, calls it overturned (tilt 100 deg)."""
    R = pin.utils.rotate("y", math.radians(100))
    roll, pitch, _ = euler_xyz(R)
    assert math.degrees(pitch) == pytest.approx(80.0) and abs(math.degrees(roll)) == pytest.approx(180.0)
    mon = PlausibilityMonitor(flat_dyn)
    err = _observe(mon, flat_dyn, 1.0, *_state(flat_dyn, R=R))
    assert err is not None and err.check == "base_overturned"
    assert err.value == pytest.approx(100.0, abs=1e-9)
    # pitched 80 deg: standing on its tail but not overturned
    assert PlausibilityMonitor(flat_dyn).observe(0.0, *_state(flat_dyn, R=pin.utils.rotate("y", math.radians(80))),
                                                 flat_dyn.evaluate(0.0, *_state(flat_dyn))) is None


def test_wheel_centre_below_flat_ground_fails_below_ground(flat_dyn):
    """Base CM 0.3 m above Flat(0.0): the wheel centres (0.8 m below the CM) are 0.5 m under
    the ground; 1.0 m up they are 0.2 m above and the check passes, value = that clearance."""
    mon = PlausibilityMonitor(flat_dyn)
    assert _observe(mon, flat_dyn, 0.0, *_state(flat_dyn, z=1.0)) is None
    assert _entry(mon, "below_ground")["value"] == pytest.approx(0.2)  # 1.0 - 0.8 m, exact geometry
    err = _observe(mon, flat_dyn, 0.5, *_state(flat_dyn, z=0.3))
    assert err is not None and (err.check, err.time) == ("below_ground", 0.5)
    assert err.value == pytest.approx(-0.5)
    assert "wheel centre FR" in str(err)
    e = _entry(mon, "below_ground")
    assert (e["ok"], e["hard"], e["first_failure_t"], e["value"]) == (False, True, 0.5, pytest.approx(-0.5))


def test_base_cm_below_the_ground_under_it_fails_below_ground():
    """On a 1 m bump under the base only (wheels on the flat either side, suspensions raised
    0.6 m so the wheel centres are above the ground), a base CM at 0.5 m is below the ground at
    its own x, y: the check uses terrain.height there, not the ground under the wheels."""
    robot = swmr.build_robot(PAPER)
    x_w = PAPER.wheel.positions[0][0]  # front wheels; the back ones are 4 m behind
    dyn = RobotDynamics(robot, at_rest_scenario(PAPER, terrain=Bump(start=x_w - 2.5, length=1.0, bump_height=1.0)))
    mon = PlausibilityMonitor(dyn)
    q, v = _state(dyn, x=0.0, z=0.5, travel=[0.6] * 4)
    ev = dyn.evaluate(0.0, q, v)
    assert np.all(ev.ground == 0.0) and np.all(ev.wheel_centre[:, 2] > 0)  # the wheels are fine
    err = mon.observe(0.0, q, v, ev)
    assert err is not None and err.check == "below_ground" and "base CM" in str(err)
    assert err.value == pytest.approx(0.5 - dyn.terrain.height(np.array([0.0]), np.array([0.0]))[0])


def test_joint_outside_its_limits_fails_joint_limits(flat_dyn):
    """armR's waist at 12 rad is inside the default +-4 pi; at 13 rad it fails joint_limits,
    naming the joint, with its value."""
    mon = PlausibilityMonitor(flat_dyn)
    home = np.array([h for a in PAPER.arms for h in a.home])
    inside, outside = home.copy(), home.copy()
    inside[0], outside[0] = 12.0, 13.0
    assert _observe(mon, flat_dyn, 0.0, *_state(flat_dyn, arm=inside)) is None
    assert _entry(mon, "joint_limits")["ok"] and _entry(mon, "joint_limits")["value"] == 12.0
    err = _observe(mon, flat_dyn, 0.2, *_state(flat_dyn, arm=outside))
    assert err is not None and (err.check, err.time, err.value) == ("joint_limits", 0.2, 13.0)
    assert "armR_q1 = 13 rad" in str(err) and "12.5664" in str(err)
    # the lower limit and a custom one: elbow of armL limited to [-1, 1] rad
    arms = (PAPER.arms[0], dataclasses.replace(PAPER.arms[1], joint_limits=((-7, 7), (-7, 7), (-1.0, 1.0))))
    params = dataclasses.replace(PAPER, arms=arms)
    dyn = RobotDynamics(swmr.build_robot(params), at_rest_scenario(params))
    low = home.copy()
    low[5] = -1.2
    err = _observe(PlausibilityMonitor(dyn), dyn, 0.0, *_state(dyn, arm=low))
    assert err is not None and err.check == "joint_limits" and "armL_q3 = -1.2 rad" in str(err)


def test_travel_beyond_the_stroke_is_a_soft_finding(flat_dyn):
    """Suspension travel 0.6 m past the default 0.5 m stroke: suspension_stroke fails (soft: no
    error returned), with the first time and the worst |travel|; within the stroke it passes."""
    mon = PlausibilityMonitor(flat_dyn)
    assert _observe(mon, flat_dyn, 0.0, *_state(flat_dyn, travel=[0.1, -0.2, 0.0, 0.0])) is None
    assert _entry(mon, "suspension_stroke")["ok"] and _entry(mon, "suspension_stroke")["value"] == 0.2
    assert _observe(mon, flat_dyn, 0.1, *_state(flat_dyn, travel=[0.0, -0.55, 0.0, 0.0])) is None
    assert _observe(mon, flat_dyn, 0.2, *_state(flat_dyn, travel=[0.6, 0.0, 0.0, 0.0])) is None
    e = _entry(mon, "suspension_stroke")
    assert (e["ok"], e["hard"], e["first_failure_t"], e["value"]) == (False, False, 0.1, 0.6)
    assert "FL" in e["detail"] and "FR" in e["detail"]  # first (FL extended), worst (FR compressed)


def test_wheel_lift_off_intervals_and_durations(flat_dyn):
    """Tire forces by hand: FR in the air at 0.1 and 0.2 s, back at 0.3 s; BL in the air from
    0.4 s to the end (0.5 s): intervals FR [[0.1, 0.3]], BL [[0.4, 0.5]]; longest 0.2 s; soft."""
    mon = PlausibilityMonitor(flat_dyn)
    q, v = _state(flat_dyn, z=1.0)
    loads = {0.0: (1, 1, 1, 1), 0.1: (0, 1, 1, 1), 0.2: (0, 1, 1, 1), 0.3: (1, 1, 1, 1), 0.4: (1, 1, 1, 0), 0.5: (1, 1, 1, 0)}
    for t, tire in loads.items():
        assert _observe(mon, flat_dyn, t, q, v, tire=6e4 * np.array(tire, dtype=float)) is None
    e = _entry(mon, "wheel_lift_off")
    assert (e["ok"], e["hard"], e["first_failure_t"]) == (False, False, 0.1)
    assert e["intervals"] == {"FR": [[0.1, 0.3]], "FL": [], "BR": [], "BL": [[0.4, 0.5]]}
    assert e["value"] == pytest.approx(0.2)
    assert "FR: 1 lift-off" in e["detail"] and "BL: 1 lift-off" in e["detail"]


def test_intervals_of_a_table_are_the_lift_off_check_intervals(flat_dyn):
    """swmr.checks.intervals(t, flag) on the tire forces the monitor saw gives its wheel_lift_off
    intervals exactly (the one rule); by hand: first sample in, first sample out, or the last."""
    mon = PlausibilityMonitor(flat_dyn)
    q, v = _state(flat_dyn, z=1.0)
    t = 0.1 * np.arange(8)
    air = np.array([[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [1, 0, 1, 0],
                    [0, 0, 1, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 1]], dtype=bool)  # rows: samples
    for ti, row in zip(t.tolist(), air):
        _observe(mon, flat_dyn, ti, q, v, tire=np.where(row, 0.0, 6e4))
    checked = _entry(mon, "wheel_lift_off")["intervals"]
    assert {w: intervals(t, air[:, i]) for i, w in enumerate(WHEEL_NAMES)} == checked
    assert checked == {"FR": [[0.0, t[1]], [t[3], t[4]], [t[5], t[6]]], "FL": [], "BR": [[t[3], t[5]]],
                       "BL": [[t[6], t[7]]]}
    assert intervals(t, t >= t[-1]) == [[t[-1], t[-1]]]  # in at the last sample only: 0 s
    assert intervals(t[:0], t[:0] > 0) == []
    with pytest.raises(ValueError, match="t and flag"):
        intervals(t, air)


def test_intervals_equal_the_streamed_rule_on_random_flags():
    """intervals(), which feeds the rule only the samples where the flag changes, equals
    WheelEpisodes fed every sample, on 200 random flags of 0 to 40 samples (exact: the same times)."""
    rng = np.random.default_rng(15)
    for _ in range(200):
        n = int(rng.integers(0, 41))
        t, flag = np.cumsum(rng.uniform(0.01, 0.1, n)), rng.uniform(size=n) < rng.uniform()
        streamed = WheelEpisodes(names=("x",))
        for ti, f in zip(t.tolist(), flag.tolist()):
            streamed.observe(ti, [f], [0.0], [0.0])
        assert intervals(t, flag) == streamed.intervals()["x"]


def test_a_nan_travel_is_not_on_the_bump_stop(flat_dyn):
    """A NaN (or inf) travel, as in a diverging state, neither fails suspension_stroke nor opens a
    bump-stop interval, on either path (compiled scan or the checks themselves); a finite 0.6 m
    travel after it fails the check and opens one interval: the check fails exactly when an
    interval is listed (what the summary's warnings rely on)."""
    for compiled in (True, False):
        mon = PlausibilityMonitor(flat_dyn, compiled=compiled)
        q, v = _state(flat_dyn, travel=[0.1, 0.0, 0.0, 0.0])
        ev = flat_dyn.evaluate(0.0, q, v)
        for t, bad in ((0.0, math.nan), (0.1, math.inf), (0.2, -math.nan)):
            q[flat_dyn.iq_s[0]] = bad  # FR's travel: the first of the four (max's start value)
            mon.observe(t, q, v, ev)
        e = _entry(mon, "suspension_stroke")
        assert e["ok"] and e["intervals"] == {w: [] for w in WHEEL_NAMES}, e
        assert e["value"] == 0.0  # the largest finite |travel| (FL, BR, BL at 0)
        q[flat_dyn.iq_s[0]] = 0.6
        mon.observe(0.3, q, v, ev)
        e = _entry(mon, "suspension_stroke")
        assert (e["ok"], e["first_failure_t"], e["value"]) == (False, 0.3, 0.6)
        assert e["intervals"]["FR"] == [[0.3, 0.3]] and e["extreme"]["FR"] == 0.6


def test_robot_at_rest_passes_every_check_and_the_entries_follow_the_interface(flat_dyn):
    """The static equilibrium on flat ground passes all six checks; every entry has the keys
    of the agreed interface and is JSON-serializable."""
    from swmr.equilibrium import static_equilibrium

    mon = PlausibilityMonitor(flat_dyn)
    q, v = static_equilibrium(flat_dyn)
    for t in (0.0, 0.01):
        assert mon.observe(t, q, v, flat_dyn.evaluate(t, q, v)) is None
    entries = json.loads(json.dumps(mon.entries()))
    assert [e["name"] for e in entries] == list(CHECK_NAMES)
    for e in entries:
        assert {"name", "ok", "hard", "first_failure_t", "value", "detail"} <= set(e)
        assert e["ok"] and e["first_failure_t"] is None, e
    assert [e["hard"] for e in entries] == [True, True, False, True, False, False, False]
    assert entries[0]["value"] == pytest.approx(0.0, abs=1e-3)  # level base
    assert entries[1]["value"] == pytest.approx(PAPER.wheel.radius, abs=0.02)  # wheel centres a radius up, less tire sink


def test_only_the_first_hard_failure_is_returned_and_nan_fails(flat_dyn):
    """Once a hard failure was returned, later samples return None (the run has stopped);
    a non-finite state fails a hard check instead of passing silently."""
    mon = PlausibilityMonitor(flat_dyn)
    q, v = _state(flat_dyn, z=0.3)
    assert _observe(mon, flat_dyn, 0.0, q, v) is not None
    assert _observe(mon, flat_dyn, 0.1, q, v) is None
    mon = PlausibilityMonitor(flat_dyn)
    q, v = _state(flat_dyn)
    ev = flat_dyn.evaluate(0.0, q, v)
    q[3] = math.nan
    err = mon.observe(0.0, q, v, ev)
    assert err is not None and err.check == "base_overturned" and math.isnan(err.value)


def test_no_samples_gives_entries_without_values(flat_dyn):
    """A monitor that saw no sample reports every check ok with value None (nothing was checked)."""
    entries = PlausibilityMonitor(flat_dyn).entries()
    assert [e["value"] for e in entries] == [None] * len(CHECK_NAMES)
    assert all("no samples observed" in e["detail"] for e in entries)
    assert set(entries[-1]["intervals"]) == set(WHEEL_NAMES)


# --- end to end: simulate() stops on a hard failure, keeps the samples -----------------------


def _assert_partial(err, name):
    """The partial result of a physically invalid run: its samples up to the failing one, its
    status, and the checks list with the failed check's first time."""
    part = err.partial
    assert part is not None and part.info["status"] == "physically_invalid"
    assert len(part) == round(err.time / 0.01) + 1 and part.t[-1] == pytest.approx(err.time)  # every 10 ms
    entry = next(e for e in part.info["checks"] if e["name"] == name)
    assert not entry["ok"] and entry["hard"] and entry["first_failure_t"] == pytest.approx(err.time)


def test_a_5_m_bump_flips_the_robot_and_ends_the_run_overturned():
    """The paper manoeuvre (8 m/s) into a 5 m high, 6 m long bump across the track: the front
    climbs 5 m within a 4 m wheelbase, the base goes over backwards, and the run ends
    base_overturned while the front wheels are on the bump (between reaching it and leaving it)."""
    from swmr.simulate import simulate

    sc = swmr.Scenario.paper()
    bump = Bump(start=10.0, length=6.0, bump_height=5.0)
    with pytest.raises(PhysicallyInvalid) as info:
        simulate(sc.replace(name="bump5", terrain=bump, duration=3.0))
    err = info.value
    x_front = PAPER.wheel.positions[0][0]  # at t = 0 the base CM is at x = 0
    reach, leave = (bump.start - x_front) / 8.0, (bump.start + bump.length - x_front) / 8.0
    assert err.check == "base_overturned" and reach < err.time < leave, (err.time, reach, leave)
    assert 90.0 < err.value < 100.0  # just past 90 deg at the first sample over it (10 ms apart)
    _assert_partial(err, "base_overturned")


def _quintic_crossing(fraction: float) -> float:
    """tau in [0, 1] where the rest-to-rest quintic 10 tau^3 - 15 tau^4 + 6 tau^5 reaches ``fraction``."""
    from scipy.optimize import brentq

    return brentq(lambda u: u**3 * (10 - 15 * u + 6 * u * u) - fraction, 0.0, 1.0, xtol=1e-14)


def test_arms_driven_through_3600_deg_end_the_run_at_the_joint_limit():
    """Both waists driven 0 -> +-3600 deg in 4 s (arms raised vertical, so the spin throws no
    mass about): the run ends joint_limits at the first sample after the waist passes 4 pi
    (the default limit), at t = 4 s x tau(720/3600) by hand, naming the joint."""
    from swmr.maneuver import QuinticTrajectory
    from swmr.simulate import simulate

    up = math.pi / 2
    robot = dataclasses.replace(PAPER, arms=tuple(dataclasses.replace(a, home=(0.0, up, 0.0)) for a in PAPER.arms))
    spin = math.radians(3600)
    arms = {"armR": QuinticTrajectory((0.0, 4.0), ((0.0, up, 0.0), (spin, up, 0.0))),
            "armL": QuinticTrajectory((0.0, 4.0), ((0.0, up, 0.0), (-spin, up, 0.0)))}
    sc = swmr.Scenario.paper()
    sc = sc.replace(name="spin", robot=robot, duration=4.0, maneuver=dataclasses.replace(sc.maneuver, arms=arms))
    with pytest.raises(PhysicallyInvalid) as info:
        simulate(sc)
    err = info.value
    crossing = 4.0 * _quintic_crossing(4 * math.pi / spin)  # 1.306 s
    assert err.check == "joint_limits" and crossing <= err.time < crossing + 0.01 + 1e-9
    assert "armR_q1" in str(err) and 4 * math.pi < err.value < 4 * math.pi + 0.5  # one sample past the limit
    _assert_partial(err, "joint_limits")
    assert next(e for e in err.partial.info["checks"] if e["name"] == "base_overturned")["ok"]  # the base stayed up


def test_a_negative_preload_sinks_the_base_below_the_ground():
    """Preload -5 MN per suspension (pulling base and wheels together): the static equilibrium
    has the base CM 0.193 m below the ground, by hand (the spring and the bump stop in parallel
    past the 0.5 m stroke), so the run ends below_ground at t = 0; released from the normal
    equilibrium instead, the base is pulled into the ground within the first second."""
    from swmr.equilibrium import static_equilibrium
    from swmr.simulate import simulate

    P = -5e6
    params = swmr.with_value(PAPER, "suspension.preload", P)
    k, kb, stroke = PAPER.suspension.stiffness, PAPER.suspension.bump_stop_stiffness, PAPER.suspension_stroke
    W = PAPER.sprung_mass * PAPER.gravity / 4  # corner load (wheels centred under the sprung CM)
    travel = (W - P + kb * stroke) / (k + kb)
    wheel_z = PAPER.wheel.radius - (W + PAPER.wheel.mass * PAPER.gravity) / PAPER.tire.stiffness
    clearance = wheel_z - PAPER.wheel.positions[0][2] - travel  # base CM 0.8 m above the wheel centres at s = 0
    sc = swmr.Scenario.paper().replace(name="sink", robot=params, duration=1.0)
    with pytest.raises(PhysicallyInvalid) as info:
        simulate(sc)
    err = info.value
    assert (err.check, err.time) == ("below_ground", 0.0) and "base CM" in str(err)
    assert err.value == pytest.approx(clearance, abs=1e-9)  # the equilibrium solve: ~1e-12 m
    _assert_partial(err, "below_ground")
    robot = swmr.build_robot(PAPER)
    q0, v0 = static_equilibrium(RobotDynamics(robot, swmr.Scenario.paper()))
    with pytest.raises(PhysicallyInvalid) as info:
        simulate(sc, initial_state=(q0, v0))
    assert info.value.check == "below_ground" and 0.0 < info.value.time < 1.0 and "base CM" in str(info.value)
    _assert_partial(info.value, "below_ground")


def test_the_paper_manoeuvre_passes_every_check():
    """The full 8 s paper manoeuvre: all six checks ok; its worst values (measured: tilt 3.5 deg,
    clearance 0.48 m, |travel| 0.060 m of the 0.5 m stroke, no lift-off) are far from the limits."""
    from swmr.simulate import simulate

    res = simulate(swmr.Scenario.paper())
    checks = {e["name"]: e for e in res.info["checks"]}
    assert list(checks) == list(CHECK_NAMES)
    assert all(e["ok"] for e in checks.values()), checks
    assert checks["base_overturned"]["value"] < 10.0  # [deg]
    assert checks["below_ground"]["value"] > 0.4  # [m]: a wheel radius less the tire sink and the waves
    assert checks["suspension_stroke"]["value"] < 0.2 * PAPER.suspension_stroke
    assert checks["wheel_lift_off"]["value"] == 0.0 and checks["wheel_lift_off"]["intervals"] == {w: [] for w in WHEEL_NAMES}
