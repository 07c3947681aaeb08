"""Time integration: static equilibrium, fixed-step RK4 on the configuration
Lie group, decimated output, divergence checks.

The integrator is Runge-Kutta-Munthe-Kaas of order 4: every stage
configuration is ``q_n (+) xi`` (``pinocchio.integrate``) with ``xi`` a
combination of stage velocities mapped back to the tangent space at ``q_n``
through the inverse of the SE(3) exponential's Jacobian (``Jlog6``). The plain
"add the stage velocities" scheme is only second order on SE(3) when the base
turns while it moves; this one keeps RK4's fourth order.
"""

from __future__ import annotations

import logging
import math
import signal
import sys
import threading
import time

import numpy as np
import pandas as pd
import pinocchio as pin

from swmr.channels import WHEEL_BLOCK, channel_values, wheel_values
from swmr.checks import PlausibilityMonitor
from swmr.dynamics import Evaluation, RobotDynamics
from swmr.equilibrium import static_equilibrium
from swmr.errors import (
    ParameterError,
    PhysicallyInvalid,
    SimulationDiverged,
    SimulationInterrupted,
    StepTooLarge,
    SwmrError,
)
from swmr.frames import base_rotation, euler_xyz
from swmr.lie import tangent_map
from swmr.maneuver import Scenario
from swmr.model import Robot, build_robot
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.result import Result, tire_columns
from swmr.result_files import utc_now
from swmr.result_writer import decode_text
from swmr.stability.measures import stability_values
from swmr.step_size import error_estimator

log = logging.getLogger(__name__)

PRIME_BLOCK = 2000
"""Steps whose arm reference is evaluated at once (bounded memory for long runs)."""

RUNAWAY_SPEED = 1e3
"""A velocity component above this [m/s or rad/s] is taken as divergence."""

SINK_BLOCK = 2000
"""Samples handed to a sink at once (memory held by a streamed run: a few MB)."""

PROGRESS_SECONDS = 5.0
"""Wall time between two progress lines [s] (``progress="lines"``)."""


RK4_STABILITY_LIMIT = 2.78
"""A round figure of RK4's stability bound on ``|lambda| dt`` (2 sqrt(2) = 2.83 on the imaginary axis,
2.785 on the real one). The step check solves the bound along each mode's own ray instead
(:func:`swmr.step_size.rk4_stability_radius`); this constant stays for scripts and tests that quote it."""


def _wheel_mode(params: RobotParams, stiffness: float) -> float:
    """Largest ``|eigenvalue|`` [rad/s] of a wheel on ``stiffness`` [N/m] and its dampers, base held."""
    m = params.wheel.mass
    c = params.suspension.damping + params.tire.damping
    return float(np.max(np.abs(np.roots([m, c, stiffness]))))


def fastest_mode(params: RobotParams) -> float:
    """Largest ``|eigenvalue|`` [rad/s] of a wheel on its suspension and tire, base held."""
    return _wheel_mode(params, params.suspension.stiffness + params.tire.stiffness)


def check_step(params: RobotParams, dt: float) -> None:
    """Refuse a step ``dt`` [s] too large for the model's stiff modes, naming the mode.

    The modes of :func:`swmr.step_size.step_modes` (the wheel on its suspension and tire, the
    wheel on its bump stop, and with tire traction the slip modes): for each, RK4's stability bound
    along the ray of its eigenvalue, times :data:`swmr.step_size.SAFETY_FACTOR`
    (:func:`swmr.step_size.max_stable_step` is the smallest). A NaN ``dt`` is left to the
    scenario's own check.
    """
    from swmr.step_size import SAFETY_FACTOR, limiting_mode

    mode = limiting_mode(params, dt)
    if mode is not None:
        lam = mode.lam
        raise StepTooLarge(
            f"dt = {dt:g} s is too large for the {mode.name}: its eigenvalue {lam.real:.1f} +/- "
            f"{lam.imag:.1f}i rad/s has |lambda| = {abs(lam):.1f} rad/s ({mode.frequency:.1f} Hz), RK4 is "
            f"stable on its ray up to |lambda| dt = {mode.radius:.3f} (dt = {mode.dt_stable:.4g} s), and swmr "
            f"admits {SAFETY_FACTOR:g} x that, i.e. dt <= {mode.dt_max:.4g} s; {mode.hint}"
        )


TIRE_LOAD_FACTOR = 2.0
"""Wheel load [x the static load] and friction coefficient (mu = :data:`TIRE_MU_BOUND`) for which
the tire's slip modes must be resolved (:func:`tire_modes`): a dynamic load up to twice the static one."""

TIRE_MU_BOUND = 1.0
"""Friction coefficient assumed by the step check of tire traction (dry asphalt is about 0.8-1)."""


def tire_modes(params: RobotParams) -> dict[str, float]:
    """Largest ``|eigenvalue|`` [rad/s] of the tire's slip modes (tire traction), by name.

    With relaxation, the slip ratio acts on the wheel's spin as a spring of rate
    ``C_kappa / relaxation_long`` at the rim (``C_kappa = B C mu Fz``, the Magic Formula's slope at
    zero slip): the spin mode ``sqrt(C_kappa r^2 / (relaxation_long I_spin))``. The lateral slip acts
    likewise on the whole robot sideways: ``sqrt(4 C_alpha / (relaxation_lat m_total))``. Loads and
    friction at :data:`TIRE_LOAD_FACTOR` x static and :data:`TIRE_MU_BOUND`.
    """
    tire, r = params.tire, params.wheel.radius
    fz = TIRE_LOAD_FACTOR * params.total_mass * params.gravity / 4.0
    d = TIRE_MU_BOUND * fz
    i_spin = float(params.wheel.inertia_matrix[1, 1])
    c_kappa = tire.long_B * tire.long_C * d
    c_alpha = tire.lat_B * tire.lat_C * d
    return {
        "wheel spin on the longitudinal slip": math.sqrt(c_kappa * r * r / (tire.relaxation_long * i_spin)),
        "robot sideways on the lateral slip": math.sqrt(4.0 * c_alpha / (tire.relaxation_lat * params.total_mass)),
    }


def state_ok(q: np.ndarray, v: np.ndarray, z=None) -> bool:
    """Whether a state is finite with velocities below :data:`RUNAWAY_SPEED` (one cheap test per
    step: NaN fails the comparisons; :func:`_first_bad` names what failed)."""
    ok = -RUNAWAY_SPEED < v.min() and v.max() < RUNAWAY_SPEED and math.isfinite(q.sum())
    return ok and (z is None or math.isfinite(z.sum()))


class Integrator:
    """RK4 (Munthe-Kaas) stepping of a :class:`RobotDynamics`."""

    engine = "python"
    """The readable reference path: :class:`swmr.dynamics.RobotDynamics` in plain Python."""

    def __init__(self, dyn: RobotDynamics):
        self.dyn = dyn
        self.model = dyn.model

    def describe(self) -> dict:
        """What ``result.info`` records of the engine: ``{"engine": "python"}`` (plus, from a
        compiled integrator that fell back to this one, why)."""
        return {"engine": self.engine}

    @staticmethod
    def step_ok(q_new: np.ndarray, v_new: np.ndarray, z_new=None) -> bool:
        """:func:`state_ok` of a step's new state."""
        return state_ok(q_new, v_new, z_new)

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, z=None) -> Evaluation:
        """Everything at (t, q, v) and slip states ``z`` (None: paper traction), for a sample."""
        return self.dyn.evaluate(t, q, v) if z is None else self.dyn.evaluate(t, q, v, z)

    def rates(self, t: float, q: np.ndarray, v: np.ndarray, z=None):
        """``(dv/dt, dz/dt)`` at (t, q, v) and slip states ``z`` (None: paper traction, and dz/dt None)."""
        if z is None:
            return self.dyn.acceleration(t, q, v), None
        return self.dyn.derivative(t, q, v, z)

    def _tangent(self, xi: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d(xi)/dt for q = q_n (+) xi moving with velocity v (base: Jlog6(exp6(xi)) v, by
        :func:`swmr.lie.tangent_map`: Pinocchio's Jlog6 loses digits at small angles)."""
        k = v.copy()
        k[:6] = tangent_map(xi) @ v[:6]
        return k

    def step(self, t: float, q: np.ndarray, v: np.ndarray, h: float, a1: np.ndarray, z=None, dz1=None):
        """One step of length ``h`` [s] from (q, v) at ``t``; ``a1`` = acceleration at (t, q, v).

        With tire traction the slip states ``z`` (rates ``dz1`` at the start) are integrated
        alongside by the same (Euclidean) RK4 stages; returns ``(q, v)`` or ``(q, v, z)``."""
        dyn, model = self.dyn, self.model
        if z is None:
            stage = lambda t_, q_, v_, z_: (dyn.acceleration(t_, q_, v_), None)  # noqa: E731
        else:
            stage = dyn.derivative
        k1 = v
        xi = 0.5 * h * k1
        q2, v2 = pin.integrate(model, q, xi), v + 0.5 * h * a1
        z2 = None if z is None else z + 0.5 * h * dz1
        dyn.impose_arms(t + 0.5 * h, q2, v2)
        a2, dz2 = stage(t + 0.5 * h, q2, v2, z2)
        k2 = self._tangent(xi, v2)
        xi = 0.5 * h * k2
        q3, v3 = pin.integrate(model, q, xi), v + 0.5 * h * a2
        z3 = None if z is None else z + 0.5 * h * dz2
        dyn.impose_arms(t + 0.5 * h, q3, v3)
        a3, dz3 = stage(t + 0.5 * h, q3, v3, z3)
        k3 = self._tangent(xi, v3)
        xi = h * k3
        q4, v4 = pin.integrate(model, q, xi), v + h * a3
        z4 = None if z is None else z + h * dz3
        dyn.impose_arms(t + h, q4, v4)
        a4, dz4 = stage(t + h, q4, v4, z4)
        k4 = self._tangent(xi, v4)
        q_new = pin.integrate(model, q, (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
        v_new = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        dyn.impose_arms(t + h, q_new, v_new)
        if z is None:
            return q_new, v_new
        return q_new, v_new, z + (h / 6.0) * (dz1 + 2.0 * dz2 + 2.0 * dz3 + dz4)


ENGINES = ("compiled", "python")
"""The values of ``simulate(engine=...)``."""


def make_integrator(dyn: RobotDynamics, engine: str | None = None):
    """The RK4 integrator of ``dyn`` on ``engine`` (:data:`ENGINES`; None: ``"compiled"``).

    ``"compiled"`` gives :class:`swmr.compiled.CompiledIntegrator` when it supports the
    scenario (its terrain, manoeuvre and robot), else this module's :class:`Integrator`
    with the reason in its ``describe()``; ``"python"`` always the latter.
    """
    engine = "compiled" if engine is None else engine
    if engine not in ENGINES:
        raise ParameterError("engine", engine, f"must be one of {ENGINES}")
    if engine == "python":
        return Integrator(dyn)
    from swmr.compiled import compiled_integrator

    return compiled_integrator(dyn, Integrator)


# --- output ---------------------------------------------------------------------------------------


class _Recorder:
    """Collects output samples; builds the data-contract table (vectorized) at the end, or for each
    block of :data:`SINK_BLOCK` samples handed to a sink."""

    def __init__(self, dyn: RobotDynamics, sink=None):
        self.dyn = dyn
        self.sink = sink
        self.samples: list[np.ndarray] = []
        self.streamed = 0
        self.last_t = math.nan
        self.arms = [(a.name, a.n_joints) for a in dyn.params.arms]

    def __len__(self) -> int:
        return self.streamed + len(self.samples)

    def record(self, t: float, q: np.ndarray, v: np.ndarray, ev: Evaluation) -> None:
        """Keep the sample at time ``t`` [s], state (q, v), with its evaluation ``ev``."""
        wrenches = self.dyn.arm_base_wrenches(q, v, ev.a)
        self.last_t = t
        self.samples.append(np.concatenate((
            [t], q, v, ev.a, ev.wheel_centre[:, 2], ev.ground, ev.suspension, ev.tire, ev.tau_arm,
            *(wrenches[name] for name, _ in self.arms), ev.drive, self._stability(q, v, ev),
            wheel_values(ev.wheel_centre, ev.ground, self.dyn.radius,
                         ev.tires.penetration if ev.tires is not None else None),
            *((self._tire_block(t, q, v, ev),) if ev.tires is not None else ()),
        )))
        if self.sink is not None and len(self.samples) >= SINK_BLOCK:
            self.flush()

    def _tire_block(self, t: float, q: np.ndarray, v: np.ndarray, ev: Evaluation) -> np.ndarray:
        """The tire-traction columns of the sample (:data:`TIRE_BLOCK` values, in that order)."""
        tires = ev.tires
        inputs = self.dyn.driver_inputs(t, q, v)
        lateral, heading = self.dyn.driver.path_errors(inputs.x, inputs.y, inputs.yaw)
        return np.concatenate((
            tires.spin_rate, ev.z[:4], np.arctan(ev.z[4:]), tires.long_force, tires.lat_force, tires.normal_force,
            tires.force[:, 0], tires.force[:, 1], tires.force[:, 2],
            tires.contact[:, 0], tires.contact[:, 1], tires.contact[:, 2], ev.steer, [lateral, heading],
        ))

    def _stability(self, q: np.ndarray, v: np.ndarray, ev: Evaluation) -> np.ndarray:
        """``[stab_fa, stab_mhs, stab_margin, stab_edge code, wheels_in_contact]`` of the sample.

        The support: the tire forces at the ground points below the wheel centres (where swmr applies
        them, :mod:`swmr.dynamics`); the course keeper's heading moment Nn about world z is the one
        non-support external moment on the base.
        """
        if ev.tires is not None:  # tire traction: the real contact points
            contact = ev.tires.contact
        else:
            contact = np.column_stack((ev.wheel_centre[:, :2], ev.ground))
        # a state that is not finite (the last sample of a diverging run) gives NaN measures and the count
        return stability_values(self.dyn.robot, q, v, ev.a, contact, ev.tire, float(ev.drive[2]))

    def _arrays(self):
        model = self.dyn.model
        nq, nv, n_tau = model.nq, model.nv, sum(n for _, n in self.arms)
        extra = TIRE_BLOCK if self.dyn.tire_traction else 0
        width = 1 + nq + 2 * nv + 16 + n_tau + 6 * len(self.arms) + 3 + 5 + WHEEL_BLOCK + extra
        data = np.array(self.samples).reshape(-1, width)
        cut = np.cumsum([1, nq, nv, nv, 4, 4, 4, 4, n_tau, 6 * len(self.arms), 3, 5, WHEEL_BLOCK])
        t, q, v, a, wheel_z, ground, susp, tire, tau, wrench, drive, stab, wheels, tires = np.split(data, cut, axis=1)
        df = contract_table(self.dyn.robot, t[:, 0], q, v, wheel_z, ground, susp, tire, tau, wrench, drive, stab,
                            tires=tires if extra else None, a=a, wheels=wheels,
                            base_points=self.dyn.scenario.base_points)
        return t[:, 0], q, v, a, df

    def flush(self) -> None:
        """Hand the samples kept so far to the sink."""
        if self.samples:
            self.sink.write(*self._arrays())
            self.streamed += len(self.samples)
            self.samples = []

    def result(self, scenario: Scenario, info: dict) -> Result:
        """The samples as a Result; with a sink, they went there and the Result holds none."""
        if self.sink is not None:
            self.flush()
        t, q, v, a, df = self._arrays()
        return Result(t=t, q=q, v=v, a=a, df=df, params=self.dyn.params, scenario_name=scenario.name, info=info)


class StopRequest:
    """Turns signals (default SIGINT, i.e. Ctrl-C) into a request to stop at the next step.

    A context manager: it installs its handler on entry (in the main thread only; elsewhere
    it does nothing) and puts the previous handlers back on exit. The first signal sets
    :attr:`signum`: the run stops at its next step and its samples are kept (and, by the
    CLI, saved). A second one raises ``KeyboardInterrupt`` at once: the way out of a save
    that takes too long, or of a model build or equilibrium that has not reached the loop.

    Attributes:
        signum: The first signal received, or None.
    """

    def __init__(self, signals=(signal.SIGINT,)):
        self.signals = tuple(signals)
        self.signum: int | None = None
        self._old: dict = {}

    def _handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
            return
        raise KeyboardInterrupt(f"second {signal.Signals(signum).name}: stopped at once")

    def __enter__(self) -> "StopRequest":
        if threading.current_thread() is threading.main_thread():
            for sig in self.signals:
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old = {}


class _ProgressLines:
    """One progress line on stderr every :data:`PROGRESS_SECONDS` (for a log, not a terminal)."""

    def __init__(self, name: str, n_steps: int, h: float):
        self.name, self.n, self.h = name, n_steps, h
        self.t0 = self.last = time.perf_counter()

    def update(self, k: int) -> None:
        now = time.perf_counter()
        if now - self.last >= PROGRESS_SECONDS:
            self.last = now
            print(f"{self.name}: t = {k * self.h:.6g} / {self.n * self.h:.6g} s ({100.0 * k / self.n:.1f} %), "
                  f"step {k} / {self.n}, wall {now - self.t0:.1f} s", file=sys.stderr, flush=True)


TIRE_BLOCK = 13 * 4 + 2
"""Values per sample of the tire-traction columns (:data:`swmr.result.TIRE_COLUMNS`)."""


def contract_table(robot, t, q, v, wheel_z, ground, susp, tire, tau, wrench, drive, stab, tires=None, *,
                   a, wheels, base_points=None) -> pd.DataFrame:
    """The data-contract table from per-sample arrays (one row per sample).

    Args:
        robot: The :class:`swmr.model.Robot` simulated.
        t: Times ``(n,)`` [s]; q ``(n, nq)``, v ``(n, nv)`` Pinocchio's state.
        wheel_z, ground, susp, tire: ``(n, 4)`` per wheel FR, FL, BR, BL: wheel-centre
            height [m], ground height [m], suspension force on the base [N], tire force [N].
        tau: ``(n, sum P)`` arm joint torques, arms in params order, proximal first.
        wrench: ``(n, 6 n_arms)`` per arm ``[f1 (3), n1 (3)]``, world frame, at joint 1.
        drive: ``(n, 3)`` FT, Ffric [N], Nn [N m].
        stab: ``(n, 5)`` stab_fa [rad N m], stab_mhs [rad/s^2], stab_margin [-], the code of stab_edge
            (:func:`swmr.result_writer.encode_text`), wheels_in_contact
            (:data:`swmr.result.STABILITY_COLUMNS`).
        tires: With tire traction, ``(n, TIRE_BLOCK)``: per wheel (4 each, order FR, FL, BR, BL) wheel
            speed, slip ratio, slip angle, long/lat/normal force, world Fx/Fy/Fz, contact x/y/z, steer
            angle; then the path's lateral and heading errors (:func:`swmr.result.tire_columns`).
        a: ``(n, nv)`` Pinocchio's accelerations.
        wheels: ``(n, WHEEL_BLOCK)`` per wheel the tire deflection [m], the wheel-centre x and y [m]
            (:func:`swmr.channels.wheel_values`).
        base_points: Name -> position in the base frame [m] (:attr:`swmr.maneuver.Scenario.base_points`).

    The derived channels (:func:`swmr.result.channel_columns`, :mod:`swmr.channels`) come last.
    """
    quat = q[:, 3:7]
    R = np.array([base_rotation(np.concatenate(([0, 0, 0], qq))) for qq in quat]).reshape(-1, 3, 3)
    rpy = euler_xyz(R)
    v_world = np.einsum("nij,nj->ni", R, v[:, :3])
    cols = {"t": t}
    for k, c in enumerate("xyz"):
        cols[f"base_{c}"] = q[:, k]
    for k, c in enumerate(("roll", "pitch", "yaw")):
        cols[f"base_{c}"] = rpy[:, k]
    for k, c in enumerate(("vx", "vy", "vz")):
        cols[f"base_{c}"] = v_world[:, k]
    for i, w in enumerate(WHEEL_NAMES):
        cols[f"wheel_z_{w}"] = wheel_z[:, i]
        cols[f"terrain_{w}"] = ground[:, i]
        cols[f"susp_force_{w}"] = susp[:, i]
        cols[f"tire_force_{w}"] = tire[:, i]
    k = 0
    for a_i, arm in enumerate(robot.params.arms):
        ref = robot.arms[arm.name]
        for j in range(arm.n_joints):
            cols[f"{arm.name}_q{j + 1}"] = q[:, ref.joints[j].idx_q]
            cols[f"{arm.name}_tau{j + 1}"] = tau[:, k + j]
        k += arm.n_joints
        for c_i, c in enumerate(("f1_x", "f1_y", "f1_z", "n1_x", "n1_y", "n1_z")):
            cols[f"{arm.name}_{c}"] = wrench[:, 6 * a_i + c_i]
    cols["drive_FT"], cols["drive_Ffric"], cols["drive_Nn"] = drive[:, 0], drive[:, 1], drive[:, 2]
    cols["stab_fa"], cols["stab_mhs"], cols["stab_margin"] = stab[:, 0], stab[:, 1], stab[:, 2]
    cols["wheels_in_contact"] = stab[:, 4].astype(np.int64)
    if tires is not None:
        for k, name in enumerate(tire_columns()):
            cols[name] = tires[:, k]
    cols.update(channel_values(robot, R, q, v, a, wheels, ground, tire, tires is not None, base_points or {}))
    df = pd.DataFrame(cols)
    df.insert(df.columns.get_loc("wheels_in_contact"), "stab_edge", decode_text("stab_edge", stab[:, 3]))
    return df


def _first_bad(dyn: RobotDynamics, q: np.ndarray, v: np.ndarray, z: np.ndarray | None = None) -> str | None:
    """Name of the first non-finite or runaway state entry (``z``: the slip states), or None."""
    model = dyn.model
    if z is not None and not np.all(np.isfinite(z)):
        i = int(np.flatnonzero(~np.isfinite(z))[0])
        name = ("slip_ratio_" if i < 4 else "slip_angle_") + WHEEL_NAMES[i % 4]
        return f"slip state {name} = {z[i]}"
    bad_q = np.flatnonzero(~np.isfinite(q))
    if bad_q.size:
        j = next(j for j in range(1, model.njoints) if model.idx_qs[j] + model.nqs[j] > bad_q[0])
        return f"q[{bad_q[0]}] ({model.names[j]}) = {q[bad_q[0]]}"
    bad_v = np.flatnonzero(~np.isfinite(v) | (np.abs(v) > RUNAWAY_SPEED))
    if bad_v.size:
        j = next(j for j in range(1, model.njoints) if model.idx_vs[j] + model.nvs[j] > bad_v[0])
        return f"v[{bad_v[0]}] ({model.names[j]}) = {v[bad_v[0]]}"
    return None


def _checked_state(robot: Robot, q, v) -> tuple[np.ndarray, np.ndarray]:
    """``(q, v)`` as float arrays, refused unless finite, of the model's sizes, unit quaternion."""
    model = robot.model
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    if q.shape != (model.nq,):
        raise ParameterError("initial_state.q", q.shape, f"must have shape ({model.nq},)")
    if v.shape != (model.nv,):
        raise ParameterError("initial_state.v", v.shape, f"must have shape ({model.nv},)")
    for name, x in (("q", q), ("v", v)):
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise ParameterError(f"initial_state.{name}[{bad[0]}]", x[bad[0]], "must be finite")
    norm = float(np.linalg.norm(q[3:7]))
    if abs(norm - 1.0) > 1e-9:
        raise ParameterError("initial_state.q[3:7]", norm, "(the base quaternion's norm) must be 1")
    return q, v


def simulate(
    scenario: Scenario | None = None,
    *,
    duration: float | None = None,
    dt: float | None = None,
    progress: bool | str = False,
    robot: Robot | None = None,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
    sink=None,
    stop: StopRequest | None = None,
    engine: str | None = None,
) -> Result:
    """Simulate ``scenario`` (default: the paper's) and return its :class:`Result`.

    Every recorded sample goes through the plausibility checks
    (:class:`swmr.checks.PlausibilityMonitor`); ``result.info["checks"]`` holds their
    entries, whatever the run's status.

    Args:
        scenario: What to simulate; default :meth:`Scenario.paper`.
        duration: Overrides ``scenario.duration``, [s].
        dt: Overrides ``scenario.dt``, [s].
        progress: ``True``: a progress bar (tqdm) on stderr; ``"lines"``: a line on stderr
            every :data:`PROGRESS_SECONDS` of wall time (for logs); ``False``: nothing.
        robot: A pre-built robot of ``scenario.robot`` (saves building it).
        initial_state: ``(q, v)`` to start from instead of the static equilibrium.
        sink: Receives the samples as they are computed, in blocks of :data:`SINK_BLOCK`:
            ``sink.write(t, q, v, a, df)`` (e.g. a :class:`swmr.result_writer.ResultWriter`),
            so that memory stays bounded whatever the duration. The Result returned (and the
            ``partial`` of the errors) then holds no samples, only ``info``.
        stop: A :class:`StopRequest` installed by the caller (e.g. for SIGINT and SIGTERM);
            default: one for SIGINT, installed during the run.
        engine: ``"compiled"`` (default): the numba hot path of :mod:`swmr.compiled` where it
            supports the scenario, else the Python path; ``"python"``: the readable reference
            (:mod:`swmr.dynamics`). ``result.info["engine"]`` says which ran, and why not the
            compiled one; the two agree to 1e-12 (``tests/test_compiled.py``).

    Raises:
        StepTooLarge: If ``dt`` cannot resolve the wheel mode.
        SimulationDiverged: If the state becomes non-finite or runs away; its
            ``partial`` attribute holds the result up to then.
        PhysicallyInvalid: If a hard plausibility check fails; ``partial`` holds the result
            up to and including that sample (status ``physically_invalid``).
        SimulationInterrupted: On Ctrl-C (or a signal of ``stop``): the run stops at the next
            step; ``partial`` holds the samples so far (status ``interrupted``).
    """
    scenario = scenario if scenario is not None else Scenario.paper()
    changes = {k: v for k, v in (("duration", duration), ("dt", dt)) if v is not None}
    check_step(scenario.robot, changes.get("dt", scenario.dt))
    scenario = scenario.replace(**changes) if changes else scenario  # validates dt, output_dt, duration
    robot = robot if robot is not None else build_robot(scenario.robot)
    dyn = RobotDynamics(robot, scenario)
    integ = make_integrator(dyn, engine)
    if initial_state is not None:
        q, v = _checked_state(robot, *initial_state)
    else:
        q, v = static_equilibrium(dyn, 0.0)
    q, v = np.array(q, dtype=float), np.array(v, dtype=float)
    if stop is None:
        with StopRequest() as own:
            return _run(scenario, dyn, integ, q, v, progress, sink, own)
    return _run(scenario, dyn, integ, q, v, progress, sink, stop)


def _run(scenario, dyn, integ, q, v, progress, sink, stop: StopRequest) -> Result:
    """The time loop of :func:`simulate`."""
    h = scenario.dt
    n_steps = int(round(scenario.duration / h))
    every = int(round(scenario.output_dt / h))
    rec = _Recorder(dyn, sink)
    monitor = PlausibilityMonitor(dyn)
    tires = dyn.tire_traction
    z = np.zeros(dyn.slip_state_size())  # slip states: 0, rolling without slip at the start
    estimator = error_estimator(integ, h, n_steps)  # step doubling on copies (swmr.step_size)
    bar = lines = None
    if progress == "lines":
        lines = _ProgressLines(scenario.name, n_steps, h)
    elif progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="step", desc=scenario.name, leave=False, mininterval=0.5)
    wall0 = time.perf_counter()
    start_time = utc_now()

    def info(steps, status):
        wall = time.perf_counter() - wall0
        sim = steps * h
        return {
            "status": status, "steps": steps, "dt": h, "output_dt": scenario.output_dt,
            "wall_time": wall, "real_time_factor": sim / wall if wall > 0 else math.inf,
            "us_per_step": 1e6 * wall / steps if steps else 0.0,
            "start_time": start_time, "end_time": utc_now(), "checks": monitor.entries(),
            **integ.describe(),
            **({"error_estimate": estimator.report(), "error_estimate_wall_time": estimator.wall}
               if estimator is not None else {}),
        }

    try:
        for k in range(n_steps + 1):
            t = k * h
            if stop.signum is not None and k > 0:  # the initial sample is always kept
                name = signal.Signals(stop.signum).name
                partial = rec.result(scenario, info(k, "interrupted"))
                raise SimulationInterrupted(
                    f"interrupted by {name} at t = {t:.6g} s; {len(rec)} samples kept (to t = {rec.last_t:.6g} s)",
                    time=rec.last_t, partial=partial)
            if k % PRIME_BLOCK == 0 and integ.engine == "python":  # the arm reference of the next steps, vectorized
                ks = np.arange(k, min(k + PRIME_BLOCK, n_steps) + 1) * h  # as step() computes them
                dyn.prime_arm_reference(np.concatenate((ks, ks + 0.5 * h, ks + h)))
            if tires:  # the driver, once per step, its command held over the step
                inputs = dyn.driver_inputs(t, q, v)
                dyn.apply_command(dyn.driver.command(inputs), v)
            if k % every == 0:  # a sample: everything at (t, q, v); else only the rates the step needs
                ev = integ.evaluate(t, q, v, z if tires else None)
                a1, dz1 = ev.a, (ev.tires.dz if tires else None)
                rec.record(t, q, v, ev)
                invalid = monitor.observe(t, q, v, ev)
                if invalid is not None:
                    invalid.partial = rec.result(scenario, info(k, "physically_invalid"))
                    invalid.args = (f"{invalid.args[0]}; {len(rec)} samples kept",)
                    raise invalid
            if k == n_steps:
                break
            if k % every:  # not a sample: the rates alone
                a1, dz1 = integ.rates(t, q, v, z if tires else None)
            if tires:
                q_new, v_new, z_new = integ.step(t, q, v, h, a1, z, dz1)
                dyn.driver.advance(h, inputs)
            else:
                q_new, v_new = integ.step(t, q, v, h, a1)
            # one cheap test per step (NaN fails the comparison); the names only when it fails
            ok = integ.step_ok(q_new, v_new, z_new if tires else None)
            bad = None if ok else _first_bad(dyn, q_new, v_new, z_new if tires else None)
            if bad is not None:
                partial = rec.result(scenario, info(k, "diverged"))
                raise SimulationDiverged(
                    f"simulation diverged at t = {t + h:.6g} s: {bad}; the last good state is at "
                    f"t = {t:.6g} s (base z = {q[2]:.6g} m); {len(rec)} samples kept",
                    time=t + h, channel=bad, last_good_q=q, last_good_v=v, partial=partial,
                )
            if estimator is not None and k % estimator.every == 0:
                q_new, v_new, z_new = estimator.observe(t, q, v, a1, z if tires else None, dz1, q_new, v_new,
                                                        z_new if tires else None)
            q, v = q_new, v_new
            if tires:
                z = z_new
            if bar is not None:
                bar.update(1)
            elif lines is not None and k % 256 == 0:
                lines.update(k)
    except (SwmrError, np.linalg.LinAlgError) as err:
        if isinstance(err, (SimulationDiverged, PhysicallyInvalid)):
            raise
        # e.g. the robot drove off a heightmap: stop, keep what was computed, say where
        partial = rec.result(scenario, info(k, "stopped"))
        raise SimulationDiverged(
            f"simulation stopped at t = {k * h:.6g} s: {err}; {len(rec)} samples kept",
            time=k * h, channel=type(err).__name__, last_good_q=q, last_good_v=v, partial=partial,
        ) from err
    finally:
        if bar is not None:
            bar.close()
    return rec.result(scenario, info(n_steps, "ok"))
