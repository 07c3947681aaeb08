"""The compiled RK4 (Munthe-Kaas) step of a robot on the paper's traction.

The physics is that of :class:`swmr.dynamics.RobotDynamics` (suspension, vertical tire force,
course keeper, prescribed or computed-torque arms, the hybrid solve), in the same order of
operations where it matters, with two changes of form that leave the mathematics exact:

- The ground forces enter as generalized forces ``J^T f`` in closed form instead of Pinocchio's
  ``fext``: each wheel joint is a prismatic joint along the base z axis, child of the base, so a
  force ``F`` (base frame) at the wheel centre ``p`` (base frame) with moment ``M`` about it gives
  ``(F, M + p x F)`` on the base's six rates and ``F_z`` on its suspension's rate; the heading
  moment Nn acts on the base's angular rates. :func:`supports` refuses a model where a wheel joint
  is not so (it then runs on the Python path).
- RNEA is called with zero acceleration (the bias forces ``nle``) and the prescribed joints' part
  is added from CRBA's ``M``: ``RNEA(q, v, [0; a_p]) = nle + M[:, p] a_p``.

Per RK4 stage Python calls ``pinocchio.integrate``, ``crba``, ``rnea`` and ``exp6``/``Jlog6``
(Pinocchio stays the dynamics core) and one kernel (:func:`stage`) that evaluates the force laws,
solves for the free accelerations (Cholesky of ``M_ff``) and combines the stages in preallocated
buffers. The prescribed arm joints are imposed through the increment: ``xi_arm = q_ref - q_n``.
"""

from __future__ import annotations

import math

import numba

from swmr.compiled.lie import tangent_series
from swmr.compiled.linalg import free_accelerations, prescribed_torques
from swmr.compiled.reference import course_keeper, quintic, speed_reference
from swmr.compiled.terrain import friction_at, height_slope
from swmr.simulate import RUNAWAY_SPEED

# rows of the work array W (each of length nv)
XI, VS, KSUM, ASUM, ACC, TAU, TAUP, RHS, V0, QREF, VREF, AREF = range(12)
SCRATCH = 12  # 24 rows of scratch for the tangent map's series (swmr.compiled.lie)
CHOL = 36  # nv rows: the Cholesky factor of M_ff
N_ROWS = 36  # rows before CHOL: the work array is (N_ROWS + nv, nv)

# layout of the integer parameters ip
IP_NV, IP_NFREE, IP_NP, IP_PRESCRIBED, IP_KIND, IP_NSPEED = 0, 1, 2, 3, 4, 5
IP_OFF_SPEED, IP_OFF_REF_T, IP_OFF_REF_P, IP_OFF_TP, IP_N_TP, IP_OFF_GX, IP_N_GX, IP_OFF_GY, IP_N_GY = range(6, 15)
IP_KEEPER, IP_OFF_FREE, IP_OFF_PV, IP_OFF_PQ, IP_OFF_REF_OFF, IP_OFF_REF_N = range(15, 21)
IP_Q_S, IP_V_S, IP_ARRAYS = 24, 28, 32

# layout of the float parameters fp
FP_RADIUS, FP_KS, FP_CS, FP_STROKE, FP_KB, FP_KT, FP_CT = range(7)
FP_PRELOAD, FP_RW, FP_KEEPER, FP_START_X, FP_KP, FP_KD = 7, 11, 23, 31, 32, 33
N_FP = 34

# layout of the output array: what a sample records of the force laws
OUT_CENTRE, OUT_GROUND, OUT_SUSP, OUT_TIRE, OUT_DRIVE, OUT_BAD = 0, 12, 16, 20, 24, 27
OUT_REL, OUT_LEVER = 30, 42  # scratch: wheel centres in the base frame (4 x 3), tire levers (4)
OUT_STEP_OK = 46  # after a step: 1.0 if its increment is finite and its velocities below RUNAWAY_SPEED
N_OUT = 47

OK, TERRAIN_OUT, NOT_POSITIVE, NEED_TANGENT = 0, 1, 2, 3
"""Kernel status codes: done, a query off the terrain (the point in ``out[OUT_BAD:]``), the free
mass matrix not positive definite (its failing pivot in ``out[OUT_BAD]``), the stage's rotation
too large for the tangent map's series (:func:`stage`: nothing done, ask Pinocchio)."""


@numba.njit(cache=True)
def _arm_reference(ip, tab, m, t):
    """Reference (q, qd, qdd) at ``t`` [s] of prescribed joint ``m`` (model order)."""
    off = ip[ip[IP_OFF_REF_OFF] + m]
    n = ip[ip[IP_OFF_REF_N] + m]
    ts = tab[ip[IP_OFF_REF_T] + off:ip[IP_OFF_REF_T] + off + n]
    ps = tab[ip[IP_OFF_REF_P] + off:ip[IP_OFF_REF_P] + off + n]
    return quintic(ts, ps, t)


@numba.njit(cache=True)
def _forces(t, q, v, W, out, fp, ip, tab, gz, gmu):
    """The force laws at (t, q, v): generalized forces into ``W[TAU]``; the sample's wheel
    centres, ground heights, suspension and tire forces and (FT, Ffric, Nn) into ``out``.
    Returns a status code. The laws and their order are those of ``RobotDynamics._forces``."""
    nv = ip[IP_NV]
    kind = ip[IP_KIND]
    tp = tab[ip[IP_OFF_TP]:ip[IP_OFF_TP] + ip[IP_N_TP]]
    gx = tab[ip[IP_OFF_GX]:ip[IP_OFF_GX] + ip[IP_N_GX]]
    gy = tab[ip[IP_OFF_GY]:ip[IP_OFF_GY] + ip[IP_N_GY]]
    # base rotation from the unit quaternion (x, y, z, w), Eigen's formula
    qx, qy, qz, qw = q[3], q[4], q[5], q[6]
    tx, ty, tz = 2.0 * qx, 2.0 * qy, 2.0 * qz
    twx, twy, twz = tx * qw, ty * qw, tz * qw
    txx, txy, txz = tx * qx, ty * qx, tz * qx
    tyy, tyz, tzz = ty * qy, tz * qy, tz * qz
    r00, r01, r02 = 1.0 - (tyy + tzz), txy - twz, txz + twy
    r10, r11, r12 = txy + twz, 1.0 - (txx + tzz), tyz - twx
    r20, r21, r22 = txz - twy, tyz + twx, 1.0 - (txx + tyy)
    px, py, pz = q[0], q[1], q[2]
    vx, vy, vz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    radius, k_t, c_t = fp[FP_RADIUS], fp[FP_KT], fp[FP_CT]

    tau = W[TAU]
    for k in range(nv):
        tau[k] = 0.0
    rel = out[OUT_REL:OUT_REL + 12].reshape((4, 3))  # wheel centre in the base frame
    tire = out[OUT_TIRE:OUT_TIRE + 4]
    lever = out[OUT_LEVER:OUT_LEVER + 4]
    n_contact = 0
    for i in range(4):
        s = q[ip[IP_Q_S + i]]
        sd = v[ip[IP_V_S + i]]
        rx, ry, rz = fp[FP_RW + 3 * i], fp[FP_RW + 3 * i + 1], fp[FP_RW + 3 * i + 2] + s
        rel[i, 0], rel[i, 1], rel[i, 2] = rx, ry, rz
        cx = px + r00 * rx + r01 * ry + r02 * rz
        cy = py + r10 * rx + r11 * ry + r12 * rz
        cz = pz + r20 * rx + r21 * ry + r22 * rz
        bx, by, bz = vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx + sd
        ux = r00 * bx + r01 * by + r02 * bz
        uy = r10 * bx + r11 * by + r12 * bz
        uz = r20 * bx + r21 * by + r22 * bz
        ground, gxs, gys, status = height_slope(kind, tp, gx, gy, gz, cx, cy)
        if status != 0:
            out[OUT_BAD], out[OUT_BAD + 1] = cx, cy
            return TERRAIN_OUT
        out[OUT_CENTRE + 3 * i], out[OUT_CENTRE + 3 * i + 1], out[OUT_CENTRE + 3 * i + 2] = cx, cy, cz
        out[OUT_GROUND + i] = ground
        lz = ground - cz
        pen = lz + radius
        if pen > 0.0:
            f = k_t * pen + c_t * (gxs * ux + gys * uy - uz)
            if f < 0.0:
                f = 0.0
        elif pen <= 0.0:
            f = 0.0
        else:  # NaN: let the integrator see it
            f = math.nan
        tire[i] = f
        lever[i] = lz
        if f > 0.0:
            n_contact += 1
        # suspension (forces.suspension_force), bump stop only beyond the stroke
        fs = fp[FP_PRELOAD + i] + fp[FP_KS] * s + fp[FP_CS] * sd
        if abs(s) > fp[FP_STROKE]:
            fs += fp[FP_KB] * (s - fp[FP_STROKE] if s > 0.0 else s + fp[FP_STROKE])
        out[OUT_SUSP + i] = fs
        tau[ip[IP_V_S + i]] = -fs

    # course keeper on the base CM, world frame
    ft = ffric = nn = 0.0
    yaw = math.atan2(-r01, r00)
    if ip[IP_KEEPER] != 0:
        ns = ip[IP_NSPEED]
        o = ip[IP_OFF_SPEED]
        x_ref, v_ref, a_ref = speed_reference(tab[o:o + ns], tab[o + ns:o + 2 * ns], fp[FP_START_X], t)
        vwx = r00 * vx + r01 * vy + r02 * vz
        vwy = r10 * vx + r11 * vy + r12 * vz
        ft, ffric, nn = course_keeper(fp[FP_KEEPER:FP_KEEPER + 8], x_ref, v_ref, a_ref, px, py, vwx, vwy, yaw,
                                      r20 * wx + r21 * wy + r22 * wz)
    if n_contact == 0:  # nothing to push on
        ft = ffric = nn = 0.0
    hx = hy = 0.0
    if n_contact > 0 and (ft != 0.0 or ffric != 0.0):
        c, sn = math.cos(yaw), math.sin(yaw)
        hx, hy = (ft * c - ffric * sn) / n_contact, (ft * sn + ffric * c) / n_contact

    applied_x = applied_y = 0.0
    capped = False
    for i in range(4):
        fz = tire[i]
        fx, fy = (hx, hy) if fz > 0.0 else (0.0, 0.0)
        if fx != 0.0 or fy != 0.0:
            mu, status = friction_at(kind, tp, gx, gy, gmu, out[OUT_CENTRE + 3 * i], out[OUT_CENTRE + 3 * i + 1])
            if status != 0:
                out[OUT_BAD], out[OUT_BAD + 1] = out[OUT_CENTRE + 3 * i], out[OUT_CENTRE + 3 * i + 1]
                return TERRAIN_OUT
            if fx * fx + fy * fy > (mu * fz) ** 2:  # a wheel's share: at most mu x its load
                scale = mu * fz / math.hypot(fx, fy)
                fx, fy = fx * scale, fy * scale
                capped = True
        applied_x += fx
        applied_y += fy
        mx, my = -lever[i] * fy, lever[i] * fx
        # R^T F and R^T (lever e_z x F), in the wheel joint's frame (parallel to the base)
        flx = r00 * fx + r10 * fy + r20 * fz
        fly = r01 * fx + r11 * fy + r21 * fz
        flz = r02 * fx + r12 * fy + r22 * fz
        mlx = r00 * mx + r10 * my
        mly = r01 * mx + r11 * my
        mlz = r02 * mx + r12 * my
        rx, ry, rz = rel[i, 0], rel[i, 1], rel[i, 2]
        tau[0] += flx
        tau[1] += fly
        tau[2] += flz
        tau[3] += mlx + ry * flz - rz * fly
        tau[4] += mly + rz * flx - rx * flz
        tau[5] += mlz + rx * fly - ry * flx
        tau[ip[IP_V_S + i]] += flz
    if capped:
        c, sn = math.cos(yaw), math.sin(yaw)
        ft, ffric = c * applied_x + sn * applied_y, -sn * applied_x + c * applied_y
    tau[3] += nn * r20
    tau[4] += nn * r21
    tau[5] += nn * r22
    out[OUT_DRIVE], out[OUT_DRIVE + 1], out[OUT_DRIVE + 2] = ft, ffric, nn
    return OK


@numba.njit(cache=True)
def _reference_at(t, W, ip, tab):
    """The arm reference at ``t`` [s] into ``W[QREF]``, ``W[VREF]``, ``W[AREF]`` (at the prescribed
    joints' velocity indices), for the stage evaluated next at that time."""
    for m in range(ip[IP_NP]):
        jv = ip[ip[IP_OFF_PV] + m]
        W[QREF, jv], W[VREF, jv], W[AREF, jv] = _arm_reference(ip, tab, m, t)


@numba.njit(cache=True)
def _prescribed(q, v, W, ip, fp):
    """The prescribed joints' accelerations at (q, v) into ``W[ACC]``: the arm reference held in
    ``W[QREF:AREF + 1]``, or the computed-torque law's on it when the arms are torque-driven."""
    a = W[ACC]
    for m in range(ip[IP_NP]):
        jv = ip[ip[IP_OFF_PV] + m]
        aa = W[AREF, jv]
        if ip[IP_PRESCRIBED] == 0:
            jq = ip[ip[IP_OFF_PQ] + m]
            aa = aa + fp[FP_KD] * (W[VREF, jv] - v[jv]) + fp[FP_KP] * (W[QREF, jv] - q[jq])
        a[jv] = aa


@numba.njit(cache=True)
def _solve(M, nle, W, ip, out, torques):
    """Free accelerations ``M_ff a_f = tau_f - nle_f - M_fp a_p`` (``a_p`` already in
    ``W[ACC]``) by Cholesky and, if ``torques``, the prescribed joints' torques into ``W[TAUP]``."""
    n_f, n_p = ip[IP_NFREE], ip[IP_NP]
    free = ip[ip[IP_OFF_FREE]:ip[IP_OFF_FREE] + n_f]
    pres = ip[ip[IP_OFF_PV]:ip[IP_OFF_PV] + n_p]
    a, tau, rhs = W[ACC], W[TAU], W[RHS]
    pivot = free_accelerations(M, nle, tau, a, rhs, W[CHOL:CHOL + n_f, 0:n_f], free, pres)
    if pivot >= 0:
        out[OUT_BAD] = pivot
        return NOT_POSITIVE
    if torques:  # tau is 0 on the arms (no ground force reaches them): subtracting it is exact
        prescribed_torques(M, nle, tau, a, pres, W[TAUP])
    return OK


@numba.njit(cache=True)
def _prepare(t_next, c_h, q0, v0, k, acc, W, ip, tab):
    """The next stage's increment ``W[XI] = c_h k`` and velocity ``W[VS] = v0 + c_h acc``, the
    prescribed arms imposed at ``t_next`` [s] (their increment ``q_ref - q0``, rate ``qd_ref``)."""
    nv = ip[IP_NV]
    xi, vs = W[XI], W[VS]
    for j in range(nv):
        xi[j] = c_h * k[j]
        vs[j] = v0[j] + c_h * acc[j]
    _reference_at(t_next, W, ip, tab)
    if ip[IP_PRESCRIBED] != 0:
        for m in range(ip[IP_NP]):
            jv, jq = ip[ip[IP_OFF_PV] + m], ip[ip[IP_OFF_PQ] + m]
            xi[jv] = W[QREF, jv] - q0[jq]
            vs[jv] = W[VREF, jv]


@numba.njit(cache=True)
def begin(t, h, q0, v0, a1, W, ip, tab):
    """Start a step of length ``h`` [s] from (q0, v0) at ``t`` with ``a1`` = the rates there:
    the sums ``k = v0``, ``a = a1`` and stage 2's increment and velocity."""
    W[V0, :] = v0
    W[KSUM, :] = v0
    W[ASUM, :] = a1
    _prepare(t + 0.5 * h, 0.5 * h, q0, v0, v0, a1, W, ip, tab)


@numba.njit(cache=True)
def _rates(t, qs, M, nle, W, out, fp, ip, tab, gz, gmu, torques):
    """:func:`rates` with the arm reference at ``t`` already in ``W`` (:func:`_reference_at`)."""
    vs = W[VS]
    status = _forces(t, qs, vs, W, out, fp, ip, tab, gz, gmu)
    if status != OK:
        return status
    W[ACC, :] = 0.0
    _prescribed(qs, vs, W, ip, fp)
    return _solve(M, nle, W, ip, out, torques)


@numba.njit(cache=True)
def rates(t, qs, M, nle, W, out, fp, ip, tab, gz, gmu, torques):
    """Accelerations at (t, qs, W[VS]) into ``W[ACC]`` (and the sample's quantities into ``out``,
    if ``torques`` the prescribed joints' torques into ``W[TAUP]``), from Pinocchio's
    ``M = crba(qs)`` and ``nle = rnea(qs, vs, 0)``. Returns a status code."""
    _reference_at(t, W, ip, tab)
    return _rates(t, qs, M, nle, W, out, fp, ip, tab, gz, gmu, torques)


@numba.njit(cache=True)
def rates_then_begin(t, h, qs, M, nle, W, out, fp, ip, tab, gz, gmu):
    """:func:`rates` at (t, qs, W[VS]) without torques, then :func:`begin` of a step of ``h`` [s]
    from there with those rates (one call where the loop makes two: the rates of a step's start
    and the step). Returns a status code."""
    status = rates(t, qs, M, nle, W, out, fp, ip, tab, gz, gmu, False)
    if status != OK:
        return status
    W[V0, :] = W[VS]
    begin(t, h, qs, W[V0], W[ACC], W, ip, tab)
    return OK


@numba.njit(cache=True)
def stage(s, t0, h, q0, qs, M, nle, J, given, W, out, fp, ip, tab, gz, gmu):
    """RK4 stage ``s`` (2, 3 or 4) of the step from ``t0`` [s] of length ``h`` [s], at the
    stage's configuration ``qs`` and velocity ``W[VS]``: its accelerations, its tangent rate
    ``k = [J vs_base; vs_rest]`` (``J = Jlog6(exp6(xi))``, from :mod:`swmr.lie`'s series into
    ``J``, or given in ``J`` if ``given``), added to the sums with RK4's weight; then stage
    ``s + 1``'s increment and velocity or, after stage 4, the step's increment in ``W[XI]`` and
    new velocity in ``W[VS]`` (arms imposed at ``t0 + h``). Returns a status code:
    :data:`NEED_TANGENT` (nothing done) when the series does not apply and ``J`` is not given."""
    if not given and not tangent_series(W[XI], J, W[SCRATCH:SCRATCH + 24]):
        return NEED_TANGENT
    t_mid, t_end = t0 + 0.5 * h, t0 + h
    # the arm reference at this stage's time is in W: the previous stage's _prepare put it there
    status = _rates(t_mid if s < 4 else t_end, qs, M, nle, W, out, fp, ip, tab, gz, gmu, False)
    if status != OK:
        return status
    nv = ip[IP_NV]
    vs, k, acc = W[VS], W[RHS], W[ACC]  # RHS is free again: k in it
    for j in range(6):
        k[j] = J[j, 0] * vs[0] + J[j, 1] * vs[1] + J[j, 2] * vs[2] + J[j, 3] * vs[3] + J[j, 4] * vs[4] + J[j, 5] * vs[5]
    for j in range(6, nv):
        k[j] = vs[j]
    ksum, asum, v0 = W[KSUM], W[ASUM], W[V0]
    weight = 1.0 if s == 4 else 2.0
    for j in range(nv):
        ksum[j] += weight * k[j]
        asum[j] += weight * acc[j]
    if s == 2:
        _prepare(t_mid, 0.5 * h, q0, v0, k, acc, W, ip, tab)
    elif s == 3:
        _prepare(t_end, h, q0, v0, k, acc, W, ip, tab)
    else:
        _prepare(t_end, h / 6.0, q0, v0, ksum, asum, W, ip, tab)
        ok = 1.0
        xi, vs = W[XI], W[VS]
        for j in range(nv):  # the run's divergence test, here where the numbers are (NaN fails it)
            if not (math.isfinite(xi[j]) and -RUNAWAY_SPEED < vs[j] < RUNAWAY_SPEED):
                ok = 0.0
        out[OUT_STEP_OK] = ok
    return OK
