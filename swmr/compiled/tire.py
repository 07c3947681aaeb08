"""Tire traction in numba: the law of :mod:`swmr.tire` and :mod:`swmr.traction` on plain arrays.

The readable reference stays :class:`swmr.traction.TireTraction` (with :mod:`swmr.tire`); the
kernels here follow it formula by formula, in the same floating-point order where numpy allows
it (``tests/test_compiled_tire.py`` holds the two equal to 1e-12 of each quantity's scale).

Kernels (``@numba.njit(cache=True)``, float64 arrays and scalars only):

- :func:`contact_kernel`: the contact point of a disc wheel on a packed terrain
  (:mod:`swmr.compiled.terrain`): the fixed-point iteration of :func:`swmr.tire.contact_point`,
  with its edge search (bisection on the swing, then in the normal cone) on heightmap ridges;
- :func:`slip_forces_kernel`, :func:`slip_rates_kernel`: the Magic Formula with combined slip, and
  the relaxation of the slips with slip-dependent lengths and the creep speed below 1 m/s;
- :func:`wheels_kernel`: :meth:`TireTraction.evaluate` for the four wheels, from the wheel
  joints' placements and local velocities (what Pinocchio's ``forwardKinematics`` gives), the
  per-wheel quantities of :class:`swmr.traction.TireState` and the spatial force on each spin
  joint in its local frame (what ``fext`` receives);
- :func:`generalized_kernel`: the same from the state ``(q, v, z)`` alone: the wheel kinematics
  in closed form along each wheel's joint chain (free-flyer base, then revolute and prismatic
  joints with constant placements), and the ground forces as generalized forces ``J^T f`` [N,
  N m] (so that no ``fext`` is needed: ``rnea(q, v, a, fext) = rnea(q, v, a) - J^T f``).

Per-wheel output: a ``(4, NCOL)`` array, one row per wheel (FR, FL, BR, BL), columns named by
the ``COL_*`` slices below (world frame unless said).

Frames: ``c`` wheel centre (the spin joint's origin), ``R`` the spin joint's rotation (its y
column is the axle), ``p`` contact point, ``n`` normal, ``e_x``/``e_y`` heading and lateral.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from swmr import tire as tire_law
from swmr.compiled.terrain import (
    OUT_OF_BOUNDS,
    friction_at,
    height_slope,
    out_of_bounds_error,
    pack_terrain,
)
from swmr.params import WHEEL_NAMES
from swmr.traction import TireState, TireTraction

# --- status codes ---------------------------------------------------------------------------------

OK = 0
"""A kernel's status: done."""
STATUS_OUT_OF_BOUNDS = OUT_OF_BOUNDS
"""A terrain query off a heightmap's extent (the terrain's own ``TerrainOutOfBounds``)."""
FLAT_WHEEL = 2
"""The axle is within 1e-9 rad of the terrain normal near the ground (``ContactNotFound``)."""
NOT_CONVERGED = 3
"""The contact iteration and the edge search did not converge near the ground (``ContactNotFound``)."""
_NO_EDGE = 4  # internal: the swing holds no edge, iterate on

# --- layouts --------------------------------------------------------------------------------------

COL_CENTRE, COL_CONTACT, COL_NORMAL = slice(0, 3), slice(3, 6), slice(6, 9)
COL_HEADING, COL_LATERAL = slice(9, 12), slice(12, 15)
COL_PEN, COL_FZ, COL_FLONG, COL_FLAT = 15, 16, 17, 18
COL_FORCE = slice(19, 22)
COL_MRR, COL_VX = 22, 23
COL_SLIP_V = slice(24, 26)
COL_PEN_RATE, COL_SPIN, COL_DK, COL_DA = 26, 27, 28, 29
COL_F_LOCAL, COL_M_LOCAL = slice(30, 33), slice(33, 36)
"""The spatial force on the spin joint, its local frame, about its origin (``fext``): linear [N], angular [N m]."""
COL_MOMENT, COL_AXLE = slice(36, 39), slice(39, 42)
"""World moment about the wheel centre [N m]; the unit axle."""
NCOL = 42

# tire parameter vector (pack_tire)
(TP_RADIUS, TP_KT, TP_CT, TP_LB, TP_LC, TP_LE, TP_AB, TP_AC, TP_AE, TP_RL, TP_RA, TP_FR, TP_TOL,
 TP_MAXIT, TP_MU) = range(15)

# joint chain codes (pack_chain)
J_NONE, J_REVOLUTE, J_REVOLUTE_UNBOUNDED, J_PRISMATIC = 0, 1, 2, 3
CHAIN_DEPTH = 4
"""Most joints between the free-flyer base and a spin joint (inclusive of the spin joint)."""
_AXES = {"X": 0, "Y": 1, "Z": 2}

RR_SPEED = tire_law.RR_SPEED
SLOPE_FLOOR = tire_law.RELAXATION_SLOPE_FLOOR
TIME_FLOOR = tire_law.RELAXATION_TIME_FLOOR
CREEP_SPEED = tire_law.CREEP_SPEED
CREEP_BELOW = tire_law.CREEP_BELOW


# --- the contact ----------------------------------------------------------------------------------


@numba.njit(cache=True)
def _plane(kind, p, gx, gy, gz, x, y):
    """``(h, nx, ny, nz, status)``: the tangent plane at (x, y) (:func:`swmr.tire._plane`)."""
    h, hx, hy, status = height_slope(kind, p, gx, gy, gz, x, y)
    k = 1.0 / math.sqrt(hx * hx + hy * hy + 1.0)
    return h, -hx * k, -hy * k, k, status


@numba.njit(cache=True)
def _on_plane(cx, cy, cz, ax, ay, az, radius, nx, ny, nz, offset):
    """``(px, py, pz, pen, nu)`` (:func:`swmr.tire._on_plane`); ``nu < 1e-9``: the wheel lies flat."""
    na = nx * ax + ny * ay + nz * az
    ux, uy, uz = nx - na * ax, ny - na * ay, nz - na * az
    nu = math.sqrt(ux * ux + uy * uy + uz * uz)
    if nu < 1e-9:
        return 0.0, 0.0, 0.0, 0.0, nu
    s = radius / nu
    px, py, pz = cx - s * ux, cy - s * uy, cz - s * uz
    pen = offset - (nx * px + ny * py + nz * pz)
    return px + pen * nx, py + pen * ny, pz + pen * nz, pen, nu


@numba.njit(cache=True)
def _write_contact(out, px, py, pz, nx, ny, nz, pen, ax, ay, az, nu):
    """``out[0:13] = p, n, pen, e_x, e_y`` (:func:`swmr.tire._contact`)."""
    ex, ey, ez = (ay * nz - az * ny) / nu, (az * nx - ax * nz) / nu, (ax * ny - ay * nx) / nu
    out[0], out[1], out[2] = px, py, pz
    out[3], out[4], out[5] = nx, ny, nz
    out[6] = pen
    out[7], out[8], out[9] = ex, ey, ez
    out[10], out[11], out[12] = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex


@numba.njit(cache=True)
def _at(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, x0, y0, dx, dy, t):
    """The plane at r(t) = r0 + t (dx, dy), the projected point and the signed move along the swing
    (``at`` of :func:`swmr.tire._edge_contact`): ``(move, x, y, h, nx, ny, nz, px, py, pz, pen, nu, status)``."""
    x, y = x0 + t * dx, y0 + t * dy
    h, nx, ny, nz, status = _plane(kind, p, gx, gy, gz, x, y)
    if status != 0:
        return 0.0, x, y, h, nx, ny, nz, 0.0, 0.0, 0.0, 0.0, 0.0, status
    px, py, pz, pen, nu = _on_plane(cx, cy, cz, ax, ay, az, radius, nx, ny, nz, nx * x + ny * y + nz * h)
    if nu < 1e-9:
        return 0.0, x, y, h, nx, ny, nz, px, py, pz, pen, nu, FLAT_WHEEL
    return (px - x) * dx + (py - y) * dy, x, y, h, nx, ny, nz, px, py, pz, pen, nu, 0


@numba.njit(cache=True)
def _blend(cx, cy, cz, ax, ay, az, radius, n0x, n0y, n0z, d0, n1x, n1y, n1z, d1, lam):
    """The plane of the pencil through the edge at ``lam`` (``blend`` of :func:`swmr.tire._edge_contact`):
    ``(g, nx, ny, nz, px, py, pz, pen, nu)``."""
    mx, my, mz = (1.0 - lam) * n0x + lam * n1x, (1.0 - lam) * n0y + lam * n1y, (1.0 - lam) * n0z + lam * n1z
    k = 1.0 / math.sqrt(mx * mx + my * my + mz * mz)
    nx, ny, nz = mx * k, my * k, mz * k
    px, py, pz, pen, nu = _on_plane(cx, cy, cz, ax, ay, az, radius, nx, ny, nz, ((1.0 - lam) * d0 + lam * d1) * k)
    g = (n1x * px + n1y * py + n1z * pz - d1) - (n0x * px + n0y * py + n0z * pz - d0)
    return g, nx, ny, nz, px, py, pz, pen, nu


@numba.njit(cache=True)
def _edge(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, x0, y0, x1, y1, tol, out):
    """:func:`swmr.tire._edge_contact`: the contact where the iteration swings between (x0, y0) and
    (x1, y1); a status (``OK``: ``out`` holds it, ``_NO_EDGE``: iterate on, else an error)."""
    dx, dy = x1 - x0, y1 - y0
    lo = _at(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, x0, y0, dx, dy, 0.0)
    if lo[12] != 0:
        return lo[12]
    hi = _at(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, x0, y0, dx, dy, 1.0)
    if hi[12] != 0:
        return hi[12]
    if not (lo[0] > 0.0 > hi[0]):
        return _NO_EDGE
    t0, t1 = 0.0, 1.0
    length = math.hypot(dx, dy)
    while (t1 - t0) * length > tol:
        tm = 0.5 * (t0 + t1)
        if tm == t0 or tm == t1:
            break
        mid = _at(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, x0, y0, dx, dy, tm)
        if mid[12] != 0:
            return mid[12]
        if math.hypot(mid[7] - mid[1], mid[8] - mid[2]) <= tol:
            _write_contact(out, mid[7], mid[8], mid[9], mid[4], mid[5], mid[6], mid[10], ax, ay, az, mid[11])
            return OK
        if mid[0] > 0.0:
            t0, lo = tm, mid
        else:
            t1, hi = tm, mid
    n0x, n0y, n0z = lo[4], lo[5], lo[6]
    n1x, n1y, n1z = hi[4], hi[5], hi[6]
    d0 = n0x * lo[1] + n0y * lo[2] + n0z * lo[3]
    d1 = n1x * hi[1] + n1y * hi[2] + n1z * hi[3]
    b0 = _blend(cx, cy, cz, ax, ay, az, radius, n0x, n0y, n0z, d0, n1x, n1y, n1z, d1, 0.0)
    if b0[8] < 1e-9:
        return FLAT_WHEEL
    b1 = _blend(cx, cy, cz, ax, ay, az, radius, n0x, n0y, n0z, d0, n1x, n1y, n1z, d1, 1.0)
    if b1[8] < 1e-9:
        return FLAT_WHEEL
    g0, g1 = b0[0], b1[0]
    if not (g0 > 0.0 > g1 or g0 < 0.0 < g1):
        return _NO_EDGE
    sign0 = g0 > 0.0
    l0, l1 = 0.0, 1.0
    for _ in range(200):
        lm = 0.5 * (l0 + l1)
        g, nx, ny, nz, px, py, pz, pen, nu = _blend(cx, cy, cz, ax, ay, az, radius, n0x, n0y, n0z, d0, n1x, n1y, n1z,
                                                   d1, lm)
        if nu < 1e-9:
            return FLAT_WHEEL
        if abs(g) <= tol or lm == l0 or lm == l1:
            _write_contact(out, px, py, pz, nx, ny, nz, pen, ax, ay, az, nu)
            return OK
        if (g > 0.0) == sign0:
            l0 = lm
        else:
            l1 = lm
    return _NO_EDGE


@numba.njit(cache=True)
def contact_kernel(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, tol, max_iter, out):
    """The contact of a disc wheel with the packed terrain (:func:`swmr.tire.contact_point`).

    Args:
        kind, p, gx, gy, gz: The packed terrain (:func:`swmr.compiled.terrain.pack_terrain`).
        cx, cy, cz: Wheel centre, world [m]. ax, ay, az: Axle, world (normalised here).
        radius: Disc radius [m]. tol: Convergence [m]. max_iter: Most plane updates.
        out: ``(13,)``, receives ``p (3) [m], n (3), pen [m], e_x (3), e_y (3)``.

    Returns:
        ``(status, x, y)``: :data:`OK`, :data:`STATUS_OUT_OF_BOUNDS` (at the query point (x, y) [m]),
        :data:`FLAT_WHEEL` or :data:`NOT_CONVERGED`.
    """
    norm_a = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / norm_a, ay / norm_a, az / norm_a
    x, y = cx, cy
    has_prev = False
    x_prev, y_prev, step_prev = 0.0, 0.0, 0.0
    for _ in range(max_iter):
        h, nx, ny, nz, status = _plane(kind, p, gx, gy, gz, x, y)
        if status != 0:
            return status, x, y
        px, py, pz, pen, nu = _on_plane(cx, cy, cz, ax, ay, az, radius, nx, ny, nz, nx * x + ny * y + nz * h)
        if nu < 1e-9:
            return FLAT_WHEEL, x, y
        dx, dy = px - x, py - y
        step = math.hypot(dx, dy)
        if step <= tol:
            _write_contact(out, px, py, pz, nx, ny, nz, pen, ax, ay, az, nu)
            return OK, x, y
        if not math.isfinite(step):
            break
        if has_prev and step > 0.5 * step_prev and dx * (x - x_prev) + dy * (y - y_prev) < 0:
            found = _edge(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, x_prev, y_prev, x, y, tol, out)
            if found == OK:
                return OK, x, y
            if found != _NO_EDGE:
                return found, x, y
        has_prev = True
        x_prev, y_prev, step_prev = x, y, step
        x, y = px, py
    return NOT_CONVERGED, x, y


@numba.njit(cache=True)
def _wheel_contact(kind, p, gx, gy, gz, tp, cx, cy, cz, ax, ay, az, out):
    """:meth:`swmr.traction.TireTraction._contact`: NaN in, NaN out; a wheel that lies flat (or whose
    search fails) more than a radius above the ground touches nothing. ``(status, x, y)``."""
    radius = tp[TP_RADIUS]
    if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(cz)
            and math.isfinite(ax) and math.isfinite(ay) and math.isfinite(az)):
        for k in range(13):
            out[k] = math.nan
        return OK, cx, cy
    status, x, y = contact_kernel(kind, p, gx, gy, gz, cx, cy, cz, ax, ay, az, radius, tp[TP_TOL],
                                  int(tp[TP_MAXIT]), out)
    if status == FLAT_WHEEL or status == NOT_CONVERGED:
        ground, _, _, st = height_slope(kind, p, gx, gy, gz, cx, cy)
        if st != 0:
            return st, cx, cy
        if cz - ground <= radius:
            return status, x, y
        out[0], out[1], out[2] = cx, cy, ground
        out[3], out[4], out[5] = 0.0, 0.0, 1.0
        out[6] = ground + radius - cz
        out[7], out[8], out[9] = 1.0, 0.0, 0.0
        out[10], out[11], out[12] = 0.0, 1.0, 0.0
        return OK, x, y
    return status, x, y


# --- the slip law ---------------------------------------------------------------------------------


@numba.njit(cache=True)
def _npmax(a, b):
    """``np.maximum`` of two floats: NaN if either is NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.nan
    return max(a, b)


@numba.njit(cache=True)
def _mf(x, B, C, D, E):
    """The Magic Formula ``D sin(C atan(B x - E (B x - atan(B x))))`` (:func:`swmr.tire.magic_formula`)."""
    bx = B * x
    return D * math.sin(C * math.atan(bx - E * (bx - math.atan(bx))))


@numba.njit(cache=True)
def slip_forces_kernel(kappa, tana, Fz, mu, tp):
    """``(F_long, F_lat)`` [N] (:func:`swmr.tire.slip_forces`) of one wheel: slips ``kappa``,
    ``tana`` [-], load ``Fz`` [N] >= 0, friction ``mu`` [-], tire parameters ``tp`` (:func:`pack_tire`)."""
    D = mu * Fz
    s = math.sqrt(kappa * kappa + tana * tana)
    if s == 0.0:
        g_long = tp[TP_LB] * tp[TP_LC] * D
        g_lat = tp[TP_AB] * tp[TP_AC] * D
    else:
        g_long = _mf(s, tp[TP_LB], tp[TP_LC], D, tp[TP_LE]) / s
        g_lat = _mf(math.atan(s), tp[TP_AB], tp[TP_AC], D, tp[TP_AE]) / s
    return kappa * g_long, -tana * g_lat


@numba.njit(cache=True)
def _slope_ratio(x, B, C, E):
    """``MF'(x) / MF'(0)`` (:func:`swmr.tire._slope_ratio`)."""
    bx = B * x
    phi = bx - E * (bx - math.atan(bx))
    dphi = B * (1.0 - E) + E * B / (1.0 + bx * bx)
    return math.cos(C * math.atan(phi)) / (1.0 + phi * phi) * dphi / B


@numba.njit(cache=True)
def slip_rates_kernel(kappa, tana, Vx, Vsx, Vsy, tp):
    """``(dkappa/dt, dtana/dt)`` [1/s] (:func:`swmr.tire.slip_rates`, with
    :func:`~swmr.tire.relaxation_lengths` and :func:`~swmr.tire.relaxation_speed`): forward speed
    ``Vx`` and slip velocities ``Vsx``, ``Vsy`` [m/s]."""
    speed = abs(Vx)
    if speed < CREEP_BELOW:
        blend = 0.5 * (1.0 + math.cos(math.pi * min(speed, CREEP_BELOW) / CREEP_BELOW))
    else:
        blend = 0.0
    v_relax = speed + CREEP_SPEED * blend
    s = math.sqrt(kappa * kappa + tana * tana)
    g_long = _npmax(_slope_ratio(s, tp[TP_LB], tp[TP_LC], tp[TP_LE]), SLOPE_FLOOR)
    g_lat = _npmax(_slope_ratio(math.atan(s), tp[TP_AB], tp[TP_AC], tp[TP_AE]) / (1.0 + s * s), SLOPE_FLOOR)
    least = speed * TIME_FLOOR
    sigma_long = _npmax(tp[TP_RL] * g_long, least)
    sigma_lat = _npmax(tp[TP_RA] * g_lat, least)
    return (-Vsx - v_relax * kappa) / sigma_long, (Vsy - v_relax * tana) / sigma_lat


# --- one wheel ------------------------------------------------------------------------------------


@numba.njit(cache=True)
def _wheel(kind, p, gx, gy, gz, gmu, tp, R, cx, cy, cz, vcx, vcy, vcz, wx, wy, wz, spin, kappa, tana, row, ct):
    """One wheel of :meth:`TireTraction.evaluate` into ``row`` (``NCOL``): world rotation ``R`` (3, 3)
    of the spin joint, centre ``c`` [m], centre velocity ``v_c`` [m/s] and angular velocity ``w``
    [rad/s] (world), spin rate [rad/s], slips. ``ct`` (13,) is scratch. ``(status, x, y)``."""
    ax, ay, az = R[0, 1], R[1, 1], R[2, 1]
    row[0], row[1], row[2] = cx, cy, cz
    row[39], row[40], row[41] = ax, ay, az  # written first: a failure's message names them
    status, x, y = _wheel_contact(kind, p, gx, gy, gz, tp, cx, cy, cz, ax, ay, az, ct)
    if status != OK:
        return status, x, y
    px, py, pz = ct[0], ct[1], ct[2]
    nx, ny, nz = ct[3], ct[4], ct[5]
    pen = ct[6]
    ex, ey, ez = ct[7], ct[8], ct[9]
    lx, ly, lz = ct[10], ct[11], ct[12]
    rx, ry, rz = px - cx, py - cy, pz - cz
    vpx = vcx + (wy * rz - wz * ry)
    vpy = vcy + (wz * rx - wx * rz)
    vpz = vcz + (wx * ry - wy * rx)
    pen_rate = -(nx * vpx + ny * vpy + nz * vpz)
    vx = ex * vcx + ey * vcy + ez * vcz
    vsx = ex * vpx + ey * vpy + ez * vpz
    vsy = lx * vpx + ly * vpy + lz * vpz
    loaded = math.sqrt(rx * rx + ry * ry + rz * rz)
    if pen > 0.0:
        fz = _npmax(tp[TP_KT] * pen + tp[TP_CT] * pen_rate, 0.0)
    else:
        fz = 0.0
    if math.isnan(pen + pen_rate):
        fz = math.nan
    mu, st = friction_at(kind, p, gx, gy, gmu, px, py)
    if st != 0:
        return st, px, py
    f_long, f_lat = slip_forces_kernel(kappa, tana, fz, mu, tp)
    m_rr = -tp[TP_FR] * fz * loaded * math.tanh(spin * loaded / RR_SPEED)
    fx = f_long * ex + f_lat * lx + fz * nx
    fy = f_long * ey + f_lat * ly + fz * ny
    fzw = f_long * ez + f_lat * lz + fz * nz
    dk, da = slip_rates_kernel(kappa, tana, vx, vsx, vsy, tp)
    mx = ry * fzw - rz * fy + m_rr * ax
    my = rz * fx - rx * fzw + m_rr * ay
    mz = rx * fy - ry * fx + m_rr * az
    for k in range(6):
        row[3 + k] = ct[k]  # contact, normal
        row[9 + k] = ct[7 + k]  # heading, lateral
    row[COL_PEN] = pen
    row[COL_FZ], row[COL_FLONG], row[COL_FLAT] = fz, f_long, f_lat
    row[19], row[20], row[21] = fx, fy, fzw
    row[COL_MRR], row[COL_VX] = m_rr, vx
    row[24], row[25] = vsx, vsy
    row[COL_PEN_RATE], row[COL_SPIN], row[COL_DK], row[COL_DA] = pen_rate, spin, dk, da
    for k in range(3):  # R^T F, R^T M
        row[30 + k] = R[0, k] * fx + R[1, k] * fy + R[2, k] * fzw
        row[33 + k] = R[0, k] * mx + R[1, k] * my + R[2, k] * mz
    row[36], row[37], row[38] = mx, my, mz
    return OK, x, y


@numba.njit(cache=True)
def wheels_kernel(terrain_i, p, gx, gy, gz, gmu, tp, kin, z, ws):
    """:meth:`swmr.traction.TireTraction.evaluate` from Pinocchio's forward kinematics.

    Args:
        terrain_i: ``[kind]`` of the packed terrain; p, gx, gy, gz, gmu: its arrays.
        tp: Tire parameters (:func:`pack_tire`).
        kin: ``(4, 19)`` per wheel: the spin joint's ``oMi`` rotation (row-major, 9), translation (3)
            [m], ``data.v`` linear (3) [m/s] and angular (3) [rad/s] (local frame), the spin rate [rad/s].
        z: Slip states ``[kappa (4), tana (4)]``.
        ws: ``(4, NCOL)`` output, one row per wheel.

    Returns:
        ``(status, wheel, x, y)``: :data:`OK`, or the first failing wheel's status and query point.
    """
    kind = terrain_i[0]
    R = np.empty((3, 3))
    ct = np.empty(13)
    for i in range(4):
        k = kin[i]
        for r in range(3):
            for c in range(3):
                R[r, c] = k[3 * r + c]
        vl0, vl1, vl2, wl0, wl1, wl2 = k[12], k[13], k[14], k[15], k[16], k[17]
        vcx = R[0, 0] * vl0 + R[0, 1] * vl1 + R[0, 2] * vl2
        vcy = R[1, 0] * vl0 + R[1, 1] * vl1 + R[1, 2] * vl2
        vcz = R[2, 0] * vl0 + R[2, 1] * vl1 + R[2, 2] * vl2
        wx = R[0, 0] * wl0 + R[0, 1] * wl1 + R[0, 2] * wl2
        wy = R[1, 0] * wl0 + R[1, 1] * wl1 + R[1, 2] * wl2
        wz = R[2, 0] * wl0 + R[2, 1] * wl1 + R[2, 2] * wl2
        status, x, y = _wheel(kind, p, gx, gy, gz, gmu, tp, R, k[9], k[10], k[11], vcx, vcy, vcz, wx, wy, wz, k[18],
                              z[i], z[4 + i], ws[i], ct)
        if status != OK:
            return status, i, x, y
    return OK, -1, 0.0, 0.0


# --- closed-form wheel kinematics and J^T f -------------------------------------------------------


@numba.njit(cache=True)
def _quat_to_rot(qx, qy, qz, qw, R):
    """Eigen's ``Quaternion::toRotationMatrix`` (what Pinocchio's free flyer uses; no normalisation)."""
    tx, ty, tz = 2.0 * qx, 2.0 * qy, 2.0 * qz
    twx, twy, twz = tx * qw, ty * qw, tz * qw
    txx, txy, txz = tx * qx, ty * qx, tz * qx
    tyy, tyz, tzz = ty * qy, tz * qy, tz * qz
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - (tyy + tzz), txy - twz, txz + twy
    R[1, 0], R[1, 1], R[1, 2] = txy + twz, 1.0 - (txx + tzz), tyz - twx
    R[2, 0], R[2, 1], R[2, 2] = txz - twy, tyz + twx, 1.0 - (txx + tyy)


@numba.njit(cache=True)
def _axis_rotation(axis, c, s, out):
    """Rotation by the angle (cos c, sin s) about coordinate axis 0, 1 or 2."""
    for r in range(3):
        for k in range(3):
            out[r, k] = 0.0
    i, j, k = axis, (axis + 1) % 3, (axis + 2) % 3
    out[i, i] = 1.0
    out[j, j], out[j, k] = c, -s
    out[k, j], out[k, k] = s, c


@numba.njit(cache=True)
def generalized_kernel(terrain_i, p, gx, gy, gz, gmu, tp, chain_i, chain_f, q, v, z, ws, tau):
    """Tire traction from the state alone: wheel kinematics in closed form, forces as ``J^T f``.

    Args:
        terrain_i: ``[kind]``; p, gx, gy, gz, gmu: the packed terrain. tp: :func:`pack_tire`.
        chain_i: ``(4 * CHAIN_DEPTH * 4,)`` int, per wheel and joint below the base (wheel-major):
            ``[code (J_*), axis 0/1/2, idx_q, idx_v]`` (``J_NONE`` past the spin joint, which is last).
        chain_f: ``(4 * CHAIN_DEPTH * 12,)``: the joint's placement in its parent, rotation row-major
            (9) and translation (3) [m].
        q, v: Pinocchio configuration (free-flyer base first) and velocity. z: slips ``(8,)``.
        ws: ``(4, NCOL)`` output per wheel. tau: ``(nv,)`` output: ``J^T f`` of the four wheels'
            ground forces [N, N m] (add it to the joint forces; no ``fext``).

    Returns:
        ``(status, wheel, x, y)`` as :func:`wheels_kernel`.
    """
    kind = terrain_i[0]
    Rb = np.empty((3, 3))
    _quat_to_rot(q[3], q[4], q[5], q[6], Rb)
    bx, by, bz = q[0], q[1], q[2]
    wb = np.empty(3)
    vb = np.empty(3)
    for r in range(3):
        vb[r] = Rb[r, 0] * v[0] + Rb[r, 1] * v[1] + Rb[r, 2] * v[2]
        wb[r] = Rb[r, 0] * v[3] + Rb[r, 1] * v[4] + Rb[r, 2] * v[5]
    for k in range(tau.size):
        tau[k] = 0.0
    R = np.empty((3, 3))
    Rp = np.empty((3, 3))
    Rj = np.empty((3, 3))
    T = np.empty((3, 3))
    ct = np.empty(13)
    axes = np.empty((CHAIN_DEPTH, 3))  # world joint axes of the chain
    origins = np.empty((CHAIN_DEPTH, 3))
    codes = np.empty(CHAIN_DEPTH, np.int64)
    for i in range(4):
        Rp[:, :] = Rb
        ox, oy, oz = bx, by, bz
        wx, wy, wz = wb[0], wb[1], wb[2]
        vx, vy, vz = vb[0], vb[1], vb[2]
        spin = 0.0
        n = 0
        for d in range(CHAIN_DEPTH):
            ci = 4 * (CHAIN_DEPTH * i + d)
            code = chain_i[ci]
            if code == J_NONE:
                break
            ax, iq, iv = chain_i[ci + 1], chain_i[ci + 2], chain_i[ci + 3]
            cf = 12 * (CHAIN_DEPTH * i + d)
            # origin: o_p + R_p t; rotation R_p R_place
            tx, ty, tz = chain_f[cf + 9], chain_f[cf + 10], chain_f[cf + 11]
            nox = ox + Rp[0, 0] * tx + Rp[0, 1] * ty + Rp[0, 2] * tz
            noy = oy + Rp[1, 0] * tx + Rp[1, 1] * ty + Rp[1, 2] * tz
            noz = oz + Rp[2, 0] * tx + Rp[2, 1] * ty + Rp[2, 2] * tz
            for r in range(3):
                for c in range(3):
                    T[r, c] = Rp[r, 0] * chain_f[cf + c] + Rp[r, 1] * chain_f[cf + 3 + c] + Rp[r, 2] * chain_f[cf + 6 + c]
            ux, uy, uz = T[0, ax], T[1, ax], T[2, ax]  # the joint axis, world (fixed by its own motion)
            qd = v[iv]
            if code == J_PRISMATIC:
                s = q[iq]
                nox, noy, noz = nox + ux * s, noy + uy * s, noz + uz * s
            # the parent's velocity carried to the new origin (the parent's angular velocity)
            rx, ry, rz = nox - ox, noy - oy, noz - oz
            vx, vy, vz = vx + (wy * rz - wz * ry), vy + (wz * rx - wx * rz), vz + (wx * ry - wy * rx)
            if code == J_PRISMATIC:
                vx, vy, vz = vx + ux * qd, vy + uy * qd, vz + uz * qd
                Rp[:, :] = T
            else:
                if code == J_REVOLUTE:
                    c_, s_ = math.cos(q[iq]), math.sin(q[iq])
                else:
                    c_, s_ = q[iq], q[iq + 1]
                _axis_rotation(ax, c_, s_, Rj)
                for r in range(3):
                    for c in range(3):
                        Rp[r, c] = T[r, 0] * Rj[0, c] + T[r, 1] * Rj[1, c] + T[r, 2] * Rj[2, c]
                wx, wy, wz = wx + ux * qd, wy + uy * qd, wz + uz * qd
                spin = qd
            codes[n] = code
            axes[n, 0], axes[n, 1], axes[n, 2] = ux, uy, uz
            origins[n, 0], origins[n, 1], origins[n, 2] = nox, noy, noz
            n += 1
            ox, oy, oz = nox, noy, noz
        R[:, :] = Rp
        row = ws[i]
        status, x, y = _wheel(kind, p, gx, gy, gz, gmu, tp, R, ox, oy, oz, vx, vy, vz, wx, wy, wz, spin, z[i],
                              z[4 + i], row, ct)
        if status != OK:
            return status, i, x, y
        fx, fy, fzw = row[19], row[20], row[21]
        mx, my, mz = row[36], row[37], row[38]
        # base: the wrench in the base frame about its origin
        rx, ry, rz = ox - bx, oy - by, oz - bz
        mbx, mby, mbz = mx + (ry * fzw - rz * fy), my + (rz * fx - rx * fzw), mz + (rx * fy - ry * fx)
        for k in range(3):
            tau[k] += Rb[0, k] * fx + Rb[1, k] * fy + Rb[2, k] * fzw
            tau[3 + k] += Rb[0, k] * mbx + Rb[1, k] * mby + Rb[2, k] * mbz
        for d in range(n):
            ux, uy, uz = axes[d, 0], axes[d, 1], axes[d, 2]
            iv = chain_i[4 * (CHAIN_DEPTH * i + d) + 3]
            if codes[d] == J_PRISMATIC:
                tau[iv] += ux * fx + uy * fy + uz * fzw
            else:
                rx, ry, rz = ox - origins[d, 0], oy - origins[d, 1], oz - origins[d, 2]
                tau[iv] += (ux * (mx + (ry * fzw - rz * fy)) + uy * (my + (rz * fx - rx * fzw))
                            + uz * (mz + (rx * fy - ry * fx)))
    return OK, -1, 0.0, 0.0


# --- packing and the Python face ------------------------------------------------------------------


def pack_tire(params) -> np.ndarray:
    """The tire parameter vector of ``params`` (:class:`swmr.params.RobotParams`): radius [m],
    kt [N/m], ct [N s/m], the six Magic Formula factors, relaxation lengths [m], f_r [-], the
    contact search's tol [m] and max_iter (those of :func:`swmr.tire.contact_point`)."""
    t = params.tire
    tp = np.zeros(15)
    tp[TP_RADIUS], tp[TP_KT], tp[TP_CT] = params.wheel.radius, t.stiffness, t.damping
    tp[TP_LB], tp[TP_LC], tp[TP_LE] = t.long_B, t.long_C, t.long_E
    tp[TP_AB], tp[TP_AC], tp[TP_AE] = t.lat_B, t.lat_C, t.lat_E
    tp[TP_RL], tp[TP_RA], tp[TP_FR] = t.relaxation_long, t.relaxation_lat, t.rolling_resistance
    tp[TP_TOL], tp[TP_MAXIT] = 1e-12, 20
    return tp


def pack_chain(robot):
    """``(chain_i, chain_f)`` of :func:`generalized_kernel`: each spin joint's chain below the base,
    from the Pinocchio model; None if a joint is of a kind the kernel does not write (the
    closed form covers the free-flyer root and axis-aligned revolute, continuous and prismatic joints)."""
    model = robot.model
    if model.joints[1].shortname() != "JointModelFreeFlyer" or model.parents[1] != 0:
        return None
    chain_i = np.zeros((4, CHAIN_DEPTH, 4), dtype=np.int64)
    chain_f = np.zeros((4, CHAIN_DEPTH, 12))
    for w, name in enumerate(WHEEL_NAMES):
        j = robot.wheels[name].spin.joint_id
        chain = []
        while j > 1:
            chain.append(j)
            j = model.parents[j]
        if j != 1 or len(chain) > CHAIN_DEPTH:
            return None
        for d, jid in enumerate(reversed(chain)):
            short = model.joints[jid].shortname()
            for prefix, code in (("JointModelRUB", J_REVOLUTE_UNBOUNDED), ("JointModelR", J_REVOLUTE),
                                 ("JointModelP", J_PRISMATIC)):
                rest = short[len(prefix):]
                if short.startswith(prefix) and rest in _AXES:
                    break
            else:
                return None
            M = model.jointPlacements[jid]
            chain_i[w, d] = (code, _AXES[rest], model.joints[jid].idx_q, model.joints[jid].idx_v)
            chain_f[w, d, :9] = M.rotation.reshape(-1)
            chain_f[w, d, 9:] = M.translation
    return chain_i.reshape(-1), chain_f.reshape(-1)


class CompiledTireTraction:
    """:class:`swmr.traction.TireTraction` on the kernels (same robot, same terrain).

    Build with :meth:`build` (None when the terrain is not a built-in kind or a wheel's joint chain
    is not one the closed form covers: then the Python path is the one to use).

    Attributes:
        ws: ``(4, NCOL)`` the last evaluation's per-wheel quantities (``COL_*``).
        tau: ``(nv,)`` the last :meth:`generalized` call's ``J^T f``.
    """

    def __init__(self, robot, terrain, packed, chain):
        self.robot = robot
        self.reference = TireTraction(robot, terrain)  # for the error messages: the same as the Python path's
        self.packed = packed
        self.args = (np.array([packed.kind], dtype=np.int64), packed.p, packed.gx, packed.gy, packed.gz, packed.gmu,
                     pack_tire(robot.params))
        self.chain = chain
        self.spin_joint = list(self.reference.spin_joint)
        self.spin_v = self.reference.spin_v
        self.ws = np.zeros((4, NCOL))
        self.tau = np.zeros(robot.model.nv)
        self._kin = np.zeros((4, 19))

    @classmethod
    def build(cls, robot, terrain):
        """The compiled traction of ``robot`` on ``terrain``, or None (see the class)."""
        packed = pack_terrain(terrain)
        if packed is None or robot.params.traction != "tire":
            return None
        chain = pack_chain(robot)
        if chain is None:
            return None
        return cls(robot, terrain, packed, chain)

    def _raise(self, status, wheel, x, y):
        """Raise what the Python path raises for wheel ``wheel``'s failure (status, at (x, y) [m]): the
        reference's contact search is run again for that wheel and raises its own error (the terrain's
        ``TerrainOutOfBounds`` or ``ContactNotFound``); if it finds the contact, the failure was the
        friction's query at the contact point, off a heightmap's friction grid."""
        c = self.ws[wheel, COL_CENTRE].copy()
        a = self.ws[wheel, COL_AXLE].copy()
        self.reference._contact(c, a)
        if status == STATUS_OUT_OF_BOUNDS:
            raise out_of_bounds_error(self.packed, x, y)
        raise RuntimeError(f"the compiled contact search of wheel {WHEEL_NAMES[wheel]} failed (status {status}) "
                           "where the Python one did not")

    def evaluate(self, data, v, z, fext=None) -> TireState:
        """:meth:`TireTraction.evaluate` on the kernel: from ``data`` after ``forwardKinematics``
        (positions and velocities); writes ``fext`` of the spin joints when given."""
        kin = self._kin
        for i, jid in enumerate(self.spin_joint):
            M = data.oMi[jid]
            vel = data.v[jid]
            kin[i, :9] = M.rotation.reshape(-1)
            kin[i, 9:12] = M.translation
            kin[i, 12:15] = vel.linear
            kin[i, 15:18] = vel.angular
        kin[:, 18] = v[self.spin_v]
        z = np.ascontiguousarray(z, dtype=float)
        result = wheels_kernel(*self.args, kin, z, self.ws)
        if result[0] != OK:
            self._raise(*result)
        if fext is not None:
            for i, jid in enumerate(self.spin_joint):
                fext[jid].linear = self.ws[i, COL_F_LOCAL]
                fext[jid].angular = self.ws[i, COL_M_LOCAL]
        return self.state()

    def generalized(self, q, v, z) -> np.ndarray:
        """``J^T f`` [N, N m], ``(nv,)``, of the ground forces at (q, v, z); fills :attr:`ws`.
        No Pinocchio call (the kinematics in closed form)."""
        result = generalized_kernel(*self.args, *self.chain, q, v, np.ascontiguousarray(z, dtype=float), self.ws,
                                    self.tau)
        if result[0] != OK:
            self._raise(*result)
        return self.tau

    def state(self):
        """The last evaluation as a :class:`swmr.traction.TireState` (copies)."""
        return tire_state(self.ws)


def tire_state(ws: np.ndarray):
    """The per-wheel rows ``ws`` ``(4, NCOL)`` as a :class:`swmr.traction.TireState` (copies)."""
    return TireState(
        centre=ws[:, COL_CENTRE].copy(), contact=ws[:, COL_CONTACT].copy(), normal=ws[:, COL_NORMAL].copy(),
        heading=ws[:, COL_HEADING].copy(), lateral=ws[:, COL_LATERAL].copy(), penetration=ws[:, COL_PEN].copy(),
        normal_force=ws[:, COL_FZ].copy(), long_force=ws[:, COL_FLONG].copy(), lat_force=ws[:, COL_FLAT].copy(),
        force=ws[:, COL_FORCE].copy(), rolling_moment=ws[:, COL_MRR].copy(), forward_speed=ws[:, COL_VX].copy(),
        slip_velocity=ws[:, COL_SLIP_V].copy(), penetration_rate=ws[:, COL_PEN_RATE].copy(),
        spin_rate=ws[:, COL_SPIN].copy(), dz=np.concatenate((ws[:, COL_DK], ws[:, COL_DA])),
    )
