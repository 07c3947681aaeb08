"""The one place where Pinocchio's local free-flyer velocity meets the paper's nu."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from swmr.frames import (
    a_from_nudot,
    base_rotation,
    euler_rates_to_body_omega,
    euler_xyz,
    nu_from_v,
    nudot_from_a,
    rotation_from_euler_xyz,
    v_from_nu,
)


def _state(robot, rng):
    model = robot.model
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    return q, rng.normal(size=model.nv), rng.normal(size=model.nv)


def test_round_trips(paper_robot, rng):
    for _ in range(20):
        q, v, a = _state(paper_robot, rng)
        # rotations by an orthonormal matrix and back: exact to a few ulps
        np.testing.assert_allclose(v_from_nu(q, nu_from_v(q, v)), v, atol=1e-14)
        np.testing.assert_allclose(a_from_nudot(q, v, nudot_from_a(q, v, a)), a, atol=1e-13)


def test_rotation_matches_pinocchio(paper_robot, rng):
    for _ in range(5):
        q, _, _ = _state(paper_robot, rng)
        np.testing.assert_allclose(base_rotation(q), pin.Quaternion(q[3:7]).matrix(), atol=1e-15)


def _skew_to_vec(S):
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2


def test_nu_matches_finite_differences(paper_robot, rng):
    """nu is the time derivative of the world CM position and the world angular velocity,
    and nudot their second derivatives, along q(t) = q0 (+) (t v + t^2/2 a)."""
    model = paper_robot.model
    h = 1e-4
    for _ in range(10):
        q0, v, a = _state(paper_robot, rng)
        qs = [pin.integrate(model, q0, t * v + 0.5 * t * t * a) for t in (-h, 0.0, h)]
        p = [q[:3] for q in qs]
        R = [base_rotation(q) for q in qs]
        nu = nu_from_v(q0, v)
        nudot = nudot_from_a(q0, v, a)
        # central differences: truncation O(h^2) ~ 1e-8 times the state's scale, round-off ~1e-12/h
        np.testing.assert_allclose((p[2] - p[0]) / (2 * h), nu[:3], atol=1e-6)
        w = _skew_to_vec((R[2] - R[0]) / (2 * h) @ R[1].T)
        np.testing.assert_allclose(w, nu[3:6], atol=1e-6)
        np.testing.assert_allclose((p[2] - 2 * p[1] + p[0]) / h**2, nudot[:3], atol=1e-4)
        Rdd = (R[2] - 2 * R[1] + R[0]) / h**2
        W = pin.skew(nu[3:6])
        alpha = _skew_to_vec(Rdd @ R[1].T - W @ W)
        np.testing.assert_allclose(alpha, nudot[3:6], atol=1e-4)
        # the joint entries are Pinocchio's own
        np.testing.assert_array_equal(nu[6:], v[6:])


def test_cross_term_matters(paper_robot):
    """With the base spinning, W_vdot differs from R a_lin by R (w x v): the term is there."""
    q = paper_robot.home_configuration()
    v = np.zeros(16)
    v[0] = 8.0  # forward
    v[5] = 0.5  # yaw rate
    a = np.zeros(16)
    nudot = nudot_from_a(q, v, a)
    np.testing.assert_allclose(nudot[:3], [0.0, 4.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("angles", [(0.1, -0.05, 0.3), (-0.4, 0.7, -2.0), (0.0, 0.0, 0.0)])
def test_euler_xyz(angles):
    R = rotation_from_euler_xyz(*angles)
    np.testing.assert_allclose(euler_xyz(R), angles, atol=1e-14)
    # the paper's (22) is the body angular velocity of R(t) = Rx Ry Rz
    rates = np.array([0.3, -0.2, 0.5])
    h = 1e-6
    Rp = rotation_from_euler_xyz(*(np.array(angles) + h * rates))
    Rm = rotation_from_euler_xyz(*(np.array(angles) - h * rates))
    w_body = _skew_to_vec(R.T @ (Rp - Rm) / (2 * h))
    np.testing.assert_allclose(euler_rates_to_body_omega(np.array(angles)) @ rates, w_body, atol=1e-9)


def test_stacked_conversions_are_the_single_state_ones(paper_robot, rng):
    """nu_from_v / nudot_from_a / base_rotation on stacks (n, nq), (n, nv): each row the same bits as
    that row alone, and the stacked formula of swmr.channels before it called frames (einsum) to
    1e-15 of the values' scale (einsum sums the three products in another order: a few ulps)."""
    model = paper_robot.model
    states = [_state(paper_robot, rng) for _ in range(50)]
    q, v, a = (np.array(x) for x in zip(*states))
    R = base_rotation(q)
    nu, nudot = nu_from_v(q, v), nudot_from_a(q, v, a)
    assert R.shape == (50, 3, 3) and nu.shape == nudot.shape == (50, model.nv)
    for i in range(len(q)):
        np.testing.assert_array_equal(R[i], base_rotation(q[i]))
        np.testing.assert_array_equal(nu[i], nu_from_v(q[i], v[i]))
        np.testing.assert_array_equal(nudot[i], nudot_from_a(q[i], v[i], a[i]))
    # the formula channels.py had written out, vectorised, kept here as the reference
    old_acc = np.einsum("nij,nj->ni", R, a[:, :3] + np.cross(v[:, 3:6], v[:, :3]))
    old_omega = np.einsum("nij,nj->ni", R, v[:, 3:6])
    old_alpha = np.einsum("nij,nj->ni", R, a[:, 3:6])
    for new, old in ((nudot[:, :3], old_acc), (nu[:, 3:6], old_omega), (nudot[:, 3:6], old_alpha)):
        np.testing.assert_allclose(new, old, rtol=0, atol=1e-15 * np.abs(old).max())
    # and the inverses, stacked, round-trip as the single-state ones do
    np.testing.assert_allclose(v_from_nu(q, nu), v, atol=1e-14)
    np.testing.assert_allclose(a_from_nudot(q, v, nudot), a, atol=1e-13)
