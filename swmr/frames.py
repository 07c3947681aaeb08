"""Conversions between Pinocchio's free-flyer state and the paper's conventions.

Pinocchio's free-flyer velocity is in the base's local frame:
``v = [B_v (base CM velocity, base frame); B_w (angular velocity, base frame);
joint rates]``, and ``a = dv/dt`` of those components. The paper's generalized
speeds are ``nu = [W_v (world); W_w (world); joint rates]`` (its eq. 6c), and
``nudot = dnu/dt``. With R the base orientation (base -> world):

    W_v = R B_v,   W_w = R B_w
    W_vdot = R (B_a_lin + B_w x B_v),   W_wdot = R B_a_ang

(the cross term is what the change from a rotating frame brings; it vanishes
for the angular part because B_w x B_w = 0). Joint entries are unchanged.

Orientation angles are the paper's: roll phi about X, pitch theta, yaw psi in
that order, ``R = Rx(phi) Ry(theta) Rz(psi)`` (its eqs. 21-22).

This module is the one place where these conversions live.
"""

from __future__ import annotations

import numpy as np


def base_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation base -> world from a free-flyer ``q`` (quaternion x, y, z, w at q[3:7]).

    Accepts one configuration ``(nq,)`` or a stack ``(n, nq)``; returns ``(3, 3)`` or ``(n, 3, 3)``
    (a row of the stack gives the same bits as that row alone).
    """
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 3], q[..., 4], q[..., 5], q[..., 6]
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n
    rows = (
        (1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)),
        (s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)),
        (s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)),
    )
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rotate(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``R x`` for one rotation ``(3, 3)`` and vector ``(3,)``, or row by row for stacks
    ``(n, 3, 3)`` and ``(n, 3)``; each row gives the same bits as ``R[i] @ x[i]``."""
    return np.matmul(R, x[..., None])[..., 0]


def nu_from_v(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Paper's generalized speeds from Pinocchio's velocity, shape ``(nv,)`` (or ``(n, nv)``).

    Args:
        q: Configuration, shape ``(nq,)``, or a stack ``(n, nq)``.
        v: Velocity, shape ``(nv,)`` (or ``(n, nv)``): base part in the base frame, [m/s], [rad/s].

    Returns:
        ``[W_v; W_w; joint rates]``: base part in the world frame (a row of a stack gives the
        same bits as that row alone).
    """
    R = base_rotation(q)
    nu = np.array(v, dtype=float, copy=True)
    nu[..., 0:3] = rotate(R, nu[..., 0:3])
    nu[..., 3:6] = rotate(R, nu[..., 3:6])
    return nu


def v_from_nu(q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Inverse of :func:`nu_from_v` (one state or stacks)."""
    Rt = np.swapaxes(base_rotation(q), -1, -2)
    v = np.array(nu, dtype=float, copy=True)
    v[..., 0:3] = rotate(Rt, v[..., 0:3])
    v[..., 3:6] = rotate(Rt, v[..., 3:6])
    return v


def nudot_from_a(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Paper's ``nudot`` from Pinocchio's acceleration ``a`` at state (q, v), shape ``(nv,)``.

    Accepts one state (``q (nq,)``, ``v, a (nv,)``) or stacks (``(n, nq)``, ``(n, nv)``); a row
    of a stack gives the same bits as that row alone.

    Returns ``[W_vdot (classical acceleration of the base CM, world) [m/s^2];
    W_wdot [rad/s^2]; joint accelerations]``.
    """
    R = base_rotation(q)
    v = np.asarray(v, dtype=float)
    nudot = np.array(a, dtype=float, copy=True)
    nudot[..., 0:3] = rotate(R, nudot[..., 0:3] + np.cross(v[..., 3:6], v[..., 0:3]))
    nudot[..., 3:6] = rotate(R, nudot[..., 3:6])
    return nudot


def a_from_nudot(q: np.ndarray, v: np.ndarray, nudot: np.ndarray) -> np.ndarray:
    """Inverse of :func:`nudot_from_a` (one state or stacks)."""
    Rt = np.swapaxes(base_rotation(q), -1, -2)
    v = np.asarray(v, dtype=float)
    a = np.array(nudot, dtype=float, copy=True)
    a[..., 0:3] = rotate(Rt, a[..., 0:3]) - np.cross(v[..., 3:6], v[..., 0:3])
    a[..., 3:6] = rotate(Rt, a[..., 3:6])
    return a


def euler_xyz(R: np.ndarray) -> np.ndarray:
    """Paper's (roll, pitch, yaw) [rad] of a rotation ``R = Rx(roll) Ry(pitch) Rz(yaw)``.

    Accepts one matrix ``(3, 3)`` or a stack ``(n, 3, 3)``; returns ``(3,)`` or ``(n, 3)``.
    Pitch is in [-pi/2, pi/2].
    """
    R = np.asarray(R)
    roll = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    pitch = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
    yaw = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation_from_euler_xyz(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rx(roll) Ry(pitch) Rz(yaw)``, the inverse of :func:`euler_xyz`."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rx @ ry @ rz


def euler_rates_to_body_omega(euler: np.ndarray) -> np.ndarray:
    """The paper's eq. (22): matrix E with ``B_w = E [roll_dot, pitch_dot, yaw_dot]``."""
    _, pitch, yaw = euler
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array([[cp * cy, sy, 0.0], [-cp * sy, cy, 0.0], [sp, 0.0, 1.0]])
