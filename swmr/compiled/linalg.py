"""The hybrid solve of the compiled engines: the free accelerations by Cholesky, in numba."""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True)
def free_accelerations(M, nle, tau, a, rhs, L, free, pres):
    """Solve ``M_ff a_f = tau_f - nle_f - M_fp a_p`` for the free rates ``free`` (the prescribed
    ``pres`` already in ``a``), writing ``a[free]``: :meth:`swmr.dynamics.RobotDynamics._hybrid`'s
    solve, with Pinocchio's ``M = crba(q)`` and ``nle = rnea(q, v, 0)``.

    ``rhs`` (at least ``len(free)``) and ``L`` (``len(free)`` x ``len(free)``) are work arrays.
    Returns -1, or the index of the first pivot that is not positive (also NaN): ``M_ff`` is
    then not positive definite and ``a`` is not written.
    """
    n_f, n_p = free.size, pres.size
    for r in range(n_f):
        i = free[r]
        x = tau[i] - nle[i]
        for c in range(n_p):
            x -= M[i, pres[c]] * a[pres[c]]
        rhs[r] = x
    for j in range(n_f):
        d = M[free[j], free[j]]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:  # also NaN
            return j
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n_f):
            x = M[free[i], free[j]]
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x / d
    for i in range(n_f):  # L y = rhs
        x = rhs[i]
        for k in range(i):
            x -= L[i, k] * rhs[k]
        rhs[i] = x / L[i, i]
    for i in range(n_f - 1, -1, -1):  # L^T a_f = y
        x = rhs[i]
        for k in range(i + 1, n_f):
            x -= L[k, i] * rhs[k]
        rhs[i] = x / L[i, i]
    for r in range(n_f):
        a[free[r]] = rhs[r]
    return -1


@numba.njit(cache=True)
def prescribed_torques(M, nle, tau, a, pres, taup):
    """The prescribed joints' torques ``tau_p = nle_p + M_p. a - tau_p`` into ``taup`` (in ``pres``
    order), with ``tau`` the generalized forces already acting on them (``J^T f`` of the ground on a
    steer joint; 0 on the paper's arms): ``RobotDynamics._hybrid``'s ``b_p + M_pf a_f``."""
    for c in range(pres.size):
        i = pres[c]
        x = nle[i]
        for k in range(a.size):
            x += M[i, k] * a[k]
        taup[c] = x - tau[i]
