"""ISO 2631-1 frequency weightings Wk (vertical) and Wd (horizontal), and the weighted RMS.

The weightings are the analogue filters of ISO 2631-1:1997 Annex A (Table A.2; the same
parameters are in ISO 8041:2005, as reproduced in the Larson Davis HVM200 reference manual's
Table 3.1, "source: ISO 8041"), the product of four parts, with ``p = j 2 pi f``
and ``w_i = 2 pi f_i``:

- band-limiting high pass (2nd-order Butterworth): ``H_h = 1 / (1 + sqrt(2) w1 / p + (w1 / p)^2)``;
- band-limiting low pass (2nd-order Butterworth): ``H_l = 1 / (1 + sqrt(2) p / w2 + (p / w2)^2)``;
- acceleration-velocity transition: ``H_t = (1 + p / w3) / (1 + p / (Q4 w4) + (p / w4)^2)``;
- upward step: ``H_s = (1 + p / (Q5 w5) + (p / w5)^2) / (1 + p / (Q6 w6) + (p / w6)^2) (w5 / w6)^2``

(Q1 = Q2 = 1/sqrt(2)), with

======  =====  =====  =====  =====  ====  =====  ====  =====  ====
weight  f1 Hz  f2 Hz  f3 Hz  f4 Hz  Q4    f5 Hz  Q5    f6 Hz  Q6
======  =====  =====  =====  =====  ====  =====  ====  =====  ====
Wk      0.4    100    12.5   12.5   0.63  2.37   0.91  3.35   0.91
Wd      0.4    100    2.0    2.0    0.63  inf    -     inf    -
======  =====  =====  =====  =====  ====  =====  ====  =====  ====

(Wd has no upward step: ``H_s = 1``). Their moduli at the one-third-octave frequencies
0.5-80 Hz are the weighting factors of ISO 2631-1:1997 Table 3 (:data:`TABLE3_FREQUENCIES_HZ`,
:data:`TABLE3_WK`, :data:`TABLE3_WD`; ``tests/test_iso2631.py`` checks them).

Digital realization: the analogue response is applied **in the frequency domain**
(:func:`weight_signal`): the record's discrete Fourier transform is multiplied by the exact
complex ``H(j 2 pi f_k)`` at each bin ``f_k = k fs / N`` and transformed back. Below the Nyquist
frequency ``fs / 2`` the weighting is therefore exact (no bilinear warping), and nothing above it
exists in a sampled record: at the default output rate of 100 Hz the weighted band covers
``1 / T`` (T the record's length) to 50 Hz, which holds the peaks of Wk (4-8 Hz) and Wd (1-2 Hz);
Table 3's 63 and 80 Hz bands (Wk 0.186, 0.132) are outside it: the robot's content there, if any,
is not in a 100 Hz record at all and is not weighted. The transform is circular: the
record is taken as one period of a periodic signal. The band-limiting high pass removes the mean,
and a record of a few seconds or more makes the wrap-around's effect small; a pure sine with an
integer number of periods in the record is weighted exactly.

The weighted RMS is ``a_w = sqrt(mean(a_w(t)^2))`` (ISO 2631-1:1997 eq. 1) over the record.
"""

from __future__ import annotations

import math

import numpy as np

from swmr.errors import ParameterError

TABLE3_FREQUENCIES_HZ = (0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3,
                         8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0)
"""Nominal one-third-octave band centres [Hz] of ISO 2631-1:1997 Table 3 (0.5-80 Hz)."""
TABLE3_WK = (0.418, 0.459, 0.477, 0.482, 0.484, 0.494, 0.531, 0.631, 0.804, 0.967, 1.039, 1.054,
             1.036, 0.988, 0.902, 0.768, 0.636, 0.513, 0.405, 0.314, 0.246, 0.186, 0.132)
"""Wk weighting factors of ISO 2631-1:1997 Table 3 (factor x 1000 / 1000) at :data:`TABLE3_FREQUENCIES_HZ`."""
TABLE3_WD = (0.853, 0.944, 0.992, 1.011, 1.008, 0.968, 0.890, 0.776, 0.642, 0.512, 0.409, 0.323,
             0.253, 0.212, 0.161, 0.125, 0.100, 0.0800, 0.0632, 0.0494, 0.0388, 0.0295, 0.0211)
"""Wd weighting factors of ISO 2631-1:1997 Table 3 at :data:`TABLE3_FREQUENCIES_HZ`. Its 10 Hz value,
0.212, is not the modulus of the Annex A filter (0.2017 there, -0.43 dB; every other entry is the
filter's to its rounding): the table's, kept as printed."""

PARAMETERS: dict[str, dict[str, float]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63, "f5": math.inf, "Q5": 1.0, "f6": math.inf,
           "Q6": 1.0},
}
"""ISO 2631-1:1997 Table A.2 (and ISO 8041:2005): frequencies [Hz] and quality factors [-]
of the weightings; Q1 = Q2 = 1/sqrt(2) (Butterworth band limits); f5 = f6 = inf: no upward step."""


def _weighting_name(weighting: str) -> dict[str, float]:
    if weighting not in PARAMETERS:
        raise ParameterError("weighting", weighting, f"must be one of {sorted(PARAMETERS)}")
    return PARAMETERS[weighting]


def response(weighting: str, f) -> np.ndarray:
    """The complex analogue response ``H(j 2 pi f)`` [-] of ``weighting`` ("Wk" or "Wd") at ``f`` [Hz].

    ISO 2631-1:1997 Annex A (formulas in the module docstring). ``f`` may be any array of
    frequencies >= 0; ``H(0) = 0`` (the high pass).
    """
    par = _weighting_name(weighting)
    f = np.asarray(f, dtype=float)
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ParameterError("f", f, "must be finite frequencies >= 0 [Hz]")
    p = 2j * np.pi * f
    w = {k: 2 * np.pi * par[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    q = math.sqrt(2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        hh = np.where(f > 0, p**2 / (p**2 + q * w["f1"] * p + w["f1"] ** 2), 0.0)
    hl = 1.0 / (1.0 + q * p / w["f2"] + (p / w["f2"]) ** 2)
    ht = (1.0 + p / w["f3"]) / (1.0 + p / (par["Q4"] * w["f4"]) + (p / w["f4"]) ** 2)
    if math.isinf(par["f5"]):
        hs = np.ones_like(p)
    else:
        hs = ((1.0 + p / (par["Q5"] * w["f5"]) + (p / w["f5"]) ** 2)
              / (1.0 + p / (par["Q6"] * w["f6"]) + (p / w["f6"]) ** 2) * (w["f5"] / w["f6"]) ** 2)
    return hh * hl * ht * hs


def gain(weighting: str, f) -> np.ndarray:
    """``|H(j 2 pi f)|`` [-]: the weighting factor of ``weighting`` at ``f`` [Hz]."""
    return np.abs(response(weighting, f))


def weight_signal(x, fs: float, weighting: str) -> np.ndarray:
    """The frequency-weighted signal of ``x`` sampled at ``fs`` [Hz] (frequency-domain filtering).

    Args:
        x: Acceleration samples ``(n,)`` [m/s^2], uniformly spaced.
        fs: Sampling rate [Hz], > 0.
        weighting: "Wk" (vertical) or "Wd" (horizontal).

    Returns:
        The weighted acceleration ``(n,)`` [m/s^2]: ``irfft(rfft(x) H(j 2 pi k fs / n))``, exact
        below ``fs / 2`` for a periodic record (see the module docstring).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ParameterError("x", x.shape, "must be one signal (n,)")
    if not (isinstance(fs, (int, float)) and math.isfinite(fs) and fs > 0):
        raise ParameterError("fs", fs, "must be a finite sampling rate > 0 [Hz]")
    if not np.all(np.isfinite(x)):
        raise ParameterError("x", int(np.flatnonzero(~np.isfinite(x))[0]), "(sample index) is NaN or inf")
    n = len(x)
    if n < 2:
        return np.zeros(n)
    spectrum = np.fft.rfft(x)
    h = response(weighting, np.fft.rfftfreq(n, 1.0 / fs))
    if n % 2 == 0:
        h[-1] = h[-1].real  # the Nyquist bin of a real signal is real: keep its modulus' real part
    return np.fft.irfft(spectrum * h, n)


def weighted_rms(x, fs: float, weighting: str) -> float:
    """ISO 2631-1:1997 eq. (1): the RMS [m/s^2] of the ``weighting``-weighted ``x`` (see :func:`weight_signal`)."""
    xw = weight_signal(x, fs, weighting)
    return float(np.sqrt(np.mean(xw**2))) if len(xw) else math.nan


__all__ = ["PARAMETERS", "TABLE3_FREQUENCIES_HZ", "TABLE3_WD", "TABLE3_WK", "gain", "response", "weight_signal",
           "weighted_rms"]
