"""The compiled hot path (swmr.compiled) equals the pure-Python reference (swmr.dynamics +
swmr.simulate.Integrator): the same state derivative at the same state, the same runs.

Tolerances. At one state the two differ only by the order of floating-point operations (the
ground forces as J^T f instead of Pinocchio's fext, RNEA's prescribed part added from M, a
hand-written Cholesky instead of LAPACK's): 1e-12 of each quantity's scale. Over a run those
rounding differences (1e-16 relative) pass through the stiff wheel modes, so a run's state is held
to 1e-12 of its scale and its accelerations to 1e-12 of the wheel's acceleration scale (its static
load over its mass: a position rounding of the wheel becomes an acceleration through k_t / m_w).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER
from swmr.compiled.integrator import CompiledIntegrator, unsupported
from swmr.dynamics import RobotDynamics
from swmr.equilibrium import static_equilibrium
from swmr.errors import SimulationDiverged, SwmrError
from swmr.forces import CourseKeeperParams
from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
from swmr.model import build_robot
from swmr.scenario_file import load_scenario
from swmr.simulate import Integrator, simulate
from swmr.terrain import Bump, Flat, Heightmap, PaperTerrain

from tests.robots import prismatic_arm_params, three_arms_params

ROOT = Path(__file__).resolve().parents[1]


def _heightmap(rng) -> Heightmap:
    """A rough grid (level where the robot starts, x < 4 m) with a friction grid (mu 0.3 to 1.0)."""
    x, y = np.linspace(-5.0, 80.0, 171), np.linspace(-4.0, 4.0, 17)
    z = 0.05 * rng.standard_normal((x.size, y.size)) * (x[:, None] > 4.0)
    return Heightmap(x, y, z, mu=rng.uniform(0.3, 1.0, z.shape))


def _terrains():
    rng = np.random.default_rng(7)
    return {
        "paper": PaperTerrain(),
        "flat": Flat(level=0.2, mu=0.5),
        "bump": Bump(start=3.0, length=1.5, bump_height=0.25, y_min=0.0),
        "heightmap": _heightmap(rng),
    }


def _robots():
    return {"paper": PAPER, "prismatic": prismatic_arm_params(), "three_arms": three_arms_params()}


def _scenario(params, terrain, **changes) -> Scenario:
    sc = Scenario.paper().replace(robot=params, terrain=terrain, maneuver=_maneuver(params))
    return sc.replace(**changes) if changes else sc


def _maneuver(params) -> Maneuver:
    """Arms moving between 0.2 s and 1.2 s (quintics through three waypoints), a speed profile
    that accelerates and brakes, and the course keeper on."""
    arms = {}
    for a in params.arms:
        home = np.array(a.home)
        arms[a.name] = QuinticTrajectory(times=(0.2, 0.7, 1.2), positions=(tuple(home), tuple(home + 0.3), tuple(home - 0.2)))
    return Maneuver(arms=arms, speed=SpeedProfile(times=(0.0, 0.5, 1.0), speeds=(2.0, 6.0, 3.0), start_x=1.0))


def _random_state(dyn, q0, rng):
    q = q0.copy()
    q[0] += rng.uniform(0.0, 40.0)
    q[1] += rng.uniform(-0.5, 0.5)
    q[2] += rng.uniform(-0.05, 0.05)
    q[3:7] = pin.Quaternion(pin.exp3(0.1 * rng.standard_normal(3))).coeffs()
    q[dyn.iq_s] += rng.uniform(-0.05, 0.05, 4)
    q[dyn.iq_arm] += rng.uniform(-0.3, 0.3, len(dyn.iq_arm))
    v = rng.standard_normal(dyn.model.nv)
    v[0] += 5.0
    return q, v


def _close(name, got, want, rel):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = max(float(np.max(np.abs(want), initial=0.0)), 1.0)
    err = float(np.max(np.abs(got - want), initial=0.0))
    assert err <= rel * scale, f"{name}: |compiled - python| = {err:.3g}, scale {scale:.3g}"


@pytest.mark.parametrize("terrain", list(_terrains()), ids=str)
@pytest.mark.parametrize("robot", list(_robots()), ids=str)
@pytest.mark.parametrize("prescribed", [True, False], ids=["prescribed", "torque_driven"])
def test_one_state_gives_the_python_paths_forces_accelerations_and_torques(robot, terrain, prescribed, rng):
    sc = _scenario(_robots()[robot], _terrains()[terrain], prescribed_arms=prescribed)
    dyn = RobotDynamics(build_robot(sc.robot), sc)
    assert unsupported(dyn) is None
    reference, compiled = Integrator(dyn), CompiledIntegrator(dyn)
    q0, _ = static_equilibrium(RobotDynamics(dyn.robot, sc.replace(terrain=Flat())), 0.0)
    for _ in range(12):
        q, v = _random_state(dyn, q0, rng)
        if terrain == "heightmap":
            q[0] = rng.uniform(0.0, 70.0)
        t = rng.uniform(0.0, 1.5)
        want, got = reference.evaluate(t, q, v), compiled.evaluate(t, q, v)
        for field in ("a", "tau_arm", "wheel_centre", "ground", "suspension", "tire", "drive"):
            # one state: only the order of operations differs, 1e-12 of the scale
            _close(field, getattr(got, field), getattr(want, field), 1e-12)
        np.testing.assert_array_equal(compiled.rates(t, q, v)[0], got.a)  # the step's rates are the sample's


def _run(sc, **kwargs):
    """The Result of a run, or the partial one of a run that ended in a swmr error."""
    try:
        return simulate(sc, **kwargs)
    except SwmrError as err:
        return err.partial


def _compare_runs(sc, *, duration, **kwargs):
    want = _run(sc, duration=duration, engine="python", **kwargs)
    got = _run(sc, duration=duration, engine="compiled", **kwargs)
    assert want.info["engine"] == "python" and got.info["engine"] == "compiled"
    assert got.info["status"] == want.info["status"] and len(got.t) == len(want.t)
    np.testing.assert_array_equal(got.t, want.t)
    p = sc.robot
    wheel_accel = p.total_mass * p.gravity / 4.0 / p.wheel.mass  # [m/s^2], see the module docstring
    _close("q", got.q, want.q, 1e-12)
    _close("v", got.v, want.v, 1e-12)
    assert np.max(np.abs(got.a - want.a)) <= 1e-12 * wheel_accel
    for name in want.df.columns:
        if want.df[name].dtype.kind == "f":
            a, b = got.df[name].to_numpy(), want.df[name].to_numpy()
            np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)  # NaN where undefined, both
            scale = p.total_mass * p.gravity if name.startswith(("susp", "tire", "drive", "arm")) else 1.0
            # forces against the weight; stab_fa [rad N m] and stab_mhs against their own scale
            scale = max(scale, float(np.nanmax(np.abs(b), initial=0.0)))
            assert np.nanmax(np.abs(a - b), initial=0.0) <= 1e-11 * scale, name
        elif name == "stab_edge":
            # where two edges tie (the robot is symmetric fore-aft: FR-FL and BL-BR have the same
            # force angle), rounding picks one; the margin is then the same (checked above)
            differ = got.df[name] != want.df[name]
            assert set(got.df[name][differ]) | set(want.df[name][differ]) <= {"FR-FL", "BL-BR"}
        else:
            assert got.df[name].equals(want.df[name]), name
    return want, got


@pytest.mark.parametrize("terrain", list(_terrains()), ids=str)
def test_a_run_on_every_terrain_equals_the_python_run(terrain):
    _compare_runs(_scenario(PAPER, _terrains()[terrain]), duration=1.5)


@pytest.mark.parametrize("robot", ["prismatic", "three_arms"], ids=str)
@pytest.mark.parametrize("prescribed", [True, False], ids=["prescribed", "torque_driven"])
def test_a_run_of_every_robot_equals_the_python_run(robot, prescribed):
    sc = _scenario(_robots()[robot], PaperTerrain(), prescribed_arms=prescribed)
    _compare_runs(sc, duration=1.5)


@pytest.mark.slow
def test_the_paper_manoeuvre_equals_the_python_run():
    _compare_runs(Scenario.paper(), duration=8.0)


@pytest.mark.parametrize("name", ["tipover.toml", "ur5_panda.toml", "tiago.toml"])
def test_the_scenario_files_equal_the_python_run(name):
    """The tip-over (wheels leave the ground, the run ends physically invalid), URDF arms on the
    paper base, and a whole robot from its URDF (TIAGo: base, arm and torso from the file)."""
    sc = load_scenario(ROOT / "scenarios" / name)
    want, got = _compare_runs(sc, duration=7.0 if name == "tipover.toml" else 1.0)
    if name == "tipover.toml":  # to the last sample on three wheels (6.62 s) and beyond, two wheels
        assert (want.df["wheels_in_contact"] == 2).any()


def test_keeper_off_and_no_arms_equal_the_python_run():
    params = dataclasses.replace(PAPER, arms=())
    sc = Scenario.paper().replace(robot=params, maneuver=Maneuver(keeper=CourseKeeperParams(enabled=False)))
    _compare_runs(sc, duration=1.0)


def test_driving_off_a_heightmap_stops_both_engines_at_the_same_sample():
    x, y = np.linspace(-2.0, 12.0, 29), np.linspace(-3.0, 3.0, 7)
    sc = Scenario.paper().replace(terrain=Heightmap(x, y, np.zeros((x.size, y.size))), duration=3.0)
    errors = {}
    for engine in ("python", "compiled"):
        with pytest.raises(SimulationDiverged) as info:
            simulate(sc, engine=engine)
        errors[engine] = info.value
    assert errors["compiled"].channel == errors["python"].channel == "TerrainOutOfBounds"
    assert str(errors["compiled"]) == str(errors["python"])
    np.testing.assert_array_equal(errors["compiled"].partial.t, errors["python"].partial.t)


class _Sine:
    """A terrain of the user's own (the Terrain protocol), unknown to the compiled path."""

    mu = 0.8

    def __init__(self, amplitude=0.02):
        self.amplitude = amplitude  # [m]

    def height(self, x, y):
        return self.amplitude * np.sin(np.asarray(x))

    def gradient(self, x, y):
        x = np.asarray(x, dtype=float)
        return self.amplitude * np.cos(x), np.zeros_like(x)

    def normal(self, x, y):
        hx, hy = self.gradient(x, y)
        n = np.stack([-hx, -hy, np.ones_like(hx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def height_and_slope(self, x, y):
        x = np.asarray(x, dtype=float)
        return self.amplitude * np.sin(x), self.amplitude * np.cos(x), np.zeros_like(x)

    def friction(self, x, y):
        return np.full(np.shape(x), self.mu)


def test_what_the_compiled_path_cannot_run_runs_on_python_and_says_why():
    res = simulate(Scenario.paper().replace(terrain=_Sine()), duration=0.2)
    assert res.info["engine"] == "python" and "_Sine" in res.info["engine_note"]
    tire = swmr.with_value(PAPER, "traction", "tire")
    res = simulate(Scenario.paper().replace(robot=tire, terrain=_Sine(0.0)), duration=0.05, dt=0.0025)
    assert res.info["engine"] == "python" and "_Sine" in res.info["engine_note"]


def test_the_default_engine_is_compiled_and_reports_its_first_use(monkeypatch):
    from swmr.compiled import warm

    monkeypatch.setattr(warm, "_warmed", set())  # as in a new process: the first run pays
    first = simulate(Scenario.paper(), duration=0.1)
    again = simulate(Scenario.paper(), duration=0.1)
    assert first.info["engine"] == again.info["engine"] == "compiled"
    assert first.info["compile_seconds"] > 0.0 and again.info["compile_seconds"] == 0.0


@pytest.mark.parametrize("traction", ["paper", "tire"])
def test_the_first_run_of_a_process_may_start_off_the_home_position(monkeypatch, traction):
    """The kernels warm up on a level copy of the scenario, not on its terrain: a heightmap that
    does not hold the home position (x = 0) runs from a state given on it, on both engines."""
    from swmr.compiled import warm

    x, y = np.linspace(20.0, 60.0, 81), np.linspace(-4.0, 4.0, 17)
    params = swmr.with_value(PAPER, "traction", traction)
    sc = Scenario.paper().replace(robot=params, terrain=Heightmap(x, y, np.zeros((x.size, y.size))),
                                  maneuver=Maneuver(speed=SpeedProfile.constant(0.0, start_x=30.0)))
    dyn = RobotDynamics(build_robot(params), sc.replace(terrain=Flat()))
    q, v = static_equilibrium(dyn, 0.0)
    q[0] = 30.0
    runs = {}
    for engine in ("compiled", "python"):
        monkeypatch.setattr(warm, "_warmed", set())
        runs[engine] = simulate(sc, duration=0.1, dt=0.0025, engine=engine, initial_state=(q, v))
    assert runs["compiled"].info["engine"] == "compiled" and runs["compiled"].info["compile_seconds"] > 0.0
    _close("q", runs["compiled"].q, runs["python"].q, 1e-12)


def test_a_runaway_state_diverges_at_the_same_step_with_the_same_message():
    """The compiled step's own divergence test (its increment finite, velocities below
    swmr.simulate.RUNAWAY_SPEED) stops the run where the Python path's stops, naming the same entry."""
    sc = Scenario.paper().replace(terrain=Flat())
    dyn = RobotDynamics(build_robot(sc.robot), sc)
    q, v = static_equilibrium(dyn, 0.0)
    v = v.copy()
    v[dyn.iv_s[0]] = 5e3  # a suspension far past the runaway speed: the first step ends beyond it
    errors = {}
    for engine in ("python", "compiled"):
        with pytest.raises(SimulationDiverged) as info:
            simulate(sc, duration=0.5, engine=engine, initial_state=(q, v))
        errors[engine] = info.value
    got, want = errors["compiled"], errors["python"]
    assert got.time == want.time and got.channel.split(" = ")[0] == want.channel.split(" = ")[0]  # same step, entry
    assert float(got.channel.split(" = ")[1]) == pytest.approx(float(want.channel.split(" = ")[1]), rel=1e-12)
