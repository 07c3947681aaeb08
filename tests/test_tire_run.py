"""A run with tire traction end to end: its columns, its files, its memory estimate."""

from __future__ import annotations

import numpy as np
import pytest

from swmr import limits, standard_maneuvers
from swmr.channels import WHEEL_BLOCK
from swmr.result import Result, contract_columns, tire_columns
from swmr.simulate import TIRE_BLOCK, simulate


def test_a_tire_run_writes_and_reads_back_every_contract_column(tmp_path):
    """0.3 s of the fishhook: the table has every data-contract column of tire traction (named in
    the issue), finite; the folder saved reads back through the validating loader, equal."""
    sc = standard_maneuvers.fishhook(duration=0.3)
    result = simulate(sc)
    expected = contract_columns(sc.robot.arm_names, [a.n_joints for a in sc.robot.arms], "tire")
    assert list(result.df.columns) == list(expected)
    for w in ("FR", "FL", "BR", "BL"):
        for name in ("wheel_speed", "slip_ratio", "slip_angle", "tire_long", "tire_lat", "tire_normal",
                     "tire_Fx", "tire_Fy", "tire_Fz", "contact_x", "contact_y", "contact_z", "steer"):
            assert f"{name}_{w}" in result.df.columns
    assert "path_lateral_error" in result.df and "path_heading_error" in result.df
    numbers = result.df.drop(columns=["stab_edge"]).to_numpy(dtype=float)
    assert np.all(np.isfinite(numbers))
    # the tire force of the older columns is the normal force; contact points lie on the ground
    np.testing.assert_array_equal(result.df["tire_force_FR"], result.df["tire_normal_FR"])
    assert np.max(np.abs(result.df["contact_z_FR"])) <= 1e-9  # flat ground at z = 0; the search's tolerance
    folder = result.save(tmp_path / "fishhook")
    back = Result.load(folder)
    assert back.params == sc.robot
    np.testing.assert_array_equal(back.df[list(tire_columns())].to_numpy(), result.df[list(tire_columns())].to_numpy())


def test_the_memory_estimate_counts_the_tire_columns():
    """The floats one sample holds (swmr.limits.output_row_floats, which the scenario's memory
    check uses) equal what the simulation records for the tire robot: t, q, v, a, the per-wheel
    block, torques, wrenches, keeper, stability, the WHEEL_BLOCK values of the derived channels
    and the TIRE_BLOCK tire values."""
    sc = standard_maneuvers.brake(duration=0.05)
    result = simulate(sc)
    nq, nv = result.q.shape[1], result.v.shape[1]
    joints = sum(a.n_joints for a in sc.robot.arms)
    recorded = 1 + nq + 2 * nv + 16 + joints + 6 * len(sc.robot.arms) + 3 + 5 + WHEEL_BLOCK + TIRE_BLOCK
    assert limits.output_row_floats(nq, nv, joints, len(sc.robot.arms), tire=True) == recorded
    assert len(tire_columns()) == TIRE_BLOCK


@pytest.mark.slow
def test_model_b_refuses_tire_traction_and_verify_sim_runs_a_and_c(tmp_path):
    """The paper's analytical model (B) has the course keeper only: a tire scenario is refused
    naming robot.traction, and the three-model verification compares A with C alone."""
    import pytest

    from swmr.analytical import simulate_analytical
    from swmr.errors import ParameterError
    from swmr.verify.compare import run_verification

    sc = standard_maneuvers.brake(duration=0.1)
    with pytest.raises(ParameterError, match=r"^robot.traction = 'tire' must be \"paper\" for model B"):
        simulate_analytical(sc)
    table, verdict = run_verification(sc, tmp_path / "verify")
    assert set(table["model"]) == {"C"} and bool(verdict)
    assert "Model B (the paper's analytical model: its traction and swmr's own arms only) is not run" in (
        tmp_path / "verify" / "report.md").read_text()


def test_skid_steering_turns_the_robot_towards_the_path():
    """A skid-steered robot on a left circle turns left: a positive, growing yaw, the right wheels
    driving harder (the review's case, where a sign error turned it right and away). It cannot
    hold the 40 m circle: skidding a 4 m wheelbase round needs more yaw moment than the tires'
    friction leaves (measured: it drifts outwards, 0.4 m in 3 s)."""
    import dataclasses

    robot = dataclasses.replace(standard_maneuvers.tire_robot(), steering="skid")
    sc = standard_maneuvers.constant_radius(40.0, 3.0, 3.0, lead_in=3.0, duration=3.0, robot=robot)
    df = simulate(sc).df
    yaw = df["base_yaw"].to_numpy()
    assert yaw[-1] > 0.02 and yaw[-1] > yaw[-50] > yaw[-100] > 0.0  # measured 0.028 rad at 3 s
    turning = df[df["t"] > 1.5]
    assert (turning["tire_long_FR"] > turning["tire_long_FL"]).all()


def test_a_circle_tighter_than_the_steering_reaches_is_refused():
    """constant_radius refuses a radius below the tightest Ackermann turn, naming the field."""
    import pytest

    from swmr.errors import ParameterError

    with pytest.raises(ParameterError, match=r"^radius = 3.0 must be >= 7.547 m: the robot's tightest turn"):
        standard_maneuvers.constant_radius(3.0)


def test_a_tire_robot_on_a_slope_is_refused_with_the_reason():
    """A run starts with the slips at 0 (no friction force yet): on ground that is not level under
    the wheels the equilibrium is refused naming robot.traction and the slope, not left to fail."""
    import pytest

    from swmr.errors import EquilibriumNotFound
    from swmr.terrain import Heightmap

    x, y = np.linspace(-20.0, 40.0, 61), np.linspace(-10.0, 10.0, 21)
    X, _ = np.meshgrid(x, y, indexing="ij")
    sc = standard_maneuvers.straight(duration=0.1).replace(terrain=Heightmap(x, y, 0.05 * X))
    with pytest.raises(EquilibriumNotFound, match=r"robot.traction = 'tire' needs level ground .* slopes 2.86 deg along x"):
        simulate(sc)
