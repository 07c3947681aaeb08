"""ISO 8608 random roads (swmr.iso8608.ISO8608Road): their spectra against the standard's Gd(n),
the left-right coherence against the isotropic model, the Terrain methods, the heightmap export,
the TOML kind and both engines on it.

Spectra are estimated with scipy.signal (Welch, Hann window) and pooled over 20 seeds; the
tolerances are set from the estimators' statistics (comments at each)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, signal

from swmr.errors import ParameterError
from swmr.iso8608 import (
    ISO_BAND,
    N0,
    ROAD_CLASSES,
    angular_gd,
    displacement_psd,
    isotropic_coherence,
    isotropic_rho,
)
from swmr.scenario_file import load_scenario, load_terrain
from swmr.simulate import simulate
from swmr.terrain import Heightmap, ISO8608Road, Terrain

ROOT = Path(__file__).resolve().parents[1]
SEEDS = range(20)
DX = 0.05  # [m], the default grid spacing
NPERSEG = 4096  # Welch segments of 204.8 m: 0.05 cycles/m is the 10th bin (Hann smoothing bias < 1 %)
LENGTH = 8 * NPERSEG * DX  # [m] 1638.4 m: 15 half-overlapping segments a road
BAND = (0.05, 2.0)  # [cycles/m], the band


def _tracks(road):
    """The right and left profiles [m] at the grid's x, read back through the Terrain protocol."""
    half = road.track / 2.0
    return road.height(road.x, np.full(road.x.size, -half)), road.height(road.x, np.full(road.x.size, half))


def test_the_class_table_is_iso_8608s_in_both_frequency_units():
    """ISO 8608 Table 1 gives each class's geometric-mean Gd(n0) [1e-6 m^3] at n0 = 0.1 cycles/m
    (16, 64, ..., 262144) and Gd(Omega0) at Omega0 = 1 rad/m (1, 4, ..., 16384, the values of
    Chrono::Vehicle's RandomSurfaceTerrain presets). The two columns are one PSD converted
    (Gd(Omega) = Gd(n) / 2 pi at Omega = 2 pi n); the standard rounds the second to 1 x 4^k, so
    they agree to its rounding (16 * (0.2 pi)^2 / (2 pi) = 1.005: 0.6 %)."""
    assert list(ROAD_CLASSES) == list("ABCDEFGH") and N0 == 0.1 and ISO_BAND == (0.011, 2.83)
    for k, (name, gd) in enumerate(ROAD_CLASSES.items()):
        assert gd == 16e-6 * 4**k, name
        assert angular_gd(gd) == pytest.approx(1e-6 * 4**k, rel=0.006), name
    assert displacement_psd(0.2, 256e-6) == pytest.approx(64e-6, rel=1e-15)  # w = 2: a quarter an octave up


@pytest.mark.parametrize("waviness", [2.0, 2.5, 1.5])
@pytest.mark.parametrize("separation", [0.5, 3.4])
def test_the_isotropic_coherence_is_the_integral_of_the_isotropic_spectrum(waviness, separation):
    """rho(n) = int cos(2 pi m b) S(n, m) dm / int S(n, m) dm for the isotropic 2-D spectrum
    S ~ (n^2 + m^2)^-(w + 1)/2 (Kamash & Robson 1978), by quadrature (QAWF for the cosine
    weight), against the closed form with the Bessel function K_nu; 1e-7 is quad's accuracy."""
    def spectrum(m, n):
        return (n * n + m * m) ** (-(waviness + 1.0) / 2.0)

    for n in (0.01, 0.05, 0.1, 0.3, 1.0):
        cross = integrate.quad(spectrum, 0.0, np.inf, args=(n,), weight="cos", wvar=2 * math.pi * separation)[0]
        auto = integrate.quad(spectrum, 0.0, np.inf, args=(n,))[0]
        assert isotropic_rho(n, separation, waviness) == pytest.approx(cross / auto, abs=1e-7)
    assert isotropic_rho(0.0, separation, waviness) == 1.0


@pytest.mark.slow
@pytest.mark.parametrize("road_class", ["A", "C", "E"])
def test_the_welch_psd_of_the_profiles_is_the_class_gd_over_octave_bands(road_class):
    """The Welch PSD of both tracks, averaged over 20 seeds and over each octave band of
    0.05-2 cycles/m, is within 10 % of Gd(n) = Gd(n0) (n/n0)^-2 (the issue's tolerance). The
    estimate's own scatter is smaller: the lowest band holds 10 bins x ~15 segments x 2 tracks x
    20 seeds, a relative standard error near 2 %; Hann smoothing biases it < 1 %. Measured over
    seeds 0-19 to 60-79: the worst band 1.4 % to 3.7 % off (the class only scales the road, so A, C
    and E give the same ratios for the same seeds)."""
    gd = ROAD_CLASSES[road_class]
    estimates = []
    for seed in SEEDS:
        road = ISO8608Road(road_class, length=LENGTH, seed=seed)
        for profile in _tracks(road):
            n, p = signal.welch(profile, fs=1.0 / DX, nperseg=NPERSEG)
            estimates.append(p)
    ratio = np.mean(estimates, axis=0) / np.where(n > 0, displacement_psd(np.maximum(n, 1e-9), gd), np.inf)
    edges = [0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 2.0]
    for lo, hi in itertools.pairwise(edges):
        band = (n >= lo) & (n < hi)
        assert abs(ratio[band].mean() - 1.0) <= 0.10, (road_class, lo, hi, ratio[band].mean())
    # the variance is the integral of Gd over ISO 8608's band (what the harmonics hold)
    variance = np.mean([np.var(_tracks(ISO8608Road(road_class, length=LENGTH, seed=s))[0]) for s in SEEDS])
    lo, hi = ISO_BAND
    assert variance == pytest.approx(gd * N0**2 * (1 / lo - 1 / hi), rel=0.25)  # long waves: few per road


def test_the_same_seed_gives_the_same_road_and_another_seed_another():
    a, b = ISO8608Road("C", length=100.0, seed=3), ISO8608Road("C", length=100.0, seed=3)
    np.testing.assert_array_equal(a.z, b.z)
    c = ISO8608Road("C", length=100.0, seed=4)
    assert np.corrcoef(a.right, c.right)[0, 1] < 0.5  # independent draws (a long wave may correlate a bit)
    assert np.max(np.abs(a.right - c.right)) > 0.01  # [m]: class C heights are ~1.5 cm RMS
    # the class only scales the road: class E = class C x sqrt(16)
    e = ISO8608Road("E", length=100.0, seed=3)
    np.testing.assert_allclose(e.z, 4.0 * a.z, rtol=1e-12, atol=1e-15)


def _pooled_coherence(correlation, track=3.4):
    """Magnitude-squared coherence of the two tracks from the cross- and auto-spectra pooled over
    the 20 seeds (scipy.signal.csd / welch, as scipy.signal.coherence computes them per road):
    pooling 300 segments, not averaging 20 per-road estimates, keeps the estimator's bias
    (about 1/K for K segments: 0.07 for one road's 15) out of the comparison."""
    pxy = pxx = pyy = 0.0
    for seed in SEEDS:
        road = ISO8608Road("C", length=LENGTH, seed=seed, track=track, correlation=correlation)
        right, left = _tracks(road)
        n, s_xy = signal.csd(right, left, fs=1.0 / DX, nperseg=NPERSEG)
        pxy = pxy + s_xy
        pxx = pxx + signal.welch(right, fs=1.0 / DX, nperseg=NPERSEG)[1]
        pyy = pyy + signal.welch(left, fs=1.0 / DX, nperseg=NPERSEG)[1]
    band = (n >= BAND[0]) & (n <= BAND[1])
    return n[band], (np.abs(pxy) ** 2 / (pxx * pyy))[band]


@pytest.mark.parametrize("track", [3.4, 1.0])
def test_the_left_right_coherence_is_the_isotropic_model(track):
    """Within 0.1 of rho(n)^2 at every Welch bin of 0.05-2 cycles/m (the issue's tolerance), and
    each octave band's mean within 0.04. The estimate's standard error is about
    sqrt(2/K) rho (1 - rho^2) <= 0.03 with K = 300 segments; measured over seeds 0-19, 20-39,
    40-59 and 60-79: worst bin 0.035 to 0.084, worst band mean 0.007 to 0.024. (Averaging 20
    per-road scipy.signal.coherence estimates instead is biased by ~1/15: worst bin 0.117.)"""
    n, coherence = _pooled_coherence("isotropic", track)
    model = isotropic_coherence(n, track)
    assert np.max(np.abs(coherence - model)) <= 0.1
    assert model[0] > 0.25  # the band does cover correlated waves (long ones): 0.29 at 3.4 m, 0.05 cycles/m
    for lo, hi in [(0.05, 0.1), (0.1, 0.2), (0.2, 0.4), (0.4, 2.0)]:
        band = (n >= lo) & (n < hi)
        assert abs(coherence[band].mean() - model[band].mean()) <= 0.04, (lo, hi)


def test_correlated_tracks_are_identical_and_independent_ones_incoherent():
    road = ISO8608Road("D", length=200.0, seed=5, correlation="correlated")
    np.testing.assert_array_equal(road.right, road.left)
    right, left = _tracks(road)
    np.testing.assert_array_equal(right, left)
    # the heights between and outside the tracks are then that profile too
    np.testing.assert_allclose(road.z, np.repeat(road.right[:, None], road.y.size, axis=1), rtol=0, atol=1e-17)
    _, coherence = _pooled_coherence("independent")
    assert np.max(coherence) <= 0.05  # the estimator's floor with K = 300: mean 1/K, tail ~ 5/K


def _pooled(pairs, roads):
    """Pooled Welch auto- and cross-spectra over ``roads`` of grid-line pairs (i, j): per pair the
    PSD of line i [m^3] and the magnitude-squared coherence of i and j, at the bins of BAND."""
    sums = {pair: [0.0, 0.0, 0.0] for pair in pairs}
    for road in roads:
        for (i, j), acc in sums.items():
            n, s_ij = signal.csd(road.z[:, i], road.z[:, j], fs=1.0 / DX, nperseg=NPERSEG)
            acc[0] = acc[0] + s_ij
            acc[1] = acc[1] + signal.welch(road.z[:, i], fs=1.0 / DX, nperseg=NPERSEG)[1]
            acc[2] = acc[2] + signal.welch(road.z[:, j], fs=1.0 / DX, nperseg=NPERSEG)[1]
    band = (n >= BAND[0]) & (n <= BAND[1])
    count = len(roads)
    return n[band], {pair: (acc[1][band] / count, (np.abs(acc[0]) ** 2 / (acc[1] * acc[2]))[band])
                     for pair, acc in sums.items()}


@pytest.mark.slow
def test_the_2d_surface_has_the_spectrum_on_every_line_and_the_coherence_at_every_distance():
    """surface="2d": a line between the tracks has the class's PSD (octave bands within 10 %), and
    lines 0.2 m, 1.0 m and 3.4 m apart (neighbours, a wheel's offset, the tracks) the isotropic
    coherence rho(n, d)^2 (tolerances below); same estimators as above (the grid here 3.8 m wide
    with lines 0.2 m apart, to keep the test quick: 0.25 s a road)."""
    roads = [ISO8608Road("C", length=LENGTH, seed=seed, surface="2d", width=3.8, dy=0.2) for seed in SEEDS]
    y = roads[0].y
    right, left = int(np.flatnonzero(y == -1.7)[0]), int(np.flatnonzero(y == 1.7)[0])
    assert y.size == 20 and np.allclose(np.diff(y), 0.2) and (left - right) == 17
    np.testing.assert_array_equal(roads[0].z[:, right], roads[0].right)
    pairs = {(right, left): 3.4, (right + 4, right + 5): 0.2, (right + 4, right + 9): 1.0}
    n, spectra = _pooled(pairs, roads)
    thirds = 0.05 * 2.0 ** (np.arange(17) / 3.0)  # third-octave band edges, 0.05 to 2 cycles/m
    for (i, j), distance in pairs.items():
        error = spectra[(i, j)][1] - isotropic_coherence(n, distance)
        # each third-octave band's mean within 0.06, each bin within 0.15: measured over seeds
        # 0-19, 20-39 and 40-59, the worst band mean 0.033 (the lowest bands hold 4 bins of
        # coherence near 0.5, scatter 0.03 a bin) and the worst bin 0.104 of 390 (a skewed estimator)
        for lo, hi in itertools.pairwise(thirds):
            assert abs(error[(n >= lo) & (n < hi)].mean()) <= 0.06, (distance, lo, hi)
        assert np.max(np.abs(error)) <= 0.15, distance
    psd = spectra[(right + 4, right + 5)][0]  # the line y = -0.9 m, between the tracks
    ratio = psd / displacement_psd(n, ROAD_CLASSES["C"])
    for lo, hi in zip([0.05, 0.1, 0.2, 0.4, 0.8, 1.6], [0.1, 0.2, 0.4, 0.8, 1.6, 2.0]):
        assert abs(ratio[(n >= lo) & (n < hi)].mean() - 1.0) <= 0.10, (lo, hi)
    flat = ISO8608Road("C", length=50.0, seed=1, surface="2d", correlation="correlated")
    np.testing.assert_array_equal(flat.z, np.repeat(flat.z[:, :1], flat.y.size, axis=1))


@pytest.mark.parametrize("surface", ["tracks", "2d"])
def test_the_terrain_methods_agree_with_each_other_and_the_profiles(surface):
    road = ISO8608Road("C", length=60.0, seed=2, start=-5.0, lead_in=5.0, surface=surface)
    assert isinstance(road, Terrain) and isinstance(road, Heightmap) and road.features() == ()
    i = np.arange(road.x.size)
    np.testing.assert_array_equal(road.height(road.x, np.full(i.size, -1.7)), road.right)  # right at y < 0
    np.testing.assert_array_equal(road.height(road.x, np.full(i.size, 1.7)), road.left)
    assert np.all(road.right[road.x <= -5.0] == 0.0) and road.x[0] == -5.0 and road.x[-1] == pytest.approx(55.0)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-5.0, 55.0, 400), rng.uniform(-3.7, 3.7, 400)
    h, hx, hy = road.height_and_slope(x, y)
    np.testing.assert_array_equal(h, road.height(x, y))
    gx, gy = road.gradient(x, y)
    np.testing.assert_array_equal(hx, gx)
    np.testing.assert_array_equal(hy, gy)
    for k in range(20):  # the scalar path (a few points) equals the vectorized one to rounding
        one = road.height_and_slope(x[k:k + 1], y[k:k + 1])
        np.testing.assert_allclose([v[0] for v in one], [h[k], hx[k], hy[k]], rtol=1e-12, atol=1e-15)
    # slopes against central differences of the height: bilinear, so exact inside a cell; steps
    # of 1e-7 m, points kept 1e-5 m from grid lines, rounding of 1e-17 m / 1e-7 m = 1e-10
    step = 1e-7
    fx = (road.height(x + step, y) - road.height(x - step, y)) / (2 * step)
    fy = (road.height(x, y + step) - road.height(x, y - step)) / (2 * step)
    far_x = np.min(np.abs(x[:, None] - road.x[None, :]), axis=1) > 1e-5
    far_y = np.min(np.abs(y[:, None] - road.y[None, :]), axis=1) > 1e-5
    np.testing.assert_allclose(fx[far_x], hx[far_x], rtol=0, atol=1e-8)
    np.testing.assert_allclose(fy[far_y], hy[far_y], rtol=0, atol=1e-8)
    nrm = road.normal(x, y)
    np.testing.assert_allclose(nrm, np.stack([-hx, -hy, np.ones_like(hx)], -1) / np.sqrt(1 + hx**2 + hy**2)[:, None],
                               rtol=1e-14)
    np.testing.assert_array_equal(road.friction(x, y), np.full(x.size, 0.8))
    if surface == "2d":
        return
    # outside the tracks the nearest track's profile: no lateral slope
    np.testing.assert_allclose(road.height(x, np.full(x.size, -3.0)), road.height(x, np.full(x.size, -1.7)),
                               rtol=1e-15, atol=1e-18)  # (1 - w) z + w z: rounding
    assert np.all(road.gradient(x, np.full(x.size, 2.5))[1] == 0.0)
    # the blend between the tracks stays within the two profiles
    hr, hl = road.height(x, np.full(x.size, -1.7)), road.height(x, np.full(x.size, 1.7))
    mid = road.height(x, np.zeros(x.size))
    assert np.all((mid >= np.minimum(hr, hl) - 1e-15) & (mid <= np.maximum(hr, hl) + 1e-15))


def test_the_heightmap_export_reproduces_the_road(tmp_path):
    road = ISO8608Road("B", length=30.0, seed=9, mu=0.6)
    plain = road.to_heightmap()
    assert type(plain) is Heightmap
    loaded = Heightmap.load(road.save(tmp_path / "road.npz"))
    for hm in (plain, loaded):
        np.testing.assert_array_equal(hm.x, road.x)
        np.testing.assert_array_equal(hm.y, road.y)
        np.testing.assert_array_equal(hm.z, road.z)
        assert hm.mu == 0.6
    rng = np.random.default_rng(1)
    x, y = rng.uniform(road.x[0], road.x[-1], 100), rng.uniform(road.y[0], road.y[-1], 100)
    np.testing.assert_array_equal(loaded.height(x, y), road.height(x, y))
    with pytest.raises(ParameterError, match="path"):
        road.save(tmp_path / "road.csv")
    again = ISO8608Road(**road.parameters())
    np.testing.assert_array_equal(again.z, road.z)


def test_the_scenario_file_loads_its_road():
    sc = load_scenario(ROOT / "scenarios" / "iso8608_class_c.toml")
    road = sc.terrain
    assert type(road) is ISO8608Road and road.road_class == "C" and road.seed == 1 and road.track == 3.4
    want = ISO8608Road("C", length=50.0, seed=1, start=-10.0, lead_in=10.0, dx=0.05, track=3.4, mu=0.8)
    np.testing.assert_array_equal(road.z, want.z)
    np.testing.assert_array_equal(load_terrain(ROOT / "scenarios" / "iso8608_class_c.toml").z, want.z)


@pytest.mark.parametrize("body, field", [
    ('road_class = "Z"', "terrain.road_class"),
    ("road_class = 3", "terrain.road_class"),
    ("length = -5.0", "terrain.length"),
    ("seed = 1.5", "terrain.seed"),
    ("seed = true", "terrain.seed"),
    ('correlation = "mirror"', "terrain.correlation"),
    ("dx = 0.5", "terrain.dx"),
    ("roughness = 2", "terrain.roughness"),
    ('gd_n0 = 1e-4\nroad_class = "C"', "terrain.road_class"),
    ("surface = 2", "terrain.surface"),
    ('surface = "2d"\ndy = -1.0', "terrain.dy"),
])
def test_the_toml_kind_refuses_bad_keys_by_name(tmp_path, body, field):
    path = tmp_path / "s.toml"
    path.write_text(f'name = "x"\nduration_s = 0.1\n\n[terrain]\nkind = "iso8608"\n{body}\n')
    with pytest.raises(ParameterError) as err:
        load_scenario(path)
    assert f": {field} = " in str(err.value), str(err.value)


def test_the_toml_kind_takes_gd_n0_and_waviness(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\n[terrain]\nkind = "iso8608"\ngd_n0 = 1e-4\nwaviness = 2.5\nlength = 20.0\n'
                    'correlation = "independent"\nseed = 7\n')
    road = load_scenario(path).terrain
    want = ISO8608Road(None, gd_n0=1e-4, waviness=2.5, length=20.0, correlation="independent", seed=7)
    np.testing.assert_array_equal(road.z, want.z)


@pytest.mark.parametrize("kwargs, field", [
    ({"road_class": "I"}, "road_class"),
    ({"road_class": None}, "road_class"),
    ({"gd_n0": -1.0, "road_class": None}, "gd_n0"),
    ({"length": -1.0}, "length"),
    ({"length": float("nan")}, "length"),
    ({"dx": 0.2}, "dx"),  # Nyquist 2.5 cycles/m < n_max = 2.83
    ({"dx": 0.02, "n_max": 30.0}, "dx"),
    ({"n_min": 1.0, "n_max": 0.5}, "n_max"),
    ({"track": 0.0}, "track"),
    ({"width": 3.0}, "width"),
    ({"correlation": "mirrored"}, "correlation"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.0}, "seed"),
    ({"waviness": 0.0}, "waviness"),
    ({"lead_in": 200.0}, "lead_in"),
    ({"length": 1e9}, "length"),  # more grid points than swmr.limits allows, refused before allocating
    ({"mu": -0.1}, "mu"),
    ({"n_min": 1e-300}, "n_min"),
    ({"surface": "3d"}, "surface"),
    ({"surface": "2d", "correlation": "independent"}, "correlation"),
    ({"surface": "2d", "dy": 0.0}, "dy"),
])
def test_bad_arguments_are_refused_by_name(kwargs, field):
    args = {"road_class": "C", "length": 100.0, "seed": 0} | kwargs
    with pytest.raises(ParameterError) as err:
        ISO8608Road(**args)
    assert err.value.field.split(".")[-1] == field, str(err.value)


@pytest.mark.parametrize("surface", ["tracks", "2d"])
def test_the_compiled_engine_runs_the_road_equal_to_the_python_engine(surface):
    """Packed as its heightmap grid: the same bilinear formulas in the same order, so a run
    differs only by the engines' rounding (tests/test_compiled.py: 1e-12 of each scale)."""
    sc = load_scenario(ROOT / "scenarios" / "iso8608_class_c.toml")
    if surface == "2d":
        sc = sc.replace(terrain=ISO8608Road(**(sc.terrain.parameters() | {"surface": "2d"})))
    got = simulate(sc, duration=0.3, engine="compiled")
    want = simulate(sc, duration=0.3, engine="python")
    assert got.info["engine"] == "compiled" and want.info["engine"] == "python"
    assert got.info["status"] == want.info["status"] == "ok"
    np.testing.assert_array_equal(got.t, want.t)
    p = sc.robot
    wheel_accel = p.total_mass * p.gravity / 4.0 / p.wheel.mass  # [m/s^2], as tests/test_compiled.py
    for name, a, b, scale in (("q", got.q, want.q, 1.0), ("v", got.v, want.v, 1.0), ("a", got.a, want.a, wheel_accel)):
        scale = max(scale, float(np.max(np.abs(b))))
        assert np.max(np.abs(a - b)) <= 1e-12 * scale, name
    # the road does move the wheels: their ground heights vary by centimetres over 1.5 m of travel
    assert np.ptp(want.df["terrain_FR"].to_numpy()) > 0.005


def test_dy_is_refused_where_it_would_change_nothing():
    """dy spaces the 2-D surface's lateral lines: with the default two-track surface it would change
    no height, so a sweep over it would be a fake axis (three run ids, one road): refused by name."""
    with pytest.raises(ParameterError, match=r"^dy = 0.2 applies to surface = '2d' only"):
        ISO8608Road("C", length=20.0, seed=1, dy=0.2)
    assert ISO8608Road("C", length=20.0, seed=1, surface="2d", dy=0.2).dy <= 0.2
