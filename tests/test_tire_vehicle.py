"""The tire traction on the whole vehicle (issue 11, Show): the linear bicycle model on a constant
radius, locked-wheel braking (deceleration, stopping distance, the friction limit), and the paper
traction's caps (unchanged paper run; nothing acts with no wheel on the ground).

All runs are model A (:func:`swmr.simulate.simulate`) on the standard manoeuvres of
:mod:`swmr.standard_maneuvers`, shortened to what each check needs (about 25 s of test time).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from swmr import tire
from swmr.driver import DriverParams, ReferencePath
from swmr.dynamics import RobotDynamics
from swmr.equilibrium import static_equilibrium
from swmr.maneuver import Scenario
from swmr.params import PAPER, WHEEL_NAMES
from swmr.simulate import simulate
from swmr.standard_maneuvers import brake, constant_radius, wheelbase
from swmr.terrain import PaperTerrain

# --- linear bicycle model on a constant radius ----------------------------------------------------

RADIUS = 40.0  # [m], the skid-pad radius of swmr.standard_maneuvers.constant_radius
SPEEDS = (3.0, 4.5, 6.0)  # [m/s]: a_y = v^2 / R = 0.023, 0.052, 0.092 g, all below 0.1 g
SETTLE, WINDOW = 8.0, 2.0  # [s]: run 10 s; the yaw rate is steady to 0.1 % from 8 s at 3 m/s (slowest)


def _bicycle_delta(df, L: float, track: float) -> np.ndarray:
    """The bicycle steer angle [rad] from the Ackermann pair, exactly: ``ackermann_angles`` gives
    ``tan d_W = L tan(delta) / (L - y_W tan(delta))`` (``y_FR = -t/2``, ``y_FL = +t/2``), so
    ``tan(delta) = L tan d_W / (L + y_W tan d_W)``; the mean of the two wheels' values (equal once
    the steering servo has settled). (The plain mean of steer_FR and steer_FL is 0.18 % above it at R = 40 m.)"""
    out = []
    for w, y in (("FR", -0.5 * track), ("FL", 0.5 * track)):
        tan_d = np.tan(df[f"steer_{w}"].to_numpy())
        out.append(np.arctan(L * tan_d / (L + y * tan_d)))
    return 0.5 * (out[0] + out[1])


@pytest.fixture(scope="module")
def circle_runs():
    """Steady state on the 40 m circle at each speed: means over the last ``WINDOW`` seconds, and
    the static axle loads of the first sample."""
    out = []
    for v in SPEEDS:
        # speed held at v throughout (v0 = v1), a 5 m lead-in: on the circle from t = 1.7 s at 3 m/s
        sc = constant_radius(RADIUS, v, v, lead_in=5.0, ramp_time=1.0, duration=SETTLE + WINDOW)
        df = simulate(sc).df
        robot = sc.robot
        pos = np.array(robot.wheel.positions)
        L, track = wheelbase(robot), float(pos[1, 1] - pos[0, 1])
        t = df["t"].to_numpy()
        last = t >= SETTLE - 1e-9
        yaw = np.unwrap(df["base_yaw"].to_numpy())
        r = float(np.polyfit(t[last], yaw[last], 1)[0])  # steady yaw rate: the slope of the yaw [rad/s]
        V = float(np.mean(np.hypot(df["base_vx"], df["base_vy"])[last]))  # CM speed [m/s]
        delta = float(np.mean(_bicycle_delta(df, L, track)[last]))
        alpha = {w: float(np.mean(np.abs(df[f"slip_angle_{w}"].to_numpy()[last]))) for w in WHEEL_NAMES}
        fz0 = {w: float(df[f"tire_normal_{w}"].iloc[0]) for w in WHEEL_NAMES}  # static (t = 0, at equilibrium)
        out.append({"v": v, "robot": robot, "L": L, "r": r, "V": V, "delta": delta, "alpha": alpha, "fz0": fz0})
    return out


def _hand_model(run):
    """The linear bicycle model of the robot, by hand from the model's own numbers.

    Axle loads: the static tire forces of the first sample, F_zf = Fz_FR + Fz_FL, F_zr = Fz_BR + Fz_BL,
    m_f = F_zf / g, m_r = F_zr / g (they sum to the total mass: the wheels carry everything).
    Cornering stiffness per wheel: the Magic Formula's slope at zero slip, in tan(alpha),
    C_alpha = lat_B lat_C D = lat_B lat_C mu Fz [N/rad], per axle C_af = lat_B lat_C mu F_zf (idem rear).
    Understeer gradient K = m_f / C_af - m_r / C_ar [rad / (m/s^2)]: since C_alpha is proportional to
    the load, m_f / C_af = 1 / (lat_B lat_C mu g) = m_r / C_ar and K = 0 whatever the CM position.
    Yaw-rate gain r / delta = V / (L + K V^2). Axle slip angles: the steady moment balance about the
    CM gives each axle the lateral force m_axle a_y, so alpha_axle = m_axle a_y / C_axle.
    """
    robot, fz = run["robot"], run["fz0"]
    g, mu, tp = robot.gravity, 0.8, robot.tire  # mu: the Flat terrain of constant_radius (default 0.8)
    F_zf, F_zr = fz["FR"] + fz["FL"], fz["BR"] + fz["BL"]
    m_f, m_r = F_zf / g, F_zr / g
    C_af, C_ar = tp.lat_B * tp.lat_C * mu * F_zf, tp.lat_B * tp.lat_C * mu * F_zr
    return {"m_f": m_f, "m_r": m_r, "C_af": C_af, "C_ar": C_ar, "K": m_f / C_af - m_r / C_ar, "scale": m_f / C_af}


@pytest.mark.slow
def test_bicycle_runs_are_linear_and_the_axle_loads_carry_the_robot(circle_runs):
    """The premises of the linear model: a_y = V r below 0.1 g on every run, and the static axle
    loads sum to m g (1e-6 relative: the static equilibrium is solved to 1e-9 m/s^2)."""
    for run in circle_runs:
        assert run["V"] * run["r"] < 0.1 * run["robot"].gravity
        model = _hand_model(run)
        m = run["robot"].total_mass
        assert (model["m_f"] + model["m_r"]) == pytest.approx(m, rel=1e-6)


@pytest.mark.slow
def test_understeer_gradient_matches_the_bicycle_model(circle_runs):
    """The understeer gradient K = d delta / d a_y at fixed R matches the hand model's (0 for this tire:
    the cornering stiffness is proportional to the load) within 2 % of the scale m_f / C_af (K itself
    being 0, a relative tolerance on it is meaningless: 2 % of one axle's compliance is the issue's 2 %).

    delta = L / R + K a_y; the measured R drifts with the speed by a few cm (pure pursuit's offset), so
    L r / V (the vehicle's own path curvature) is taken off: K = slope of (delta - L r / V) against
    a_y = V r, fitted with an intercept over the three speeds. The intercept carries the geometric terms
    that do not grow with a_y (delta vs tan(delta), the CM's radius vs the rear axle's: -2e-4 rad).
    """
    a_y = np.array([run["V"] * run["r"] for run in circle_runs])
    excess = np.array([run["delta"] - run["L"] * run["r"] / run["V"] for run in circle_runs])
    K_measured = float(np.polyfit(a_y, excess, 1)[0])
    model = _hand_model(circle_runs[-1])
    assert model["K"] == pytest.approx(0.0, abs=1e-15 * model["scale"])  # proportional stiffness: 0 by hand
    # measured: K = 2.0e-5 rad/(m/s^2) = 0.2 % of the scale 9.8e-3 (the curvature and load transfer above)
    assert abs(K_measured - model["K"]) < 0.02 * model["scale"], (K_measured, model)


@pytest.mark.slow
def test_yaw_rate_gain_matches_the_bicycle_model(circle_runs):
    """The steady yaw-rate gain r / delta equals the bicycle model's V / (L + K V^2) within 2 % (the
    issue's), at each speed. Measured +0.19 to +0.20 %: the linear model neglects delta vs tan(delta)
    (delta^2 / 3 = 0.3 %) and the CM's vs the rear axle's radius ((b / R)^2 / 2 = 0.1 %)."""
    for run in circle_runs:
        model = _hand_model(run)
        gain = run["r"] / run["delta"]
        expected = run["V"] / (run["L"] + model["K"] * run["V"] ** 2)
        assert gain == pytest.approx(expected, rel=0.02), (run["v"], gain, expected)


@pytest.mark.slow
def test_axle_slip_angles_match_the_cornering_stiffness(circle_runs):
    """Each axle's mean slip angle (the mean of |slip_angle| of its two wheels) equals m_axle a_y / C_axle
    within 2 %, at each speed: the cornering stiffness B C mu Fz itself, not only a ratio of two (where
    the 2 % has teeth: a stiffness off by a factor, or the slope taken in the wrong variable, fails it).

    Measured +0.2 % (front) / +0.4 % (rear) at 3 m/s to +0.7 % / +0.9 % at 6 m/s, growing with a_y as
    the second-order terms the linear model neglects: the Magic Formula's curvature (-0.2 % of force at
    0.009 rad, the slip angle grows to make up for it) and the lateral load transfer (the less loaded
    inner wheel takes the larger slip angle, so the plain mean exceeds the load-weighted one, ~0.3 %).
    """
    for run in circle_runs:
        model = _hand_model(run)
        a_y = run["V"] * run["r"]
        for (a, b), m_axle, C_axle in ((("FR", "FL"), model["m_f"], model["C_af"]),
                                       (("BR", "BL"), model["m_r"], model["C_ar"])):
            measured = 0.5 * (run["alpha"][a] + run["alpha"][b])
            expected = m_axle * a_y / C_axle
            assert measured == pytest.approx(expected, rel=0.02), (run["v"], a, b, measured, expected)


# --- braking ------------------------------------------------------------------------------------

BRAKE_SPEED = 15.0  # [m/s]: a 15.7 m stop; the slip's build-up (about 0.3 m) is 2 % of it, half of it lost
BRAKE_TIME = 0.5  # [s]


@pytest.fixture(scope="module")
def braking():
    """brake(): straight along x at 15 m/s, all wheels locked at 0.5 s, samples every step."""
    sc = brake(BRAKE_SPEED, brake_time=BRAKE_TIME, output_dt=5e-3)
    res = simulate(sc)
    mu_slide = tire.locked_wheel_ratio(sc.robot.tire) * 0.8  # Flat(mu = 0.8), the default of brake()
    return sc, res.df, mu_slide


def _first_stop(t, x, vx, k0):
    """Time and x [s, m] where vx first crosses 0 after sample k0, linearly interpolated."""
    k = k0 + int(np.argmax(vx[k0:] <= 0.0))
    assert vx[k] <= 0.0 < vx[k - 1]
    f = vx[k - 1] / (vx[k - 1] - vx[k])
    return t[k - 1] + f * (t[k] - t[k - 1]), x[k - 1] + f * (x[k] - x[k - 1]), k


def test_locked_wheels_decelerate_at_the_sliding_friction(braking):
    """Over the sliding phase, the mean deceleration equals mu_slide g within 1 % (the issue's), with
    mu_slide = locked_wheel_ratio x mu = 0.916 x 0.8 = 0.732.

    Sliding phase: from the first sample where all four slip ratios are <= -0.9 (the slips have built
    up: before, the slip passes the curve's peak, mu instead of mu_slide, for some 30 ms) to the first
    where the forward speed falls below 1 m/s (below, the relaxation time floor and the stop).

    Why it is not exact: the wheels' loads sum to m (g + a_z) and the robot pitches (to 5 deg, the rear
    wheels lift for a while), so the CM's vertical speed differs at the two ends; the mean deceleration
    is then mu_slide (g + dv_z / dt). Measured +0.6 % against mu_slide g; against mu_slide (g + dv_z/dt)
    (the base's vertical speed: the base carries 97 % of the mass) +0.2 %, checked within 0.5 % (the
    slips sit at -0.98 to -1.0, not exactly -1, and the wheels and arms are left out of dv_z).
    """
    sc, df, mu_slide = braking
    g = sc.robot.gravity
    t, vx, vz = df["t"].to_numpy(), df["base_vx"].to_numpy(), df["base_vz"].to_numpy()
    kappa = np.column_stack([df[f"slip_ratio_{w}"].to_numpy() for w in WHEEL_NAMES])
    i0 = int(np.flatnonzero(np.all(kappa <= -0.9, axis=1))[0])
    i1 = i0 + int(np.argmax(vx[i0:] < 1.0)) - 1
    assert t[i0] < BRAKE_TIME + 0.1 and t[i1] - t[i0] > 1.5  # the phase: most of the 2.1 s stop
    decel = (vx[i0] - vx[i1]) / (t[i1] - t[i0])
    assert decel == pytest.approx(mu_slide * g, rel=0.01), (decel / (mu_slide * g) - 1.0)
    heave = (vz[i1] - vz[i0]) / (t[i1] - t[i0])
    assert decel == pytest.approx(mu_slide * (g + heave), rel=0.005), (decel / (mu_slide * (g + heave)) - 1.0)


def test_locked_wheel_stopping_distance(braking):
    """From the lock to the first stop (vx crossing 0, interpolated) the base CM travels
    v^2 / (2 mu_slide g) within 2 % (the issue's). Measured -0.3 %: the slip passes the curve's peak
    (mu > mu_slide) while it builds up, which shortens the stop, and the build-up lengthens it."""
    sc, df, mu_slide = braking
    t, x, vx = df["t"].to_numpy(), df["base_x"].to_numpy(), df["base_vx"].to_numpy()
    k_lock = int(np.argmax(t >= BRAKE_TIME - 1e-9))
    v_lock = vx[k_lock]
    assert v_lock == pytest.approx(BRAKE_SPEED, rel=1e-3)  # the speed loop held 15 m/s to the lock
    _, x_stop, _ = _first_stop(t, x, vx, k_lock)
    expected = v_lock**2 / (2.0 * mu_slide * sc.robot.gravity)
    assert x_stop - x[k_lock] == pytest.approx(expected, rel=0.02)


def test_hard_braking_in_a_turn_never_exceeds_the_friction_limit():
    """ABS-free hard braking in a turn (locked wheels at 1.5 s on a 30 m circle at 10 m/s, the
    steering still following the path: combined slip, the side forces up to 0.99 mu Fz while the
    wheels slide): at every step, no wheel's hypot(tire_long, tire_lat) exceeds mu tire_normal
    (1 + 1e-12: the rounding of the Magic Formula's sin and the products), and a wheel with no load
    carries no force."""
    sc = brake(10.0, brake_time=1.5, output_dt=5e-3)
    driver = DriverParams(path=ReferencePath.lead_in_circle(30.0, 5.0), brake_time=1.5)
    sc = sc.replace(maneuver=dataclasses.replace(sc.maneuver, driver=driver))
    df = simulate(sc).df
    mu = sc.terrain.mu
    lat_share = 0.0
    for w in WHEEL_NAMES:
        f = np.hypot(df[f"tire_long_{w}"].to_numpy(), df[f"tire_lat_{w}"].to_numpy())
        limit = mu * df[f"tire_normal_{w}"].to_numpy()
        assert np.all(f <= limit * (1.0 + 1e-12)), (w, float(np.max(f - limit)))
        loaded = limit > 0.0
        lat_share = max(lat_share, float(np.max(np.abs(df[f"tire_lat_{w}"].to_numpy()[loaded]) / limit[loaded])))
    assert lat_share > 0.5  # the run does load the tires sideways (combined slip), measured 0.99


# --- the paper traction's caps ------------------------------------------------------------------


def test_paper_caps_change_nothing_on_the_paper_terrain(paper_robot):
    """simulate(Scenario.paper()) equals, bit for bit on every column, the same run on
    PaperTerrain(mu = 1e12), where the caps (each wheel's keeper force at most mu times its load)
    cannot bind: at mu = 0.8 they never bind on the paper's manoeuvre either. Also the largest
    per-wheel keeper force over mu x its load stays below 1 (measured ratio reported on failure)."""
    base = Scenario.paper()
    a = simulate(base, robot=paper_robot).df
    b = simulate(base.replace(terrain=PaperTerrain(mu=1e12)), robot=paper_robot).df
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if x.dtype.kind == "f":
            assert x.tobytes() == y.tobytes(), col  # bit-identical, NaN and signed zeros included
        else:
            assert np.array_equal(x, y), col
    # the share of each wheel in contact, against mu x its load (equal shares: forces.CourseKeeper in dynamics)
    tire_f = np.column_stack([a[f"tire_force_{w}"].to_numpy() for w in WHEEL_NAMES])
    n = (tire_f > 0.0).sum(axis=1)
    share = np.hypot(a["drive_FT"], a["drive_Ffric"]).to_numpy() / np.maximum(n, 1)
    loaded = tire_f > 0.0
    ratio = np.where(loaded, share[:, None] / np.where(loaded, 0.8 * tire_f, 1.0), 0.0).max()
    assert ratio < 1.0, ratio


def test_paper_keeper_is_off_with_no_wheel_on_the_ground(paper_robot):
    """The paper robot lifted 1 m above its equilibrium (every wheel in the air), off its course
    (0.5 m to the side, yawed 0.1 rad, at 2 m/s against the keeper's 8 m/s): drive == (0, 0, 0), no
    tire force, every external force of fext zero, and the whole robot's CM accelerates at exactly
    -g (1e-9 relative: the round-off of the mass matrix solve): nothing but gravity acts. On the
    ground, the same state gets a non-zero keeper force (the check can fail)."""
    sc = Scenario.paper()
    dyn = RobotDynamics(paper_robot, sc)
    q0, v0 = static_equilibrium(dyn, 0.0)
    q, v = q0.copy(), v0.copy()
    q[1] += 0.5
    q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.0, 0.0, 0.1)).coeffs()  # level, yawed (x, y, z, w)
    v[0] = 2.0
    on_ground = dyn.evaluate(0.0, q, v)
    assert abs(on_ground.drive[0]) > 1e3 and abs(on_ground.drive[2]) > 1.0  # the keeper acts on the ground
    q[2] += 1.0
    ev = dyn.evaluate(0.0, q, v)
    assert ev.drive == (0.0, 0.0, 0.0)
    assert np.all(ev.tire == 0.0)
    for j in range(paper_robot.model.njoints):
        f = dyn.fext[j]
        assert np.all(f.linear == 0.0) and np.all(f.angular == 0.0), paper_robot.model.names[j]
    data = paper_robot.model.createData()
    pin.centerOfMass(paper_robot.model, data, q, v, ev.a)
    g = PAPER.gravity
    np.testing.assert_allclose(data.acom[0], [0.0, 0.0, -g], rtol=0, atol=1e-9 * g)
