"""The RK4 tangent map ``Jlog6(exp6(xi))`` in numba: :func:`swmr.lie.tangent_map`'s series."""

from __future__ import annotations

import math

import numba
import numpy as np

from swmr.lie import BERNOULLI, SERIES_ANGLE

_B = np.array(BERNOULLI)


@numba.njit(cache=True)
def _matmul6(A, B, out):
    for i in range(6):
        for j in range(6):
            x = 0.0
            for k in range(6):
                x += A[i, k] * B[k, j]
            out[i, j] = x


@numba.njit(cache=True)
def tangent_series(xi, J, scratch):
    """``J = Jlog6(exp6(xi[:6]))`` by the series of :mod:`swmr.lie` and True, when the rotation
    angle of ``xi`` is below :data:`swmr.lie.SERIES_ANGLE`; else False (``J`` untouched: the
    caller asks Pinocchio, accurate there). ``scratch``: a work array of at least 24 x 6."""
    wx, wy, wz = xi[3], xi[4], xi[5]
    if not math.sqrt(wx * wx + wy * wy + wz * wz) < SERIES_ANGLE:
        return False
    ad, ad2, power, tmp = scratch[0:6, 0:6], scratch[6:12, 0:6], scratch[12:18, 0:6], scratch[18:24, 0:6]
    ad[:, :] = 0.0
    for o in (0, 3):  # w^ on both diagonal blocks
        ad[o, o + 1], ad[o, o + 2], ad[o + 1, o], ad[o + 1, o + 2], ad[o + 2, o], ad[o + 2, o + 1] = (
            -wz, wy, wz, -wx, -wy, wx)
    vx, vy, vz = xi[0], xi[1], xi[2]
    ad[0, 4], ad[0, 5], ad[1, 3], ad[1, 5], ad[2, 3], ad[2, 4] = -vz, vy, vz, -vx, -vy, vx
    _matmul6(ad, ad, ad2)
    power[:, :] = ad2
    for i in range(6):
        for j in range(6):
            J[i, j] = (1.0 if i == j else 0.0) + 0.5 * ad[i, j]
    for k in range(_B.size):
        if k:
            _matmul6(power, ad2, tmp)
            power[:, :] = tmp
        for i in range(6):
            for j in range(6):
                J[i, j] += _B[k] * power[i, j]
    return True
