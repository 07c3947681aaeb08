"""Step selection from the dynamics (swmr.step_size): RK4's stability bound along each mode's ray,
the admitted step, and the step-doubling error estimate, against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import swmr
import swmr.simulate as simulate_module
from swmr import step_size
from swmr.dynamics import RobotDynamics
from swmr.equilibrium import static_equilibrium
from swmr.errors import ParameterError, StepTooLarge
from swmr.maneuver import Scenario
from swmr.simulate import Integrator, check_step, simulate
from swmr.step_size import (
    SAFETY_FACTOR,
    ErrorEstimator,
    max_stable_step,
    mode_table,
    rk4_amplification,
    rk4_stability_radius,
    step_modes,
)

PAPER = Scenario.paper().robot
EVERY = step_size.ERROR_ESTIMATE_EVERY


def _scan_radius(w: complex, ds: float = 2e-6) -> float:
    """Brute force: the first s on a grid of ``ds`` where |R(s w)| exceeds 1 (beyond rounding: near
    s = 0 on the imaginary axis |R| = 1 - s^6/72 rounds to 1 + ulp, hence the 1e-12)."""
    s = np.arange(ds, 4.0, ds)
    z = s * w
    r = np.abs(1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0)  # R written out again, not the module's
    bad = np.flatnonzero(r > 1.0 + 1e-12)
    return float(s[bad[0]])


@pytest.mark.parametrize("degrees", [90.0, 95.0, 100.0, 109.7, 120.0, 135.0, 150.0, 165.0, 180.0])
def test_stability_radius_against_a_brute_force_scan(degrees):
    """The solved bound is the first crossing of |R| = 1 on the ray, to the scan's grid (2e-6)."""
    w = complex(math.cos(math.radians(degrees)), math.sin(math.radians(degrees)))
    if degrees == 90.0:
        w = 1j  # exactly on the axis (cos(pi/2) rounds to 6e-17)
    got = rk4_stability_radius(w)
    scanned = _scan_radius(w)
    assert scanned - 2e-6 <= got <= scanned  # the scan's first unstable point is within one grid step above
    assert abs(complex(rk4_amplification(got * w))) <= 1.0 + 1e-12


def test_stability_radius_on_the_axes():
    """Known bounds: 2 sqrt(2) on the imaginary axis (|R(iy)|^2 = 1 - y^6/72 + y^8/576), and on the
    negative real axis the real root of x^3 - 4x^2 + 12x - 24 (R(-x) = 1 with x != 0), 2.7853."""
    assert rk4_stability_radius(1j) == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-14)
    assert rk4_stability_radius(-5.0j) == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-14)  # only the ray counts
    roots = np.roots([1.0, -4.0, 12.0, -24.0])
    x = float(roots[np.abs(roots.imag) < 1e-12].real[0])
    assert x == pytest.approx(2.785293563405282, rel=1e-12)
    assert rk4_stability_radius(-1.0) == pytest.approx(x, rel=1e-14)  # bisection to rounding
    # the whole closed left half plane: the bound lies in [2.6, 3.0] (the scan's start 0.5 is safe)
    radii = [rk4_stability_radius(np.exp(1j * a)) for a in np.radians(np.linspace(90.0, 180.0, 181))[1:]]
    assert 2.6 < min(radii) and max(radii) < 3.0


def test_a_growing_mode_is_refused():
    with pytest.raises(ParameterError, match="real part"):
        rk4_stability_radius(1.0 + 1.0j)
    with pytest.raises(ParameterError, match="non-zero"):
        rk4_stability_radius(0.0)


def test_the_paper_modes_by_hand():
    """Wheel mode: roots of 100 s^2 + 15e3 s + 4.95e6 = -75 +/- 209.46i; its ray's bound 2.784
    (12.51 ms, the issue's 12.5 ms); the bump stop (k + 10 k + kt) binds: 0.95 x 9.44 ms."""
    rows = {r["name"].split(" ")[0]: r for r in mode_table(PAPER)}
    wheel, bump = rows["wheel"], rows["bump"]
    np.testing.assert_allclose(wheel["lambda"], complex(-75.0, math.sqrt(4.95e6 / 100.0 - 75.0**2)), rtol=1e-14)
    np.testing.assert_allclose(bump["lambda"], complex(-75.0, math.sqrt(9.45e6 / 100.0 - 75.0**2)), rtol=1e-14)
    assert wheel["dt_stable"] == pytest.approx(0.012512, abs=1e-6)
    assert max_stable_step(PAPER) == pytest.approx(SAFETY_FACTOR * bump["dt_stable"], rel=1e-15)
    assert 5e-3 < max_stable_step(PAPER) < 9e-3  # the paper's step is admitted; 9 ms (the old 2.0 / |lambda|) not


def test_check_step_admits_the_bound_and_refuses_above_it_naming_the_mode():
    dt = max_stable_step(PAPER)
    check_step(PAPER, dt)
    with pytest.raises(StepTooLarge, match=r"bump stops.*48\.9 Hz.*dt <= 0\.00897"):
        check_step(PAPER, 1.001 * dt)
    # the bump-stop mode is stiffer than the wheel mode whatever its stiffness: it binds; its
    # message says so even when the wheel mode is exceeded too
    with pytest.raises(StepTooLarge, match=r"bump stops.*stable on its ray up to \|lambda\| dt = 2\.903"):
        check_step(PAPER, 0.02)


def test_tire_traction_adds_its_slip_modes():
    tire = swmr.with_value(PAPER, "traction", "tire")
    names = [m.name for m in step_modes(tire)]
    assert any("longitudinal slip" in n for n in names) and any("lateral slip" in n for n in names)
    lam = {n: lam for n, lam in simulate_module.tire_modes(tire).items()}
    worst = step_size.worst_ray_radius()
    for m in step_modes(tire)[2:]:  # damping unknown: the worst ray's bound
        key = next(k for k in lam if k in m.name)
        assert m.dt_stable == pytest.approx(worst / lam[key], rel=1e-14)
    # the worst ray: below the bound of every ray of a 0.05 deg scan, and above their minimum by < 1e-6
    radii = [rk4_stability_radius(np.exp(1j * a)) for a in np.radians(np.arange(90.05, 180.0, 0.05))]
    assert min(radii) - 1e-6 < worst <= min(radii)
    assert worst == pytest.approx(2.6156, abs=1e-4)


def _jacobian_eigenvalues(scenario):
    """Eigenvalues [rad/s] of the full robot linearised at its static equilibrium (central
    differences of the integrator's rates, 1e-7 in q and v; the prescribed arm rows left out)."""
    robot = swmr.build_robot(scenario.robot)
    dyn = RobotDynamics(robot, scenario)
    integ = Integrator(dyn)
    q0, v0 = (np.array(x, dtype=float) for x in static_equilibrium(dyn, 0.0))
    nv, eps = dyn.model.nv, 1e-7
    jac = np.zeros((2 * nv, 2 * nv))
    jac[:nv, nv:] = np.eye(nv)  # d(dq)/dt = Jlog(dq) v = v to first order at dq = 0
    for i in range(nv):
        e = np.zeros(nv)
        e[i] = eps
        jac[nv:, i] = (integ.rates(0.0, pin.integrate(dyn.model, q0, e), v0)[0]
                       - integ.rates(0.0, pin.integrate(dyn.model, q0, -e), v0)[0]) / (2 * eps)
        jac[nv:, nv + i] = (integ.rates(0.0, q0, v0 + e)[0] - integ.rates(0.0, q0, v0 - e)[0]) / (2 * eps)
    free = np.asarray(dyn.iv_free)
    keep = np.concatenate((free, nv + free))
    return np.linalg.eigvals(jac[np.ix_(keep, keep)])


def test_the_full_robot_has_no_mode_stiffer_than_the_wheel_mode():
    """The base-held wheel mode is the stiffest of the whole linearised robot (base free, four
    wheels, arms): the safety factor need not cover a coupled mode. Measured: the largest |lambda|
    equals it to 5e-11; 1e-6 is the finite differences' error (eps^2 times third derivatives)."""
    lam = _jacobian_eigenvalues(Scenario.paper())
    wheel = step_modes(PAPER)[0].lam
    assert np.abs(lam).max() == pytest.approx(abs(wheel), rel=1e-6)
    stiffest = lam[np.argmax(np.abs(lam))]
    assert rk4_stability_radius(complex(stiffest.real, abs(stiffest.imag))) / abs(stiffest) == pytest.approx(
        step_modes(PAPER)[0].dt_stable, rel=1e-5)


@pytest.mark.parametrize("fraction, decays", [(0.99, True), (1.01, False)])
def test_an_undamped_wheel_mode_decays_below_the_bound_and_grows_above(monkeypatch, fraction, decays):
    """Damping off, the wheel mode is on the imaginary axis (bound 2 sqrt(2) / |lambda| = 12.71 ms).
    A 1 cm/s kick to one wheel, 80 steps on the paper's flat start: the step-to-step motion of the
    wheel shrinks just below the bound and grows just above it, by RK4's |R|^60 within a factor 1.5
    (measured 1.10 and 0.84: the coupled wheel modes of the four corners sit 0.3-0.7% lower).
    The check refuses both steps (the bump-stop mode binds), so it is bypassed: the stop is not reached."""
    monkeypatch.setattr(simulate_module, "check_step", lambda *args, **kwargs: None)
    params = swmr.with_value(PAPER, "suspension.damping", 0.0)
    wheel = step_modes(params)[0]
    assert wheel.lam.real == 0.0
    dt = fraction * wheel.dt_stable
    sc = Scenario.paper().replace(robot=params, dt=dt, output_dt=dt, duration=80 * dt)
    robot = swmr.build_robot(params)
    q, v = static_equilibrium(RobotDynamics(robot, sc), 0.0)
    v = np.array(v, dtype=float)
    v[robot.suspension_idx_v[0]] += 0.01
    res = simulate(sc, robot=robot, initial_state=(q, v), engine="python")
    motion = np.abs(np.diff(res.q[:, robot.suspension_idx_q[0]]))
    growth = motion[-20:].max() / motion[:20].max()
    expected = abs(complex(rk4_amplification(wheel.lam * dt))) ** 60
    assert (growth < 0.1) if decays else (growth > 10.0)
    assert expected / 1.5 < growth < 1.5 * expected


def _one_step_against_substeps(integ, t, q, v, h, n=64):
    """The actual local error of one RK4 step: against ``n`` substeps (error n^4 smaller)."""
    a1, _ = integ.rates(t, q, v, None)
    q1, v1 = integ.step(t, q, v, h, a1)
    qr, vr = q.copy(), v.copy()
    for j in range(n):
        tj = t + j * h / n
        qr, vr = integ.step(tj, qr, vr, h / n, integ.rates(tj, qr, vr, None)[0])
    return a1, q1, v1, pin.difference(integ.model, q1, qr)


@pytest.mark.parametrize("h", [5e-3, 1e-2])
def test_the_local_error_estimate_against_the_actual_local_error(paper_robot, h):
    """16/15 of (one step of h - two of h/2) is the step's local error to O(h) relative: within 5%
    (measured 1.2% at 5 ms and 2.6% at 10 ms, doubling with h as the next term predicts), at states
    on the paper's waves (t = 2.5 and 3.5 s)."""
    sc = Scenario.paper()
    res = simulate(sc.replace(duration=3.5), robot=paper_robot, engine="python")
    for t0 in (2.5, 3.5):
        i = int(np.argmin(np.abs(res.t - t0)))
        t, q, v = float(res.t[i]), res.q[i].copy(), res.v[i].copy()
        integ = Integrator(RobotDynamics(paper_robot, sc))
        a1, q1, v1, actual = _one_step_against_substeps(integ, t, q, v, h)
        est = ErrorEstimator(integ, h, 1, every=1)
        q_back, v_back, _ = est.observe(t, q, v, a1, None, None, q1, v1, None)
        assert np.array_equal(q_back, q1) and np.array_equal(v_back, v1)
        local = est.report()
        assert np.linalg.norm(actual[:3]) > 1e-10  # well above the substeps' rounding (4e-14 m)
        assert local["local_position_m"] == pytest.approx(np.linalg.norm(actual[:3]), rel=0.05)
        assert local["local_attitude_rad"] == pytest.approx(np.linalg.norm(actual[3:6]), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_the_run_reports_its_error_unchanged_results_and_a_bound_that_holds(paper_robot, monkeypatch, engine):
    """The paper run (4 s, 5 ms) reports ``info["error_estimate"]``; its results are bit-identical
    with the estimate off; against a converged reference (dt / 8: RK4's error 4096x smaller) the
    actual error of the base stays below the estimate's bound, and within a factor 4 of the largest
    local error (the damped wheel mode forgets a step's error in ~3 steps, |R| = 0.69 per step, so
    the global error is a few local errors; measured 0.9x on 8 s)."""
    sc = Scenario.paper().replace(duration=4.0, output_dt=0.02)
    on = simulate(sc, robot=paper_robot, engine=engine)
    monkeypatch.setattr(step_size, "ERROR_ESTIMATE_EVERY", 0)
    off = simulate(sc, robot=paper_robot, engine=engine)
    ref = simulate(sc.replace(dt=sc.dt / 8), robot=paper_robot, engine=engine)
    assert "error_estimate" not in off.info
    assert np.array_equal(on.q, off.q) and np.array_equal(on.v, off.v) and on.df.equals(off.df)
    est = on.info["error_estimate"]
    assert est["samples"] == math.ceil(800 / EVERY) and "step doubling" in est["method"]
    dp = np.linalg.norm(on.q[:, :3] - ref.q[:, :3], axis=1).max()
    dtheta = max(np.linalg.norm(pin.log3(pin.Quaternion(a[6], *a[3:6]).toRotationMatrix().T
                                         @ pin.Quaternion(b[6], *b[3:6]).toRotationMatrix()))
                 for a, b in zip(on.q, ref.q))
    assert 1e-10 < dp <= est["position_m"] and 1e-10 < dtheta <= est["attitude_rad"]
    assert est["local_position_m"] / 4 < dp < 4 * est["local_position_m"]
    assert est["local_attitude_rad"] / 4 < dtheta < 4 * est["local_attitude_rad"]


def test_step_candidates_divide_the_output_step_and_are_admitted():
    sc = Scenario.paper()
    cands = step_size.step_candidates(sc)
    np.testing.assert_allclose(cands[:4], [5e-3, 1e-2 / 3, 2.5e-3, 2e-3], rtol=1e-15)  # 10 ms: above 8.97 ms
    bound = max_stable_step(PAPER)
    assert len(cands) == 64 and all(c <= bound for c in cands) and cands == sorted(cands, reverse=True)
    assert all(abs(sc.output_dt / c - round(sc.output_dt / c)) < 1e-9 for c in cands)


@pytest.mark.slow
def test_choose_step_takes_the_largest_candidate_that_meets_rtol(paper_robot):
    """rtol 1e-10 on the paper's first 4 s: 5 ms misses (3.2e-9 m > 6e-10 m: 1e-10 x the base's 6 m),
    the dt^5 prediction jumps to 2.5 ms, which meets it; 3.33 ms, the candidate between, does not
    (so 2.5 ms is the largest that meets the estimate). Not checked: the chosen run's actual error,
    which below 5 ms is dominated by an error the estimate does not see (see choose_step)."""
    sc = Scenario.paper().replace(duration=4.0)
    choice = step_size.choose_step(sc, 1e-10, robot=paper_robot, engine="python")
    assert choice["met"] and choice["dt"] == pytest.approx(2.5e-3, rel=1e-15)
    assert [p["dt"] for p in choice["pilots"]] == pytest.approx([5e-3, 2.5e-3], rel=1e-15)
    assert choice["tolerance_m"] == pytest.approx(6e-10, rel=1e-15)
    between = simulate(sc, dt=1e-2 / 3, robot=paper_robot, engine="python").info["error_estimate"]
    assert max(between["local_position_m"] / choice["tolerance_m"], between["local_attitude_rad"] / 1e-10) > 1.0


def test_choose_step_refuses_a_bad_rtol():
    for bad in (0.0, -1e-6, math.nan, math.inf):
        with pytest.raises(ParameterError, match="rtol"):
            step_size.choose_step(Scenario.paper(), bad)


def test_the_cli_chooses_the_step_for_rtol(tmp_path):
    """``swmr simulate --rtol``: one pilot meets a loose 1e-3 at the largest admitted step (5 ms, as
    10 ms output samples allow); the choice goes to summary.json; --dt with --rtol is refused."""
    import json

    from click.testing import CliRunner

    from swmr.cli import main

    out = tmp_path / "r"
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.5", "--rtol", "1e-3", "--no-plot", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dt"] == summary["step_choice"]["dt"] == 5e-3 and summary["step_choice"]["met"]
    assert "estimated error" in res.output
    res = CliRunner().invoke(main, ["simulate", "--dt", "1e-3", "--rtol", "1e-3", "--out", str(tmp_path / "x")])
    assert res.exit_code != 0 and "not both" in res.output
