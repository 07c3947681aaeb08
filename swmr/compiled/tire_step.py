"""The compiled RK4 (Munthe-Kaas) step of a robot with tire traction (``traction = "tire"``).

The physics is that of :class:`swmr.dynamics.RobotDynamics` with tire traction (``derivative``:
``_tire_forces``, ``_tire_prescribed``, ``_hybrid``), the step that of
:class:`swmr.simulate.Integrator` (the slip states ``z`` by the same Euclidean RK4 stages), and
the structure that of :mod:`swmr.compiled.paper` (self-contained here: its own layouts):

- the ground forces of :mod:`swmr.compiled.tire` (contact search on the packed terrain, Magic
  Formula, relaxation) enter as generalized forces ``J^T f`` in closed form along each wheel's
  joint chain (base, steer, suspension, spin), not through ``fext``;
- suspensions (:func:`swmr.forces.suspension_force`, bump stops), wheel motors (the driver's
  command, held over a step; none once locked), steering servos and locked spins (prescribed
  rates) as in ``RobotDynamics``;
- RNEA is called with zero acceleration (``nle``) and the prescribed part is added from CRBA's
  ``M`` (``RNEA(q, v, [0; a_p]) = nle + M[:, p] a_p``); the free accelerations by Cholesky of
  ``M_ff``; the prescribed joints' torques subtract their own share of ``J^T f`` (the steer joints
  carry the wheels: ``tau_p = b_p + M_pf a_f`` of the Python path, whose ``b`` holds ``-J^T f``).

Per RK4 stage Python calls Pinocchio's ``integrate``, ``crba``, ``rnea``, ``exp6``/``Jlog6`` and one
kernel (:func:`stage`). The driver runs once per step outside the step (the simulation loop calls
it): the command is read from ``dyn.command`` at each :meth:`CompiledTireIntegrator.step` /
``rates``, and a lock (``dyn.locked``) re-partitions the solve. :class:`CompiledDriver` is
:class:`swmr.driver.Driver` with its laws in a kernel (:func:`driver_law`), a drop-in.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pinocchio as pin

from swmr import validate
from swmr.compiled import tire as T
from swmr.compiled.lie import tangent_series
from swmr.compiled.linalg import free_accelerations, prescribed_torques
from swmr.compiled.reference import pack_trajectories, quintic, speed_reference
from swmr.compiled.terrain import pack_terrain
from swmr.compiled.warm import warm_up
from swmr.driver import DriveCommand, Driver, DriverInputs, wrap_angle
from swmr.dynamics import TRACKING_KD, TRACKING_KP, Evaluation, RobotDynamics
from swmr.errors import ParameterError
from swmr.maneuver import QuinticTrajectory

# rows of the work array W (each of length nv)
XI, VS, KSUM, ASUM, ACC, TAU, TAUP, RHS, V0 = range(9)
N_ROWS = 9
# rows of the slip work array Z (each of length 8)
Z0, ZS, ZSUM, DZ = range(4)
N_ZROWS = 4

# the integer parameters ti
(TI_NV, TI_NFREE, TI_NP, TI_NARM, TI_PRESCRIBED, TI_KIND, TI_LOCKED, TI_NSTEER, TI_OFF_FREE, TI_OFF_PV, TI_OFF_PQ,
 TI_OFF_REF_OFF, TI_OFF_REF_N, TI_OFF_REF_T, TI_OFF_REF_P, TI_OFF_GX, TI_N_GX, TI_OFF_GY, TI_N_GY, TI_OFF_TP,
 TI_N_TP) = range(21)
TI_V_S, TI_Q_S, TI_V_SPIN, TI_V_STEER, TI_Q_STEER, TI_W_STEER = 21, 25, 29, 33, 37, 41  # 4 each
TI_CHAIN = 45  # the wheel chains (4 * CHAIN_DEPTH * 4), then the free list, the prescribed v and q lists
N_CHAIN_I = 4 * T.CHAIN_DEPTH * 4

# the float parameters tf
TF_TIRE = 0  # pack_tire (15)
TF_PRELOAD, TF_KS, TF_CS, TF_STROKE, TF_KB, TF_WN2, TF_2ZW, TF_KP, TF_KD = 15, 19, 20, 21, 22, 23, 24, 25, 26
TF_TORQUE, TF_STEER = 27, 31  # the command: wheel torques [N m] (4), steer angles [rad] (4)
TF_CHAIN = 35  # the chains (4 * CHAIN_DEPTH * 12), then the terrain's p, gx, gy, the arms' reference

OK, NOT_POSITIVE = 0, 2
TIRE_FAILED = 10
"""Status codes: done; the free mass matrix not positive definite (its pivot in ``out[OUT_BAD]``);
``TIRE_FAILED +`` a :mod:`swmr.compiled.tire` status (the wheel in ``out[OUT_BAD + 2]``, the query
point in ``out[OUT_BAD:OUT_BAD + 2]``)."""
OUT_SUSP, OUT_BAD = 0, 4
N_OUT = 8


@numba.njit(cache=True)
def _suspension(p0, ks, cs, stroke, kb, s, sd):
    """:func:`swmr.forces.suspension_force` of one wheel [N] (the bump stop beyond the stroke, NaN kept)."""
    if s > stroke:
        beyond = s - stroke
    elif s < -stroke:
        beyond = s + stroke
    elif not math.isnan(s):
        beyond = 0.0
    else:
        beyond = math.nan
    return p0 + ks * s + cs * sd + kb * beyond


@numba.njit(cache=True)
def _arm(ti, tf, m, t):
    """Reference (q, qd, qdd) at ``t`` [s] of prescribed arm joint ``m`` (model order)."""
    off, n = ti[ti[TI_OFF_REF_OFF] + m], ti[ti[TI_OFF_REF_N] + m]
    o_t, o_p = ti[TI_OFF_REF_T] + off, ti[TI_OFF_REF_P] + off
    return quintic(tf[o_t:o_t + n], tf[o_p:o_p + n], t)


@numba.njit(cache=True)
def _solve(M, nle, W, ti, out, torques):
    """``M_ff a_f = tau_f - nle_f - M_fp a_p`` (``a_p`` in ``W[ACC]``) by Cholesky; with ``torques``
    the prescribed joints' ``tau_p = nle_p + M_p. a - (J^T f)_p`` into ``W[TAUP]`` (``RobotDynamics._hybrid``:
    ``b_p + M_pf a_f``, its ``b`` from RNEA with ``fext``, here ``W[TAU]`` holding ``J^T f`` there)."""
    n_f, n_p = ti[TI_NFREE], ti[TI_NP]
    free = ti[ti[TI_OFF_FREE]:ti[TI_OFF_FREE] + n_f]
    pres = ti[ti[TI_OFF_PV]:ti[TI_OFF_PV] + n_p]
    a, tau, rhs = W[ACC], W[TAU], W[RHS]
    pivot = free_accelerations(M, nle, tau, a, rhs, np.empty((n_f, n_f)), free, pres)
    if pivot >= 0:
        out[OUT_BAD] = pivot
        return NOT_POSITIVE
    if torques:
        prescribed_torques(M, nle, tau, a, pres, W[TAUP])
    return OK


@numba.njit(cache=True)
def rates(t, qs, M, nle, W, Z, ws, out, ti, tf, gz, gmu, torques):
    """``(dv/dt, dz/dt)`` at (t, qs, W[VS], Z[ZS]) into ``W[ACC]`` and ``Z[DZ]``; the wheels' rows into
    ``ws`` (:mod:`swmr.compiled.tire` layout), the suspension forces into ``out[OUT_SUSP:]`` and, with
    ``torques``, the prescribed joints' torques into ``W[TAUP]`` (arms in model order, steer joints,
    locked spins). ``M = crba(qs)``, ``nle = rnea(qs, vs, 0)``. Returns a status code."""
    vs, zs, tau = W[VS], Z[ZS], W[TAU]
    o_gx, o_gy, o_tp = ti[TI_OFF_GX], ti[TI_OFF_GY], ti[TI_OFF_TP]
    status, wheel, x, y = T.generalized_kernel(
        ti[TI_KIND:TI_KIND + 1], tf[o_tp:o_tp + ti[TI_N_TP]], tf[o_gx:o_gx + ti[TI_N_GX]], tf[o_gy:o_gy + ti[TI_N_GY]],
        gz, gmu, tf[TF_TIRE:TF_TIRE + 15], ti[TI_CHAIN:TI_CHAIN + N_CHAIN_I], tf[TF_CHAIN:], qs, vs, zs, ws, tau)
    if status != T.OK:
        out[OUT_BAD], out[OUT_BAD + 1], out[OUT_BAD + 2] = x, y, wheel
        return TIRE_FAILED + status
    locked = ti[TI_LOCKED] != 0
    for i in range(4):  # suspensions (tau[v_s] = -F_s), motors unless locked
        fs = _suspension(tf[TF_PRELOAD + i], tf[TF_KS], tf[TF_CS], tf[TF_STROKE], tf[TF_KB],
                         qs[ti[TI_Q_S + i]], vs[ti[TI_V_S + i]])
        out[OUT_SUSP + i] = fs
        tau[ti[TI_V_S + i]] -= fs
        if not locked:
            tau[ti[TI_V_SPIN + i]] += tf[TF_TORQUE + i]
    a = W[ACC]
    a[:] = 0.0
    for m in range(ti[TI_NARM]):  # the arms: reference, or computed torque on it
        jv = ti[ti[TI_OFF_PV] + m]
        qa, va, aa = _arm(ti, tf, m, t)
        if ti[TI_PRESCRIBED] == 0:
            aa = aa + tf[TF_KD] * (va - vs[jv]) + tf[TF_KP] * (qa - qs[ti[ti[TI_OFF_PQ] + m]])
        a[jv] = aa
    for k in range(ti[TI_NSTEER]):  # the steering servos; locked spins stay at 0
        iv = ti[TI_V_STEER + k]
        a[iv] = tf[TF_WN2] * (tf[TF_STEER + ti[TI_W_STEER + k]] - qs[ti[TI_Q_STEER + k]]) - tf[TF_2ZW] * vs[iv]
    status = _solve(M, nle, W, ti, out, torques)
    if status != OK:
        return status
    dz = Z[DZ]
    for i in range(4):
        dz[i] = ws[i, T.COL_DK]
        dz[4 + i] = ws[i, T.COL_DA]
    return OK


@numba.njit(cache=True)
def _prepare(t_next, c_h, q0, v0, k, acc, z0, c_z, dz, W, Z, ti, tf):
    """The next stage's increment ``W[XI] = c_h k``, velocity ``W[VS] = v0 + c_h acc`` and slips
    ``Z[ZS] = z0 + c_z dz``, the prescribed arms imposed at ``t_next`` [s] (increment ``q_ref - q0``,
    rate ``qd_ref``)."""
    xi, vs, zs = W[XI], W[VS], Z[ZS]
    for j in range(xi.size):
        xi[j] = c_h * k[j]
        vs[j] = v0[j] + c_h * acc[j]
    for j in range(zs.size):
        zs[j] = z0[j] + c_z * dz[j]
    if ti[TI_PRESCRIBED] != 0:
        for m in range(ti[TI_NARM]):
            jv, jq = ti[ti[TI_OFF_PV] + m], ti[ti[TI_OFF_PQ] + m]
            qa, va, _ = _arm(ti, tf, m, t_next)
            xi[jv] = qa - q0[jq]
            vs[jv] = va


@numba.njit(cache=True)
def begin(t, h, q0, v0, a1, z0, dz1, W, Z, ti, tf):
    """Start a step of length ``h`` [s] from (q0, v0, z0) at ``t`` (rates ``a1``, ``dz1`` there):
    the sums and stage 2's increment, velocity and slips."""
    W[V0, :] = v0
    W[KSUM, :] = v0
    W[ASUM, :] = a1
    Z[Z0, :] = z0
    Z[ZSUM, :] = dz1
    _prepare(t + 0.5 * h, 0.5 * h, q0, v0, v0, a1, z0, 0.5 * h, dz1, W, Z, ti, tf)


@numba.njit(cache=True)
def stage(s, t0, h, q0, qs, M, nle, J, W, Z, ws, out, ti, tf, gz, gmu):
    """RK4 stage ``s`` (2, 3 or 4) of the step from ``t0`` [s] of length ``h`` [s] at the stage's
    ``qs``, ``W[VS]``, ``Z[ZS]``: its rates, its tangent rate ``k = [J vs_base; vs_rest]``
    (``J = Jlog6(exp6(xi))``) and slip rates added to the sums with RK4's weight; then the next
    stage's state or, after stage 4, the step's increment in ``W[XI]``, velocity in ``W[VS]`` and
    slips in ``Z[ZS]`` (arms imposed at ``t0 + h``). Returns a status code."""
    t_mid, t_end = t0 + 0.5 * h, t0 + h
    status = rates(t_mid if s < 4 else t_end, qs, M, nle, W, Z, ws, out, ti, tf, gz, gmu, False)
    if status != OK:
        return status
    nv = W.shape[1]
    vs, k, acc = W[VS], W[RHS], W[ACC]  # RHS is free again: k in it
    for j in range(6):
        k[j] = J[j, 0] * vs[0] + J[j, 1] * vs[1] + J[j, 2] * vs[2] + J[j, 3] * vs[3] + J[j, 4] * vs[4] + J[j, 5] * vs[5]
    for j in range(6, nv):
        k[j] = vs[j]
    ksum, asum, v0 = W[KSUM], W[ASUM], W[V0]
    z0, zsum, dz = Z[Z0], Z[ZSUM], Z[DZ]
    weight = 1.0 if s == 4 else 2.0
    for j in range(nv):
        ksum[j] += weight * k[j]
        asum[j] += weight * acc[j]
    for j in range(zsum.size):
        zsum[j] += weight * dz[j]
    if s == 2:
        _prepare(t_mid, 0.5 * h, q0, v0, k, acc, z0, 0.5 * h, dz, W, Z, ti, tf)
    elif s == 3:
        _prepare(t_end, h, q0, v0, k, acc, z0, h, dz, W, Z, ti, tf)
    else:
        _prepare(t_end, h / 6.0, q0, v0, ksum, asum, z0, h / 6.0, zsum, W, Z, ti, tf)
    return OK


# --- the Python face ------------------------------------------------------------------------------

def unsupported(dyn: RobotDynamics) -> str | None:
    """Why ``dyn`` (tire traction) cannot run on the compiled tire path, or None if it can."""
    if not dyn.tire_traction:
        return "not tire traction (see swmr.compiled.integrator)"
    if pack_terrain(dyn.terrain) is None:
        return f"the terrain {type(dyn.terrain).__name__} has no compiled query (only swmr.terrain's built-in kinds)"
    if T.pack_chain(dyn.robot) is None:
        return ("a wheel's joint chain is not a free-flyer base followed by axis-aligned revolute, continuous "
                "and prismatic joints")
    if any(type(tr) is not QuinticTrajectory for tr in dyn.trajectories):
        return "an arm trajectory is not a swmr.maneuver.QuinticTrajectory"
    return None


class CompiledTireIntegrator:
    """RK4 (Munthe-Kaas) stepping of a tire-traction :class:`swmr.dynamics.RobotDynamics` on the
    compiled kernels; the methods of :class:`swmr.simulate.Integrator` (``rates``, ``step``,
    ``evaluate``, ``describe``), results equal to it to rounding (``tests/test_compiled_tire.py``).

    Args:
        dyn: The dynamics; :func:`unsupported` must say None.
    """

    engine = "compiled"

    def __init__(self, dyn: RobotDynamics):
        reason = unsupported(dyn)
        if reason is not None:
            raise ValueError(f"the compiled tire path cannot run this scenario: {reason}")
        self.dyn = dyn
        self.model = dyn.model
        self.data = dyn.model.createData()
        self._terrain = pack_terrain(dyn.terrain)
        self.gz, self.gmu = self._terrain.gz, self._terrain.gmu
        self._reference = T.CompiledTireTraction(dyn.robot, dyn.terrain, self._terrain, T.pack_chain(dyn.robot))
        self._pack()
        nv = self.model.nv
        self.W = np.zeros((N_ROWS, nv))
        self.Z = np.zeros((N_ZROWS, 8))
        self.ws = np.zeros((4, T.NCOL))
        self.out = np.zeros(N_OUT)
        self._zero = np.zeros(nv)
        self._J = np.zeros((6, 6))  # the stage tangent map, when the series gives it (swmr.lie)
        self._Jscratch = np.zeros((24, 6))
        self.compile_seconds = warm_up("tire", dyn, CompiledTireIntegrator)

    def _pack(self) -> None:
        """The kernels' parameters ``tf`` (floats) and ``ti`` (integers, with the partition of the solve)."""
        dyn, params, packed = self.dyn, self.dyn.params, self._terrain
        chain_f = self._reference.chain[1]
        columns = []  # the prescribed arm joints in model order: (trajectory, column)
        for arm, traj in zip(params.arms, dyn.trajectories):
            columns += [(traj, c) for c in range(arm.n_joints)]
        columns = [columns[i] for i in dyn.arm_order]
        ref_t, ref_p, ref_off, ref_n = pack_trajectories(columns)
        floats = [chain_f, packed.p, packed.gx, packed.gy, ref_t, ref_p]
        at = np.cumsum([TF_CHAIN] + [a.size for a in floats])
        tf = np.zeros(int(at[-1]))
        tf[TF_TIRE:TF_TIRE + 15] = T.pack_tire(params)
        tf[TF_PRELOAD:TF_PRELOAD + 4] = dyn.preload
        tf[TF_KS], tf[TF_CS], tf[TF_STROKE], tf[TF_KB] = dyn.k_s, dyn.c_s, dyn.stroke, dyn.k_b
        tf[TF_WN2], tf[TF_2ZW] = dyn.servo_gains
        tf[TF_KP], tf[TF_KD] = TRACKING_KP, TRACKING_KD
        for arr, o in zip(floats, at):
            tf[o:o + arr.size] = arr
        self.tf = tf
        self._float_offsets = at
        self._ints = (ref_off, ref_n)
        self._partition()

    def _partition(self) -> None:
        """``ti`` for the current partition (``dyn.locked``: the spins prescribed at rest)."""
        dyn, packed, at = self.dyn, self._terrain, self._float_offsets
        self._locked = dyn.locked
        free = np.asarray(dyn.iv_free, dtype=np.int64)
        pres = np.asarray(dyn.iv_prescribed, dtype=np.int64)  # arms (model order), steer joints, locked spins
        arm_q = np.asarray(dyn.iq_arm[dyn.arm_order], dtype=np.int64)
        ref_off, ref_n = self._ints
        lists = [self._reference.chain[0], free, pres, arm_q, ref_off, ref_n]
        offsets = np.cumsum([TI_CHAIN] + [a.size for a in lists])
        ti = np.zeros(int(offsets[-1]), dtype=np.int64)
        for arr, o in zip(lists, offsets):
            ti[o:o + arr.size] = arr
        ti[TI_NV], ti[TI_NFREE], ti[TI_NP], ti[TI_NARM] = self.model.nv, free.size, pres.size, len(dyn.iv_arm)
        ti[TI_PRESCRIBED], ti[TI_KIND], ti[TI_LOCKED] = int(dyn.prescribed), packed.kind, int(dyn.locked)
        n = len(dyn.iv_steer)
        ti[TI_NSTEER] = n
        ti[TI_OFF_FREE], ti[TI_OFF_PV], ti[TI_OFF_PQ], ti[TI_OFF_REF_OFF], ti[TI_OFF_REF_N] = offsets[1:6]
        ti[TI_OFF_TP], ti[TI_N_TP] = at[1], packed.p.size
        ti[TI_OFF_GX], ti[TI_N_GX] = at[2], packed.gx.size
        ti[TI_OFF_GY], ti[TI_N_GY] = at[3], packed.gy.size
        ti[TI_OFF_REF_T], ti[TI_OFF_REF_P] = at[4], at[5]
        ti[TI_V_S:TI_V_S + 4], ti[TI_Q_S:TI_Q_S + 4] = dyn.iv_s, dyn.iq_s
        ti[TI_V_SPIN:TI_V_SPIN + 4] = dyn.iv_spin
        ti[TI_V_STEER:TI_V_STEER + n], ti[TI_Q_STEER:TI_Q_STEER + n] = dyn.iv_steer, dyn.iq_steer
        ti[TI_W_STEER:TI_W_STEER + n] = dyn.steer_wheels
        self.ti = ti

    def describe(self) -> dict:
        """``{"engine": "compiled", "compile_seconds": ...}``: what this run paid for the kernels'
        first use in the process [s] (compilation or cache load; 0.0 once done)."""
        return {"engine": self.engine, "compile_seconds": self.compile_seconds}

    def _command(self) -> None:
        """The driver's command (held over the step) and the partition, from ``dyn``."""
        dyn = self.dyn
        if dyn.locked != self._locked:
            self._partition()
        command, tf = dyn.command, self.tf
        tf[TF_TORQUE:TF_TORQUE + 4] = command.wheel_torque
        tf[TF_STEER:TF_STEER + 4] = command.steer_angles

    def _check(self, status: int) -> None:
        if status == OK:
            return
        out = self.out
        if status >= TIRE_FAILED:  # the reference raises its own error for that wheel
            self._reference.ws[:] = self.ws
            self._reference._raise(status - TIRE_FAILED, int(out[OUT_BAD + 2]), float(out[OUT_BAD]),
                                   float(out[OUT_BAD + 1]))
        raise np.linalg.LinAlgError(f"mass matrix not positive definite (its leading minor of order {int(out[OUT_BAD]) + 1} is not)")

    def _rates(self, t, q, v, z, torques) -> None:
        self._command()
        W, Z = self.W, self.Z
        W[VS] = v
        Z[ZS] = z
        M = pin.crba(self.model, self.data, q)
        nle = pin.rnea(self.model, self.data, q, W[VS], self._zero)
        self._check(rates(t, q, M, nle, W, Z, self.ws, self.out, self.ti, self.tf, self.gz, self.gmu, torques))

    def rates(self, t: float, q: np.ndarray, v: np.ndarray, z=None):
        """``(dv/dt, dz/dt)`` at (t, q, v) and slip states ``z``."""
        self._rates(t, q, v, z, False)
        return self.W[ACC].copy(), self.Z[DZ].copy()

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, z=None) -> Evaluation:
        """Everything at (t, q, v, z) for a sample (:meth:`RobotDynamics.evaluate` with tire traction)."""
        dyn = self.dyn
        z = np.zeros(8) if z is None else np.asarray(z, dtype=float)
        self._rates(t, q, v, z, True)
        tires = T.tire_state(self.ws)
        n_arm, n_steer = len(dyn.iv_arm), len(dyn.iv_steer)
        taup = self.W[TAUP]
        public = np.empty(n_arm)
        public[dyn.arm_order] = taup[:n_arm]
        ground = np.asarray(dyn.terrain.height(tires.centre[:, 0], tires.centre[:, 1]), dtype=float)
        steer, steer_torque = np.zeros(4), np.zeros(4)
        steer[dyn.steer_wheels] = q[dyn.iq_steer]
        steer_torque[dyn.steer_wheels] = taup[n_arm:n_arm + n_steer]
        return Evaluation(self.W[ACC].copy(), public, tires.centre, ground, self.out[OUT_SUSP:OUT_SUSP + 4].copy(),
                          tires.normal_force.copy(), (0.0, 0.0, 0.0), tires=tires, z=z.copy(), steer=steer,
                          steer_torque=steer_torque)

    @staticmethod
    def step_ok(q_new: np.ndarray, v_new: np.ndarray, z_new=None) -> bool:
        """:func:`swmr.simulate.state_ok` of a step's new state."""
        from swmr.simulate import state_ok

        return state_ok(q_new, v_new, z_new)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, h: float, a1: np.ndarray, z=None, dz1=None):
        """One step of length ``h`` [s] from (q, v, z) at ``t`` (rates ``a1``, ``dz1`` there).
        Returns ``(q, v, z)``."""
        self._command()
        model, data, W, Z, ws, out = self.model, self.data, self.W, self.Z, self.ws, self.out
        ti, tf, gz, gmu = self.ti, self.tf, self.gz, self.gmu
        integrate, crba, rnea, exp6, jlog6, zero = pin.integrate, pin.crba, pin.rnea, pin.exp6, pin.Jlog6, self._zero
        Jbuf = self._J
        xi, vs = W[XI], W[VS]
        begin(t, h, q, v, a1, z, dz1, W, Z, ti, tf)
        for s in (2, 3, 4):
            qs = integrate(model, q, xi)
            M = crba(model, data, qs)
            nle = rnea(model, data, qs, vs, zero)
            J = Jbuf if tangent_series(xi, Jbuf, self._Jscratch) else jlog6(exp6(xi[:6]))
            status = stage(s, t, h, q, qs, M, nle, J, W, Z, ws, out, ti, tf, gz, gmu)
            if status != OK:
                self._check(status)
        return integrate(model, q, xi), vs.copy(), Z[ZS].copy()


# --- the driver -----------------------------------------------------------------------------------

# the driver's table dtab: parameters, then its arrays (offsets in dint)
(DP_LOOK_MIN, DP_LOOK_TIME, DP_KP, DP_KI, DP_YAW_GAIN, DP_COAST, DP_BRAKE, DP_L, DP_TRACK, DP_REAR_X, DP_REAR_Y,
 DP_TPA, DP_TMAX, DP_MASS, DP_RADIUS, DP_NDRIVEN, DP_MAXBIKE, DP_START_X) = range(18)
DP_DRIVEN = 18  # 4: 1.0 on a driven wheel
N_DP = 22
(DI_SKID, DI_STEERED, DI_PROGRAM, DI_NSPEED, DI_NPROG, DI_NPATH, DI_OFF_SPEED, DI_OFF_PROG, DI_OFF_P, DI_OFF_D,
 DI_OFF_SEG, DI_OFF_U, DI_OFF_S) = range(13)
N_DI = 13
_LEFT = (-1.0, 1.0, -1.0, 1.0)  # side of each wheel FR, FL, BR, BL: +1 left


@numba.njit(cache=True)
def _project(dtab, dint, x, y):
    """:meth:`swmr.driver.ReferencePath.project`: ``(s, lateral, k)`` of the nearest path point."""
    n = dint[DI_NPATH] - 1  # segments
    op, od, oseg, ou, os_ = dint[DI_OFF_P], dint[DI_OFF_D], dint[DI_OFF_SEG], dint[DI_OFF_U], dint[DI_OFF_S]
    best, k_best, t_best, fx_best, fy_best = math.inf, 0, 0.0, 0.0, 0.0
    for k in range(n):
        px, py = dtab[op + 2 * k], dtab[op + 2 * k + 1]
        dx, dy = dtab[od + 2 * k], dtab[od + 2 * k + 1]
        seg = dtab[oseg + k]
        t = ((x - px) * dx + (y - py) * dy) / (seg * seg)
        lo = -math.inf if k == 0 else 0.0
        hi = math.inf if k == n - 1 else 1.0
        t = min(max(t, lo), hi)
        fx, fy = px + t * dx, py + t * dy
        dist2 = (x - fx) ** 2 + (y - fy) ** 2
        if math.isnan(dist2):  # np.argmin: the first NaN, if any
            k_best, t_best, fx_best, fy_best = k, t, fx, fy
            break
        if dist2 < best:  # else the first smallest
            best, k_best, t_best, fx_best, fy_best = dist2, k, t, fx, fy
    ux, uy = dtab[ou + 2 * k_best], dtab[ou + 2 * k_best + 1]
    rx, ry = x - fx_best, y - fy_best
    return dtab[os_ + k_best] + t_best * dtab[oseg + k_best], ux * ry - uy * rx, k_best


@numba.njit(cache=True)
def path_errors_kernel(dtab, dint, x, y):
    """``(lateral error [m], path heading [rad])`` at the nearest path point to (x, y) [m]
    (:meth:`swmr.driver.ReferencePath.project`; the headings after the path's arrays in ``dtab``)."""
    _, lateral, k = _project(dtab, dint, x, y)
    return lateral, dtab[dint[DI_OFF_S] + dint[DI_NPATH] + k]


@numba.njit(cache=True)
def _point_at(dtab, dint, s):
    """:meth:`swmr.driver.ReferencePath.point_at`: the path point at arc length ``s`` [m]."""
    n = dint[DI_NPATH] - 1
    op, ou, os_ = dint[DI_OFF_P], dint[DI_OFF_U], dint[DI_OFF_S]
    k = np.searchsorted(dtab[os_:os_ + n + 1], s, side="right") - 1
    k = min(max(k, 0), n - 1)
    ds = s - dtab[os_ + k]
    return dtab[op + 2 * k] + ds * dtab[ou + 2 * k], dtab[op + 2 * k + 1] + ds * dtab[ou + 2 * k + 1]


@numba.njit(cache=True)
def _interp(ts, vs, t):
    """``np.interp(t, ts, vs)`` (numpy's formula: ``slope (t - t_j) + v_j``)."""
    n = ts.size
    if t <= ts[0] or n == 1:
        return vs[0]
    if t >= ts[n - 1]:
        return vs[n - 1]
    j = np.searchsorted(ts, t, side="right") - 1
    slope = (vs[j + 1] - vs[j]) / (ts[j + 1] - ts[j])
    return slope * (t - ts[j]) + vs[j]


@numba.njit(cache=True)
def driver_law(t, x, y, yaw, fwd, yaw_rate, integral, dtab, dint, out):
    """:meth:`swmr.driver.Driver.command` at the inputs ``(t [s], x, y [m], yaw [rad], forward speed
    [m/s], yaw rate [rad/s])`` with the PI integral [m]: ``out[0:4]`` wheel torques [N m],
    ``out[4:8]`` steer angles [rad], ``out[8]`` the bicycle angle [rad], ``out[9]`` locked (1/0),
    ``out[10:12]`` the unclipped speed torque [N m] and speed error [m/s], ``out[12]`` coasting."""
    brake, coast = dtab[DP_BRAKE], dtab[DP_COAST]
    locked = not math.isnan(brake) and t >= brake
    coasting = (not math.isnan(coast) and t >= coast) or locked
    # steering: the program's angle, or pure pursuit from the rear axle centre
    if dint[DI_PROGRAM] != 0:
        o, n = dint[DI_OFF_PROG], dint[DI_NPROG]
        delta = _interp(dtab[o:o + n], dtab[o + n:o + 2 * n], t)
    else:
        c, s_ = math.cos(yaw), math.sin(yaw)
        rx, ry = dtab[DP_REAR_X], dtab[DP_REAR_Y]
        px = x + c * rx - s_ * ry
        py = y + s_ * rx + c * ry
        s, _, _ = _project(dtab, dint, px, py)
        ld = max(dtab[DP_LOOK_MIN], dtab[DP_LOOK_TIME] * abs(fwd))
        gx, gy = _point_at(dtab, dint, s + ld)
        dx, dy = gx - px, gy - py
        dist = math.hypot(dx, dy)
        kappa = 0.0 if dist == 0.0 else 2.0 * (-s_ * dx + c * dy) / (dist * dist)
        delta = math.atan(dtab[DP_L] * kappa)
    m = dtab[DP_MAXBIKE]
    delta = min(max(delta, -m), m)
    # speed
    o, n = dint[DI_OFF_SPEED], dint[DI_NSPEED]
    _, v_ref, a_ref = speed_reference(dtab[o:o + n], dtab[o + n:o + 2 * n], dtab[DP_START_X], t)
    e = v_ref - fwd
    u = dtab[DP_TPA] * (a_ref + dtab[DP_KP] * e + dtab[DP_KI] * integral)
    for i in range(8):
        out[i] = 0.0
    if not coasting:
        for i in range(4):
            out[i] = u
    if dint[DI_SKID] != 0:
        if not locked:
            r_cmd = fwd * math.tan(delta) / dtab[DP_L]
            half = 0.5 * dtab[DP_TRACK]
            moment = dtab[DP_YAW_GAIN] * dtab[DP_MASS] * half * half * (r_cmd - yaw_rate)
            nd = max(dtab[DP_NDRIVEN], 1.0)
            for i in range(4):
                out[i] = out[i] - _LEFT[i] * moment * dtab[DP_RADIUS] / (nd * half)
        delta = 0.0
    elif dint[DI_STEERED] != 0:
        L, half = dtab[DP_L], 0.5 * dtab[DP_TRACK]
        tan_d = math.tan(delta)
        out[4], out[5] = math.atan2(L * tan_d, L + half * tan_d), math.atan2(L * tan_d, L - half * tan_d)
    tmax = dtab[DP_TMAX]
    for i in range(4):
        out[i] = min(max(out[i], -tmax), tmax) * dtab[DP_DRIVEN + i]
    out[8], out[9], out[10], out[11], out[12] = delta, 1.0 if locked else 0.0, u, e, 1.0 if coasting else 0.0




class CompiledDriver(Driver):
    """:class:`swmr.driver.Driver` with :meth:`command` and :meth:`advance` on :func:`driver_law`
    (the same laws, equal to it to rounding: ``tests/test_compiled_tire.py``); a drop-in
    (``dyn.driver = CompiledDriver.of(dyn.driver)``), the integral carried over.

    Args: as :class:`swmr.driver.Driver`.
    """

    def __init__(self, params, robot, speed) -> None:
        super().__init__(params, robot, speed)
        p, path, prog = self.params, self.path, self.params.steering_program
        dp = np.zeros(N_DP)
        dp[DP_LOOK_MIN], dp[DP_LOOK_TIME], dp[DP_KP], dp[DP_KI] = p.lookahead_min, p.lookahead_time, p.speed_kp, p.speed_ki
        dp[DP_YAW_GAIN] = p.yaw_rate_gain
        dp[DP_COAST] = math.nan if p.coast_time is None else p.coast_time
        dp[DP_BRAKE] = math.nan if p.brake_time is None else p.brake_time
        dp[DP_L], dp[DP_TRACK], (dp[DP_REAR_X], dp[DP_REAR_Y]) = self.wheelbase, self.track, self.rear_axle
        dp[DP_TPA], dp[DP_TMAX], dp[DP_MASS] = self.torque_per_accel, self.torque_limit, self.robot.total_mass
        dp[DP_RADIUS], dp[DP_NDRIVEN], dp[DP_MAXBIKE] = self.robot.wheel.radius, self.driven.sum(), self.max_bicycle_angle
        dp[DP_START_X] = self.speed.start_x
        dp[DP_DRIVEN:DP_DRIVEN + 4] = self.driven
        pieces = [dp, np.asarray(self.speed.times, float), np.asarray(self.speed.speeds, float),
                  *((prog._t, prog._a) if prog is not None else (np.zeros(0), np.zeros(0))),
                  path._p.ravel(), path._d.ravel(), path._seg, path._u.ravel(), path._s, path._heading]
        offsets = np.cumsum([0] + [a.size for a in pieces])
        self._dtab = np.concatenate(pieces).astype(float)
        di = np.zeros(N_DI, dtype=np.int64)
        di[DI_SKID], di[DI_STEERED], di[DI_PROGRAM] = int(self.skid), int(self.steered.any()), int(prog is not None)
        di[DI_NSPEED], di[DI_NPROG], di[DI_NPATH] = len(self.speed.times), 0 if prog is None else prog._t.size, path._p.shape[0]
        di[DI_OFF_SPEED], di[DI_OFF_PROG] = offsets[1], offsets[3]
        di[DI_OFF_P], di[DI_OFF_D], di[DI_OFF_SEG], di[DI_OFF_U], di[DI_OFF_S] = offsets[5:10]
        self._dint = di
        self._out = np.zeros(13)

    @classmethod
    def of(cls, driver: Driver) -> CompiledDriver:
        """The compiled twin of ``driver`` (its parameters and its integral)."""
        twin = cls(driver.params, driver.robot, driver.speed)
        twin.integral = driver.integral
        return twin

    def _law(self, inputs) -> np.ndarray:
        out = self._out
        driver_law(inputs.t, inputs.x, inputs.y, inputs.yaw, inputs.forward_speed, inputs.yaw_rate, self.integral,
                   self._dtab, self._dint, out)
        return out

    def command(self, inputs) -> DriveCommand:
        """The command for the step starting at ``inputs.t`` (:meth:`swmr.driver.Driver.command`)."""
        if not isinstance(inputs, DriverInputs):
            raise ParameterError("inputs", inputs, "must be a DriverInputs")
        out = self._law(inputs)
        return DriveCommand(wheel_torque=out[0:4].copy(), steer_angle=float(out[8]), steer_angles=out[4:8].copy(),
                            locked=bool(out[9]))

    def path_errors(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """:meth:`swmr.driver.Driver.path_errors`: lateral error [m] (+ = left of the path) and heading
        error ``yaw - path heading`` wrapped to [-pi, pi) [rad]."""
        lateral, heading = path_errors_kernel(self._dtab, self._dint, float(x), float(y))
        return lateral, float(wrap_angle(yaw - heading))

    def advance(self, h: float, inputs) -> None:
        """:meth:`swmr.driver.Driver.advance` (the PI integral over the step, anti-windup)."""
        h = validate.non_negative("h", h, "[s]")
        out = self._law(inputs)
        if out[12] != 0.0:
            return
        u, e, tmax = out[10], out[11], self.torque_limit
        if (u > tmax and e > 0.0) or (u < -tmax and e < 0.0):
            return
        self.integral += h * e
