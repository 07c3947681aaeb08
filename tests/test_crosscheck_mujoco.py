"""Model C (MuJoCo) against model A (Pinocchio): same robot, same force laws, another engine."""

from __future__ import annotations

import dataclasses
import sys
from operator import attrgetter

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER, WHEEL_NAMES
from swmr.crosscheck.mujoco import (
    MujocoNotInstalled,
    MujocoRobot,
    _Callbacks,
    _mjcf_string,
    mjcf_string,
    simulate_mujoco,
)
from swmr.driver import DriveCommand, DriverParams
from swmr.dynamics import RobotDynamics
from swmr.errors import SimulationDiverged, SwmrError
from swmr.maneuver import Scenario
from swmr.simulate import simulate, static_equilibrium
from swmr.standard_maneuvers import double_lane_change
from swmr.terrain import Flat
from swmr.tire import locked_wheel_ratio
from swmr.verify.compare import check_tolerances, compare_results, shortened_paper_scenario

import mujoco  # noqa: E402  (the [test] extra installs it: these tests are never skipped)

PAPER_NQ = 17  # base 7, four suspensions, two 3-joint arms


@pytest.fixture(scope="module")
def scenario():
    return shortened_paper_scenario(3.0)


@pytest.fixture(scope="module")
def runs(scenario):
    """A and C on the shortened paper manoeuvre (terrain from 1.2 s, arm lift 0.5-2.5 s)."""
    a = simulate(scenario)
    c = simulate_mujoco(scenario)
    return a, c, compare_results({"A": a, "C": c})


def _random_state(robot, rng):
    q = pin.randomConfiguration(robot.model, -np.ones(robot.model.nq), np.ones(robot.model.nq))
    v = rng.normal(size=robot.model.nv)
    return q, v


def test_mjcf_is_generated_from_params():
    """The MJCF carries the params' masses: a changed link mass shows up in MuJoCo's model."""
    heavier = swmr.with_value(PAPER, "arms[1].link_masses[2]", 700.0)
    m0 = mujoco.MjModel.from_xml_string(mjcf_string(PAPER))
    m1 = mujoco.MjModel.from_xml_string(mjcf_string(heavier))
    assert np.isclose(m0.body_mass.sum(), 27_436.0)
    assert np.isclose(m1.body_mass.sum() - m0.body_mass.sum(), 12.0)
    assert m0.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_kinetic_energy_matches_pinocchio(paper_robot, rng):
    """Same inertias and kinematics: 1/2 v^T M v agrees at random states (rotated base, bent arms),
    which also checks the free-joint mapping (world linear velocity, wxyz quaternion)."""
    mjr = MujocoRobot(shortened_paper_scenario(1.0))
    m, d = mjr.model, mjr.data
    pdata = paper_robot.model.createData()
    M = np.zeros((m.nv, m.nv))
    for _ in range(5):
        q, v = _random_state(paper_robot, rng)
        d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(paper_robot, q, v)
        mujoco.mj_forward(m, d)
        if hasattr(d, "qM"):
            mujoco.mj_fullM(m, M, d.qM)
        else:
            mujoco.mj_fullM(m, d, M)
        ke_mj = 0.5 * d.qvel @ M @ d.qvel
        ke_pin = pin.computeKineticEnergy(paper_robot.model, pdata, q, v)
        np.testing.assert_allclose(ke_mj, ke_pin, rtol=1e-10)
        # and the round trip of the state mapping
        q2, v2, _ = mjr.pinocchio_from_qpos_qvel(paper_robot, d.qpos, d.qvel, np.zeros(m.nv))
        np.testing.assert_allclose(q2[:3], q[:3], atol=1e-12)
        np.testing.assert_allclose(v2, v, atol=1e-12)


@pytest.mark.parametrize("steering", ["ackermann", "skid"])
def test_tire_traction_mjcf_and_state_mapping_match_pinocchio(steering, rng):
    """With tire traction each MuJoCo wheel body carries steer (steered wheels), slide and spin
    joints; at random states (steer and spin angles, rotated base, bent arms) the mapped state puts
    every wheel at Pinocchio's centre and orientation, gives the same kinetic energy, and maps back
    (spin (cos, sin) <-> hinge angle). The 8 slip states are MuJoCo activations."""
    params = dataclasses.replace(PAPER, traction="tire", steering=steering)
    robot = swmr.build_robot(params)
    mjr = MujocoRobot(shortened_paper_scenario(1.0).replace(robot=params))
    m, d = mjr.model, mjr.data
    assert m.na == 8 and m.nv == robot.model.nv and np.isclose(m.body_mass.sum(), robot.total_mass)
    n_steer = 2 if steering == "ackermann" else 0
    assert m.njnt == 1 + 4 * 2 + n_steer + 6  # root, slide + spin per wheel, steer, arm joints
    pdata = robot.model.createData()
    M = np.zeros((m.nv, m.nv))
    for _ in range(5):
        q, v = _random_state(robot, rng)
        d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(robot, q, v)
        mujoco.mj_forward(m, d)
        pin.framesForwardKinematics(robot.model, pdata, q)
        for i, w in enumerate(WHEEL_NAMES):
            placement = pdata.oMf[robot.wheels[w].frame_id]
            # same kinematics, only round-off of a few rotations: 1e-12
            np.testing.assert_allclose(d.xpos[mjr.wheel_body[i]], placement.translation, atol=1e-12)
            np.testing.assert_allclose(d.xmat[mjr.wheel_body[i]].reshape(3, 3), placement.rotation, atol=1e-12)
        if hasattr(d, "qM"):
            mujoco.mj_fullM(m, M, d.qM)
        else:
            mujoco.mj_fullM(m, d, M)
        ke_pin = pin.computeKineticEnergy(robot.model, pdata, q, v)
        # two mass-matrix computations of a 27 t robot: relative round-off ~1e-15
        np.testing.assert_allclose(0.5 * d.qvel @ M @ d.qvel, ke_pin, rtol=1e-12)
        q2, v2, _ = mjr.pinocchio_from_qpos_qvel(robot, d.qpos, d.qvel, np.zeros(m.nv))
        np.testing.assert_allclose(q2, q, atol=1e-12)  # the spin (cos, sin) back from the angle
        np.testing.assert_allclose(v2, v, atol=1e-12)


def test_model_a_equilibrium_is_at_rest_in_mujoco(paper_robot):
    """A's static equilibrium, mapped to MuJoCo, has zero free accelerations there: force points,
    signs and preloads agree (a force applied at the wheel centre instead of the contact point,
    or about the wrong axis, would pitch the base)."""
    sc = shortened_paper_scenario(1.0)
    q, v = static_equilibrium(RobotDynamics(paper_robot, sc), 0.0)
    mjr = MujocoRobot(sc)
    m, d = mjr.model, mjr.data
    d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(paper_robot, q, v)
    saved = (mujoco.get_mjcb_passive(), mujoco.get_mjcb_control())
    mujoco.set_mjcb_passive(mjr.passive)
    mujoco.set_mjcb_control(mjr.control)
    try:
        mujoco.mj_forward(m, d)
    finally:
        mujoco.set_mjcb_passive(saved[0])
        mujoco.set_mjcb_control(saved[1])
    # A's Newton solve leaves 1e-11 m/s^2; MuJoCo's own arithmetic adds round-off of ~1e-9
    assert np.max(np.abs(d.qacc[mjr.free])) < 1e-8
    np.testing.assert_allclose(mjr.last["tire"].sum(), 27_436 * PAPER.gravity, rtol=1e-9)


@pytest.mark.slow
def test_a_and_c_agree_on_the_shortened_paper_manoeuvre(runs):
    """nRMS(A - C) < 1% on base z, roll, pitch and the suspension forces, < 2% on the wrenches.

    Measured: ~5e-8 on the base motion, ~1e-5 on suspension forces and wrenches; the bound is
    the issue's, the figures are far inside it."""
    a, c, table = runs
    passed, bad = check_tolerances(table, model="C")
    assert passed, bad.to_string()
    gated = table[table["tolerance"].notna()]
    assert set(gated["channel"]) >= {"base_z", "base_roll", "base_pitch"} | {f"susp_force_{w}" for w in WHEEL_NAMES}
    assert gated["channel"].str.contains("_f1_|_n1_").sum() == 12
    # much tighter than the gate: same model, same force laws -> only integrator differences
    assert table.set_index("channel").loc["base_z", "max_abs_diff"] < 1e-6  # [m]
    assert table[table["group"] == "suspension forces"]["nrms_diff"].max() < 1e-4


@pytest.mark.slow
def test_c_has_every_contract_column_and_its_derived_channels_are_as_close_to_a(runs):
    """C fills the data contract but the stability columns, the derived channels (swmr.channels of C's own q, v, a and wheel
    columns) included, and those follow A as closely as the state they come from: the same force laws
    in a second engine differ by its integrator only (base z agrees to < 1e-6 m, above)."""
    from swmr.result import CONTRACT_COLUMNS, STABILITY_COLUMNS, channel_columns

    a, c, _ = runs
    # every column but the tip-over ones (swmr.stability), which model C does not compute
    assert set(CONTRACT_COLUMNS) - set(STABILITY_COLUMNS) <= set(c.df.columns)
    for col in channel_columns(PAPER.arm_names, "paper"):
        diff = np.max(np.abs(c.df[col].to_numpy() - a.df[col].to_numpy()))
        scale = max(np.max(np.abs(a.df[col].to_numpy())), 1.0)  # a flag, metres or m/s^2, rad
        # 1e-4 of scale: measured worst 4.2e-5 (susp_rate_W), 2.9e-5 (base_az); the travels, tip
        # poses and contact points agree far closer (the integrators' difference in the state)
        assert diff < 1e-4 * scale, (col, diff)


@pytest.mark.slow
def test_arm_tracking_error_is_below_1e_4_rad(runs):
    """C's computed torque follows the prescribed arm motion to < 1e-4 rad."""
    a, c, _ = runs
    assert c.info["max_tracking_error"] < 1e-4
    for arm in PAPER.arm_names:
        for j in (1, 2, 3):
            col = f"{arm}_q{j}"
            assert np.max(np.abs(c.df[col] - a.df[col])) < 1e-4
    assert np.ptp(a.df["armR_q2"]) > 0.5  # the arms did move


@pytest.mark.slow
def test_remaining_difference_is_the_time_step():
    """The A-C difference shrinks at RK4's order when dt halves (it is integration error of two
    different fourth-order schemes on SE(3), not a modelling difference).

    Measured max |A - C| of base z: 2.4e-9, 1.6e-10, 1.0e-11 m at 5, 2.5, 1.25 ms; of the
    suspension force BR 0.094, 0.017, 0.0014 N. From 5 ms the wheel mode (|lambda| dt = 1.1)
    is not yet in RK4's asymptotic range (ratio 5.5); from 2.5 ms on the ratio is 12-17."""
    diffs = []
    for dt in (2.5e-3, 1.25e-3):
        sc = shortened_paper_scenario(2.0, lift=(0.3, 1.8), dt=dt).replace(output_dt=1e-2)
        t = compare_results({"A": simulate(sc), "C": simulate_mujoco(sc)}).set_index("channel")
        channels = ["base_z", "base_pitch", "tire_force_FR", "susp_force_BR", "armR_f1_z", "armR_n1_y"]
        diffs.append(t.loc[channels, "max_abs_diff"].to_numpy())
    ratio = diffs[0] / diffs[1]
    assert np.all(ratio > 10.0), ratio  # 16 for a 4th-order error; a modelling error would give ~1


@pytest.mark.slow
@pytest.mark.parametrize(
    "field, factor",
    [("base.mass", 1.01), ("suspension.stiffness", 1.03), ("suspension.damping", 1.05)],
    ids=["base_mass_1pct", "stiffness_3pct", "damping_5pct"],
)
def test_a_perturbed_parameter_in_c_is_caught(scenario, runs, field, factor):
    """A 1% heavier base, a 3% stiffer suspension or a 5% higher damping in C only (same initial
    state) fails the A-C comparison (docs/verification.md). Measured worst suspension-force nRMS:
    4.1%, 3.9% and 1.4% against the 1% gate (damping is the closest call)."""
    a, _, _ = runs
    perturbed = scenario.replace(robot=swmr.with_value(PAPER, field, factor * attrgetter(field)(PAPER)))
    c = simulate_mujoco(perturbed, initial_state=(a.q[0], a.v[0]))
    passed, bad = check_tolerances(compare_results({"A": a, "C": c}), model="C")
    assert not passed
    assert bad["channel"].str.startswith("susp_force_").any()


def test_missing_mujoco_gives_a_clear_error(monkeypatch):
    """Without the [mujoco] extra, model C says what to install."""
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(MujocoNotInstalled, match=r"pip install 'swmr\[mujoco\]'"):
        simulate_mujoco(shortened_paper_scenario(0.1))
    with pytest.raises(ImportError):
        simulate_mujoco(shortened_paper_scenario(0.1))


def test_divergence_raises_simulation_diverged_with_the_partial_result(monkeypatch, tmp_path):
    """Past RK4's limit (50 ms against the 35 Hz wheel mode; the step check switched off) C blows
    up; it says when and in which joint, with the last good state and the samples so far, as A does.
    MuJoCo's auto-reset is off, so the blow-up is not hidden by a silent restart at qpos0."""
    import swmr.simulate

    monkeypatch.setattr(swmr.simulate, "check_step", lambda *args, **kwargs: None)
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working directory
    sc = Scenario.paper().replace(terrain=Flat(), duration=20.0, dt=0.05, output_dt=0.1)
    with pytest.raises(SimulationDiverged, match=r"MuJoCo simulation diverged at t = [0-9.]+ s: q(pos|vel)\[\d+\] \(\w+\)") as info:
        simulate_mujoco(sc)
    err = info.value
    assert isinstance(err, SwmrError) and isinstance(err, RuntimeError)
    assert 0.0 < err.time < 20.0
    assert err.last_good_q.shape == (PAPER_NQ,) and np.all(np.isfinite(err.last_good_q))
    assert np.all(np.isfinite(err.last_good_v))
    partial = err.partial
    assert partial.info["status"] == "diverged" and 1 <= len(partial) and partial.t[-1] < err.time
    assert list(partial.df["t"]) == list(partial.t)


# --- tire traction ------------------------------------------------------------------------------


def _tire_scenario(duration: float, steering: str = "ackermann", **driver):
    """The shortened paper manoeuvre (8 m/s, arm lift, terrain from 1.2 s) on tire traction."""
    params = dataclasses.replace(PAPER, traction="tire", steering=steering)
    sc = shortened_paper_scenario(duration).replace(robot=params)
    if driver:
        sc = sc.replace(maneuver=dataclasses.replace(sc.maneuver, driver=DriverParams(**driver)))
    return sc


def _tire_state(robot, rng):
    """A rolling, slipping, steering state: rest height, 8 m/s forward, random rates and slips."""
    q = robot.home_configuration((0.0, 0.0, 0.0))
    q[2] = PAPER.wheel.radius - np.array(PAPER.wheel.positions)[:, 2].mean() - 0.01  # 1 cm tire deflection
    v = 0.3 * rng.normal(size=robot.model.nv)
    v[0] += 8.0
    v[robot.spin_idx_v] += 16.0
    if len(robot.steer_idx_q):
        q[robot.steer_idx_q] = (0.1, 0.12)
    return q, v, 0.05 * rng.normal(size=8)


@pytest.mark.parametrize("steering", ["ackermann", "skid"])
def test_tire_forces_and_slip_rates_in_c_follow_the_model_law(steering, rng):
    """C's tire forces (world, at the contact point) and slip-state rates at a rolling, slipping,
    steered state equal THE MODEL LAW evaluated by hand from Pinocchio's kinematics (wheel-joint
    placement and velocity) with swmr.tire: MuJoCo's kinematics, the contact velocity and the law's
    wiring (heading, lateral, normal, signs) agree."""
    from swmr import tire as law

    sc = _tire_scenario(1.0, steering)
    robot = swmr.build_robot(sc.robot)
    q, v, z = _tire_state(robot, rng)
    mjr = MujocoRobot(sc)
    m, d = mjr.model, mjr.data
    d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(robot, q, v)
    d.act[mjr.adr_slip] = z
    with _Callbacks(mjr):
        mujoco.mj_forward(m, d)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    tire = sc.robot.tire
    for i, w in enumerate(WHEEL_NAMES):
        jid = robot.wheels[w].spin.joint_id
        R, c = data.oMi[jid].rotation, data.oMi[jid].translation
        v_c, omega = R @ data.v[jid].linear, R @ data.v[jid].angular
        ct = law.contact_point(sc.terrain, c, R[:, 1], PAPER.wheel.radius)
        v_p = v_c + np.cross(omega, ct.point - c)
        fz = max(tire.stiffness * ct.penetration - tire.damping * (ct.normal @ v_p), 0.0)
        assert fz > 0.0  # in contact: the slip forces are exercised
        f_long, f_lat = law.slip_forces(z[i], z[4 + i], fz, 0.8, tire)
        force = f_long * ct.heading + f_lat * ct.lateral + fz * ct.normal
        dk, da = law.slip_rates(z[i], z[4 + i], ct.heading @ v_c, ct.heading @ v_p, ct.lateral @ v_p, tire)
        # two kinematics codes, forces of ~7e4 N: round-off ~1e-10 N
        np.testing.assert_allclose(mjr.last["force"][i], force, rtol=0, atol=1e-8)
        np.testing.assert_allclose(mjr.last["contact"][i], ct.point, rtol=0, atol=1e-12)
        np.testing.assert_allclose(d.act_dot[mjr.adr_slip[[i, 4 + i]]], [dk, da], rtol=0, atol=1e-10)


def test_slip_states_are_integrated_by_mujocos_rk4():
    """The slip states are MuJoCo activations: one mj_step moves them by MuJoCo's RK4 combination
    h/6 (k1 + 2 k2 + 2 k3 + k4) of the four stage rates the tire law returned (the rates change
    over the step: the slips are relaxing), so that q, v and z share one integrator."""
    sc = _tire_scenario(1.0)
    robot = swmr.build_robot(sc.robot)
    q, v, z = _tire_state(robot, np.random.default_rng(7))
    mjr = MujocoRobot(sc)
    m, d = mjr.model, mjr.data
    d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(robot, q, v)
    d.act[mjr.adr_slip] = z
    stages = []
    passive = mjr.passive

    def recording(m_, d_):
        passive(m_, d_)
        stages.append(mjr._slip_rates.copy())

    mjr.passive = recording
    with _Callbacks(mjr):
        mujoco.mj_step(m, d)
    assert len(stages) == 4
    k1, k2, k3, k4 = stages
    assert np.max(np.abs(k4 - k1)) > 1.0  # [1/s]: the stages differ, the weights matter
    expected = z + sc.dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(d.act[mjr.adr_slip], expected, rtol=0, atol=1e-14)  # round-off only


@pytest.mark.slow
def test_tire_traction_run_in_c_has_the_tire_columns_and_locks_the_wheels():
    """A 1.2 s C run on tire traction, wheels locked from 0.6 s: the table has every tire column,
    finite; before the lock the driver holds 8 m/s with slips near 0; from the lock the spin
    rates are exactly 0, the slip ratio relaxes to -1 (a sliding wheel) and the tires brake
    with the sliding friction mu_slide = mu |MF_long(-1)| / D of its load."""
    sc = _tire_scenario(1.2, brake_time=0.6)
    c = simulate_mujoco(sc)
    df = c.df
    per_wheel = ("wheel_speed", "slip_ratio", "slip_angle", "tire_long", "tire_lat", "tire_normal", "tire_Fx",
                 "tire_Fy", "tire_Fz", "contact_x", "contact_y", "contact_z", "steer")
    columns = [f"{n}_{w}" for n in per_wheel for w in WHEEL_NAMES] + ["path_lateral_error", "path_heading_error"]
    assert set(columns) <= set(df.columns)
    assert np.all(np.isfinite(df[columns].to_numpy()))
    np.testing.assert_array_equal(df[[f"tire_force_{w}" for w in WHEEL_NAMES]].to_numpy(),
                                  df[[f"tire_normal_{w}" for w in WHEEL_NAMES]].to_numpy())
    before, after = df[df["t"] < 0.6], df[df["t"] >= 0.6]
    assert np.all(np.abs(before["base_vx"] - 8.0) < 0.1)  # [m/s]: tracking, the arm lift disturbs it
    assert np.all(np.abs(before[[f"slip_ratio_{w}" for w in WHEEL_NAMES]].to_numpy()) < 1e-2)
    assert np.all(after[[f"wheel_speed_{w}" for w in WHEEL_NAMES]].to_numpy() == 0.0)
    late = df[df["t"] >= 1.0]
    # -1 is the fixed point of the relaxation when the contact point slides at the centre's speed;
    # the base pitching on its suspension under the braking moves the contact point relative to
    # the centre (w x (p - c)), measured 3% off -1 at 1.0 s, 1% at 1.2 s
    assert np.all(np.abs(late[[f"slip_ratio_{w}" for w in WHEEL_NAMES]].to_numpy() + 1.0) < 0.05)
    braking = late[[f"tire_long_{w}" for w in WHEEL_NAMES]].sum(axis=1)
    load = late[[f"tire_normal_{w}" for w in WHEEL_NAMES]].sum(axis=1)
    mu_slide = 0.8 * locked_wheel_ratio(sc.robot.tire)
    # the slip ratio is 1-3% short of -1 (above): the Magic Formula there is 0.2% above its value at -1
    np.testing.assert_allclose(braking / load, -mu_slide, rtol=1e-2)


def _nrms(a, c, col: str, floor: float) -> float:
    """RMS(C - A) / max(RMS(A - mean A), floor), as swmr.verify.compare (the samples coincide)."""
    x, y = a.df[col].to_numpy(dtype=float), c.df[col].to_numpy(dtype=float)
    return float(np.sqrt(np.mean((y - x) ** 2)) / max(np.sqrt(np.mean((x - x.mean()) ** 2)), floor))


@pytest.mark.parametrize("steering, locked", [("ackermann", False), ("skid", False), ("ackermann", True)])
def test_tire_traction_one_evaluation_agrees_with_pinocchio(steering, locked, rng):
    """At one rolling, slipping, steered state, with the same held driver command (wheel torques,
    steer targets; or locked wheels), C's accelerations (MuJoCo's solve with the computed torques of
    the arms, steer servos and locked spins), slip-state rates and tire forces equal model A's
    (RobotDynamics.derivative / evaluate): the two models have the same law, not just close runs."""
    sc = _tire_scenario(1.0, steering)
    robot = swmr.build_robot(sc.robot)
    dyn = RobotDynamics(robot, sc)
    q, v, z = _tire_state(robot, rng)
    t = 0.3  # [s]: the arms are lifting
    dyn.impose_arms(t, q, v)  # A's prescribed arms sit on the reference; C's drift correction is then 0
    command = DriveCommand(wheel_torque=np.array([1e3, 2e3, -5e2, 3e2]), steer_angle=0.1,
                           steer_angles=np.array([0.2, 0.25, 0.0, 0.0]), locked=locked)
    v_a = v.copy()
    dyn.apply_command(command, v_a)  # a lock sets the spin rates to 0 in place
    a, dz = dyn.derivative(t, q, v_a, z)
    ev = dyn.evaluate(t, q, v_a, z)
    mjr = MujocoRobot(sc)
    m, d = mjr.model, mjr.data
    d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(robot, q, v)
    d.act[mjr.adr_slip] = z
    d.time = t
    mjr.apply_command(command, d)
    with _Callbacks(mjr):
        mujoco.mj_forward(m, d)
    _, v_c, a_c = mjr.pinocchio_from_qpos_qvel(robot, d.qpos, d.qvel, d.qacc)
    np.testing.assert_array_equal(v_c, v_a)
    if locked:
        assert np.all(a[robot.spin_idx_v] == 0.0) and np.all(np.abs(a_c[robot.spin_idx_v]) < 1e-9)
    # accelerations up to ~2e3 m/s^2 (rad/s^2) from forces of 1e5 N: two solvers' round-off ~1e-11
    np.testing.assert_allclose(a_c, a, rtol=0, atol=1e-9)
    np.testing.assert_allclose(d.act_dot[mjr.adr_slip], dz, rtol=0, atol=1e-12)  # [1/s], rates ~10
    np.testing.assert_allclose(mjr.last["force"], ev.tires.force, rtol=0, atol=1e-8)  # [N], ~7e4
    np.testing.assert_allclose(mjr.last["tau"], ev.tau_arm, rtol=0, atol=1e-7)  # [N m], ~1e6


@pytest.fixture(scope="module")
def lane_change_runs():
    """A and C on the first 5 s of the ISO 3888-2 double lane change at 50 km/h (30 m lead-in,
    the swerve to the left lane and the start of the way back: the steering goes both ways), at
    2.5 ms (see the test for why not the manoeuvre's 5 ms)."""
    sc = double_lane_change(duration=5.0, dt=2.5e-3)
    return simulate(sc), simulate_mujoco(sc)


@pytest.mark.slow
def test_tire_traction_double_lane_change_agrees_with_pinocchio(lane_change_runs):
    """Model C (MuJoCo: its own kinematics, mass matrix and RK4, slip states as activations) and
    model A (Pinocchio) on the double lane change: nRMS(C - A) < 1e-4 on the base pose, every tire
    force (contact frame and world) and both arm wrenches, with the same driver closing the loop on
    each model's own state. The manoeuvre is real: the front wheels steer both ways by > 0.15 rad,
    the robot moves 8 m sideways and yaws by 0.5 rad, the tires carry lateral forces of > 10 kN.

    Measured at 2.5 ms: base pose <= 5e-8, tire forces <= 3e-6 (the longitudinal ones; lateral and
    normal <= 6e-7), arm wrenches <= 4e-6. At the manoeuvre's 5 ms: base pose <= 1e-7, lateral and
    normal tire forces <= 1e-5, wrenches <= 7e-5, but the longitudinal tire forces 1.1e-4 (FR):
    after the throttle release they vary by only ~100 N RMS, and the wheel's spin-slip mode
    (sqrt(R^2 C_x / (I_spin sigma)) ~ 260 rad/s, |lambda| h = 1.3) is far from RK4's asymptotic
    range. Halving the step divides that difference by 38 (an integration error of two different
    RK4 schemes, not a law difference: the one-evaluation test above agrees to round-off)."""
    a, c = lane_change_runs
    np.testing.assert_array_equal(a.df["t"], c.df["t"])
    assert a.df["steer_FR"].max() > 0.15 and a.df["steer_FR"].min() < -0.15  # [rad]: both ways
    assert a.df["base_y"].max() > 5.0 and np.ptp(a.df["base_yaw"]) > 0.4  # [m], [rad]
    assert a.df[[f"tire_lat_{w}" for w in WHEEL_NAMES]].abs().to_numpy().max() > 1e4  # [N]
    pose = [f"base_{c}" for c in ("x", "y", "z", "roll", "pitch", "yaw")]
    tires = [f"tire_{k}_{w}" for k in ("long", "lat", "normal", "Fx", "Fy", "Fz") for w in WHEEL_NAMES]
    wrenches = [f"{arm}_{k}1_{c}" for arm in PAPER.arm_names for k in "fn" for c in "xyz"]
    # the floors of swmr.verify.compare (a channel that does not move: 1e-6 m, 1e-6 rad, 1e-3 N)
    floors = {**{p: 1e-6 for p in pose}, **{t: 1e-3 for t in tires}, **{w: 1e-3 for w in wrenches}}
    nrms = {col: _nrms(a, c, col, floor) for col, floor in floors.items()}
    bad = {col: x for col, x in nrms.items() if not x < 1e-4}  # the gate
    assert not bad, bad
    np.testing.assert_allclose(c.df["steer_FR"], a.df["steer_FR"], rtol=0, atol=1e-6)  # [rad]


# --- arms built from the Pinocchio model (the path of arms from URDF) ---------------------------


def _full_M(m, d) -> np.ndarray:
    M = np.zeros((m.nv, m.nv))
    if hasattr(d, "qM"):
        mujoco.mj_fullM(m, M, d.qM)
    else:
        mujoco.mj_fullM(m, d, M)
    return M


@pytest.mark.parametrize("traction", ["paper", "tire"])
def test_arms_built_from_the_pinocchio_model_give_the_same_mujoco_model(traction, rng):
    """The generic path (each arm joint's body, axis and inertia read from the Pinocchio model, as
    for an ArmSpec) builds the paper robot's arms into the same MuJoCo model as the ArmParams path:
    same bodies and joints by name, and at random states (rotated base, bent arms, moving) the same
    mass matrix (mj_fullM) and bias forces (qfrc_bias: Coriolis, centrifugal, gravity) to 1e-10."""
    params = dataclasses.replace(PAPER, traction=traction)
    robot = swmr.build_robot(params)
    m0 = mujoco.MjModel.from_xml_string(mjcf_string(params))
    m1 = mujoco.MjModel.from_xml_string(_mjcf_string(params, robot=robot, generic=True))
    assert (m0.nq, m0.nv, m0.nbody, m0.njnt, m0.nu) == (m1.nq, m1.nv, m1.nbody, m1.njnt, m1.nu)
    names = lambda m, obj, n: [mujoco.mj_id2name(m, obj, i) for i in range(n)]  # noqa: E731
    for obj, n in ((mujoco.mjtObj.mjOBJ_BODY, m0.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m0.njnt),
                   (mujoco.mjtObj.mjOBJ_ACTUATOR, m0.nu)):
        assert names(m0, obj, n) == names(m1, obj, n)
    np.testing.assert_array_equal(m0.jnt_type, m1.jnt_type)
    np.testing.assert_allclose(m1.body_mass, m0.body_mass, rtol=1e-12)
    d0, d1 = mujoco.MjData(m0), mujoco.MjData(m1)
    for _ in range(5):
        qpos = rng.normal(size=m0.nq)
        qpos[3:7] /= np.linalg.norm(qpos[3:7])
        qvel = rng.normal(size=m0.nv)
        for m, d in ((m0, d0), (m1, d1)):
            d.qpos[:], d.qvel[:] = qpos, qvel
            mujoco.mj_forward(m, d)
        M0, M1 = _full_M(m0, d0), _full_M(m1, d1)
        assert np.max(np.abs(M0)) > 1e4  # [kg, kg m, kg m^2]: a 27 t robot
        # entries up to 2e5, forces up to 6e5 N: measured differences <= 3e-11 (round-off)
        np.testing.assert_allclose(M1, M0, rtol=0, atol=1e-10)
        np.testing.assert_allclose(d1.qfrc_bias, d0.qfrc_bias, rtol=0, atol=1e-10)
        np.testing.assert_allclose(d1.xpos, d0.xpos, rtol=0, atol=1e-12)


UR5_HOME = (0.0, -1.0, 1.2, -0.5, 0.3, 0.0)
UR5_TARGET = (0.8, -0.4, 0.5, -1.2, 1.0, 0.5)


@pytest.fixture(scope="module")
def ur5_scenario():
    """A UR5 from example-robot-data (root base_link, tip tool0) in place of the paper's right arm,
    on the shortened paper manoeuvre started 4 m further (the front wheels reach the terrain's rise at
    0.3 s); the UR5 moves all six joints over 0.2-0.9 s, the paper's left arm lifts from 0.5 s."""
    import importlib.metadata

    from swmr.maneuver import QuinticTrajectory
    from swmr.urdf_arm import ArmSpec

    share = importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots")
    ur5 = ArmSpec.from_urdf(share / "ur_description/urdf/ur5_robot.urdf", root="base_link", tip="tool0",
                            mount=PAPER.arms[0].mount, name="ur5", home=UR5_HOME)
    sc = shortened_paper_scenario(1.0, dt=2.5e-3)
    arms = {"armL": sc.maneuver.arms["armL"],
            "ur5": QuinticTrajectory(times=(0.2, 0.9), positions=(UR5_HOME, UR5_TARGET))}
    speed = dataclasses.replace(sc.maneuver.speed, start_x=4.0)  # [m]: the front wheels on the rise from 0.3 s
    return sc.replace(robot=dataclasses.replace(PAPER, arms=(ur5, PAPER.arms[1])),
                      maneuver=dataclasses.replace(sc.maneuver, arms=arms, speed=speed))


def test_ur5_arm_in_c_is_built_from_the_pinocchio_model(ur5_scenario, rng):
    """The UR5's MuJoCo bodies carry Pinocchio's masses (its root link merged into the base), its
    joints the URDF's names; one evaluation at a moving state on the terrain's level (arms on their
    reference, base tilted, suspensions deflected) gives model A's accelerations, arm torques,
    interaction wrenches, suspension and tire forces to round-off."""
    robot = swmr.build_robot(ur5_scenario.robot)
    mjr = MujocoRobot(ur5_scenario, robot=robot)
    m, d = mjr.model, mjr.data
    assert np.isclose(m.body_mass.sum(), robot.total_mass, rtol=1e-14)
    assert np.isclose(m.body_mass[mjr.base_body], robot.model.inertias[1].mass, rtol=1e-14)  # 18000 + 4 kg
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, mjr.arm_joint1["ur5"]) == "ur5_shoulder_pan_joint"
    assert m.nv == robot.model.nv and len(mjr.dadr_a) == 6 + 3
    dyn = RobotDynamics(robot, ur5_scenario)
    t = 0.5  # [s]: both arms moving
    q = robot.home_configuration((0.0, 0.0, 0.0))
    q[0] = mjr.speed(t)[0]  # on the course keeper's reference: no friction cap, no large correction
    q[2] = PAPER.wheel.radius - np.array(PAPER.wheel.positions)[:, 2].mean() - 0.03  # 3 cm tire deflection
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(np.array([0.004, -0.003, 0.1]))).coeffs()
    q[robot.suspension_idx_q] = 0.005 * rng.normal(size=4)
    v = 0.3 * rng.normal(size=robot.model.nv)
    v[0] += 8.0
    dyn.impose_arms(t, q, v)  # on the reference: C's drift correction is then 0
    ev = dyn.evaluate(t, q, v)
    wrench_a = dyn.arm_base_wrenches(q, v, ev.a)
    d.qpos[:], d.qvel[:] = mjr.qpos_qvel_from_pinocchio(robot, q, v)
    d.time = t
    with _Callbacks(mjr):
        mujoco.mj_forward(m, d)
    _, _, a_c = mjr.pinocchio_from_qpos_qvel(robot, d.qpos, d.qvel, d.qacc)
    wrench_c = mjr.arm_base_wrenches()
    assert np.all(ev.tire > 0.0)
    # measured: a 8e-12 of 4e3 m/s^2, torques 1.4e-9 of 1e6 N m, UR5 wrench 2e-12 of 1.4e3
    np.testing.assert_allclose(a_c, ev.a, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mjr.last["tau"], ev.tau_arm, rtol=0, atol=1e-7)
    np.testing.assert_allclose(mjr.last["susp"], ev.suspension, rtol=0, atol=1e-8)
    np.testing.assert_allclose(mjr.last["tire"], ev.tire, rtol=0, atol=1e-8)
    np.testing.assert_allclose(wrench_c["ur5"], wrench_a["ur5"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(wrench_c["armL"], wrench_a["armL"], rtol=0, atol=1e-7)


@pytest.mark.slow
def test_ur5_on_the_paper_terrain_agrees_with_pinocchio(ur5_scenario):
    """A 1 s run of the UR5 robot over the paper terrain's start: nRMS(C - A) < 1e-4 on every
    compared channel (base motion, suspension and tire forces, both arms' wrenches and torques);
    the UR5 did move, the front wheels did climb 3 cm of the rise. Measured at 2.5 ms: <= 7e-5
    (tire_force_BL: 0.02 N of 48 kN; the rear wheels stay on the flat, their forces hardly vary),
    the rest <= 1.4e-5. At the scenario's 5 ms tire_force_BL differs by 1.2e-3 (0.4 N): RK4's error,
    divided by 18 when the step halves, not a law difference (the one-evaluation test above)."""
    a, c = simulate(ur5_scenario), simulate_mujoco(ur5_scenario)
    table = compare_results({"A": a, "C": c})
    assert {f"ur5_tau{j}" for j in range(1, 7)} | {"ur5_f1_x", "armL_n1_y"} <= set(table["channel"])
    worst = table.set_index("channel")["nrms_diff"]
    assert worst.max() < 1e-4, worst.sort_values().tail(5).to_string()
    assert np.ptp(a.df["ur5_q1"]) > 0.7 and c.info["max_tracking_error"] < 1e-6
    assert np.ptp(a.df["terrain_FR"]) > 0.02  # [m]: the terrain acted
