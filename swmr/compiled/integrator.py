"""The compiled integrator of a robot on the paper's traction: :mod:`swmr.compiled.paper`'s
kernels between Pinocchio's calls, with the interface of :class:`swmr.simulate.Integrator`."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from swmr.compiled import paper as K
from swmr.compiled.reference import pack_trajectories
from swmr.compiled.terrain import out_of_bounds_error, pack_terrain
from swmr.compiled.warm import warm_up
from swmr.dynamics import TRACKING_KD, TRACKING_KP, Evaluation, RobotDynamics
from swmr.maneuver import QuinticTrajectory, SpeedProfile
from swmr.params import WHEEL_NAMES

def unsupported(dyn: RobotDynamics) -> str | None:
    """Why ``dyn`` cannot run on the compiled paper-traction path, or None if it can."""
    if type(dyn) is not RobotDynamics:
        return f"the dynamics are a {type(dyn).__name__}, not swmr.dynamics.RobotDynamics (its laws may differ)"
    if dyn.tire_traction:
        return "tire traction (see swmr.compiled.tire_step)"
    if pack_terrain(dyn.terrain) is None:
        return f"the terrain {type(dyn.terrain).__name__} has no compiled query (only swmr.terrain's built-in kinds)"
    model = dyn.model
    if model.nq != model.nv + 1 or model.joints[1].shortname() != "JointModelFreeFlyer":
        return "the model has joints other than the base's free-flyer with a non-Euclidean configuration"
    for w, jid, r in zip(WHEEL_NAMES, dyn.wheel_joint, dyn.r_w):
        placement = model.jointPlacements[jid]
        if (model.parents[jid] != 1 or model.joints[jid].shortname() != "JointModelPZ"
                or not np.array_equal(placement.rotation, np.eye(3)) or not np.array_equal(placement.translation, r)):
            return f"wheel {w}'s joint is not a prismatic joint along the base z at the wheel position"
    covered = np.concatenate((np.asarray(dyn.iv_free), np.asarray(dyn.iv_arm)))
    if sorted(covered.tolist()) != list(range(model.nv)):
        return "the model has joints that are neither the base's, a suspension's nor an arm's"
    if type(dyn.speed) is not SpeedProfile:
        return "the speed profile is not a swmr.maneuver.SpeedProfile"
    if any(type(tr) is not QuinticTrajectory for tr in dyn.trajectories):
        return "an arm trajectory is not a swmr.maneuver.QuinticTrajectory"
    return None


def _pack(dyn: RobotDynamics):
    """The kernels' parameters of ``dyn``: ``(fp, ip, tab, gz, gmu)`` (layouts in :mod:`swmr.compiled.paper`)."""
    params = dyn.params
    terrain = pack_terrain(dyn.terrain)
    keeper = dyn.keeper
    g = keeper.gains
    fp = np.zeros(K.N_FP)
    fp[K.FP_RADIUS:K.FP_CT + 1] = (dyn.radius, dyn.k_s, dyn.c_s, dyn.stroke, dyn.k_b, dyn.k_t, dyn.c_t)
    fp[K.FP_PRELOAD:K.FP_PRELOAD + 4] = dyn.preload
    fp[K.FP_RW:K.FP_RW + 12] = np.asarray(dyn.r_w, dtype=float).ravel()
    fp[K.FP_KEEPER:K.FP_KEEPER + 8] = (keeper.mass, keeper.yaw_inertia, g.speed_frequency, g.speed_damping,
                                       g.lateral_frequency, g.lateral_damping, g.heading_frequency, g.heading_damping)
    fp[K.FP_START_X], fp[K.FP_KP], fp[K.FP_KD] = dyn.speed.start_x, TRACKING_KP, TRACKING_KD

    # the prescribed joints in model order: (trajectory, column) of each
    columns = []
    for arm, traj in zip(params.arms, dyn.trajectories):
        columns += [(traj, c) for c in range(arm.n_joints)]
    columns = [columns[i] for i in dyn.arm_order]
    ref_t, ref_p, ref_off, ref_n = pack_trajectories(columns)
    speed = dyn.speed
    pieces = {"speed": np.concatenate((speed.times, speed.speeds)), "ref_t": ref_t, "ref_p": ref_p,
              "tp": terrain.p, "gx": terrain.gx, "gy": terrain.gy}
    offsets, at = {}, 0
    for name, arr in pieces.items():
        offsets[name], at = at, at + arr.size
    tab = np.concatenate([np.asarray(a, dtype=float) for a in pieces.values()])

    iv_p = np.asarray(dyn.iv_arm[dyn.arm_order], dtype=np.int64)
    iq_p = np.asarray(dyn.iq_arm[dyn.arm_order], dtype=np.int64)
    free = np.asarray(dyn.iv_free, dtype=np.int64)
    arrays = [free, iv_p, iq_p, ref_off, ref_n]
    ip = np.zeros(K.IP_ARRAYS + sum(a.size for a in arrays), dtype=np.int64)
    ip[K.IP_NV], ip[K.IP_NFREE], ip[K.IP_NP] = dyn.model.nv, free.size, iv_p.size
    ip[K.IP_PRESCRIBED] = 1 if dyn.prescribed else 0
    ip[K.IP_KIND], ip[K.IP_NSPEED] = terrain.kind, len(speed.times)
    ip[K.IP_OFF_SPEED], ip[K.IP_OFF_REF_T], ip[K.IP_OFF_REF_P] = offsets["speed"], offsets["ref_t"], offsets["ref_p"]
    ip[K.IP_OFF_TP], ip[K.IP_N_TP] = offsets["tp"], terrain.p.size
    ip[K.IP_OFF_GX], ip[K.IP_N_GX] = offsets["gx"], terrain.gx.size
    ip[K.IP_OFF_GY], ip[K.IP_N_GY] = offsets["gy"], terrain.gy.size
    ip[K.IP_KEEPER] = 1 if g.enabled else 0
    ip[K.IP_Q_S:K.IP_Q_S + 4] = dyn.iq_s
    ip[K.IP_V_S:K.IP_V_S + 4] = dyn.iv_s
    at = K.IP_ARRAYS
    for slot, arr in zip((K.IP_OFF_FREE, K.IP_OFF_PV, K.IP_OFF_PQ, K.IP_OFF_REF_OFF, K.IP_OFF_REF_N), arrays):
        ip[slot] = at
        ip[at:at + arr.size] = arr
        at += arr.size
    return fp, ip, tab, terrain.gz, terrain.gmu, terrain


class CompiledIntegrator:
    """RK4 (Munthe-Kaas) stepping of a paper-traction :class:`swmr.dynamics.RobotDynamics` on
    the compiled kernels; the same methods as :class:`swmr.simulate.Integrator`, and results
    equal to it to rounding (``tests/test_compiled.py``).

    Args:
        dyn: The dynamics; :func:`unsupported` must say None.
    """

    engine = "compiled"

    def __init__(self, dyn: RobotDynamics):
        reason = unsupported(dyn)
        if reason is not None:
            raise ValueError(f"the compiled path cannot run this scenario: {reason}")
        self.dyn = dyn
        self.model = dyn.model
        self.data = dyn.model.createData()
        self.fp, self.ip, self.tab, self.gz, self.gmu, self._terrain = _pack(dyn)
        nv = self.model.nv
        self.W = np.zeros((K.N_ROWS + nv, nv))
        self.out = np.zeros(K.N_OUT)
        self._zero = np.zeros(nv)
        self.h = dyn.scenario.dt  # [s] the step that rates() starts
        self._begun = None  # (t, q, v, a1) of the step rates() started
        self._J = np.zeros((6, 6))  # the stage tangent map, when the series gives it (swmr.lie)
        self.compile_seconds = warm_up("paper", dyn, CompiledIntegrator)

    def describe(self) -> dict:
        """``{"engine": "compiled", "compile_seconds": ...}``: what this run paid for the kernels'
        first use in the process [s] (numba's compilation, or its cache's load; 0.0 once done)."""
        return {"engine": self.engine, "compile_seconds": self.compile_seconds}

    def _check(self, status: int) -> None:
        if status == K.OK:
            return
        if status == K.TERRAIN_OUT:
            raise out_of_bounds_error(self._terrain, float(self.out[K.OUT_BAD]), float(self.out[K.OUT_BAD + 1]))
        raise np.linalg.LinAlgError(
            f"mass matrix not positive definite (its leading minor of order {int(self.out[K.OUT_BAD]) + 1} is not)")

    def _rates(self, t: float, q: np.ndarray, v: np.ndarray, torques: bool) -> None:
        model, data, W = self.model, self.data, self.W
        W[K.VS] = v
        M = pin.crba(model, data, q)
        nle = pin.rnea(model, data, q, W[K.VS], self._zero)
        self._check(K.rates(t, q, M, nle, W, self.out, self.fp, self.ip, self.tab, self.gz, self.gmu, torques))

    def rates(self, t: float, q: np.ndarray, v: np.ndarray, z=None):
        """``(dv/dt, None)`` at (t, q, v).

        It also starts a step of the scenario's ``dt`` from there (:func:`swmr.compiled.paper.
        rates_then_begin`): a :meth:`step` from the same ``t``, ``q``, ``v`` (the same objects)
        with these rates and that ``h`` then skips its own start."""
        model, data, W = self.model, self.data, self.W
        W[K.VS] = v
        M = pin.crba(model, data, q)
        nle = pin.rnea(model, data, q, W[K.VS], self._zero)
        self._check(K.rates_then_begin(t, self.h, q, M, nle, W, self.out, self.fp, self.ip, self.tab, self.gz,
                                       self.gmu))
        a = W[K.ACC].copy()
        self._begun = (t, q, v, a)
        return a, None

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, z=None) -> Evaluation:
        """Everything at (t, q, v) for a sample (:class:`swmr.dynamics.Evaluation`)."""
        self._rates(t, q, v, True)
        self._begun = None
        out, dyn = self.out, self.dyn
        n_p = int(self.ip[K.IP_NP])
        public = np.empty(n_p)
        public[dyn.arm_order] = self.W[K.TAUP, :n_p]
        return Evaluation(
            self.W[K.ACC].copy(), public, out[K.OUT_CENTRE:K.OUT_CENTRE + 12].reshape(4, 3).copy(),
            out[K.OUT_GROUND:K.OUT_GROUND + 4].copy(), out[K.OUT_SUSP:K.OUT_SUSP + 4].copy(),
            out[K.OUT_TIRE:K.OUT_TIRE + 4].copy(), tuple(float(x) for x in out[K.OUT_DRIVE:K.OUT_DRIVE + 3]),
        )

    def step_ok(self, q_new: np.ndarray, v_new: np.ndarray, z_new=None) -> bool:
        """Whether the state of the last :meth:`step` (``q_new``, ``v_new``, which it returned) is
        finite with velocities below :data:`swmr.simulate.RUNAWAY_SPEED`: the kernel's test of its
        increment and velocities (``q`` finite and a finite increment give a finite ``q_new``)."""
        return self.out[K.OUT_STEP_OK] == 1.0

    def step(self, t: float, q: np.ndarray, v: np.ndarray, h: float, a1: np.ndarray, z=None, dz1=None):
        """One step of length ``h`` [s] from (q, v) at ``t``; ``a1`` = the rates at (t, q, v).
        Returns ``(q, v)``."""
        model, data, W, out = self.model, self.data, self.W, self.out
        fp, ip, tab, gz, gmu = self.fp, self.ip, self.tab, self.gz, self.gmu
        integrate, crba, rnea, exp6, jlog6, zero = pin.integrate, pin.crba, pin.rnea, pin.exp6, pin.Jlog6, self._zero
        Jbuf = self._J
        xi, vs = W[K.XI], W[K.VS]
        begun, self._begun = self._begun, None
        if not (h == self.h and begun is not None and begun[0] == t and begun[1] is q and begun[2] is v
                and begun[3] is a1):
            K.begin(t, h, q, v, a1, W, ip, tab)
        for s in (2, 3, 4):
            qs = integrate(model, q, xi)
            M = crba(model, data, qs)
            nle = rnea(model, data, qs, vs, zero)
            status = K.stage(s, t, h, q, qs, M, nle, Jbuf, False, W, out, fp, ip, tab, gz, gmu)
            if status == K.NEED_TANGENT:  # a rotation beyond the series: Pinocchio's map, exact there
                Jbuf[:] = jlog6(exp6(xi[:6]))
                status = K.stage(s, t, h, q, qs, M, nle, Jbuf, True, W, out, fp, ip, tab, gz, gmu)
            if status != K.OK:
                self._check(status)
        return integrate(model, q, xi), vs.copy()
