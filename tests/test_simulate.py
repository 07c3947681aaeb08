"""The simulation: equilibrium, energy, frequency, convergence, the paper manoeuvre."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER, WHEEL_NAMES
from swmr.dynamics import RobotDynamics
from swmr.errors import SimulationDiverged, StepTooLarge
from swmr.maneuver import Scenario
from swmr.simulate import simulate, static_equilibrium
from swmr.terrain import Bump, Flat
from tests.helpers import at_rest_scenario, energy, heave_mode, linearize, undamped

G = PAPER.gravity


def _hand_corner_loads(params):
    """Static loads of the sprung mass on the four wheels, by hand.

    Sprung CM from the link geometry at home (PUMA arms, link 1 vertical, links 2, 3
    along x at zero, the CM of each link at its middle); loads from moment balance about
    the axles, shared equally left/right when the CM is on the x axis (as here).
    """
    m_base = params.base.mass
    moment_x, mass = 0.0, m_base
    for arm in params.arms:
        (m1, m2, m3), (_, l2, l3) = arm.link_masses, arm.link_lengths
        _, q2, q3 = arm.home
        x0 = arm.mount[0]
        moment_x += m1 * x0 + m2 * (x0 + 0.5 * l2 * math.cos(q2))
        moment_x += m3 * (x0 + l2 * math.cos(q2) + 0.5 * l3 * math.cos(q2 + q3))
        mass += m1 + m2 + m3
    x_cm = moment_x / mass
    x_front, x_back = params.wheel.positions[0][0], params.wheel.positions[2][0]
    weight = mass * params.gravity
    front = weight * (x_cm - x_back) / (x_front - x_back)
    return np.array([front / 2, front / 2, (weight - front) / 2, (weight - front) / 2])


@pytest.mark.parametrize("preload", [None, 0.0])
def test_static_equilibrium_matches_hand_calculation(preload):
    """Tires carry the total weight; each suspension deflects by its corner load over k."""
    params = dataclasses.replace(PAPER, suspension=dataclasses.replace(PAPER.suspension, preload=preload))
    robot = swmr.build_robot(params)
    dyn = RobotDynamics(robot, at_rest_scenario(params))
    q, v = static_equilibrium(dyn)
    ev = dyn.evaluate(0.0, q, v)
    # the Newton solve drives accelerations to 1e-11 m/s^2: forces to ~1e-7 N of ~7e4 N
    np.testing.assert_allclose(ev.tire.sum(), 27_436 * G, rtol=1e-9)
    corner = _hand_corner_loads(params)
    deflection = (dyn.preload + params.suspension.stiffness * q[robot.suspension_idx_q]) / params.suspension.stiffness
    np.testing.assert_allclose(deflection, corner / params.suspension.stiffness, rtol=1e-6)
    np.testing.assert_allclose(ev.tire, corner + params.wheel.mass * G, rtol=1e-6)
    if preload is None:  # design height: zero travel
        np.testing.assert_allclose(q[robot.suspension_idx_q], 0.0, atol=1e-9)


def test_rest_state_stays_put():
    """Released at equilibrium on flat ground, the robot does not move over 2 s."""
    res = simulate(at_rest_scenario(PAPER, duration=2.0))
    drift = np.abs(res.q[:, :3] - res.q[0, :3]).max()
    assert drift < 1e-6  # the bound; measured ~1e-12 m
    assert np.abs(res.q[:, 7:] - res.q[0, 7:]).max() < 1e-6


@pytest.fixture(scope="module")
def heave_release():
    """Undamped, keeper off, flat ground: the base released 1 cm below equilibrium
    along the linearized heave mode (so the 35 Hz wheel mode is not excited)."""
    params = undamped(PAPER)
    robot = swmr.build_robot(params)
    scenario = at_rest_scenario(params, duration=5.0)
    dyn = RobotDynamics(robot, scenario)
    q_eq, v_eq = static_equilibrium(dyn)
    omega, shape = heave_mode(linearize(dyn, q_eq, v_eq))
    dq = np.zeros(robot.model.nv)
    dq[dyn.iv_free] = -0.01 * shape  # base 1 cm down, wheels as the mode says
    q0 = pin.integrate(robot.model, q_eq, dq)
    return robot, dyn, scenario, q_eq, v_eq, q0, omega


def _energies(robot, dyn, res):
    return np.array([energy(robot, dyn, q, v) for q, v in zip(res.q, res.v)])


def test_energy_is_conserved_without_damping(heave_release):
    """With damping and the keeper off, total energy drifts < 1e-5 of the initial
    energy above equilibrium over 5 s at the default step, and never grows."""
    robot, dyn, scenario, q_eq, v_eq, q0, _ = heave_release
    res = simulate(scenario, robot=robot, initial_state=(q0, v_eq))
    assert res.df[[f"tire_force_{w}" for w in WHEEL_NAMES]].min().min() > 0  # tires stay in contact
    E = _energies(robot, dyn, res)
    scale = E[0] - energy(robot, dyn, q_eq, v_eq)
    drift = (E - E[0]) / scale
    assert np.abs(drift).max() < 1e-5
    assert drift.max() < 1e-9  # RK4 dissipates; a wrong force law would create energy


def test_energy_loss_shrinks_at_rk4_order(heave_release):
    """Halving the step shrinks the energy lost by about 2^5 (RK4's amplitude error)."""
    robot, dyn, scenario, q_eq, v_eq, q0, _ = heave_release
    losses = []
    for dt in (0.02 / 3, 0.01 / 3):  # large steps, so the loss stands above round-off
        res = simulate(scenario.replace(dt=dt, output_dt=dt * 30), robot=robot, initial_state=(q0, v_eq))
        E = _energies(robot, dyn, res)
        losses.append(E[0] - E[-1])
    assert losses[1] > 0
    assert 16 < losses[0] / losses[1] < 64  # 2^5 = 32 for a fifth-order global amplitude error


def test_heave_frequency_matches_linearized_model(heave_release):
    """Free-vibration heave frequency = linearized eigenvalue (1%) = quarter-car formula."""
    robot, dyn, scenario, q_eq, v_eq, q0, omega = heave_release
    res = simulate(scenario, robot=robot, initial_state=(q0, v_eq))
    z = res.df["base_z"].to_numpy() - q_eq[2]
    t = res.t
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    measured = 2 * math.pi / np.diff(crossings).mean()
    assert measured == pytest.approx(omega, rel=0.01)
    # hand calculation: a quarter car (sprung M/4 on k, wheel m on kt); exact for a centred CM
    p = robot.params
    M, m, k, kt = p.sprung_mass / 4, p.wheel.mass, p.suspension.stiffness, p.tire.stiffness
    roots = np.roots([M * m, -(M * (k + kt) + m * k), k * kt])
    assert omega == pytest.approx(math.sqrt(roots.min()), rel=1e-6)  # FD linearization, ~1e-8


@pytest.fixture(scope="module")
def paper_run():
    return simulate(Scenario.paper())


@pytest.mark.slow
def test_step_convergence(paper_run):
    """Default step vs step/8 on the paper manoeuvre: < 1e-4 m and < 1e-5 rad."""
    sc = Scenario.paper()
    fine = simulate(sc.replace(dt=sc.dt / 8))
    a, b = paper_run.df, fine.df
    np.testing.assert_allclose(a["t"], b["t"], atol=1e-12)
    assert np.abs(a["base_z"] - b["base_z"]).max() < 1e-4  # the bounds
    for col in ("base_roll", "base_pitch"):
        assert np.abs(a[col] - b[col]).max() < 1e-5
    # measured 3e-9 m and 1.2e-9 rad; the second-order scheme that adds stage velocities
    # without Jlog6 gives 3.8e-6 m and 9e-8 rad, which these bounds catch
    assert np.abs(a["base_z"] - b["base_z"]).max() < 1e-7
    for col in ("base_roll", "base_pitch"):
        assert np.abs(a[col] - b[col]).max() < 1e-8


def test_paper_manoeuvre(paper_run):
    """Speed, course, arm tracking and small angles on the paper manoeuvre."""
    df = paper_run.df
    late = df[df["t"] >= 1.0]
    assert late["base_vx"].mean() == pytest.approx(8.0, rel=5e-3)
    assert df["base_y"].abs().max() < 0.01
    assert df["base_yaw"].abs().max() < 1e-3
    sc = Scenario.paper()
    robot = swmr.build_robot(PAPER)
    for arm in PAPER.arms:
        traj = sc.arm_trajectory(arm.name)
        ref = [np.array([traj(t)[k] for t in df["t"]]) for k in range(3)]
        got = df[[f"{arm.name}_q{j}" for j in (1, 2, 3)]].to_numpy()
        assert np.abs(got - ref[0]).max() < 1e-9
        # and the dynamics ran with the reference rates and accelerations (exact copies)
        iv = robot.arms[arm.name].idx_v
        assert np.abs(paper_run.v[:, iv] - ref[1]).max() < 1e-12
        assert np.abs(paper_run.a[:, iv] - ref[2]).max() < 1e-12
    for col in ("base_roll", "base_pitch"):
        peak = df[col].abs().max()
        assert math.radians(0.1) < peak < math.radians(6.0)  # 3-D motion, small angles
    # every number finite (the four wheels stay on the ground: the stability measures are defined too)
    assert np.isfinite(df.drop(columns="stab_edge").to_numpy(dtype=float)).all()
    assert (df["wheels_in_contact"] == 4).all() and (df["stab_edge"] != "").all()


def test_interaction_force_at_rest_is_arm_weight(paper_run):
    """Before the terrain and the arms move, each arm's f1 is its weight, upward."""
    row = paper_run.df.iloc[0]
    for arm in PAPER.arms:
        np.testing.assert_allclose(
            [row[f"{arm.name}_f1_{c}"] for c in "xyz"], [0.0, 0.0, arm.total_mass * G], atol=1e-6
        )


def test_hybrid_torques_reproduce_accelerations_through_aba(paper_robot):
    """Arm torques from the hybrid solve, fed to ABA with the same external forces,
    give back the prescribed arm and the computed free accelerations."""
    sc = Scenario.paper()
    dyn = RobotDynamics(paper_robot, sc)
    q, v = static_equilibrium(dyn)
    rng = np.random.default_rng(3)
    v = v + 0.3 * rng.normal(size=v.size)
    q = pin.integrate(paper_robot.model, q, 0.05 * rng.normal(size=v.size))
    t = 4.0  # arms moving
    ev = dyn.evaluate(t, q, v)
    tau = np.zeros(paper_robot.model.nv)
    tau[dyn.iv_s] = -ev.suspension
    tau[dyn.iv_arm] = ev.tau_arm
    a = pin.aba(paper_robot.model, paper_robot.model.createData(), q, v, tau, dyn.fext)
    # two exact algorithms on a mass matrix of condition ~1e6: agreement to ~1e-9
    np.testing.assert_allclose(a, ev.a, atol=1e-8)
    np.testing.assert_allclose(ev.a[dyn.iv_arm], dyn.arm_reference(t)[2], atol=1e-12)


def test_external_forces_enter_at_contact_points(paper_robot):
    """The generalized force of fext equals J^T F with Pinocchio's Jacobian of each
    contact point (world frame) -- fext is in the right local frames."""
    sc = Scenario.paper()
    dyn = RobotDynamics(paper_robot, sc)
    model = paper_robot.model
    q, v = static_equilibrium(dyn, 0.0)
    q[0] = 19.0  # on the quintic rise: the ground slopes
    rng = np.random.default_rng(5)
    q = pin.integrate(model, q, 0.05 * rng.normal(size=model.nv))  # tilted base, travels
    v = v + 0.2 * rng.normal(size=model.nv)
    ev = dyn.evaluate(2.5, q, v)
    data = model.createData()
    zero = np.zeros(model.nv)
    with_f = pin.rnea(model, data, q, zero, zero, dyn.fext)
    without = pin.rnea(model, data, q, zero, zero)
    generalized = without - with_f  # rnea subtracts J^T fext
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    expected = np.zeros(model.nv)
    ft, ffric, nn = ev.drive
    yaw = swmr.frames.euler_xyz(swmr.frames.base_rotation(q))[2]
    contact = ev.tire > 0
    for i, w in enumerate(WHEEL_NAMES):
        F = np.array([0.0, 0.0, ev.tire[i]])
        if contact[i]:
            F[:2] += np.array([ft * math.cos(yaw) - ffric * math.sin(yaw), ft * math.sin(yaw) + ffric * math.cos(yaw)]) / contact.sum()
        point = ev.wheel_centre[i].copy()
        point[2] = ev.ground[i]
        jid = paper_robot.wheels[w].joint.joint_id
        J = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        lever = point - data.oMi[jid].translation
        J_point = J[:3] - pin.skew(lever) @ J[3:]
        expected += J_point.T @ F
    J_base = pin.getJointJacobian(model, data, 1, pin.LOCAL_WORLD_ALIGNED)
    expected += J_base[3:].T @ np.array([0.0, 0.0, nn])
    np.testing.assert_allclose(generalized, expected, rtol=1e-10, atol=1e-6)


def test_lift_off_over_a_bump():
    """A bump under the right track throws the front-right wheel: its tire force is
    exactly 0 while airborne, never negative, and the run stays finite."""
    bump = Bump(start=8.0, length=0.8, bump_height=0.3, y_max=0.0)
    sc = Scenario.paper().replace(terrain=bump, duration=2.0, maneuver=dataclasses.replace(Scenario.paper().maneuver, arms={}))
    res = simulate(sc, dt=0.001)
    df = res.df
    _assert_finite_but_undefined_measures(df)
    airborne = df["wheel_z_FR"] - PAPER.wheel.radius > df["terrain_FR"]
    assert airborne.sum() >= 3  # it did fly, for several samples
    assert (df.loc[airborne, "tire_force_FR"] == 0.0).all()
    for w in WHEEL_NAMES:
        assert (df[f"tire_force_{w}"] >= 0.0).all()


def _assert_finite_but_undefined_measures(df):
    """Every number of the table is finite, but the stability measures, which are NaN exactly where
    fewer than three wheels touch the ground (and then stab_edge is "")."""
    undefined = (df["wheels_in_contact"] < 3).to_numpy()
    measures = ["stab_fa", "stab_mhs", "stab_margin"]
    assert np.isfinite(df.drop(columns=["stab_edge", *measures]).to_numpy(dtype=float)).all()
    values = df[measures].to_numpy()
    assert np.isnan(values[undefined]).all() and np.isfinite(values[~undefined]).all()
    assert ((df["stab_edge"] == "").to_numpy() == undefined).all()


class _PoisonedGround(Flat):
    """Flat ground that answers NaN beyond x = 4 m (a broken terrain model)."""

    def height_and_slope(self, x, y):
        h, hx, hy = super().height_and_slope(x, y)
        return np.where(np.asarray(x) > 4.0, np.nan, h), hx, hy


def test_divergence_names_time_channel_and_keeps_samples():
    sc = Scenario.paper().replace(terrain=_PoisonedGround(), duration=1.0)
    with pytest.raises(SimulationDiverged) as info:
        simulate(sc)
    err = info.value
    assert 0.0 < err.time < 1.0
    assert "diverged at t =" in str(err) and err.channel
    assert np.isfinite(err.last_good_q).all()
    assert len(err.partial) > 0
    _assert_finite_but_undefined_measures(err.partial.df)
    assert err.partial.t[-1] <= err.time


def test_non_finite_start_is_refused():
    """A terrain that is NaN under the wheels at t = 0 stops before integrating."""
    sc = Scenario.paper().replace(terrain=_PoisonedGround(), duration=1.0)
    sc = sc.replace(maneuver=dataclasses.replace(sc.maneuver, speed=swmr.maneuver.SpeedProfile.constant(8.0, start_x=5.0)))
    with pytest.raises(SimulationDiverged, match="initial state"):
        simulate(sc)


def test_step_too_large_is_refused():
    with pytest.raises(StepTooLarge, match=r"Hz.*dt <= "):
        simulate(Scenario.paper(), dt=0.02, duration=0.1)


def test_torque_driven_arms_track(paper_robot):
    """Torque-driven arms (computed torque through ABA) follow the trajectories."""
    sc = Scenario.paper().replace(prescribed_arms=False, duration=8.0)
    res = simulate(sc, robot=paper_robot)
    traj = sc.arm_trajectory("armR")
    expected = np.array([traj(t)[0] for t in res.t])
    got = res.df[["armR_q1", "armR_q2", "armR_q3"]].to_numpy()
    assert np.abs(got - expected).max() < 1e-4  # the bound
    assert np.abs(got - expected).max() < 1e-7  # measured 7e-10 rad with the 20 rad/s loop


def test_tire_law_in_the_simulation_is_forces_tire_force():
    """The simulation's (inlined) tire force equals swmr.forces.tire_force, with tire damping
    on, from the penetration and its rate computed independently with Pinocchio."""
    from swmr.forces import tire_force

    params = swmr.with_value(PAPER, "tire.damping", 2e3)
    robot = swmr.build_robot(params)
    sc = Scenario.paper().replace(robot=params)
    dyn = RobotDynamics(robot, sc)
    model, data = robot.model, robot.model.createData()
    q, v = static_equilibrium(dyn)
    rng = np.random.default_rng(11)
    for x in (5.0, 16.0, 27.0):  # flat, quintic, waves
        q1 = pin.integrate(model, q, 0.02 * rng.normal(size=model.nv))
        q1[0] = x
        v1 = v + 0.2 * rng.normal(size=model.nv)
        ev = dyn.evaluate(3.0, q1, v1)
        pin.forwardKinematics(model, data, q1, v1)
        pin.updateFramePlacements(model, data)
        pen, rate = [], []
        for w in WHEEL_NAMES:
            fid = robot.wheels[w].frame_id
            c = data.oMf[fid].translation
            vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            h, hx, hy = sc.terrain.height_and_slope(np.array([c[0]]), np.array([c[1]]))
            pen.append(h[0] + params.wheel.radius - c[2])
            rate.append(hx[0] * vel[0] + hy[0] * vel[1] - vel[2])
        # two evaluations of one formula from independently computed kinematics: rounding only
        np.testing.assert_allclose(ev.tire, tire_force(params, np.array(pen), np.array(rate)), rtol=1e-10, atol=1e-6)


def test_bad_initial_state_is_refused():
    sc = at_rest_scenario(PAPER, duration=0.1)
    robot = swmr.build_robot(PAPER)
    q = robot.home_configuration()
    v = np.zeros(robot.model.nv)
    bad_q = q.copy()
    bad_q[3:7] = 0.0
    with pytest.raises(ValueError, match=r"initial_state.q\[3:7\] = 0.0 .*norm.* must be 1"):
        simulate(sc, robot=robot, initial_state=(bad_q, v))
    with pytest.raises(ValueError, match=r"initial_state.v = \(3,\) must have shape \(16,\)"):
        simulate(sc, robot=robot, initial_state=(q, np.zeros(3)))
    nan_v = v.copy()
    nan_v[4] = np.nan
    with pytest.raises(ValueError, match=r"initial_state.v\[4\] = nan must be finite"):
        simulate(sc, robot=robot, initial_state=(q, nan_v))


def test_duration_and_output_must_fit_the_step():
    with pytest.raises(ValueError, match="output_dt = 0.01 must be a multiple of dt = 0.003"):
        simulate(Scenario.paper(), dt=0.003, duration=0.3)
    with pytest.raises(ValueError, match="duration = 0.2001 must be a multiple of dt"):
        simulate(Scenario.paper(), duration=0.2001)


def test_driving_off_a_heightmap_stops_with_the_samples_so_far():
    """Leaving a heightmap's extent stops the run with the reason; the samples are kept."""
    from swmr.terrain import Heightmap

    ground = Heightmap([-10.0, 6.0], [-5.0, 5.0], np.zeros((2, 2)))
    sc = Scenario.paper().replace(terrain=ground, duration=1.0)
    with pytest.raises(SimulationDiverged, match=r"stopped at t = .*outside the heightmap extent") as info:
        simulate(sc)
    err = info.value
    assert err.channel == "TerrainOutOfBounds"
    # the front wheels (x = CM + 2.16 m at 8 m/s) leave x = 6 m near t = 0.48 s
    assert 0.4 < err.time < 0.5 and len(err.partial) == int(err.time / 0.01) + 1


def test_no_static_equilibrium_is_an_error():
    """Arms already accelerating at t = 0 leave no state at rest: a clear error, no guess."""
    from swmr.errors import EquilibriumNotFound
    from swmr.maneuver import QuinticTrajectory

    sc = Scenario.paper()
    lift = QuinticTrajectory((-0.5, 1.5), ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))  # mid-motion at t = 0
    sc = sc.replace(maneuver=dataclasses.replace(sc.maneuver, arms={"armR": lift}))
    with pytest.raises(EquilibriumNotFound, match="did not converge: residual") as info:
        static_equilibrium(RobotDynamics(swmr.build_robot(PAPER), sc))
    assert info.value.residual > 1e-3


def test_equilibrium_on_raised_ground():
    """The equilibrium is found on any ground level (the solver starts from the ground)."""
    dyn = RobotDynamics(swmr.build_robot(PAPER), at_rest_scenario(PAPER, terrain=Flat(-50.0)))
    q, v = static_equilibrium(dyn)
    flat = RobotDynamics(swmr.build_robot(PAPER), at_rest_scenario(PAPER))
    q0, _ = static_equilibrium(flat)
    assert q[2] - q0[2] == pytest.approx(-50.0, abs=1e-9)
