"""The compiled RK4 (Munthe-Kaas) step of a robot with tire traction (``traction = "tire"``).

The physics is that of :class:`swmr.dynamics.RobotDynamics` with tire traction (``derivative``:
``_tire_forces``, ``_tire_prescribed``, ``_hybrid``), the step that of
:class:`swmr.simulate.Integrator` (the slip states ``z`` by the same Euclidean RK4 stages), and
the structure that of :mod:`swmr.compiled.paper`, whose arm reference, hybrid solve and stage
bookkeeping it reuses:

- the ground forces of :mod:`swmr.compiled.tire` (contact search on the packed terrain, Magic
  Formula, relaxation) enter as generalized forces ``J^T f`` in closed form along each wheel's
  joint chain (base, steer, suspension, spin), not through ``fext``;
- suspensions (:func:`swmr.forces.suspension_force`, bump stops), wheel motors (the driver's
  command, held over a step; none once locked), steering servos and locked spins (prescribed
  rates) as in ``RobotDynamics``;
- RNEA is called with zero acceleration (``nle``) and the prescribed part is added from CRBA's
  ``M`` (:func:`swmr.compiled.paper._solve`); the prescribed joints' torques subtract their own
  share of ``J^T f`` (the steer joints carry the wheels: ``tau_p = b_p + M_pf a_f`` of the Python
  path, whose ``b`` has ``-J^T f`` in it).

Per RK4 stage Python calls Pinocchio's ``integrate``, ``crba``, ``rnea``, ``exp6``/``Jlog6`` and one
kernel (:func:`stage`). The driver (:mod:`swmr.driver`) stays Python, once per step: the command
is read from ``dyn.command`` at each :meth:`CompiledTireIntegrator.step` / ``rates``, and a lock
(``dyn.locked``) re-partitions the solve.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
import pinocchio as pin

from swmr.compiled import paper as P
from swmr.compiled import tire as T
from swmr.compiled.terrain import pack_terrain
from swmr.dynamics import Evaluation, RobotDynamics
from swmr.errors import SwmrError
from swmr.maneuver import QuinticTrajectory
from swmr.params import WHEEL_NAMES

# rows of the slip work array Z (each of length 8)
Z0, ZS, ZSUM, DZ = range(4)
N_ZROWS = 4

# the integer parameters ti: the first P.IP_ARRAYS slots in paper's layout for P._solve (free and
# prescribed rates: IP_NFREE, IP_NP, IP_OFF_FREE, IP_OFF_PV), then
TI_KIND, TI_LOCKED, TI_NSTEER = 32, 33, 34
TI_V_S, TI_Q_S, TI_V_SPIN, TI_V_STEER, TI_Q_STEER, TI_W_STEER = 35, 39, 43, 47, 51, 55  # 4 each
TI_OFF_CHAIN, TI_OFF_TP, TI_OFF_GX, TI_N_GX, TI_OFF_GY, TI_N_GY, TI_N_P = 59, 60, 61, 62, 63, 64, 65
TI_CHAIN = 66  # the chains (4 * CHAIN_DEPTH * 4), then the free and prescribed lists
N_CHAIN_I = 4 * T.CHAIN_DEPTH * 4

# the float parameters tf
TF_TIRE = 0  # pack_tire (15)
TF_PRELOAD, TF_KS, TF_CS, TF_STROKE, TF_KB, TF_WN2, TF_2ZW = 15, 19, 20, 21, 22, 23, 24
TF_TORQUE, TF_STEER = 25, 29  # the command: wheel torques [N m] (4), steer angles [rad] (4)
TF_CHAIN = 33  # the chains (4 * CHAIN_DEPTH * 12), then the terrain's p, gx, gy

TIRE_FAILED = 10
"""Status base of a tire failure: ``TIRE_FAILED + swmr.compiled.tire`` status, the wheel in
``out[OUT_BAD + 2]``, the query point in ``out[OUT_BAD:OUT_BAD + 2]``."""


@numba.njit(cache=True)
def _suspension(p0, ks, cs, stroke, kb, s, sd):
    """:func:`swmr.forces.suspension_force` of one wheel [N] (the bump stop beyond the stroke, NaN kept)."""
    if s > stroke:
        beyond = s - stroke
    elif s < -stroke:
        beyond = s + stroke
    elif s == s:
        beyond = 0.0
    else:
        beyond = math.nan
    return p0 + ks * s + cs * sd + kb * beyond


@numba.njit(cache=True)
def rates(t, qs, M, nle, W, Z, ws, out, fp, ip, tab, ti, tf, gz, gmu):
    """``(dv/dt, dz/dt)`` at (t, qs, W[VS], Z[ZS]) into ``W[ACC]`` and ``Z[DZ]``; the wheels' rows into
    ``ws`` (``swmr.compiled.tire`` layout), the suspension forces into ``out[OUT_SUSP:]``, the
    prescribed joints' torques into ``W[TAUP]`` (arms in model order, steer joints, locked spins).
    ``M = crba(qs)``, ``nle = rnea(qs, vs, 0)``; ``fp, ip, tab`` the arms' reference
    (:func:`swmr.compiled.integrator._pack`). Returns a status code."""
    vs, zs, tau = W[P.VS], Z[ZS], W[P.TAU]
    o_gx, o_gy = ti[TI_OFF_GX], ti[TI_OFF_GY]
    o_p = o_gy + ti[TI_N_GY]
    status, wheel, x, y = T.generalized_kernel(
        ti[TI_KIND:TI_KIND + 1], tf[o_p:o_p + ti[TI_N_P]], tf[o_gx:o_gx + ti[TI_N_GX]], tf[o_gy:o_gy + ti[TI_N_GY]], gz, gmu,
        tf[TF_TIRE:TF_TIRE + 15], ti[TI_CHAIN:TI_CHAIN + N_CHAIN_I], tf[TF_CHAIN:], qs, vs, zs, ws, tau)
    if status != T.OK:
        out[P.OUT_BAD], out[P.OUT_BAD + 1], out[P.OUT_BAD + 2] = x, y, wheel
        return TIRE_FAILED + status
    locked = ti[TI_LOCKED] != 0
    for i in range(4):
        fs = _suspension(tf[TF_PRELOAD + i], tf[TF_KS], tf[TF_CS], tf[TF_STROKE], tf[TF_KB],
                         qs[ti[TI_Q_S + i]], vs[ti[TI_V_S + i]])
        out[P.OUT_SUSP + i] = fs
        tau[ti[TI_V_S + i]] -= fs
        if not locked:
            tau[ti[TI_V_SPIN + i]] += tf[TF_TORQUE + i]
    a = W[P.ACC]
    a[:] = 0.0
    P._prescribed(t, qs, vs, ip, fp, tab, a)  # the arms (reference, or computed torque)
    for k in range(ti[TI_NSTEER]):  # the steering servos
        iv = ti[TI_V_STEER + k]
        a[iv] = tf[TF_WN2] * (tf[TF_STEER + ti[TI_W_STEER + k]] - qs[ti[TI_Q_STEER + k]]) - tf[TF_2ZW] * vs[iv]
    status = P._solve(M, nle, W, ti, out)
    if status != P.OK:
        return status
    n_p = ti[P.IP_NP]
    pres = ti[ti[P.IP_OFF_PV]:ti[P.IP_OFF_PV] + n_p]
    taup = W[P.TAUP]
    for c in range(n_p):  # b_p of the Python path holds -J^T f (the steer joints carry the wheels)
        taup[c] -= tau[pres[c]]
    dz = Z[DZ]
    for i in range(4):
        dz[i] = ws[i, T.COL_DK]
        dz[4 + i] = ws[i, T.COL_DA]
    return P.OK


@numba.njit(cache=True)
def begin(t, h, q0, v0, a1, z0, dz1, W, Z, ip, tab):
    """Start a step of length ``h`` [s] from (q0, v0, z0) at ``t`` (rates ``a1``, ``dz1`` there):
    the sums and stage 2's increment, velocity and slips."""
    P.begin(t, h, q0, v0, a1, W, ip, tab)
    for j in range(z0.size):
        Z[Z0, j] = z0[j]
        Z[ZSUM, j] = dz1[j]
        Z[ZS, j] = z0[j] + 0.5 * h * dz1[j]


@numba.njit(cache=True)
def stage(s, t0, h, q0, qs, M, nle, J, W, Z, ws, out, fp, ip, tab, ti, tf, gz, gmu):
    """RK4 stage ``s`` (2, 3 or 4) of the step from ``t0`` [s] of length ``h`` [s] at the stage's
    ``qs``, ``W[VS]``, ``Z[ZS]`` (as :func:`swmr.compiled.paper.stage`, the slips alongside); after
    stage 4 the step's increment is in ``W[XI]``, its velocity in ``W[VS]``, its slips in ``Z[ZS]``."""
    t_mid, t_end = t0 + 0.5 * h, t0 + h
    status = rates(t_mid if s < 4 else t_end, qs, M, nle, W, Z, ws, out, fp, ip, tab, ti, tf, gz, gmu)
    if status != P.OK:
        return status
    nv = W.shape[1]
    vs, k, acc = W[P.VS], W[P.RHS], W[P.ACC]
    for j in range(6):
        k[j] = J[j, 0] * vs[0] + J[j, 1] * vs[1] + J[j, 2] * vs[2] + J[j, 3] * vs[3] + J[j, 4] * vs[4] + J[j, 5] * vs[5]
    for j in range(6, nv):
        k[j] = vs[j]
    ksum, asum, v0 = W[P.KSUM], W[P.ASUM], W[P.V0]
    z0, zs, zsum, dz = Z[Z0], Z[ZS], Z[ZSUM], Z[DZ]
    weight = 1.0 if s == 4 else 2.0
    for j in range(nv):
        ksum[j] += weight * k[j]
        asum[j] += weight * acc[j]
    for j in range(zs.size):
        zsum[j] += weight * dz[j]
    if s == 2:
        P._prepare(t_mid, 0.5 * h, q0, v0, k, acc, W, ip, tab)
        for j in range(zs.size):
            zs[j] = z0[j] + 0.5 * h * dz[j]
    elif s == 3:
        P._prepare(t_end, h, q0, v0, k, acc, W, ip, tab)
        for j in range(zs.size):
            zs[j] = z0[j] + h * dz[j]
    else:
        P._prepare(t_end, h / 6.0, q0, v0, ksum, asum, W, ip, tab)
        for j in range(zs.size):
            zs[j] = z0[j] + (h / 6.0) * zsum[j]
    return P.OK


# --- the Python face ------------------------------------------------------------------------------

_first_use_seconds: float | None = None
"""Wall time of the first use of the kernels in this process [s] (compilation or cache load)."""


def unsupported(dyn: RobotDynamics) -> str | None:
    """Why ``dyn`` (tire traction) cannot run on the compiled tire path, or None if it can."""
    if not dyn.tire_traction:
        return "not tire traction (see swmr.compiled.integrator)"
    if pack_terrain(dyn.terrain) is None:
        return f"the terrain {type(dyn.terrain).__name__} has no compiled query (only swmr.terrain's built-in kinds)"
    if T.pack_chain(dyn.robot) is None:
        return ("a wheel's joint chain is not a free-flyer base followed by axis-aligned revolute, continuous "
                "and prismatic joints")
    if any(type(tr) is not QuinticTrajectory for tr in dyn._trajectories):
        return "an arm trajectory is not a swmr.maneuver.QuinticTrajectory"
    return None


class CompiledTireIntegrator:
    """RK4 (Munthe-Kaas) stepping of a tire-traction :class:`swmr.dynamics.RobotDynamics` on the
    compiled kernels; the methods of :class:`swmr.simulate.Integrator` (``rates``, ``step``,
    ``evaluate``, ``describe``), results equal to it to rounding.

    Args:
        dyn: The dynamics; :func:`unsupported` must say None.
    """

    engine = "compiled"

    def __init__(self, dyn: RobotDynamics):
        global _first_use_seconds
        from swmr.compiled.integrator import _pack

        reason = unsupported(dyn)
        if reason is not None:
            raise ValueError(f"the compiled tire path cannot run this scenario: {reason}")
        self.dyn = dyn
        self.model = dyn.model
        self.data = dyn.model.createData()
        # the arms' reference and prescribed joints in paper's layout (its free list is not used here)
        self.fp, self.ip, self.tab, _, _, self._terrain = _pack(dyn)
        self.gz, self.gmu = self._terrain.gz, self._terrain.gmu
        self._reference = T.CompiledTireTraction(dyn.robot, dyn.terrain, self._terrain, T.pack_chain(dyn.robot))
        self.tf = self._pack_floats()
        self._locked = None
        self.ti = None
        self._partition()
        nv = self.model.nv
        self.W = np.zeros((P.N_ROWS, nv))
        self.Z = np.zeros((N_ZROWS, 8))
        self.ws = np.zeros((4, T.NCOL))
        self.out = np.zeros(P.N_OUT)
        self._zero = np.zeros(nv)
        if _first_use_seconds is None:
            t0 = time.perf_counter()
            self._warm_up()
            _first_use_seconds = time.perf_counter() - t0

    def _warm_up(self) -> None:
        """One rates call and one step at the home configuration lifted clear of the ground
        (compiles or loads the kernels; the dynamics' command is left as it was)."""
        q = self.dyn.robot.home_configuration()
        pin.forwardKinematics(self.model, self.data, q)
        top = max(float(self.dyn.terrain.height(*self.data.oMi[j].translation[:2])) for j in self._reference.spin_joint)
        q[2] = top + 2.0
        v = np.zeros(self.model.nv)
        try:
            a, dz = self.rates(0.0, q, v, np.zeros(8))
            self.step(0.0, q, v, 1e-3, a, np.zeros(8), dz)
        except (SwmrError, np.linalg.LinAlgError):  # only the compilation matters here; a run reports its own
            pass

    def _pack_floats(self) -> np.ndarray:
        dyn, params = self.dyn, self.dyn.params
        chain_f = self._reference.chain[1]
        packed = self._terrain
        tf = np.zeros(TF_CHAIN + chain_f.size + packed.gx.size + packed.gy.size + packed.p.size)
        tf[TF_TIRE:TF_TIRE + 15] = T.pack_tire(params)
        tf[TF_PRELOAD:TF_PRELOAD + 4] = dyn.preload
        tf[TF_KS], tf[TF_CS], tf[TF_STROKE], tf[TF_KB] = dyn.k_s, dyn.c_s, dyn.stroke, dyn.k_b
        tf[TF_WN2], tf[TF_2ZW] = dyn._servo
        at = TF_CHAIN
        for arr in (chain_f, packed.gx, packed.gy, packed.p):
            tf[at:at + arr.size] = arr
            at += arr.size
        return tf

    def _partition(self) -> None:
        """The integer parameters for the current partition (``dyn.locked``: spins prescribed)."""
        dyn = self.dyn
        self._locked = dyn.locked
        free = np.asarray(dyn.iv_free, dtype=np.int64)
        pres = np.asarray(dyn._v_p, dtype=np.int64)
        chain_i = self._reference.chain[0]
        ti = np.zeros(TI_CHAIN + N_CHAIN_I + free.size + pres.size, dtype=np.int64)
        ti[P.IP_NV], ti[P.IP_NFREE], ti[P.IP_NP] = self.model.nv, free.size, pres.size
        ti[TI_KIND], ti[TI_LOCKED], ti[TI_NSTEER] = self._terrain.kind, int(dyn.locked), len(dyn.iv_steer)
        ti[TI_V_S:TI_V_S + 4], ti[TI_Q_S:TI_Q_S + 4] = dyn.iv_s, dyn.iq_s
        ti[TI_V_SPIN:TI_V_SPIN + 4] = dyn.iv_spin
        n = len(dyn.iv_steer)
        ti[TI_V_STEER:TI_V_STEER + n], ti[TI_Q_STEER:TI_Q_STEER + n] = dyn.iv_steer, dyn.iq_steer
        ti[TI_W_STEER:TI_W_STEER + n] = dyn._steer_wheels
        ti[TI_OFF_CHAIN] = TI_CHAIN
        packed = self._terrain
        ti[TI_OFF_GX], ti[TI_N_GX] = TF_CHAIN + self._reference.chain[1].size, packed.gx.size
        ti[TI_OFF_GY], ti[TI_N_GY] = ti[TI_OFF_GX] + packed.gx.size, packed.gy.size
        ti[TI_N_P] = packed.p.size
        ti[TI_CHAIN:TI_CHAIN + N_CHAIN_I] = chain_i
        at = TI_CHAIN + N_CHAIN_I
        ti[P.IP_OFF_FREE], ti[at:at + free.size] = at, free
        at += free.size
        ti[P.IP_OFF_PV], ti[at:at + pres.size] = at, pres
        self.ti = ti

    def describe(self) -> dict:
        """``{"engine": "compiled", "compile_seconds": ...}`` (the first use of the kernels in this process)."""
        return {"engine": self.engine, "compile_seconds": _first_use_seconds}

    def _command(self) -> None:
        """The driver's command (held over the step) and the partition, from ``dyn``."""
        dyn = self.dyn
        if dyn.locked != self._locked:
            self._partition()
        command, tf = dyn.command, self.tf
        tf[TF_TORQUE:TF_TORQUE + 4] = command.wheel_torque
        tf[TF_STEER:TF_STEER + 4] = command.steer_angles

    def _check(self, status: int) -> None:
        if status == P.OK:
            return
        if status >= TIRE_FAILED:  # the reference raises its own error for that wheel
            self._reference.ws[:] = self.ws
            out = self.out
            self._reference._raise(status - TIRE_FAILED, int(out[P.OUT_BAD + 2]), float(out[P.OUT_BAD]),
                                   float(out[P.OUT_BAD + 1]))
        raise np.linalg.LinAlgError(f"mass matrix not positive definite (Cholesky pivot {int(self.out[P.OUT_BAD]) + 1})")

    def _rates(self, t, q, v, z) -> None:
        self._command()
        W, Z = self.W, self.Z
        W[P.VS] = v
        Z[ZS] = z
        M = pin.crba(self.model, self.data, q)
        nle = pin.rnea(self.model, self.data, q, W[P.VS], self._zero)
        self._check(rates(t, q, M, nle, W, Z, self.ws, self.out, self.fp, self.ip, self.tab, self.ti, self.tf,
                          self.gz, self.gmu))

    def rates(self, t: float, q: np.ndarray, v: np.ndarray, z=None):
        """``(dv/dt, dz/dt)`` at (t, q, v) and slip states ``z``."""
        self._rates(t, q, v, z)
        return self.W[P.ACC].copy(), self.Z[DZ].copy()

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, z=None) -> Evaluation:
        """Everything at (t, q, v, z) for a sample (:meth:`RobotDynamics.evaluate` with tire traction)."""
        dyn = self.dyn
        z = np.zeros(8) if z is None else np.asarray(z, dtype=float)
        self._rates(t, q, v, z)
        tires = T.tire_state(self.ws)
        n_arm, n_steer = len(dyn.iv_arm), len(dyn.iv_steer)
        taup = self.W[P.TAUP]
        public = np.empty(n_arm)
        public[dyn._arm_order] = taup[:n_arm]
        ground = np.asarray(dyn.terrain.height(tires.centre[:, 0], tires.centre[:, 1]), dtype=float)
        steer, steer_torque = np.zeros(4), np.zeros(4)
        steer[dyn._steer_wheels] = q[dyn.iq_steer]
        steer_torque[dyn._steer_wheels] = taup[n_arm:n_arm + n_steer]
        return Evaluation(self.W[P.ACC].copy(), public, tires.centre, ground, self.out[P.OUT_SUSP:P.OUT_SUSP + 4].copy(),
                          tires.normal_force.copy(), (0.0, 0.0, 0.0), tires=tires, z=z.copy(), steer=steer,
                          steer_torque=steer_torque)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, h: float, a1: np.ndarray, z=None, dz1=None):
        """One step of length ``h`` [s] from (q, v, z) at ``t`` (rates ``a1``, ``dz1`` there).
        Returns ``(q, v, z)``."""
        self._command()
        model, data, W, Z, ws, out = self.model, self.data, self.W, self.Z, self.ws, self.out
        fp, ip, tab, ti, tf, gz, gmu = self.fp, self.ip, self.tab, self.ti, self.tf, self.gz, self.gmu
        integrate, crba, rnea, exp6, jlog6, zero = pin.integrate, pin.crba, pin.rnea, pin.exp6, pin.Jlog6, self._zero
        xi, vs = W[P.XI], W[P.VS]
        begin(t, h, q, v, a1, z, dz1, W, Z, ip, tab)
        for s in (2, 3, 4):
            qs = integrate(model, q, xi)
            M = crba(model, data, qs)
            nle = rnea(model, data, qs, vs, zero)
            J = jlog6(exp6(xi[:6]))
            status = stage(s, t, h, q, qs, M, nle, J, W, Z, ws, out, fp, ip, tab, ti, tf, gz, gmu)
            if status != P.OK:
                self._check(status)
        return integrate(model, q, xi), vs.copy(), Z[ZS].copy()
