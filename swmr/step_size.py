"""Step selection from the dynamics: RK4's stability region on the model's stiffest modes, and
an estimate of a run's integration error by step doubling.

**The admitted step.** A linear mode ``x' = lambda x`` integrated by classical RK4 with step ``dt``
is multiplied per step by ``R(lambda dt)``, ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``. The step is
stable while ``|R| <= 1``. Along the ray of ``lambda`` the stable steps are ``0 < dt <= s* / |lambda|``
with ``s*`` the first root of ``|R(s lambda/|lambda|)| = 1`` (:func:`rk4_stability_radius`): 2 sqrt(2)
on the imaginary axis (undamped), 2.785 on the negative real axis, 2.62-2.95 in between, so a
damped mode's bound depends on its damping, and is solved, not a fixed number.

The modes (:func:`step_modes`, base held, linear laws; eigenvalues of ``m s^2 + c s + k``):

- the **wheel mode**: the unsprung mass on the suspension and tire springs and dampers;
- the **bump-stop mode**: the same on its bump stop too (only beyond the stroke);
- with tire traction, the **slip modes** of :func:`swmr.simulate.tire_modes` (damping unknown: the
  bound of the worst left-half-plane ray, 2.616, not the imaginary axis' 2.83).

The admitted step is :data:`SAFETY_FACTOR` times the smallest bound (:func:`max_stable_step`). Why
a factor, and why 0.95:

- the bound is for the base-held linear mode; the full linearised paper robot (base free, four
  wheels, arms) has no stiffer mode: its stiffest eigenvalue equals the wheel mode's to 5e-11
  (``tests/test_step_size.py``), so the factor is not for coupling;
- the tire's contact is unilateral and the stop engages beyond the stroke: the stiffness jumps
  between the modes above, so a step at the exact bound would leave a mode that was excited by
  such an event undamped numerically (``|R| = 1``). At 0.95 of the bound an undamped mode keeps
  ``|R(0.95 * 2 sqrt(2) i)|`` = 0.70 of its amplitude per step (and the paper's damped wheel mode
  at 0.95 of its own bound: 0.82), so an event's error dies out in a few steps;
- the test of the bump stops holds a stop of 1e8 N/m to be refused 2% above ``2.78 / |lambda|``
  and accepted 1% below it: its exact ray bound is ``2.93 / |lambda|``, so the factor must lie in
  [0.94, 0.967); 0.95 does (the old wheel-mode limit 2.0 was 0.72 of that mode's bound).

On the paper robot the bump-stop mode binds: 0.95 x 9.44 ms = 8.97 ms (before: 8.99 ms from the
wheel mode's 2.0). 10 ms, which the issue measured accurate (9e-8 m), is beyond the stop mode's
RK4 bound and stays refused: a wheel touching its stop there would blow up.

**The error estimate** (:class:`ErrorEstimator`): every :data:`ERROR_ESTIMATE_EVERY`-th step is
redone, from the same state, as two steps of h/2 (on copies: the run's own results are not
touched); ``16/15`` of the difference is the local error of the run's step of h (RK4: the local
error scales as h^5, so the two half steps carry 1/16 of it). The local errors, times the stride,
are summed into a global estimate (see :meth:`ErrorEstimator.report`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from swmr.errors import ParameterError, SwmrError
from swmr.params import RobotParams

SAFETY_FACTOR = 0.95
"""The admitted step as a fraction of RK4's stability bound on the stiffest mode (see the module
docstring for the reasons and the range the tests allow)."""

_RK4_COEFFS = (1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0)

_SCAN_START, _SCAN_END, _SCAN_STEP = 0.5, 4.0, 1e-3
"""Where :func:`rk4_stability_radius` looks for the boundary along a ray (in ``|z|``): RK4's region holds
the closed left half of the disc ``|z| <= 2.6`` and lies inside ``|z| < 3.1`` (checked by the tests)."""


def rk4_amplification(z):
    """RK4's amplification factor ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (complex, array or scalar)."""
    z = np.asarray(z, dtype=complex)
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def rk4_stability_radius(lam: complex) -> float:
    """The largest ``s`` [-] with ``|R(s lam/|lam|)| <= 1`` on all of ``(0, s]``: RK4's stability
    bound on ``|lambda| dt`` along the ray of ``lam`` (``Re lam <= 0``).

    A scan in steps of 1e-3 from 0.5 finds the first unstable point, bisection the boundary to
    rounding (the boundary lies beyond ``|z|`` = 2.6 for every left-half-plane ray).
    """
    lam = complex(lam)
    if not (math.isfinite(lam.real) and math.isfinite(lam.imag)) or lam == 0:
        raise ParameterError("lambda", lam, "must be finite and non-zero [rad/s]")
    if lam.real > 1e-12 * abs(lam):  # beyond rounding of a purely imaginary one
        raise ParameterError("lambda", lam, "must have a real part <= 0 (a growing mode has no stable step)")
    w = lam / abs(lam)
    s = np.arange(_SCAN_START, _SCAN_END, _SCAN_STEP)
    unstable = np.abs(rk4_amplification(s * w)) > 1.0
    if unstable[0] or not unstable.any():  # cannot happen in the left half plane (tests)
        raise AssertionError(f"RK4's stability boundary not found along the ray of {lam}")
    i = int(np.argmax(unstable))
    lo, hi = float(s[i - 1]), float(s[i])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if abs(complex(rk4_amplification(mid * w))) > 1.0:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 4e-16 * hi:
            break
    return lo


_WORST = []


def worst_ray_radius() -> float:
    """RK4's smallest stability bound on ``|lambda| dt`` over all rays of the closed left half plane
    [-]: 2.6156 (at 122.7 deg), the bound of a mode whose damping is not known. Scanned in 0.1 deg,
    then 1e-3 deg around the smallest."""
    if not _WORST:
        ray = lambda deg: rk4_stability_radius(complex(math.cos(math.radians(deg)), math.sin(math.radians(deg))))  # noqa: E731
        coarse = np.arange(90.1, 180.0, 0.1)
        best = float(coarse[int(np.argmin([ray(a) for a in coarse]))])
        _WORST.append(min(ray(a) for a in np.arange(best - 0.1, best + 0.1, 1e-3)))
    return _WORST[0]


@dataclass(frozen=True)
class StepMode:
    """One mode that bounds the step.

    Attributes:
        name: What it is, e.g. ``"wheel mode"``.
        lam: Its eigenvalue [rad/s] (complex; the one of the pair with Im >= 0).
        radius: RK4's stability bound on ``|lam| dt`` along its ray [-] (:func:`rk4_stability_radius`).
        dt_stable: RK4's stability bound on dt [s]: ``radius / |lam|``.
        dt_max: The admitted step [s]: :data:`SAFETY_FACTOR` x ``dt_stable``.
        hint: What to change to admit a larger step.
    """

    name: str
    lam: complex
    radius: float
    dt_stable: float
    dt_max: float
    hint: str = ""

    @property
    def frequency(self) -> float:
        """``|lam| / (2 pi)`` [Hz]."""
        return abs(self.lam) / (2.0 * math.pi)


def _mode(name: str, lams, hint: str, damping_known: bool = True) -> StepMode:
    """The most restrictive of the eigenvalues ``lams`` of one mode as a :class:`StepMode`; without
    ``damping_known``, its bound is the worst ray's (:func:`worst_ray_radius`)."""
    best = None
    for lam in lams:
        lam = complex(lam.real, abs(lam.imag))
        radius = rk4_stability_radius(lam) if damping_known else worst_ray_radius()
        dt = radius / abs(lam)
        if best is None or dt < best.dt_stable:
            best = StepMode(name, lam, radius, dt, SAFETY_FACTOR * dt, hint)
    return best


def spring_mode(name: str, mass: float, damping: float, stiffness: float, hint: str = "") -> StepMode:
    """The mode of ``mass`` [kg] on ``stiffness`` [N/m] and ``damping`` [N s/m]: roots of
    ``m s^2 + c s + k`` (both, when overdamped: the faster bounds the step)."""
    return _mode(name, np.roots([mass, damping, stiffness]), hint)


def step_modes(params: RobotParams) -> list[StepMode]:
    """The modes that bound the step of ``params``, each with its eigenvalue and admitted dt.

    The wheel mode (suspension + tire), the bump-stop mode (suspension + bump stop + tire) and, with
    tire traction, the slip modes of :func:`swmr.simulate.tire_modes` (their damping is not modelled
    there: taken undamped, ``lam = i |lam|``).
    """
    from swmr.simulate import TIRE_LOAD_FACTOR, TIRE_MU_BOUND, tire_modes

    m = params.wheel.mass
    c = params.suspension.damping + params.tire.damping
    k, kt = params.suspension.stiffness, params.tire.stiffness
    kb = params.suspension.bump_stop_stiffness
    modes = [
        spring_mode("wheel mode (tire + suspension on the unsprung mass)", m, c, k + kt,
                    "lower dt, or tire.stiffness / suspension.stiffness"),
        spring_mode(f"bump stops: a wheel on its stop (suspension.bump_stiffness = {kb:g} N/m)", m, c, k + kb + kt,
                    "lower dt or suspension.bump_stiffness"),
    ]
    if params.traction == "tire":
        for name, lam in tire_modes(params).items():
            modes.append(_mode(
                f"tire traction: '{name}' (at {TIRE_LOAD_FACTOR:g} x the static wheel load and mu = "
                f"{TIRE_MU_BOUND:g})", [complex(0.0, lam)], "lower dt or raise tire.relaxation_long/_lat",
                damping_known=False))
    return modes


def mode_table(params: RobotParams) -> list[dict]:
    """:func:`step_modes` as rows: name, lambda [rad/s], ``|lambda|`` [rad/s], frequency [Hz],
    radius [-], dt_stable [s], dt_max [s]."""
    return [{"name": m.name, "lambda": m.lam, "abs_lambda": abs(m.lam), "frequency_hz": m.frequency,
             "radius": m.radius, "dt_stable": m.dt_stable, "dt_max": m.dt_max} for m in step_modes(params)]


def max_stable_step(params: RobotParams) -> float:
    """The largest step [s] admitted for ``params``: the smallest ``dt_max`` of :func:`step_modes`."""
    return min(m.dt_max for m in step_modes(params))


def limiting_mode(params: RobotParams, dt: float) -> StepMode | None:
    """The binding mode (smallest ``dt_max`` of :func:`step_modes`) if ``dt`` [s] exceeds its admitted
    step, else None (also for a NaN ``dt``)."""
    modes = step_modes(params)
    low = min(m.dt_max for m in modes)
    mode = next(m for m in modes if m.dt_max <= low * (1.0 + 1e-9))  # a tie (a stop of ~0 N/m): the first
    return mode if dt > low else None


# --- the error estimate -----------------------------------------------------------------------------

ERROR_ESTIMATE_EVERY = 32
"""Stride of the step doubling [steps]: one step in this many is redone as two half steps (about
1.75 steps' work: 7 rate evaluations against 4), i.e. ~5% of a run's cost; 0 turns it off."""


class ErrorEstimator:
    """Step doubling at every :data:`ERROR_ESTIMATE_EVERY`-th step of a run, on copies.

    Uses only the integrator's generic ``step(t, q, v, h, a1, z, dz1)`` and ``rates(t, q, v, z)``, so
    it runs on any engine. The driver's command (tire traction) is the one the run holds over the
    step; the prescribed arms are imposed by ``step`` itself.

    Args:
        integ: The run's integrator.
        h: The run's step [s].
        n_steps: The run's number of steps.
        every: The stride [steps] (default :data:`ERROR_ESTIMATE_EVERY`).
    """

    def __init__(self, integ, h: float, n_steps: int, every: int | None = None):
        self.integ, self.h, self.n_steps = integ, float(h), int(n_steps)
        self.every = int(ERROR_ESTIMATE_EVERY if every is None else every)
        if self.every < 1:
            raise ParameterError("every", every, "must be >= 1 [steps]")
        self.model = integ.model
        self.samples = 0
        self.wall = 0.0  # [s] spent in observe (not in the report: a clock reading would make two
        # identical runs' summaries differ)
        self.t: list[float] = []
        self.local: list[np.ndarray] = []  # per sample: |dp| [m], |dtheta| [rad], |dv_lin| [m/s], |dv_ang| [rad/s]
        self.failed, self.failure = 0, ""  # samples whose half steps raised, and the last message

    def observe(self, t, q, v, a1, z, dz1, q_new, v_new, z_new):
        """Redo the step from ``(t, q, v, z)`` (rates ``a1``, ``dz1``) as two of h/2 and keep the
        difference to the run's ``(q_new, v_new, z_new)``. Returns copies of the latter, which the
        run must carry on with (an engine may hand out buffers that the extra steps overwrite)."""
        wall0 = time.perf_counter()
        q_new, v_new = np.array(q_new, dtype=float), np.array(v_new, dtype=float)
        z_new = None if z is None else np.array(z_new, dtype=float)
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        a1 = np.array(a1, dtype=float)
        integ, h2 = self.integ, 0.5 * self.h
        try:
            if z is None:
                qm, vm = integ.step(t, q, v, h2, a1)
                qm, vm = np.array(qm), np.array(vm)
                am, _ = integ.rates(t + h2, qm, vm, None)
                q2, v2 = integ.step(t + h2, qm, vm, h2, np.array(am))
            else:
                z, dz1 = np.array(z, dtype=float), np.array(dz1, dtype=float)
                qm, vm, zm = (np.array(x) for x in integ.step(t, q, v, h2, a1, z, dz1))
                am, dzm = integ.rates(t + h2, qm, vm, zm)
                q2, v2, _ = integ.step(t + h2, qm, vm, h2, np.array(am), zm, np.array(dzm))
        except (SwmrError, np.linalg.LinAlgError) as err:
            # a half step's state the run never visits (e.g. off a heightmap): this sample is lost,
            # not the run; the report counts it
            self.failed += 1
            self.failure = f"{type(err).__name__}: {err}"
            self.wall += time.perf_counter() - wall0
            return q_new, v_new, z_new
        dq = pin.difference(self.model, q_new, q2)  # q2 (-) q_new, tangent at q_new
        dv = np.asarray(v2) - v_new
        scale = 16.0 / 15.0  # the single step's error: y_h - y = C h^5, y_h/2,h/2 - y = C h^5 / 16
        self.t.append(float(t))
        self.local.append(scale * np.array([np.linalg.norm(dq[:3]), np.linalg.norm(dq[3:6]),
                                            np.linalg.norm(dv[:3]), np.linalg.norm(dv[3:6])]))
        self.samples += 1
        self.wall += time.perf_counter() - wall0
        return q_new, v_new, z_new

    def report(self) -> dict:
        """The estimate from the steps observed so far, for ``result.info["error_estimate"]``.

        Keys: ``position_m`` [m] / ``attitude_rad`` [rad]: a bound on the base's global error, the
        local errors of its position and attitude times the stride, summed (it holds if errors do not
        grow once made; on the damped paper run they die out in a few steps, so it is ~700x the
        actual error); ``local_position_m`` / ``local_attitude_rad``: the largest local error of one
        step, the practical estimate of a damped run's error (the paper run's is 0.7-0.9x it);
        ``method``, ``every`` (the stride), ``samples``, ``extra_rate_evaluations`` (the cost: 7 per
        sample, against 4 per step of the run).
        """
        out = {"method": f"step doubling (RK4: 16/15 of one step of h against two of h/2) every "
                         f"{self.every} steps, local errors summed", "every": self.every,
               "samples": self.samples, "extra_rate_evaluations": 7 * self.samples}
        if self.failed:
            out.update(failed_samples=self.failed, last_failure=self.failure)
        if not self.samples:
            out.update(position_m=math.nan, attitude_rad=math.nan, local_position_m=math.nan,
                       local_attitude_rad=math.nan)
            return out
        e = np.array(self.local)
        w = float(self.every)
        out["position_m"] = float(w * np.sum(e[:, 0]))
        out["attitude_rad"] = float(w * np.sum(e[:, 1]))
        out["local_position_m"] = float(e[:, 0].max())
        out["local_attitude_rad"] = float(e[:, 1].max())
        return out


def error_estimator(integ, h: float, n_steps: int) -> ErrorEstimator | None:
    """The :class:`ErrorEstimator` of a run (None if :data:`ERROR_ESTIMATE_EVERY` is 0)."""
    return ErrorEstimator(integ, h, n_steps) if ERROR_ESTIMATE_EVERY else None


# --- an error-controlled choice of the fixed step ---------------------------------------------------


def step_candidates(scenario, dt_max: float | None = None, count: int = 64) -> list[float]:
    """Steps [s] a run of ``scenario`` can take, largest first: the first ``count`` of ``output_dt / n``
    (n = 1, 2, ...) that also divide its duration, from the largest admitted one (``dt_max``, default
    :func:`max_stable_step`) on, none below :data:`swmr.limits.MIN_DT` or beyond
    :data:`swmr.limits.MAX_STEPS` (64 candidates from 5 ms reach 78 us: RK4's local error 1e-9 x)."""
    from swmr import limits

    dt_max = max_stable_step(scenario.robot) if dt_max is None else dt_max
    out, n = [], max(1, math.ceil(scenario.output_dt / dt_max - 1e-9))
    while True:
        dt = scenario.output_dt / n
        if dt < limits.MIN_DT or scenario.duration / dt > limits.MAX_STEPS or len(out) >= count:
            return out
        steps = scenario.duration / dt
        if dt <= dt_max * (1.0 + 1e-12) and abs(steps - round(steps)) <= 1e-9 * max(steps, 1.0):
            out.append(dt)
        n += 1


def length_scale(params: RobotParams) -> float:
    """The robot's size [m] that ``rtol`` is relative to for positions: the base's longest side."""
    return float(max(params.base.size))


def choose_step(scenario, rtol: float, *, robot=None, engine: str | None = None, max_runs: int = 5) -> dict:
    """The largest fixed step whose run meets ``rtol``, by pilot runs with the error estimate.

    The tolerance: the largest local error of a step (``local_position_m`` / ``local_attitude_rad``
    of :meth:`ErrorEstimator.report`, the practical estimate of a damped run's error) at most
    ``rtol`` x :func:`length_scale` [m] for the base position and ``rtol`` [rad] for its attitude.
    Each pilot is the whole scenario at a candidate step (:func:`step_candidates`), with two output
    samples only; the first takes the largest admitted step, the next the candidate predicted by
    RK4's local error ~ dt^5 (with a 0.95 margin), until one meets the tolerance.

    The estimate sees RK4's truncation error. (An error of ~3e-9 m that hardly shrank below 5 ms,
    which the sampled steps did not see, came from Pinocchio's ``Jlog6`` at small angles; RK4's
    tangent map now comes from :func:`swmr.lie.tangent_map`, and the order is 4 again:
    ``tests/test_lie.py``.)

    Args:
        scenario: The :class:`swmr.maneuver.Scenario` (its ``dt`` is ignored).
        rtol: The relative tolerance [-], > 0.
        robot: A pre-built robot of ``scenario.robot``.
        engine: As for :func:`swmr.simulate.simulate`.
        max_runs: Pilot runs at most.

    Returns:
        A dict,
        ``{"dt": [s], "rtol", "tolerance_m", "tolerance_rad", "met": bool, "pilots": [{"dt",
        "local_position_m", "local_attitude_rad", "wall_time"}, ...]}``; ``met`` False if no pilot
        within ``max_runs`` (or the smallest candidate) met it: ``dt`` is then the last tried.
    """
    from swmr.simulate import simulate

    rtol = float(rtol)
    if not (math.isfinite(rtol) and rtol > 0.0):
        raise ParameterError("rtol", rtol, "must be finite and > 0 [-]")
    cands = step_candidates(scenario)
    if not cands:
        raise ParameterError("output_dt", scenario.output_dt, "admits no step (see swmr.step_size.step_candidates)")
    tol_m, tol_rad = rtol * length_scale(scenario.robot), rtol
    pilots, i = [], 0
    while True:
        dt = cands[i]
        res = simulate(scenario.replace(dt=dt, output_dt=scenario.duration), robot=robot, engine=engine)
        est = res.info["error_estimate"]
        ratio = max(est["local_position_m"] / tol_m, est["local_attitude_rad"] / tol_rad)
        pilots.append({"dt": dt, "local_position_m": est["local_position_m"],
                       "local_attitude_rad": est["local_attitude_rad"], "wall_time": res.info["wall_time"]})
        if ratio <= 1.0 or i == len(cands) - 1 or len(pilots) >= max_runs:
            return {"dt": dt, "rtol": rtol, "tolerance_m": tol_m, "tolerance_rad": tol_rad, "met": ratio <= 1.0,
                    "pilots": pilots}
        target = 0.95 * dt * ratio ** (-0.2)
        i = next((j for j in range(i + 1, len(cands)) if cands[j] <= target), len(cands) - 1)
