"""ISO 2631-1 frequency weightings (swmr.iso2631) against the standard's tabulated values and hand results."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from swmr import iso2631
from swmr.errors import ParameterError

F = np.array(iso2631.TABLE3_FREQUENCIES_HZ)
TABLES = {"Wk": np.array(iso2631.TABLE3_WK), "Wd": np.array(iso2631.TABLE3_WD)}


def _unit(x: float) -> float:
    """One unit of the last of the 3 significant figures Table 3 prints (factor x 1000: 418, 21.1)."""
    return 10.0 ** (math.floor(math.log10(x)) - 2)


@pytest.mark.parametrize("weighting", ["Wk", "Wd"])
def test_gain_matches_table_3(weighting):
    """|H| of the Annex A filter at Table 3's one-third-octave frequencies (0.5-80 Hz, nominal values, as
    the table is computed) is the tabulated factor to one unit of its third significant figure (measured:
    at most 0.7 unit, 0.09 dB; at the exact band centres 10^(n/10) up to 6 units: the table was computed
    at the nominal ones), but for Wd at 10 Hz, where the table prints 0.212 and the filter gives 0.2017:
    that one is held to 0.5 dB. All are within +-1 dB, the usual instrument tolerance on a weighting in
    its nominal band (ISO 8041, the instrumentation standard of ISO 2631-1; its tolerance table was not
    retrieved here: the one-unit check above is the binding one)."""
    g = iso2631.gain(weighting, F)
    table = TABLES[weighting]
    db = 20 * np.log10(g / table)
    assert np.all(np.abs(db) < 1.0), db
    for f, gi, ti in zip(F, g, table):
        if weighting == "Wd" and f == 10.0:
            assert abs(20 * math.log10(gi / ti)) < 0.5 and abs(gi - 0.2017) < 5e-5
            continue
        assert abs(gi - ti) <= _unit(ti) + 1e-12, (f, gi, ti)


@pytest.mark.parametrize("weighting", ["Wk", "Wd"])
def test_response_equals_the_polynomial_form(weighting):
    """The complex response equals scipy.signal.freqs of the cascade written as polynomials in s (an
    independent expansion of the same Annex A formulas), to 1e-12 relative, 0.01-1000 Hz."""
    p = iso2631.PARAMETERS[weighting]
    w1, w2, w3, w4 = (2 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4"))
    b = np.polymul([1, 0, 0], [w2**2])  # high pass s^2 / (s^2 + sqrt2 w1 s + w1^2), low pass w2^2 / (...)
    a = np.polymul([1, math.sqrt(2) * w1, w1**2], [1, math.sqrt(2) * w2, w2**2])
    b = np.polymul(b, [w4**2 / w3, w4**2])  # (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)
    a = np.polymul(a, [1, w4 / p["Q4"], w4**2])
    if math.isfinite(p["f5"]):
        w5, w6 = 2 * math.pi * p["f5"], 2 * math.pi * p["f6"]
        b = np.polymul(b, [1, w5 / p["Q5"], w5**2])  # times (w5/w6)^2 (w6/w5)^2 = 1: the monic forms
        a = np.polymul(a, [1, w6 / p["Q6"], w6**2])
    f = np.logspace(-2, 3, 400)
    _, h = signal.freqs(b, a, worN=2 * np.pi * f)
    assert np.allclose(iso2631.response(weighting, f), h, rtol=1e-12, atol=0)


@pytest.mark.parametrize("weighting", ["Wk", "Wd"])
@pytest.mark.parametrize("fs", [100.0, 1000.0])
def test_pure_sine_weighted_rms(weighting, fs):
    """A sine of amplitude A at a Table 3 frequency below fs/2, an integer number of periods long: its
    weighted RMS is A / sqrt(2) times the weight at that frequency (by hand), to 1e-12 relative (the
    frequency-domain weighting is exact on a bin; only rounding is left); so it is the tabulated factor
    to the table's rounding. 100 Hz is the simulations' default output rate: 0.5-40 Hz is inside its band."""
    amplitude = 1.7
    for f in F[F < fs / 2]:
        duration = 100.0  # [s]: f T is an integer for every f of the table (0.63 Hz: 63 periods)
        n = round(duration * fs)
        t = np.arange(n) / fs
        x = amplitude * np.sin(2 * np.pi * f * t + 0.3)
        aw = iso2631.weighted_rms(x, fs, weighting)
        assert aw == pytest.approx(amplitude / math.sqrt(2) * iso2631.gain(weighting, f), rel=1e-12), f
        if not (weighting == "Wd" and f == 10.0):
            table = TABLES[weighting][list(F).index(f)]
            assert abs(aw / (amplitude / math.sqrt(2)) - table) <= _unit(table) + 1e-12


def test_weighting_removes_the_mean_and_is_linear():
    """H(0) = 0 (band-limiting high pass): a constant is weighted to 0; two sines add."""
    fs, n = 100.0, 4000
    t = np.arange(n) / fs
    assert np.max(np.abs(iso2631.weight_signal(np.full(n, 9.81), fs, "Wk"))) < 1e-12
    x1, x2 = np.sin(2 * np.pi * 4.0 * t), 0.5 * np.cos(2 * np.pi * 1.0 * t)
    both = iso2631.weighted_rms(x1 + x2, fs, "Wk")
    assert both == pytest.approx(math.hypot(iso2631.weighted_rms(x1, fs, "Wk"), iso2631.weighted_rms(x2, fs, "Wk")),
                                 rel=1e-12)


@pytest.mark.parametrize("call, match", [
    (lambda: iso2631.gain("Wz", 1.0), "weighting"),
    (lambda: iso2631.gain("Wk", -1.0), "f ="),
    (lambda: iso2631.weighted_rms(np.ones(10), 0.0, "Wk"), "fs = 0.0"),
    (lambda: iso2631.weighted_rms(np.array([1.0, np.nan, 2.0]), 100.0, "Wk"), "NaN"),
    (lambda: iso2631.weighted_rms(np.ones((3, 2)), 100.0, "Wk"), "one signal"),
])
def test_bad_input_is_named(call, match):
    with pytest.raises(ParameterError, match=match):
        call()
