"""The tangent map of RK4 on SE(3): ``Jlog6(exp6(xi))``, accurate at every angle.

Munthe-Kaas RK4 maps each stage velocity back to the tangent space at ``q_n`` through the
inverse of the SE(3) exponential's (right) Jacobian, ``dexp^-1_xi = Jlog6(exp6(xi))``
(:class:`swmr.simulate.Integrator`). Pinocchio 4.1's closed form of ``Jlog6`` loses up to seven
digits just above its Taylor threshold: for rotation angles between about 1.5e-4 and 1e-3 rad,
the size of a base's rotation over an RK4 stage of a few milliseconds, its entries are off by up
to 8e-7 (its ``beta`` terms subtract numbers of order 1/theta^4 to get 1/360; Pinocchio issues
#581/#585 discuss the same expressions). That error kept RK4 from its fourth order below a 5 ms
step (the base position error fell as dt^2 from ~3e-9 m).

Below :data:`SERIES_ANGLE` this module sums the Bernoulli series of the same map,

    dexp^-1_xi = I + ad/2 + ad^2/12 - ad^4/720 + ad^6/30240 - ad^8/1209600,

``ad = ad_xi`` the SE(3) adjoint of ``xi = (v, w)`` (linear first, Pinocchio's ``Motion``
order): ``ad = [[w^, v^], [0, w^]]``, so that ``|ad^n| <= theta^n + n theta^(n-1) |v|``. Its
first omitted term, ``B_10/10! ad^10``, is then below ``2.1e-8 theta^9 (theta + 10 |v|)``: 2e-16
at ``theta = 0.1`` rad and ``|v| = 1`` m. Above it, Pinocchio's closed form is accurate to
rounding (measured: 3e-15 at 3e-3 rad).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

SERIES_ANGLE = 0.1
"""Rotation angle [rad] of ``xi`` below which the series is summed instead of Pinocchio's form."""

BERNOULLI = (1.0 / 12.0, -1.0 / 720.0, 1.0 / 30240.0, -1.0 / 1209600.0)
"""Coefficients B_2n / (2n)! of ad^2, ad^4, ad^6, ad^8 in the series (B_1 / 1! = 1/2 of ad aside)."""


def adjoint(xi: np.ndarray) -> np.ndarray:
    """The SE(3) adjoint matrix ``ad_xi`` (6 x 6) of a twist ``xi = (v, w)`` [m, rad]."""
    v, w = xi[:3], xi[3:6]
    ad = np.zeros((6, 6))
    ad[:3, :3] = ad[3:, 3:] = pin.skew(w)
    ad[:3, 3:] = pin.skew(v)
    return ad


def tangent_map(xi: np.ndarray) -> np.ndarray:
    """``Jlog6(exp6(xi))`` (6 x 6) for a twist ``xi = (v, w)`` [m, rad], accurate at every angle:
    the series below :data:`SERIES_ANGLE`, Pinocchio's closed form above."""
    xi = np.asarray(xi[:6], dtype=float)
    if not math.hypot(xi[3], xi[4], xi[5]) < SERIES_ANGLE:  # NaN too: Pinocchio's answer
        return pin.Jlog6(pin.exp6(xi))
    ad = adjoint(xi)
    ad2 = ad @ ad
    out = np.eye(6) + 0.5 * ad
    power = ad2
    for k, b in enumerate(BERNOULLI):
        if k:
            power = power @ ad2
        out += b * power
    return out
