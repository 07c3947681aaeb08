"""The derived channels of the data contract (issue 15, Deliver 1), each against an independent
computation: Pinocchio's frame placements and velocities on a fresh ``Data``, finite differences of
the recorded states, the tire laws' geometry; and the compiled engine against the Python one."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from swmr import standard_maneuvers
from swmr.errors import ParameterError
from swmr.frames import base_rotation
from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
from swmr.model import build_robot
from swmr.params import PAPER, WHEEL_NAMES
from swmr.result import Result, channel_columns, contract_columns
from swmr.scenario_file import load_scenario, schema_keys
from swmr.simulate import simulate
from swmr.terrain import Bump

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
SEAT = (0.3, 0.2, 0.25)
"""A named base point [m], base frame from the CM: off every axis, so that alpha x r and w x (w x r) count."""


def bump_scenario() -> Scenario:
    """0.8 s at 8 m/s over a 0.1 m bump, both arms swinging: the base heaves, pitches and rolls,
    the suspensions travel +-0.17 m and FL leaves the ground for 0.19 s. dt = output_dt = 1 ms:
    every step is a sample, the grid of the finite differences (the 35 Hz wheel mode: omega h = 0.22)."""
    arms = {"armR": QuinticTrajectory((0.0, 0.6), ((0.0, 0.0, 0.0), (-0.8, 0.4, 0.3))),
            "armL": QuinticTrajectory((0.1, 0.7), ((0.0, 0.0, 0.0), (0.6, -0.3, 0.2)))}
    return Scenario(name="channels", terrain=Bump(start=2.4, length=1.2, bump_height=0.1),
                    maneuver=Maneuver(arms=arms, speed=SpeedProfile.constant(8.0)),
                    duration=0.8, dt=1e-3, output_dt=1e-3, base_points={"seat": SEAT})


@pytest.fixture(scope="module")
def runs():
    """The bump scenario on both engines."""
    sc = bump_scenario()
    out = {engine: simulate(sc, engine=engine) for engine in ("compiled", "python")}
    assert out["compiled"].info["engine"] == "compiled"
    return sc, out


@pytest.fixture(scope="module")
def robot():
    return build_robot(PAPER)


def _cols(df, names):
    return df[list(names)].to_numpy()


def _valid(df, margin: int = 4) -> np.ndarray:
    """Interior samples (a central difference needs both neighbours) at least ``margin`` samples from a
    change of any contact flag: there the tire force jumps by its damping term (the acceleration is
    discontinuous and no finite difference converges)."""
    contact = _cols(df, [f"contact_{w}" for w in WHEEL_NAMES])
    ok = np.ones(len(df), dtype=bool)
    ok[[0, -1]] = False
    for k in np.flatnonzero(np.any(np.diff(contact, axis=0) != 0, axis=1)):
        ok[max(k - margin + 1, 0):k + margin + 1] = False
    return ok


def _fd_bound(x: np.ndarray, h: float) -> np.ndarray:
    """A bound of the central difference's truncation error of ``y`` with ``y' = x`` at each sample:
    ``h^2/6 |y'''| = h^2/6 |x''|``, with ``x''`` from second differences of the samples ``x``, its largest
    over the 5 samples around (``y'''`` is taken anywhere within +-h), times 3 for the kinks where
    ``x''`` jumps (an arm trajectory's start: a quintic's jerk jumps; the bump's start: its curvature),
    which second differences underestimate. Measured: the error reaches 1.6 x the bound without the 3."""
    x2 = np.zeros_like(x)
    x2[1:-1] = np.abs(x[2:] - 2.0 * x[1:-1] + x[:-2]) / h**2
    x2[0], x2[-1] = x2[1], x2[-2]
    window = np.max([np.roll(x2, s, axis=0) for s in range(-2, 3)], axis=0)
    return 3.0 * h * h / 6.0 * window


def _central(y: np.ndarray, h: float) -> np.ndarray:
    d = np.full_like(y, np.nan)
    d[1:-1] = (y[2:] - y[:-2]) / (2.0 * h)
    return d


def _rx_ry_rz(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The paper's ``Rx(roll) Ry(pitch) Rz(yaw)`` from the three elementary rotations (right-handed)."""
    c, s = math.cos(roll), math.sin(roll)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    c, s = math.cos(pitch), math.sin(pitch)
    ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rx @ ry @ rz


# --- the column list --------------------------------------------------------------------------------


def test_the_contract_lists_every_channel_with_its_unit_and_the_table_has_them_in_order(runs):
    sc, out = runs
    df = out["compiled"].df
    expected = contract_columns(sc.robot.arm_names, [a.n_joints for a in sc.robot.arms], "paper", sc.base_points)
    assert list(df.columns) == list(expected)
    channels = channel_columns(sc.robot.arm_names, "paper", ["seat"])
    assert list(df.columns[-len(channels):]) == list(channels)  # last: the older columns keep their places
    for name in ("susp_travel_FR", "susp_rate_BL", "tire_deflection_FL", "contact_BR", "contact_x_FR", "contact_z_BL",
                 "base_ax", "base_wz", "base_alphay", "armR_tip_x", "armL_tip_yaw", "seat_az"):
        assert expected[name].startswith("["), name
    assert expected["seat_ax"].startswith("[m/s^2]") and expected["armR_tip_roll"].startswith("[rad]")
    tire = contract_columns(["armR", "armL"], [3, 3], "tire")
    assert len(set(tire)) == len(tire) and "contact_x_FR" in tire  # the tire's own contact point, once
    assert "disc's lowest point" in tire["contact_x_FR"]


def test_the_paper_columns_keep_their_values_and_places(runs):
    """The new channels come after the old columns; the old ones are what the table held before
    (base_vx is R v_lin of the state, wheel_z the evaluation's wheel centre, and so on)."""
    sc, out = runs
    r = out["compiled"]
    old = [c for c in contract_columns(sc.robot.arm_names, [3, 3]) if c not in channel_columns(sc.robot.arm_names)]
    assert list(r.df.columns[:len(old)]) == old
    R = np.array([base_rotation(q) for q in r.q])
    np.testing.assert_array_equal(_cols(r.df, ["base_vx", "base_vy", "base_vz"]),
                                  np.einsum("nij,nj->ni", R, r.v[:, :3]))


# --- per wheel ----------------------------------------------------------------------------------------


def test_suspension_travel_is_wheel_minus_base_geometry(runs, robot):
    """s = e_z . (R^T (wheel centre - base origin)) - z of the wheel's design position, from Pinocchio's
    frame placements on a fresh Data (x and y of the same vector stay the design position's); to
    1e-12 m, rounding of positions of ~10 m. The rate against central differences of the travel."""
    sc, out = runs
    for engine, r in out.items():
        df = r.df
        model, data = robot.model, robot.model.createData()
        travel = np.empty((len(r.t), 4))
        for k, q in enumerate(r.q):
            pin.framesForwardKinematics(model, data, q)
            base = data.oMf[robot.base_frame_id]
            for i, w in enumerate(WHEEL_NAMES):
                rel = base.rotation.T @ (data.oMf[robot.wheels[w].frame_id].translation - base.translation)
                design = np.array(PAPER.wheel.positions[i])
                np.testing.assert_allclose(rel[:2], design[:2], rtol=0, atol=1e-12)
                travel[k, i] = rel[2] - design[2]
        got = _cols(df, [f"susp_travel_{w}" for w in WHEEL_NAMES])
        np.testing.assert_allclose(got, travel, rtol=0, atol=1e-12, err_msg=engine)
        assert np.ptp(got) > 0.2  # the bump moves them by +-0.1 m or more
        rate = _cols(df, [f"susp_rate_{w}" for w in WHEEL_NAMES])
        ok = _valid(df)
        err = np.abs(_central(got, sc.output_dt) - rate)[ok]
        assert np.all(err <= _fd_bound(rate, sc.output_dt)[ok] + 1e-9), (engine, err.max())


def test_tire_deflection_contact_flag_and_point_follow_the_paper_tire_law(runs):
    """Paper traction: the deflection is max(0, ground + radius - wheel-centre height) of the table's
    own columns; the flag is tire force > 0 exactly; where the deflection is 0 the tire carries nothing;
    the contact point is the ground point under the wheel centre (x, y of the wheel's frame placement).
    FL leaves the ground on the bump: the flag is 0 there, for 0.19 s."""
    sc, out = runs
    radius = PAPER.wheel.radius
    for engine, r in out.items():
        df = r.df
        for w in WHEEL_NAMES:
            pen = df[f"terrain_{w}"] + radius - df[f"wheel_z_{w}"]
            np.testing.assert_allclose(df[f"tire_deflection_{w}"], np.maximum(pen, 0.0), rtol=0, atol=1e-15)
            contact = df[f"contact_{w}"].to_numpy()
            np.testing.assert_array_equal(contact, (df[f"tire_force_{w}"].to_numpy() > 0).astype(float))
            assert np.all(df[f"tire_force_{w}"][df[f"tire_deflection_{w}"] == 0.0] == 0.0)
            np.testing.assert_array_equal(df[f"contact_z_{w}"], df[f"terrain_{w}"])
        np.testing.assert_array_equal(df["wheels_in_contact"], _cols(df, [f"contact_{w}" for w in WHEEL_NAMES]).sum(axis=1))
        airborne = df["contact_FL"].to_numpy() == 0.0
        assert 0.15 < airborne.sum() * sc.output_dt < 0.25, engine
        assert np.all(df["tire_deflection_FL"][airborne] >= 0.0)
        # the paper's law (its eq. 28, swmr.forces.tire_force) from the deflection column: PAPER's
        # tire damping is 0, so the force is kt * deflection exactly where in contact (rounding: 1e-9 N
        # of forces of ~1e3 N), and a force > 0 needs a deflection > 0
        assert PAPER.tire.damping == 0.0
        for w in WHEEL_NAMES:
            force, defl = df[f"tire_force_{w}"].to_numpy(), df[f"tire_deflection_{w}"].to_numpy()
            np.testing.assert_allclose(force, PAPER.tire.stiffness * defl, rtol=1e-12, atol=1e-9)
            assert np.all(defl[force > 0.0] > 0.0)
    r = out["python"]
    robot = build_robot(PAPER)
    data = robot.model.createData()
    for k in (0, len(r.t) // 2, len(r.t) - 1):
        pin.framesForwardKinematics(robot.model, data, r.q[k])
        for w in WHEEL_NAMES:
            centre = data.oMf[robot.wheels[w].frame_id].translation
            got = [r.df[f"contact_{c}_{w}"].iloc[k] for c in "xy"]
            np.testing.assert_allclose(got, centre[:2], rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_the_recorded_deflection_gives_the_recorded_tire_force_through_the_damped_law(engine):
    """The paper's tire law ``F = max(kt d + ct dd/dt, 0)`` where ``d > 0``, else 0 (its eq. 28), with a
    tire damping ct > 0 (PAPER's is 0, which leaves the rate term untested): d is the table's
    tire_deflection_W and dd/dt = grad(h) . v_xy - v_z of the wheel centre, its velocity from
    Pinocchio's frame velocity (LOCAL_WORLD_ALIGNED, fresh Data) of the recorded (q, v) and the slope
    from the terrain. 0.3 s over the bump at 8 m/s: the wheels hit it and FL unloads. Rounding: the
    force is ~1e3 N from products of ~1e6 N/m and ~1e-3 m; 1e-9 relative, 1e-6 N absolute."""
    import dataclasses

    damping = 20000.0  # [N s/m]
    params = dataclasses.replace(PAPER, tire=dataclasses.replace(PAPER.tire, damping=damping))
    sc = bump_scenario().replace(robot=params, maneuver=Maneuver(speed=SpeedProfile.constant(8.0)), base_points={})
    r = simulate(sc, engine=engine)
    df = r.df
    robot = build_robot(params)
    model = robot.model
    kt = params.tire.stiffness
    checked = rate_mattered = 0
    for k in range(len(r.t)):
        data = model.createData()
        pin.forwardKinematics(model, data, r.q[k], r.v[k])
        for w in WHEEL_NAMES:
            fid = robot.wheels[w].frame_id
            pin.updateFramePlacement(model, data, fid)
            centre = data.oMf[fid].translation
            vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            _, hx, hy = (float(x[0]) for x in sc.terrain.height_and_slope(np.array([centre[0]]), np.array([centre[1]])))
            rate = hx * vel[0] + hy * vel[1] - vel[2]
            d = df[f"tire_deflection_{w}"].iloc[k]
            force = df[f"tire_force_{w}"].iloc[k]
            expected = max(kt * d + damping * rate, 0.0) if d > 0.0 else 0.0
            assert force == pytest.approx(expected, rel=1e-9, abs=1e-6), (k, w)
            if force > 0.0:
                assert d > 0.0
                checked += 1
                rate_mattered += abs(damping * rate) > 1e-6 * force + 1e-3  # far above the tolerance
    assert checked > 500 and rate_mattered > 500, (checked, rate_mattered)  # the rate term is exercised


@pytest.mark.slow
def test_the_contact_flag_on_the_tipover_scenario():
    """scenarios/tipover.toml (compiled, to 6.9 s, as it starts to roll over): the left wheels lift off
    after the swing (BL at 6.58 s, FL at 6.63 s), FR stays down; the flag is tire force > 0, sample by
    sample, and the left wheels are clear of the ground at the end (deflection 0)."""
    sc = load_scenario(SCENARIOS / "tipover.toml").replace(duration=6.9)
    df = simulate(sc).df
    for w in WHEEL_NAMES:
        np.testing.assert_array_equal(df[f"contact_{w}"], (df[f"tire_force_{w}"] > 0).astype(float))
    lifted = {w for w in WHEEL_NAMES if (df[f"contact_{w}"] == 0).any()}
    assert lifted >= {"FL", "BL"} and "FR" not in lifted, lifted
    assert 6.5 < df["t"][df["contact_FL"] == 0].iloc[0] < 6.8
    assert df["tire_deflection_FL"].iloc[-1] == 0.0 and df["tire_deflection_BL"].iloc[-1] == 0.0


def test_tire_traction_deflection_is_the_discs_depth_and_the_contact_columns_are_the_tires(robot):
    """Tire traction on flat ground: the disc's lowest point lies radius * sin(angle(axle, z)) below the
    wheel centre, so the deflection is max(0, ground - z_centre + radius sqrt(1 - a_z^2)) with the axle
    a from Pinocchio's placement of the spin joint (fresh Data); the flag is the normal force > 0; the
    contact point columns appear once, the tire's."""
    sc = standard_maneuvers.brake(duration=0.3, brake_time=0.1)
    r = simulate(sc, engine="python")
    df = r.df
    assert len(set(df.columns)) == len(df.columns)
    tire_robot = build_robot(sc.robot)
    model, data = tire_robot.model, tire_robot.model.createData()
    radius = sc.robot.wheel.radius
    ground = sc.terrain.height(0.0, 0.0)
    for k in range(0, len(r.t), 5):
        pin.forwardKinematics(model, data, r.q[k])
        for w in WHEEL_NAMES:
            M = data.oMi[tire_robot.wheels[w].spin.joint_id]
            axle_z = M.rotation[2, 1]
            pen = ground - M.translation[2] + radius * math.sqrt(1.0 - axle_z**2)
            assert df[f"tire_deflection_{w}"].iloc[k] == pytest.approx(max(pen, 0.0), abs=1e-12)
            assert df[f"contact_{w}"].iloc[k] == float(df[f"tire_normal_{w}"].iloc[k] > 0)
            assert df[f"contact_z_{w}"].iloc[k] == pytest.approx(ground, abs=1e-12)
    assert df["tire_deflection_FR"].min() > 0.01  # all four wheels loaded throughout


# --- the base ------------------------------------------------------------------------------------------


def test_base_acceleration_is_the_derivative_of_the_recorded_velocity(runs):
    """base_a* against central differences of base_v* (the world CM velocity, R v_lin), within the
    truncation bound of :func:`_fd_bound`; the error is far below the w x v_lin term that Pinocchio's
    spatial acceleration lacks (a wrong convention fails by ~3 m/s^2)."""
    sc, out = runs
    h = sc.output_dt
    for engine, r in out.items():
        df = r.df
        acc = _cols(df, ["base_ax", "base_ay", "base_az"])
        vel = _cols(df, ["base_vx", "base_vy", "base_vz"])
        ok = _valid(df)
        err = np.abs(_central(vel, h) - acc)[ok]
        assert np.all(err <= _fd_bound(acc, h)[ok] + 1e-9), (engine, err.max())
        coriolis = np.abs(np.cross(r.v[:, 3:6], r.v[:, :3])).max()
        assert err.max() < 0.02 * coriolis and coriolis > 2.0


def test_base_angular_velocity_and_acceleration_against_the_orientation(runs):
    """omega (world): log3(R_{k+1} R_{k-1}^T) / (2h), R from the quaternions of q (a central
    difference on SO(3): its error is h^2/6 |omega''| + O(h^2 |omega|^2 h |omega|), bounded by
    :func:`_fd_bound` of alpha = omega'); alpha: central differences of the recorded omega."""
    sc, out = runs
    h = sc.output_dt
    for engine, r in out.items():
        df = r.df
        omega = _cols(df, ["base_wx", "base_wy", "base_wz"])
        alpha = _cols(df, ["base_alphax", "base_alphay", "base_alphaz"])
        R = np.array([pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix() for q in r.q])
        fd = np.full_like(omega, np.nan)
        for k in range(1, len(R) - 1):
            fd[k] = pin.log3(R[k + 1] @ R[k - 1].T) / (2.0 * h)
        ok = _valid(df)
        err = np.abs(fd - omega)[ok]
        assert np.all(err <= _fd_bound(alpha, h)[ok] + 1e-9), (engine, err.max())
        assert np.abs(omega).max() > 0.3
        err = np.abs(_central(omega, h) - alpha)[ok]
        assert np.all(err <= _fd_bound(alpha, h)[ok] + 1e-9), (engine, err.max())


def test_a_base_points_acceleration_is_the_derivative_of_its_velocity(runs, robot):
    """The seat's world velocity R (v_lin + w x r) from Pinocchio's root-joint velocity
    (forwardKinematics on a fresh Data), differenced centrally, against seat_a*; the omega^2 r and
    alpha x r parts are checked too (the seat's acceleration differs from the CM's by more than the error)."""
    sc, out = runs
    h = sc.output_dt
    model, data = robot.model, robot.model.createData()
    r_base = np.array(SEAT)
    for engine, r in out.items():
        df = r.df
        vel = np.empty((len(r.t), 3))
        for k in range(len(r.t)):
            pin.forwardKinematics(model, data, r.q[k], r.v[k])
            M, nu = data.oMi[1], data.v[1]
            vel[k] = M.rotation @ (nu.linear + np.cross(nu.angular, r_base))
        acc = _cols(df, ["seat_ax", "seat_ay", "seat_az"])
        ok = _valid(df)
        err = np.abs(_central(vel, h) - acc)[ok]
        assert np.all(err <= _fd_bound(acc, h)[ok] + 1e-9), (engine, err.max())
        differs = np.abs(acc - _cols(df, ["base_ax", "base_ay", "base_az"]))[ok].max()
        assert differs > 50 * err.max()


# --- the arms ------------------------------------------------------------------------------------------


def test_tip_pose_is_pinocchios_frame_placement(runs, robot):
    """<arm>_tip_* against pinocchio.updateFramePlacement of the frame <arm>_tip on a fresh Data
    (after forwardKinematics): the position to 1e-12 m, and Rx(roll) Ry(pitch) Rz(yaw) of the columns
    (built here from the elementary rotations, not by swmr) equal to the frame's rotation to 1e-12."""
    sc, out = runs
    model = robot.model
    for engine, r in out.items():
        df = r.df
        for k in range(0, len(r.t), 20):
            data = model.createData()
            pin.forwardKinematics(model, data, r.q[k])
            for arm in ("armR", "armL"):
                fid = model.getFrameId(f"{arm}_tip")
                M = pin.updateFramePlacement(model, data, fid)
                row = df.iloc[k]
                np.testing.assert_allclose([row[f"{arm}_tip_{c}"] for c in "xyz"], M.translation, rtol=0, atol=1e-12)
                R = _rx_ry_rz(*(row[f"{arm}_tip_{c}"] for c in ("roll", "pitch", "yaw")))
                np.testing.assert_allclose(R, M.rotation, rtol=0, atol=1e-12)
        assert np.ptp(df["armR_tip_z"]) > 0.1 and np.ptp(df["armL_tip_yaw"]) > 0.1  # the arms moved


# --- both engines ----------------------------------------------------------------------------------------


def test_compiled_equals_python_on_the_new_columns(runs):
    """The compiled engine's channels equal the Python engine's to 1e-11 of each column's scale
    (the two agree on the state to ~1e-12, tests/test_compiled.py; the channels are one computation)."""
    sc, out = runs
    names = list(channel_columns(sc.robot.arm_names, "paper", sc.base_points))
    a, b = _cols(out["compiled"].df, names), _cols(out["python"].df, names)
    scale = np.maximum(np.abs(b).max(axis=0), 1.0)
    worst = (np.abs(a - b) / scale).max(axis=0)
    assert worst.max() <= 1e-11, dict(zip(names, worst))


@pytest.mark.slow
def test_compiled_equals_python_on_the_tire_channels():
    sc = standard_maneuvers.brake(duration=0.3, brake_time=0.1)
    a, b = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert a.info["engine"] == "compiled"
    names = list(channel_columns(sc.robot.arm_names, "tire")) + [f"contact_{c}_{w}" for c in "xyz" for w in WHEEL_NAMES]
    x, y = _cols(a.df, names), _cols(b.df, names)
    scale = np.maximum(np.abs(y).max(axis=0), 1.0)
    assert (np.abs(x - y) / scale).max() <= 1e-11


# --- base points: the scenario and its file ----------------------------------------------------------------


@pytest.mark.parametrize("points, field, words", [
    ({"base": (0, 0, 0)}, "base_points.base", "base_ax"),
    ({"armR_tip": (0, 0, 0)}, None, None),
    ({"2seat": (0, 0, 0)}, "base_points", "identifier"),
    ({"seat": (0, 0)}, "base_points.seat", "3 numbers"),
    ({"seat": (0, math.nan, 0)}, "base_points.seat[1]", "finite"),
    ({"seat": "abc"}, "base_points.seat", "3 numbers"),
    ([("seat", (0, 0, 0))], "base_points", "dict"),
])
def test_base_points_are_checked(points, field, words):
    if field is None:  # armR_tip_ax is no column: allowed
        assert Scenario(base_points=points).base_points == {"armR_tip": (0.0, 0.0, 0.0)}
        return
    with pytest.raises(ParameterError) as err:
        Scenario(base_points=points)
    assert err.value.field == field and words in str(err.value)


def test_the_base_points_table_of_a_scenario_file(tmp_path):
    assert "base_points" in schema_keys()["top"]
    f = tmp_path / "s.toml"
    f.write_text('duration_s = 0.02\n[base_points]\nseat = [0.3, 0.0, 0.25]\nimu = [0, 0.1, 0]\n')
    sc = load_scenario(f)
    assert sc.base_points == {"seat": (0.3, 0.0, 0.25), "imu": (0.0, 0.1, 0.0)}
    df = simulate(sc).df
    assert {"seat_ax", "seat_ay", "seat_az", "imu_ax", "imu_ay", "imu_az"} <= set(df.columns)
    f.write_text('duration_s = 0.02\n[base_points]\nseat = [0.3, 0.0]\n')
    with pytest.raises(ParameterError, match=r"s\.toml:3: base_points\.seat"):
        load_scenario(f)
    f.write_text('duration_s = 0.02\n[base_points]\nbase = [0.3, 0.0, 0.0]\n')
    with pytest.raises(ParameterError, match="base_ax"):
        load_scenario(f)


def test_a_result_folder_written_before_the_channels_gets_them_rebuilt_but_no_base_points(tmp_path, runs):
    """A folder without the derived channels (written before them) loads with them rebuilt from the
    state and the table (swmr.channels.channels_of_table) to 1e-12 of each column's scale (at least 1
    in its unit; measured: 6e-17 m on the contact points, 0 elsewhere), named in info["derived_on_load"];
    the base point's columns cannot be known and are absent, as they were."""
    sc, out = runs
    r = out["compiled"]
    derived = list(channel_columns(sc.robot.arm_names, "paper"))
    old = r.df.drop(columns=derived + ["seat_ax", "seat_ay", "seat_az"])
    folder = Result(r.t, r.q, r.v, r.a, old, r.params, "old", dict(r.info)).save(tmp_path / "old")
    back = Result.load(folder)
    assert back.info["derived_on_load"] == derived and "seat_ax" not in back.df.columns
    for c in derived:
        scale = max(float(np.abs(r.df[c]).max()), 1.0)
        np.testing.assert_allclose(back.df[c], r.df[c], rtol=0, atol=1e-12 * scale, err_msg=c)
    back = Result.load(r.save(tmp_path / "new"))  # a folder of today loads, the base point's columns too
    np.testing.assert_array_equal(back.df["seat_az"], r.df["seat_az"])
