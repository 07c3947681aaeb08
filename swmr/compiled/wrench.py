"""The closed-form interaction wrench (eqs 7a-20) as one numba kernel, for control rates.

The same direct-path sums as :func:`swmr.closed_form.arm_wrenches` (read that function for the
equations and the two prismatic corrections), written as scalar loops over plain float64 arrays:

- :func:`pack_geometry` packs every arm's :class:`~swmr.arm_geometry.ArmGeometry` once into one
  float table ``geo`` (a row per joint, columns :data:`COLUMNS`) and one int table ``ints``
  (a row per joint: its index in Pinocchio's ``q``, in ``v``, and its arm);
- :func:`wrenches_from_pinocchio` takes Pinocchio's ``q, v, a`` (free-flyer root at
  ``q[0:7]``, ``v[0:6]``) and :func:`wrenches_from_motion` the paper's base motion, and both
  return every joint's ``[f_e, n_e, tau_e]``, world frame, couples about joint e, and each
  arm's ``W_1 = [n_1; f_1]``.

Only rounding differs from the numpy reference (the sums are associated differently, inertias
act as ``R (I (R^T w))``): ``tests/test_closed_form_compiled.py`` holds them equal to 1e-12.
The two entry points are compiled for one signature each (C-contiguous float64 arrays) when this
module is first imported, and cached (``cache=True``, in ``__pycache__``): a later process loads
them in a fraction of a second.
:class:`swmr.closed_form.WrenchEvaluator` is the door; these functions are its machinery.

Symbols as in :mod:`swmr.closed_form`: per joint j of an arm (1-based in the comments, rows
0-based), ``F_j`` the orientation of link j (``F_0`` the base's), ``z_j``, ``l_j``, ``r_j``,
``w_j`` = omega_j, ``wd_j`` = omegadot_j, all world frame once rotated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from swmr.arm_geometry import ArmGeometry

# --- the packed geometry --------------------------------------------------------------------------

DELTA, DELTA_C = 0, 1  # delta_j (1 prismatic), Delta_j = 1 - delta_j
E, EK, EK2 = 2, 11, 20  # E_j, E_j [z_j]x, E_j [z_j]x^2: link j in link j-1 at q_j (Rodrigues), 3x3 row-major
L_BODY, R_BODY = 29, 32  # l_j, r_j in link j's frame [m]
Z_PARENT = 35  # E_j z_j: joint j's axis in link j-1's frame (the base's for j = 1)
MASS = 38  # m_j [kg]
INERTIA = 39  # I_j about link j's CM, link j frame, 3x3 row-major [kg m^2]
R0_BODY = 48  # r_0 (C0 to joint 1, base frame) [m]; on the arm's first row only, zeros elsewhere
GRAVITY = 51  # g, world frame [m/s^2] (the same on every row)
N_COLUMNS = 54

COLUMNS = {
    "delta": DELTA, "Delta": DELTA_C, "E": E, "EK": EK, "EK2": EK2, "l": L_BODY, "r": R_BODY,
    "z_parent": Z_PARENT, "mass": MASS, "inertia": INERTIA, "r0": R0_BODY, "gravity": GRAVITY,
}  # fmt: skip
"""First column of each quantity in a row of ``geo`` (vectors take 3 columns, matrices 9)."""

IDX_Q, IDX_V, ARM = 0, 1, 2  # columns of ``ints``

# The entry points are compiled for these types only (at import, or loaded from the cache):
# C-contiguous float64 (int64 for ``ints``) arrays, read-only or not (numba takes a writable
# array where a read-only one is declared, not the reverse), so that no call compiles anew.
_VEC = numba.types.Array(numba.float64, 1, "C", readonly=True)
_MAT = numba.types.Array(numba.float64, 2, "C", readonly=True)
_INTS = numba.types.Array(numba.int64, 2, "C", readonly=True)
_OUT = numba.float64[:, ::1]


def pack_geometry(
    geometries: Sequence[ArmGeometry],
    idx_q: Sequence[np.ndarray],
    idx_v: Sequence[np.ndarray],
    gravity: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(geo, ints)``: the arms' constants for the kernels, computed once per robot.

    Args:
        geometries: Each arm's geometry, in arm order.
        idx_q, idx_v: Per arm, the indices of its joints in Pinocchio's ``q`` and ``v``, ``(P,)``
            (use zeros for :func:`wrenches_from_motion`, which does not read them).
        gravity: g, world frame, ``(3,)`` [m/s^2].

    Returns:
        ``geo``: float64 ``(J, N_COLUMNS)``, one row per joint of every arm (arm after arm,
        proximal first), columns :data:`COLUMNS`; ``ints``: int64 ``(J, 3)``, per row its
        index in ``q``, in ``v`` and its arm (0-based), both C-contiguous and read-only.
    """
    rows, ints = [], []
    g = np.asarray(gravity, dtype=float).reshape(3)
    for k, (geom, iq, iv) in enumerate(zip(geometries, idx_q, idx_v)):
        EKs, EK2s = geom.turn_terms
        for j in range(geom.n_joints):
            row = np.zeros(N_COLUMNS)
            row[DELTA], row[DELTA_C] = geom.delta[j], geom.Delta[j]
            row[E:E + 9] = geom.placement_rotations[j].ravel()
            row[EK:EK + 9], row[EK2:EK2 + 9] = EKs[j].ravel(), EK2s[j].ravel()
            row[L_BODY:L_BODY + 3], row[R_BODY:R_BODY + 3] = geom.l_body[j], geom.r_body[j]
            row[Z_PARENT:Z_PARENT + 3] = geom.axes_in_parent[j]
            row[MASS] = geom.masses[j]
            row[INERTIA:INERTIA + 9] = geom.inertias[j].ravel()
            if j == 0:
                row[R0_BODY:R0_BODY + 3] = geom.r0_body
            row[GRAVITY:GRAVITY + 3] = g
            rows.append(row)
            ints.append((int(iq[j]), int(iv[j]), k))
    geo = np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(-1, N_COLUMNS))
    table = np.ascontiguousarray(np.array(ints, dtype=np.int64).reshape(-1, 3))
    geo.setflags(write=False)
    table.setflags(write=False)
    return geo, table


# --- small vector helpers (inlined by numba) ---------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _cross_into(out, a0, a1, a2, b0, b1, b2):
    """``out[:] = a x b`` for scalars (the same products as np.cross)."""
    out[0] = a1 * b2 - a2 * b1
    out[1] = a2 * b0 - a0 * b2
    out[2] = a0 * b1 - a1 * b0


@numba.njit(cache=True, inline="always")
def _rotate_into(out, Fk, row, col):
    """``out = F_k u`` with ``u = row[col:col + 3]``: a vector of body k's frame in the world frame."""
    for a in range(3):
        out[a] = Fk[a, 0] * row[col] + Fk[a, 1] * row[col + 1] + Fk[a, 2] * row[col + 2]


@numba.njit(cache=True, inline="always")
def _inertia_times(Fe, row, x, bw, tmp, out):
    """``out = F_e (I_body (F_e^T x))``: link e's world inertia about its CM times ``x`` (3,)."""
    for b in range(3):
        bw[b] = Fe[0, b] * x[0] + Fe[1, b] * x[1] + Fe[2, b] * x[2]
    for b in range(3):
        tmp[b] = row[INERTIA + 3 * b] * bw[0] + row[INERTIA + 3 * b + 1] * bw[1] + row[INERTIA + 3 * b + 2] * bw[2]
    for a in range(3):
        out[a] = Fe[a, 0] * tmp[0] + Fe[a, 1] * tmp[1] + Fe[a, 2] * tmp[2]


@numba.njit(cache=True)
def _arm(R, lin_acc, w0, wd0, q, qd, qdd, ee, geo, s, P, out):
    """Eqs (7a)-(20) for the arm on rows ``s .. s+P-1``; writes ``out[s:s+P] = [f, n, tau]``.

    ``R`` the base orientation (3, 3), ``lin_acc`` Rddot_C0, ``w0``/``wd0`` omega_0 and
    omegadot_0 (world), ``q, qd, qdd`` the arm's joint values (P,), ``ee`` ``[f_ee, n_ee]`` (6,).
    """
    # three allocations per arm: F, the (P + 1, 3) tables, the 3-vectors (rows of the tables
    # indexed by link j = 1..P, or by joint j - 1 = 0..P-1, of which the last row is unused)
    F = np.empty((P + 1, 3, 3))  # link orientations: F_0 = R (base), F_j = F_{j-1} E_j exp(Delta_j q_j K_j)
    T = np.empty((9, P + 1, 3))
    z, lw, rw, w, wd, zd, zdd, ldd, a_C = T[0], T[1], T[2], T[3], T[4], T[5], T[6], T[7], T[8]
    S = np.empty((11, 3))
    tmp, step, ud, udd, fn, nn, mD, arm, bw, Iw, Ia = S[0], S[1], S[2], S[3], S[4], S[5], S[6], S[7], S[8], S[9], S[10]
    F[0] = R
    for j in range(P):
        row = geo[s + j]
        t = row[DELTA_C] * q[j]  # prismatic joints do not turn
        sn, c1 = math.sin(t), 1.0 - math.cos(t)
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    m = 3 * c + b
                    acc += F[j, a, c] * (row[E + m] + sn * row[EK + m] + c1 * row[EK2 + m])
                F[j + 1, a, b] = acc

    # world vectors: z_j = F_{j-1} E_j z_j; l_j, r_j = F_j (l_j, r_j) body; r_0 = R r0 body
    # z (joints), lw, rw (bodies k = 0 (base, l_0 = 0), 1..P)
    lw[0] = 0.0
    _rotate_into(rw[0], F[0], geo[s], R0_BODY)
    for j in range(P):
        row = geo[s + j]
        _rotate_into(z[j], F[j], row, Z_PARENT)
        _rotate_into(lw[j + 1], F[j + 1], row, L_BODY)
        _rotate_into(rw[j + 1], F[j + 1], row, R_BODY)

    # (8), (17): w_j = w_{j-1} + Delta_j qd_j z_j; wd_j = wd_{j-1} + Delta_j (qdd_j z_j + qd_j zdot_j)
    # zd: zdot_j = w_{j-1} x z_j (z_j is fixed in link j-1); zdd: zddot_j = wd_{j-1} x z_j + w_{j-1} x zdot_j
    w[0], wd[0] = w0, wd0
    for j in range(P):
        _cross_into(zd[j], w[j, 0], w[j, 1], w[j, 2], z[j, 0], z[j, 1], z[j, 2])
        Dj = geo[s + j, DELTA_C]
        for a in range(3):
            w[j + 1, a] = w[j, a] + Dj * qd[j] * z[j, a]
            wd[j + 1, a] = wd[j, a] + Dj * (qdd[j] * z[j, a] + qd[j] * zd[j, a])
        _cross_into(zdd[j], wd[j, 0], wd[j, 1], wd[j, 2], z[j, 0], z[j, 1], z[j, 2])
        _cross_into(tmp, w[j, 0], w[j, 1], w[j, 2], zd[j, 0], zd[j, 1], zd[j, 2])
        for a in range(3):
            zdd[j, a] += tmp[a]

    # (16): Rddot_Cj = Rddot_C0 + sum_{k<j} (r_k - l_k)'' + [prismatic slides]'' - l_j'', with
    # u'' = wd_k x u + w_k x (w_k x u) for u fixed in body k
    ldd[0] = 0.0  # l_0 = 0; step: the running joint-to-joint sum of second derivatives
    for a in range(3):
        step[a] = lin_acc[a]
    for k in range(P + 1):
        wk0, wk1, wk2 = w[k, 0], w[k, 1], w[k, 2]
        if k > 0:  # l_k''
            _cross_into(ud, wk0, wk1, wk2, lw[k, 0], lw[k, 1], lw[k, 2])
            _cross_into(udd, wd[k, 0], wd[k, 1], wd[k, 2], lw[k, 0], lw[k, 1], lw[k, 2])
            _cross_into(tmp, wk0, wk1, wk2, ud[0], ud[1], ud[2])
            for a in range(3):
                ldd[k, a] = udd[a] + tmp[a]
                a_C[k - 1, a] = step[a] - ldd[k, a]
        if k == P:
            break
        _cross_into(ud, wk0, wk1, wk2, rw[k, 0], rw[k, 1], rw[k, 2])  # r_k''
        _cross_into(udd, wd[k, 0], wd[k, 1], wd[k, 2], rw[k, 0], rw[k, 1], rw[k, 2])
        _cross_into(tmp, wk0, wk1, wk2, ud[0], ud[1], ud[2])
        dl = geo[s + k, DELTA]  # joint k+1 slides: (delta q z)'' = delta (qdd z + 2 qd zdot + q zddot)
        for a in range(3):
            step[a] += (udd[a] + tmp[a]) - ldd[k, a]
            if dl != 0.0:
                step[a] += dl * (qdd[k] * z[k, a] + 2.0 * qd[k] * zd[k, a] + q[k] * zdd[k, a])

    # (18)-(20), outboard to inboard: f_e = f_{e+1} + m_e D_e, D_e = a_Ce - g;
    # n_e = n_{e+1} + (rt_e - l_e) x f_{e+1} + (-l_e) x m_e D_e + I_e wd_e + w_e x I_e w_e
    for a in range(3):
        fn[a], nn[a] = ee[a], ee[3 + a]
    for e in range(P - 1, -1, -1):
        row = geo[s + e]
        m = row[MASS]
        for a in range(3):
            mD[a] = m * (a_C[e, a] - row[GRAVITY + a])
            arm[a] = rw[e + 1, a] - lw[e + 1, a]  # r_e - l_e, plus (correction 2) delta_{e+1} q_{e+1} z_{e+1}
            if e + 1 < P:
                arm[a] += geo[s + e + 1, DELTA] * q[e + 1] * z[e + 1, a]
        _inertia_times(F[e + 1], row, w[e + 1], bw, tmp, Iw)  # I_e w_e, I_e = F_e I_body F_e^T
        _inertia_times(F[e + 1], row, wd[e + 1], bw, tmp, Ia)  # I_e wd_e
        we0, we1, we2 = w[e + 1, 0], w[e + 1, 1], w[e + 1, 2]
        # (19) terms
        _cross_into(tmp, arm[0], arm[1], arm[2], fn[0], fn[1], fn[2])
        _cross_into(ud, -lw[e + 1, 0], -lw[e + 1, 1], -lw[e + 1, 2], mD[0], mD[1], mD[2])
        _cross_into(udd, we0, we1, we2, Iw[0], Iw[1], Iw[2])
        for a in range(3):
            nn[a] += tmp[a] + ud[a] + (Ia[a] + udd[a])
            fn[a] += mD[a]
        o = out[s + e]
        tau = 0.0
        for a in range(3):
            o[a], o[3 + a] = fn[a], nn[a]
            tau += (fn[a] if row[DELTA] != 0.0 else nn[a]) * z[e, a]
        o[6] = tau


@numba.njit(cache=True)
def _all_arms(R, lin_acc, w0, wd0, qj, qdj, qddj, ee, geo, ints):
    """Every arm's ``[f, n, tau]`` rows, then its ``[n_1, f_1, 0]`` row, from the base's world
    motion and the joints' values (J,)."""
    J, n_arms = geo.shape[0], ee.shape[0]
    out = np.empty((J + n_arms, 7))
    starts = np.zeros(n_arms + 1, dtype=np.int64)  # arm k on rows starts[k] .. starts[k+1]-1
    for r in range(J):
        starts[ints[r, ARM] + 1] = r + 1
    for k in range(n_arms):  # (s, P from an array: int64, so _arm is compiled for one signature)
        s, P = starts[k], starts[k + 1] - starts[k]
        _arm(R, lin_acc, w0, wd0, qj[s:s + P], qdj[s:s + P], qddj[s:s + P], ee[k], geo, s, P, out)
        for i in range(3):  # W_1 = [n_1; f_1]
            out[J + k, i], out[J + k, 3 + i] = out[s, 3 + i], out[s, i]
        out[J + k, 6] = 0.0
    return out


@numba.njit(_OUT(_VEC, _VEC, _VEC, _MAT, _MAT, _INTS), cache=True)
def wrenches_from_pinocchio(q, v, a, ee, geo, ints):
    """Every joint's wrench from Pinocchio's state of a free-flyer model.

    Args:
        q: Configuration ``(nq,)``: base position [m] at ``q[0:3]``, quaternion (x, y, z, w) at
            ``q[3:7]``, the arms' joints at ``ints[:, 0]`` [rad or m].
        v: Velocity ``(nv,)``: base linear [m/s] and angular [rad/s] velocity in the base frame
            at ``v[0:6]``, joint rates at ``ints[:, 1]``.
        a: Acceleration ``dv/dt`` ``(nv,)``, same layout [m/s^2, rad/s^2].
        ee: ``(n_arms, 6)``: per arm ``[f_{P+1} [N], n_{P+1} [N m]]``, the wrench its end
            effector exerts on the environment, world frame, couple about the tip.
        geo, ints: From :func:`pack_geometry`.

    Returns:
        ``(J + n_arms, 7)``: rows ``0..J-1`` per joint (rows of ``geo``) ``[f_e [N], n_e [N m],
        tau_e [N m or N]]``, world frame, couple about joint e; then per arm ``[W_1, 0]`` with
        ``W_1 = [n_1; f_1]`` (5a). ``(0, 7)`` if an entry of q, v, a or ee that the closed form
        reads is not finite (the caller names it).
    """
    J = geo.shape[0]
    for i in range(7):
        if not math.isfinite(q[i]):
            return np.empty((0, 7))
    for i in range(6):
        if not (math.isfinite(v[i]) and math.isfinite(a[i])):
            return np.empty((0, 7))
    joints = np.empty((3, J))
    qj, qdj, qddj = joints[0], joints[1], joints[2]
    for r in range(J):
        qj[r], qdj[r], qddj[r] = q[ints[r, IDX_Q]], v[ints[r, IDX_V]], a[ints[r, IDX_V]]
        if not (math.isfinite(qj[r]) and math.isfinite(qdj[r]) and math.isfinite(qddj[r])):
            return np.empty((0, 7))
    for k in range(ee.shape[0]):
        for i in range(6):
            if not math.isfinite(ee[k, i]):
                return np.empty((0, 7))

    # the base's motion, as swmr.closed_form.base_motion_from_pinocchio (swmr.frames.base_rotation)
    x, y, zq, wq = q[3], q[4], q[5], q[6]
    sc = 2.0 / (x * x + y * y + zq * zq + wq * wq)
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - sc * (y * y + zq * zq), sc * (x * y - zq * wq), sc * (x * zq + y * wq)
    R[1, 0], R[1, 1], R[1, 2] = sc * (x * y + zq * wq), 1.0 - sc * (x * x + zq * zq), sc * (y * zq - x * wq)
    R[2, 0], R[2, 1], R[2, 2] = sc * (x * zq - y * wq), sc * (y * zq + x * wq), 1.0 - sc * (x * x + y * y)
    B = np.empty((4, 3))
    body_acc, lin_acc, w0, wd0 = B[0], B[1], B[2], B[3]  # body_acc = a_lin + v_ang x v_lin (base frame)
    _cross_into(body_acc, v[3], v[4], v[5], v[0], v[1], v[2])
    for i in range(3):
        body_acc[i] += a[i]
    for i in range(3):
        lin_acc[i] = R[i, 0] * body_acc[0] + R[i, 1] * body_acc[1] + R[i, 2] * body_acc[2]
        w0[i] = R[i, 0] * v[3] + R[i, 1] * v[4] + R[i, 2] * v[5]
        wd0[i] = R[i, 0] * a[3] + R[i, 1] * a[4] + R[i, 2] * a[5]
    return _all_arms(R, lin_acc, w0, wd0, qj, qdj, qddj, ee, geo, ints)


@numba.njit(_OUT(_MAT, _VEC, _VEC, _VEC, _VEC, _VEC, _MAT, _MAT, _INTS), cache=True)
def wrenches_from_motion(R, nudot_base, omega_base, qj, qdj, qddj, ee, geo, ints):
    """Every joint's wrench from the paper's base motion (the closed form's BaseMotion/ArmMotion).

    Args:
        R: Base orientation (base -> world), ``(3, 3)``.
        nudot_base: ``[Rddot_C0 [m/s^2]; omegadot_0 [rad/s^2]]``, world frame, ``(6,)``.
        omega_base: omega_0, world frame, ``(3,)`` [rad/s] (Rdot_C0 does not enter the wrench).
        qj, qdj, qddj: Every arm's joint values, rates, accelerations, concatenated in the
            row order of ``geo``, ``(J,)``.
        ee: ``(n_arms, 6)`` end-effector wrenches, as in :func:`wrenches_from_pinocchio`.
        geo, ints: From :func:`pack_geometry` (``ints``' q and v indices are not read).

    Returns:
        ``(J + n_arms, 7)`` as :func:`wrenches_from_pinocchio` (no finiteness check: NaN propagates).
    """
    # writable copies: _all_arms then has the argument types of wrenches_from_pinocchio's call,
    # so it is compiled once for both entry points
    return _all_arms(R.copy(), nudot_base[0:3].copy(), omega_base.copy(), nudot_base[3:6].copy(),
                     qj.copy(), qdj.copy(), qddj.copy(), ee, geo, ints)
