"""The tire (swmr.tire): Magic Formula curves and peak, combined slip inside the friction
circle, regular through zero speed, the relaxation's steady state, and the contact point on
slopes, curved terrain, heightmaps and ridges against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from swmr import tire
from swmr.errors import ParameterError
from swmr.params import TireParams
from swmr.terrain import Bump, Flat, Heightmap, PaperTerrain

TIRE = TireParams()
SHARP = TireParams(long_B=14.0, long_C=1.6, long_E=-0.5, lat_B=12.0, lat_C=1.3, lat_E=-1.0)
R = 0.5  # the paper robot's wheel radius [m]


def _mf(x, B, C, D, E):
    """The Magic Formula written out again, in plain floats (Pacejka 2012, eq. 4.49)."""
    return D * math.sin(C * math.atan(B * x - E * (B * x - math.atan(B * x))))


@pytest.mark.parametrize("t", [TIRE, SHARP], ids=["default", "other"])
def test_pure_slip_is_the_magic_formula(t):
    """With one slip zero, slip_forces is the Magic Formula curve (longitudinal in kappa,
    lateral -MF(atan(tana))) to 1e-12 of the peak, and the other force is exactly 0."""
    Fz, mu = 6.7e4, 0.8
    D = mu * Fz
    k = np.linspace(-3.0, 3.0, 2001)
    f_long, f_lat = tire.slip_forces(k, np.zeros_like(k), Fz, mu, t)
    expected = np.array([_mf(x, t.long_B, t.long_C, D, t.long_E) for x in k])
    # the same formula in numpy and in math: rounding, a few ulp of D
    np.testing.assert_allclose(f_long, expected, rtol=0, atol=1e-12 * D)
    assert np.all(f_lat == 0.0)
    f_long, f_lat = tire.slip_forces(np.zeros_like(k), k, Fz, mu, t)
    expected = np.array([-_mf(math.atan(x), t.lat_B, t.lat_C, D, t.lat_E) for x in k])
    np.testing.assert_allclose(f_lat, expected, rtol=0, atol=1e-12 * D)
    assert np.all(f_long == 0.0)
    np.testing.assert_allclose(tire.magic_formula(k, t.long_B, t.long_C, D, t.long_E),
                               [_mf(x, t.long_B, t.long_C, D, t.long_E) for x in k], rtol=0, atol=1e-12 * D)


LONG_E = TireParams(lat_E=0.97)
"""The default tire with the lateral E equal to the longitudinal 0.97: its lateral peak lies at
3.8 rad, beyond pi/2 (see test_lateral_peak_beyond_reach_with_E_097), why the default is -1."""


@pytest.mark.parametrize("t", [TIRE, SHARP], ids=["default", "other"])
@pytest.mark.parametrize("mu, Fz", [(0.8, 6.7e4), (0.3, 1.0e3), (1.2, 2.0e5)])
def test_peak_is_mu_Fz(t, mu, Fz):
    """The curve's peak, where C atan(B x - E (B x - atan B x)) = pi/2 (solved by hand with
    brentq), equals mu Fz to 1e-12, in both directions and both signs; nowhere is it larger."""
    for B, C, E, lateral in ((t.long_B, t.long_C, t.long_E, False), (t.lat_B, t.lat_C, t.lat_E, True)):
        target = math.tan(math.pi / (2 * C))
        x_peak = brentq(lambda x: B * x - E * (B * x - math.atan(B * x)) - target, 1e-9, 1e3, xtol=1e-15)
        slip = math.tan(x_peak) if lateral else x_peak  # the lateral state is tan(alpha)
        for sign in (1.0, -1.0):
            kappa, tana = (0.0, sign * slip) if lateral else (sign * slip, 0.0)
            f = tire.slip_forces(kappa, tana, Fz, mu, t)[1 if lateral else 0]
            # sin near its maximum: the root's 1e-15 error in x changes F by ~1e-30 relative
            assert abs(float(f)) == pytest.approx(mu * Fz, rel=1e-12)
        dense = np.linspace(-20, 20, 40001)
        f = tire.slip_forces(*((0 * dense, dense) if lateral else (dense, 0 * dense)), Fz, mu, t)[1 if lateral else 0]
        assert np.max(np.abs(f)) <= mu * Fz * (1 + 1e-15)  # a product of D and a sine: at most D, plus rounding


def test_lateral_peak_beyond_reach_with_E_097():
    """With lat_E = 0.97 (B 10, C 1.3) the lateral curve would peak at alpha = 3.80 rad > pi/2: the
    force grows monotonically with |tana| and stays below 0.99 mu Fz (0.73 mu Fz at 5 deg); the
    default lat_E = -1 puts the peak at 0.186 rad (10.6 deg)."""
    for t, expected in ((LONG_E, 3.7955), (TIRE, 0.1857)):
        target = math.tan(math.pi / (2 * t.lat_C))
        x_peak = brentq(lambda x: t.lat_B * x - t.lat_E * (t.lat_B * x - math.atan(t.lat_B * x)) - target, 1e-9, 1e3)
        assert x_peak == pytest.approx(expected, abs=1e-4)
    D = 0.8 * 6.7e4
    tana = np.tan(np.linspace(0, 1.5707, 20001))
    f_lat = -tire.slip_forces(0 * tana, tana, 6.7e4, 0.8, LONG_E)[1]
    assert np.all(np.diff(f_lat) > 0) and f_lat[-1] < 0.99 * D


def test_relaxation_length_follows_the_force_slope():
    """The relaxation lengths are relaxation x (the curve's slope / its slope at 0) at the resultant
    slip, against a central finite difference of slip_forces (1e-6 relative: the difference's
    truncation at a step of 1e-6); floored at 5 % and at |Vx| x 0.02 s."""
    Fz, mu, d = 6.7e4, 0.8, 1e-6
    for kappa in (0.0, 0.03, 0.08):
        slope = (tire.slip_forces(kappa + d, 0.0, Fz, mu, TIRE)[0] - tire.slip_forces(kappa - d, 0.0, Fz, mu, TIRE)[0]) / (2 * d)
        expected = TIRE.relaxation_long * max(slope / (TIRE.long_B * TIRE.long_C * mu * Fz), 0.05)
        assert tire.relaxation_lengths(kappa, 0.0, 0.0, TIRE)[0] == pytest.approx(expected, rel=1e-6)
    for tana in (0.0, 0.05, 0.15):
        slope = -(tire.slip_forces(0.0, tana + d, Fz, mu, TIRE)[1] - tire.slip_forces(0.0, tana - d, Fz, mu, TIRE)[1]) / (2 * d)
        expected = TIRE.relaxation_lat * max(slope / (TIRE.lat_B * TIRE.lat_C * mu * Fz), 0.05)
        assert tire.relaxation_lengths(0.0, tana, 0.0, TIRE)[1] == pytest.approx(expected, rel=1e-6)
    # beyond the peaks the slope is <= 0: the floor; at speed the time floor
    assert tire.relaxation_lengths(-1.0, 0.0, 0.0, TIRE) == pytest.approx((0.025, 0.025), rel=1e-12)
    assert tire.relaxation_lengths(-1.0, 0.0, 20.0, TIRE) == pytest.approx((0.4, 0.4), rel=1e-12)


def test_zero_slip_or_zero_load_gives_zero_force():
    """No slip, no force (the s -> 0 limit taken exactly, no 0/0); no load, exactly no force
    whatever the slip; the slope at zero slip is B C D (the cornering/slip stiffness)."""
    for Fz in (0.0, 1.0, 6.7e4):
        f_long, f_lat = tire.slip_forces(np.zeros(4), np.zeros(4), np.full(4, Fz), 0.8, TIRE)
        assert np.all(f_long == 0.0) and np.all(f_lat == 0.0)
    f_long, f_lat = tire.slip_forces([0.3, -1.0, 5.0, 1e-300], [0.2, 0.0, -3.0, 1e-300], np.zeros(4), 0.8, TIRE)
    assert np.all(f_long == 0.0) and np.all(f_lat == 0.0)
    D, eps = 0.8 * 6.7e4, 1e-9
    f_long, f_lat = tire.slip_forces([eps, 0.0], [0.0, eps], 6.7e4, 0.8, TIRE)
    # MF(x) = B C D x (1 + O(x^2)): at x = 1e-9 the relative error is ~1e-16
    assert f_long[0] / eps == pytest.approx(TIRE.long_B * TIRE.long_C * D, rel=1e-12)
    assert -f_lat[1] / eps == pytest.approx(TIRE.lat_B * TIRE.lat_C * D, rel=1e-12)


def test_nan_in_nan_out_and_bad_loads_refused():
    """A NaN in any input gives NaN forces (never a silent number); a negative load or
    friction coefficient is refused naming the field."""
    cases = [(np.nan, 0.1, 1e4, 0.8), (0.1, np.nan, 1e4, 0.8), (0.1, 0.1, np.nan, 0.8), (0.1, 0.1, 1e4, np.nan),
             (0.0, np.nan, 1e4, 0.8), (np.nan, 0.0, 1e4, 0.8)]
    for kappa, tana, Fz, mu in cases:
        f_long, f_lat = tire.slip_forces(kappa, tana, Fz, mu, TIRE)
        assert np.isnan(f_long) and np.isnan(f_lat), (kappa, tana, Fz, mu)
    d_kappa, d_tana = tire.slip_rates(0.1, 0.1, np.nan, 0.0, 0.0, TIRE)
    assert np.isnan(d_kappa) and np.isnan(d_tana)
    with pytest.raises(ParameterError, match=r"^Fz = .* must be >= 0 \[N\]"):
        tire.slip_forces(0.1, 0.0, [1e4, -1.0, 1e4, 1e4], 0.8, TIRE)
    with pytest.raises(ParameterError, match=r"^mu = "):
        tire.slip_forces(0.1, 0.0, 1e4, -0.1, TIRE)


@settings(max_examples=300, deadline=None)
@given(
    kappa=st.floats(-50, 50), tana=st.floats(-50, 50), Fz=st.floats(0, 5e5), mu=st.floats(0, 3),
    use_sharp=st.booleans(),
)
def test_combined_slip_stays_inside_the_friction_circle(kappa, tana, Fz, mu, use_sharp):
    """For any slip pair, load and mu: |(F_long, F_lat)| <= mu Fz (D is the same both ways, so
    the friction ellipse is a circle); each force keeps the sign of its slip (F_lat opposes)."""
    t = SHARP if use_sharp else TIRE
    f_long, f_lat = tire.slip_forces(kappa, tana, Fz, mu, t)
    assert math.hypot(f_long, f_lat) <= mu * Fz * (1 + 1e-14)  # |MF| <= D; rounding of the products
    assert f_long * kappa >= 0.0 and f_lat * tana <= 0.0


@settings(max_examples=300, deadline=None)
@given(
    kappa=st.floats(-2, 2), tana=st.floats(-2, 2), Fz=st.floats(0, 2e5),
    Vx=st.floats(-1e-3, 1e-3), Vsx=st.floats(-5, 5), Vsy=st.floats(-5, 5),
    dk=st.floats(-1e-6, 1e-6), dt=st.floats(-1e-6, 1e-6),
)
def test_continuous_through_zero_speed(kappa, tana, Fz, Vx, Vsx, Vsy, dk, dt):
    """Near and at Vx = 0 the rates and forces are finite and Lipschitz (no jump): the rates
    differ from those at Vx = 0 by at most |Vx| |slip| / sigma, and a slip change d moves
    the force by at most 3 B C D |d| (the curve's slope is at most its slope B C D at 0)."""
    r = tire.slip_rates(kappa, tana, Vx, Vsx, Vsy, TIRE)
    r0 = tire.slip_rates(kappa, tana, 0.0, Vsx, Vsy, TIRE)
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(r0))
    # at |Vx| <= 1e-3 the speed floor of the lengths (|Vx| 0.02 s) is below their slope floor
    # (0.05 x 0.5 m): the lengths are those at Vx = 0 and the rates differ by |Vx| |slip| / sigma
    sigma_long, sigma_lat = tire.relaxation_lengths(kappa, tana, 0.0, TIRE)
    assert tire.relaxation_lengths(kappa, tana, Vx, TIRE) == (sigma_long, sigma_lat)
    # exact in real numbers; the 1e-12 covers the rounding of terms up to 5 / 0.025
    assert abs(r[0] - r0[0]) <= abs(Vx * kappa) / sigma_long + 1e-12
    assert abs(r[1] - r0[1]) <= abs(Vx * tana) / sigma_lat + 1e-12
    f = np.array(tire.slip_forces(kappa, tana, Fz, 0.8, TIRE))
    g = np.array(tire.slip_forces(kappa + dk, tana + dt, Fz, 0.8, TIRE))
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(g))
    slope = max(TIRE.long_B * TIRE.long_C, TIRE.lat_B * TIRE.lat_C) * 0.8 * Fz
    assert np.linalg.norm(g - f) <= 3 * slope * math.hypot(dk, dt) + 1e-9 * Fz  # 1e-9 Fz: rounding of ~Fz terms


@pytest.mark.slow
def test_stopping_and_starting_are_regular():
    """A locked wheel (Vsx = Vx) sliding to rest and then pushed backwards, integrated with
    small explicit steps through Vx = 0: kappa stays finite, every step is bounded by
    (|Vsx| + V |kappa|) h / sigma_min (V = relaxation_speed: no jump), it follows an accurate
    integration of the same rates (scipy's DOP853 at rtol 1e-10), slides to kappa -> -1, relaxes
    at rest (the creep), and turns to kappa -> +1 backwards; the relaxation length it slides with
    is the slope floor's (a sliding tread stores little deflection)."""
    from scipy.integrate import solve_ivp

    h, kappa = 1e-4, 0.0
    sigma_min = TIRE.relaxation_long * tire.RELAXATION_SLOPE_FLOOR

    def speed(t):
        return 2.0 * (1.0 - t)  # 2 m/s decelerating through 0 at t = 1 s to -2 m/s at t = 2 s

    at = {}
    for i in range(20000):
        t = i * h
        Vx = speed(t)
        d_kappa, _ = tire.slip_rates(kappa, 0.0, Vx, Vx, 0.0, TIRE)
        step = float(d_kappa) * h
        V = float(tire.relaxation_speed(Vx))
        assert math.isfinite(step) and abs(step) <= (abs(Vx) + V * abs(kappa)) * h / sigma_min + 1e-15
        kappa += step
        at[i + 1] = kappa
    ref = solve_ivp(lambda t, k: [float(tire.slip_rates(k[0], 0.0, speed(t), speed(t), 0.0, TIRE)[0])],
                    (0.0, 2.0), [0.0], method="DOP853", rtol=1e-10, atol=1e-12, t_eval=[0.5, 1.0, 2.0],
                    max_step=1e-3)
    # explicit Euler at h = 1e-4 s; the rates' settling rate is at most 1 / RELAXATION_TIME_FLOOR
    # = 50 1/s: a global error of a few 1e-3
    for i, t in zip((5000, 10000, 20000), ref.t):
        assert at[i] == pytest.approx(ref.y[0][list(ref.t).index(t)], abs=5e-3)
    # sliding forwards, kappa -> -1; at rest the creep lets the held slip relax (towards 0);
    # pushed backwards at up to 2 m/s, kappa -> +1
    assert at[5000] == pytest.approx(-1.0, abs=0.02)
    assert abs(at[10000]) < abs(at[5000])
    assert at[20000] == pytest.approx(1.0, abs=0.02)
    assert tire.relaxation_lengths(-1.0, 0.0, 0.0, TIRE)[0] == pytest.approx(sigma_min, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    omega=st.floats(-100, 100), Vx=st.floats(-30, 30).filter(lambda v: abs(v) > 1e-3),
    Vsy=st.floats(-5, 5), kappa0=st.floats(-1, 1), tana0=st.floats(-1, 1),
)
def test_slip_rates_steady_state(omega, Vx, Vsy, kappa0, tana0):
    """The relaxation settles on the usual slips: with the tread speed w R, Vsx = Vx - w R, the
    rates vanish at kappa = -Vsx / V, tana = Vsy / V (V = |Vx| above 1 m/s: kappa = (w R - Vx)/|Vx|;
    plus the creep below), and elsewhere they are -(V / sigma) (slip - steady slip): first order,
    time constant sigma / V."""
    Vsx = Vx - omega * R
    V = float(tire.relaxation_speed(Vx))  # |Vx| above 1 m/s; plus the creep below
    k_ss, t_ss = -Vsx / V, Vsy / V
    d_kappa, d_tana = tire.slip_rates(k_ss, t_ss, Vx, Vsx, Vsy, TIRE)
    # rounding of |Vx| k_ss against Vsx, both up to ~80 m/s
    assert abs(d_kappa) <= 1e-12 * (abs(Vsx) + 1) / TIRE.relaxation_long
    assert abs(d_tana) <= 1e-12 * (abs(Vsy) + 1) / TIRE.relaxation_lat
    d_kappa, d_tana = tire.slip_rates(kappa0, tana0, Vx, Vsx, Vsy, TIRE)
    sigma_long, sigma_lat = tire.relaxation_lengths(kappa0, tana0, Vx, TIRE)
    assert d_kappa == pytest.approx(-V / sigma_long * (kappa0 - k_ss), rel=1e-9, abs=1e-9)
    assert d_tana == pytest.approx(-V / sigma_lat * (tana0 - t_ss), rel=1e-9, abs=1e-9)
    if abs(Vx) >= tire.CREEP_BELOW:  # the usual slips
        assert k_ss == pytest.approx((omega * R - Vx) / abs(Vx), rel=1e-12, abs=1e-12)


def test_locked_wheel_ratio_and_rolling_resistance():
    """A locked wheel (kappa = -1) brakes with locked_wheel_ratio mu Fz, by hand
    sin(1.9 atan(10 - 0.97 (10 - atan 10))) for the defaults; the rolling-resistance moment
    opposes the spin, is f_r Fz R_l when spinning fast and 0 at rest or with f_r = 0."""
    by_hand = math.sin(1.9 * math.atan(10 - 0.97 * (10 - math.atan(10))))
    assert tire.locked_wheel_ratio(TIRE) == pytest.approx(by_hand, rel=1e-15)
    assert 0.9 < by_hand < 0.93  # the slide is ~9 % below the peak on this curve
    f_long, _ = tire.slip_forces(-1.0, 0.0, 6.7e4, 0.8, TIRE)
    assert f_long == pytest.approx(-by_hand * 0.8 * 6.7e4, rel=1e-14)
    t = TireParams(rolling_resistance=0.015)
    m = tire.rolling_resistance_moment(np.full(4, 6.7e4), np.full(4, 0.48), np.array([20.0, -20.0, 0.0, 1e-3]), t)
    assert m[0] == pytest.approx(-0.015 * 6.7e4 * 0.48, rel=1e-12)  # tanh(96) = 1 in floats
    assert m[1] == -m[0] and m[2] == 0.0 and -1e-2 * abs(m[0]) < m[3] < 0.0
    assert np.all(tire.rolling_resistance_moment(6.7e4, 0.48, np.array([5.0, -5.0]), TIRE) == 0.0)


# --- contact -------------------------------------------------------------------------------------


def _plane_heightmap(z0, sx, sy):
    """A plane z = z0 + sx x + sy y as a heightmap (bilinear is exact on a plane)."""
    x, y = np.linspace(-10, 10, 5), np.linspace(-10, 10, 7)
    X, Y = np.meshgrid(x, y, indexing="ij")
    return Heightmap(x, y, z0 + sx * X + sy * Y, source="plane")


def _check_frame(c, contact, axle):
    a = np.asarray(axle) / np.linalg.norm(axle)
    n, ex, ey = contact.normal, contact.heading, contact.lateral
    for v in (n, ex, ey):
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-14)  # unit vectors built from unit vectors
    assert abs(ex @ a) < 1e-14 and abs(ex @ n) < 1e-14 and abs(ey @ n) < 1e-14
    np.testing.assert_allclose(np.cross(ex, ey), n, atol=1e-14)  # right-handed (e_x, e_y, n)
    assert ex[0] > 0.0 if abs(a[1]) > 0.5 else True  # an axle to the left rolls forwards (+x)


@pytest.mark.parametrize("camber, slope", [(0.0, 0.0), (0.1, 0.0), (0.0, 0.25), (0.15, 0.3), (-0.2, 0.3)])
def test_cambered_wheel_on_a_side_slope_by_hand(camber, slope):
    """A wheel cambered by g (axle (0, cos g, sin g)) on a side slope of angle b (z = z0 +
    tan(b) y): by hand, the lowest disc point w.r.t. the plane is straight down in the wheel
    plane, c + R (0, sin g, -cos g), its depth below the plane (z_plane - z) cos b, the
    contact that point plus depth times n = (0, -sin b, cos b), e_x = (1, 0, 0) and
    e_y = (0, cos b, sin b)."""
    z0, b, g = 0.2, math.atan(slope), camber
    terrain = _plane_heightmap(z0, 0.0, math.tan(b))
    c = np.array([1.3, -1.7, z0 + math.tan(b) * -1.7 + 0.45])
    axle = np.array([0.0, math.cos(g), math.sin(g)])
    contact = tire.contact_point(terrain, c, axle, R)
    low = c + R * np.array([0.0, math.sin(g), -math.cos(g)])
    depth = (z0 + math.tan(b) * low[1] - low[2]) * math.cos(b)
    n = np.array([0.0, -math.sin(b), math.cos(b)])
    # the same numbers by two routes: rounding only
    np.testing.assert_allclose(contact.normal, n, atol=1e-15)
    assert contact.penetration == pytest.approx(depth, abs=1e-14)
    np.testing.assert_allclose(contact.point, low + depth * n, atol=1e-14)
    np.testing.assert_allclose(contact.heading, [1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(contact.lateral, [0.0, math.cos(b), math.sin(b)], atol=1e-15)
    _check_frame(c, contact, axle)


def test_contact_is_the_lowest_disc_point_on_a_sloped_plane(rng):
    """Cambered, yawed and tilted wheels on a plane sloped both ways: the contact depth equals
    the deepest of 200,000 points sampled round the disc rim (brute force, no formula), the
    point lies on the plane to 1e-12 and the sampled deepest point is within a sample of it."""
    terrain = _plane_heightmap(-0.1, 0.3, -0.2)
    n = terrain.normal(0.0, 0.0)
    theta = np.linspace(0, 2 * np.pi, 200_000, endpoint=False)
    for _ in range(10):
        yaw, camber, pitch = rng.uniform(-1, 1), rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5)
        axle = np.array([-math.sin(yaw) * math.cos(camber), math.cos(yaw) * math.cos(camber), math.sin(camber)])
        c = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), 0.0])
        c[2] = float(terrain.height(c[0], c[1])) + rng.uniform(0.3, 0.6)
        contact = tire.contact_point(terrain, c, axle, R)
        v1 = np.cross(axle, [0.0, 0.0, 1.0])
        v1 /= np.linalg.norm(v1)
        v2 = np.cross(axle / np.linalg.norm(axle), v1)
        rim = c + R * (np.cos(theta)[:, None] * v1 + np.sin(theta)[:, None] * v2)
        depth = (terrain.height(rim[:, 0], rim[:, 1]) - rim[:, 2]) * n[2]  # below the plane, along n
        k = int(np.argmax(depth))
        # sampling step 3.1e-5 rad: the deepest sample misses the depth by <= R dtheta^2 / 8 ~ 6e-11 m
        assert contact.penetration == pytest.approx(depth[k], abs=1e-10)
        assert np.linalg.norm(rim[k] + depth[k] * n - contact.point) < 2 * R * (theta[1] - theta[0])
        assert abs(contact.point[2] - float(terrain.height(contact.point[0], contact.point[1]))) < 1e-12
        _check_frame(c, contact, axle)


def _smooth_heightmap():
    x, y = np.linspace(-5, 60, 651), np.linspace(-4, 4, 81)
    X, Y = np.meshgrid(x, y, indexing="ij")
    return Heightmap(x, y, 0.12 * (1 + np.cos(2 * np.pi * X / 16)) + 0.05 * np.sin(Y))


@pytest.mark.parametrize(
    "terrain",
    [PaperTerrain(), Bump(start=5.0, length=3.0, bump_height=0.2), Flat(0.3), _smooth_heightmap()],
    ids=["paper", "bump", "flat", "heightmap"],
)
def test_contact_point_lies_on_the_terrain(terrain, rng):
    """On curved terrain and on a heightmap (where the normal jumps between cells, so some
    contacts rest on a ridge), 300 random wheel poses: the contact point is on the terrain
    to 1e-9 m, the frame is orthonormal, and away from ridges the normal is the terrain's
    normal at the point and the point is the projected lowest disc point of that plane."""
    for _ in range(300):
        x, y = rng.uniform(0, 40), rng.uniform(-2.5, 2.5)
        axle = np.array([rng.uniform(-0.2, 0.2), 1.0, rng.uniform(-0.2, 0.2)])
        c = np.array([x, y, float(terrain.height(x, y)) + rng.uniform(0.35, 0.6)])
        contact = tire.contact_point(terrain, c, axle, R)
        p = contact.point
        assert abs(p[2] - float(terrain.height(p[0], p[1]))) < 1e-9
        _check_frame(c, contact, axle)
        n_here = terrain.normal(p[0], p[1])
        if np.linalg.norm(n_here - contact.normal) < 1e-9:  # not on a ridge: the tangent-plane fixed point
            a = axle / np.linalg.norm(axle)
            u = contact.normal - (contact.normal @ a) * a
            low = c - R * u / np.linalg.norm(u)
            np.testing.assert_allclose(low + contact.penetration * contact.normal, p, atol=1e-9)
        else:  # on a ridge: the normal lies between the normals either side
            assert isinstance(terrain, Heightmap)


def test_contact_on_a_ridge_between_cells():
    """A roof (slopes +-0.2 meeting at x = 5, one heightmap cell edge) under a straight wheel
    whose centre is within R sin(atan 0.2) of the ridge: no tangent plane holds a fixed point;
    by hand the disc rests on the ridge point (5, y, 1), the normal is the radial direction
    unit(c - p) and the penetration R - |c - p|; past the window the contact is on a slope."""
    x = np.array([0.0, 5.0, 10.0])
    y = np.array([-3.0, 3.0])
    terrain = Heightmap(x, y, np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]), source="roof")
    window = R * math.sin(math.atan(0.2))
    for dx in (-0.9 * window, -0.3 * window, 0.0, 0.05 * window, 0.7 * window):
        c = np.array([5.0 + dx, 0.4, 1.0 + 0.45])
        contact = tire.contact_point(terrain, c, [0.0, 1.0, 0.0], R)
        ridge = np.array([5.0, 0.4, 1.0])
        np.testing.assert_allclose(contact.point, ridge, atol=1e-11)  # bisection to 1e-12 m along the swing
        radial = (c - ridge) / np.linalg.norm(c - ridge)
        np.testing.assert_allclose(contact.normal, radial, atol=1e-11)
        assert contact.penetration == pytest.approx(R - np.linalg.norm(c - ridge), abs=1e-11)
    c = np.array([5.0 + 1.5 * window, 0.4, 1.4])  # past the window: on the far slope
    contact = tire.contact_point(terrain, c, [0.0, 1.0, 0.0], R)
    np.testing.assert_allclose(contact.normal, np.array([0.2, 0.0, 1.0]) / math.sqrt(1.04), atol=1e-14)


def test_contact_errors_name_the_problem():
    """A wheel lying flat (axle along the normal), a bad radius or axle, or a NaN centre is
    refused with an error that says so."""
    flat = Flat(0.0)
    with pytest.raises(tire.ContactNotFound, match=r"axle .* is along the terrain normal .* lies flat"):
        tire.contact_point(flat, [0.0, 0.0, 0.3], [0.0, 0.0, 1.0], R)
    with pytest.raises(ParameterError, match=r"^radius = 0 must be finite and > 0 \[m\]"):
        tire.contact_point(flat, [0.0, 0.0, 0.3], [0.0, 1.0, 0.0], 0)
    with pytest.raises(ParameterError, match=r"^axle .* must be non-zero"):
        tire.contact_point(flat, [0.0, 0.0, 0.3], [0.0, 0.0, 0.0], R)
    with pytest.raises(ParameterError, match=r"^centre = .* must be finite"):
        tire.contact_point(flat, [np.nan, 0.0, 0.3], [0.0, 1.0, 0.0], R)
    with pytest.raises(tire.ContactNotFound, match=r"did not converge to 1e-12 m in 1 plane updates"):
        tire.contact_point(PaperTerrain(), [15.0, -1.7, 0.6], [0.0, 1.0, 0.0], R, max_iter=1)
