"""The RK4 tangent map Jlog6(exp6(xi)) of swmr.lie: exact at every angle, and RK4's fourth order
back below a 5 ms step (Pinocchio 4.1's Jlog6 loses digits between ~1.5e-4 and 1e-3 rad)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from swmr.compiled.lie import tangent_series
from swmr.lie import SERIES_ANGLE, adjoint, tangent_map
from swmr.maneuver import Scenario
from swmr.simulate import simulate

ANGLES = (1e-8, 5e-5, 1.5e-4, 1.9e-4, 5e-4, 1e-3, 3e-3, 0.05, 0.0999, 0.1001, 0.5, 2.0)


def _right_jacobian(xi: np.ndarray) -> np.ndarray:
    """The SE(3) exponential's right Jacobian ``sum_k (-ad)^k / (k+1)!``, summed to 40 terms
    (no cancellation: every term is a plain power): the inverse of the map under test."""
    minus_ad = -adjoint(xi)
    out, power = np.zeros((6, 6)), np.eye(6)
    for k in range(40):
        out += power / math.factorial(k + 1)
        power = power @ minus_ad
    return out


def _twists(angle, rng, n=20):
    for _ in range(n):
        w = rng.standard_normal(3)
        yield np.concatenate([0.5 * rng.standard_normal(3), angle * w / np.linalg.norm(w)])


@pytest.mark.parametrize("angle", ANGLES)
def test_the_map_inverts_the_exponentials_jacobian_at_every_angle(angle, rng):
    for xi in _twists(angle, rng):
        # both sides O(1): rounding of a 6 x 6 product, a few 1e-16
        np.testing.assert_allclose(tangent_map(xi) @ _right_jacobian(xi), np.eye(6), rtol=0, atol=1e-14)


@pytest.mark.parametrize("angle", [1e-8, 5e-5, 3e-3, 0.05, 0.5, 2.0])
def test_the_map_is_pinocchios_where_pinocchio_is_accurate(angle, rng):
    """Below Pinocchio's Taylor threshold (1.2e-4 rad) and above ~3e-3 rad its Jlog6 is exact."""
    for xi in _twists(angle, rng):
        np.testing.assert_allclose(tangent_map(xi), pin.Jlog6(pin.exp6(xi)), rtol=0, atol=1e-13)


def test_pinocchios_jlog6_is_off_in_between_which_is_why_the_series_is_there(rng):
    """The defect this module exists for: at 1.9e-4 rad Pinocchio's map misses the identity by
    far more than rounding (measured 2e-5). If a Pinocchio release fixes it, this test says so."""
    worst = max(np.abs(pin.Jlog6(pin.exp6(xi)) @ _right_jacobian(xi) - np.eye(6)).max() for xi in _twists(1.9e-4, rng))
    assert worst > 1e-9


@pytest.mark.parametrize("angle", [1e-8, 1.9e-4, 0.05, 0.0999])
def test_the_compiled_series_equals_the_numpy_one(angle, rng):
    J = np.zeros((6, 6))
    for xi in _twists(angle, rng):
        assert tangent_series(xi, J, np.zeros((24, 6)))
        np.testing.assert_allclose(J, tangent_map(xi), rtol=0, atol=1e-15)  # summation order only
    assert not tangent_series(np.array([0.0, 0.0, 0.0, SERIES_ANGLE, 0.0, 0.0]), J, np.zeros((24, 6)))  # Pinocchio's part


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_rk4_is_fourth_order_again_below_5_ms(engine):
    """The paper manoeuvre (6 s, arms lifting from 2 s) against a run at 0.3125 ms: halving the
    step divides the base position error by about 16 (RK4's order 4; measured 17 and 20). With
    Pinocchio's Jlog6 the error stalled at ~3e-9 m below 5 ms (ratios of 2-4)."""
    sc = Scenario.paper().replace(duration=6.0, output_dt=0.02)
    ref = simulate(sc, dt=0.0003125, engine="compiled")
    errors = [np.abs(simulate(sc, dt=dt, engine=engine).q[:, :3] - ref.q[:, :3]).max() for dt in (0.005, 0.0025, 0.00125)]
    assert errors[0] < 1e-8
    assert errors[0] / errors[1] > 12.0 and errors[1] / errors[2] > 12.0, errors
