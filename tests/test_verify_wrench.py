"""swmr.verify.wrench (the closed form vs RNEA as a table) and ``swmr verify wrench``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner

import swmr
from swmr.arm_geometry import arm_geometry_from_params
from swmr.cli import main
from swmr.closed_form import arm_motion_from_pinocchio, arm_wrenches, base_motion_from_pinocchio
from swmr.errors import ParameterError, UnknownNameError
from swmr.verify import TOLERANCE, check_random_states, check_trajectory, compare_state, locate_arms, summarize, worst_case
from swmr.verify.wrench import COLUMNS, random_state

from tests.robots import ur5_panda_model


def test_table_layout(paper_robot, rng):
    """One row per arm, joint, quantity (f, n: 3 components; tau: 1): 2 arms x 3 joints x 7 rows."""
    model = paper_robot.model
    arms = locate_arms(model, [arm_geometry_from_params(a) for a in paper_robot.params.arms])
    q, v, a, ee = random_state(model, arms, rng, wrench_scale=1e4)
    table = compare_state(model, arms, q, v, a, ee_wrenches=ee, sample=7)
    assert list(table.columns) == COLUMNS
    assert len(table) == 2 * 3 * 7
    assert set(table["sample"]) == {7}
    assert set(table["quantity"]) == {"f", "n", "tau"}
    np.testing.assert_array_equal(table["abs_err"], np.abs(table["closed_form"] - table["pinocchio"]))
    # see swmr.verify.wrench: a correct closed form sits at a few eps of the scale
    assert table["rel_err"].max() < 1e-12


def test_random_states_pass_for_every_robot():
    """The packaged check passes (rel err << 1e-9) on the UR5 + Panda robot, end-effector wrenches included."""
    model, geoms = ur5_panda_model()
    table = check_random_states(model, 30, seed=3, geometries=geoms)
    summary = summarize(table)
    assert set(summary["arm"]) == {"ur5", "panda"}
    assert summary["max_rel_err"].max() < TOLERANCE
    assert worst_case(table)["rel_err"] == table["rel_err"].max()


def test_a_wrong_closed_form_is_caught(paper_robot):
    """The check can fail: one link 1 % heavier in the closed form only gives errors of order 1e-3."""
    model = paper_robot.model
    arm = paper_robot.params.arms[0]
    heavier = dataclasses.replace(arm, link_masses=(arm.link_masses[0], arm.link_masses[1] * 1.01, arm.link_masses[2]))
    table = check_random_states(model, 5, seed=1, geometries=[arm_geometry_from_params(heavier)])
    assert table["rel_err"].max() > 1e-3


def test_unknown_joint_is_refused(paper_robot):
    geom = arm_geometry_from_params(dataclasses.replace(paper_robot.params.arms[0], name="armX"))
    with pytest.raises(UnknownNameError, match="no joint 'armX_q1'"):
        locate_arms(paper_robot.model, [geom])


def test_trajectory_shapes_are_checked(paper_robot):
    with pytest.raises(ParameterError, match=r"v = \(2, 15\) must have shape \(2, 16\)"):
        check_trajectory(paper_robot, np.zeros((2, 17)), np.zeros((2, 15)), np.zeros((2, 16)))


# --- along a simulation -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_paper_run():
    """0.6 s of the paper scenario with the arms' lift moved to 0-0.5 s (the paper's is 2-6 s),
    so that the arms accelerate while the base bounces."""
    from swmr.maneuver import QuinticTrajectory, Scenario
    from swmr.simulate import simulate

    scenario = Scenario.paper()
    arms = {k: QuinticTrajectory(times=(0.0, 0.5), positions=tr.positions) for k, tr in scenario.maneuver.arms.items()}
    scenario = scenario.replace(maneuver=dataclasses.replace(scenario.maneuver, arms=arms), duration=0.6)
    return simulate(scenario)


def test_every_sample_of_a_simulation_agrees(short_paper_run):
    """Along the simulated paper manoeuvre every sample's f_e, n_e, tau_e agree to 1e-9."""
    res = short_paper_run
    robot = swmr.build_robot(res.params)
    assert np.abs(res.v[:, robot.arm_idx_v]).max() > 0.5  # the arms do move
    table = check_trajectory(robot, res.q, res.v, res.a)
    assert table["sample"].nunique() == len(res.t)
    assert table["rel_err"].max() < TOLERANCE


def test_recorded_interaction_wrench_is_the_closed_form(short_paper_run):
    """The simulator's data-contract columns A_f1_*, A_n1_*, A_tau* equal the closed form's
    W_1 and tau at every sample (same state, two independent computations: 1e-9 of the scale)."""
    res = short_paper_run
    robot = swmr.build_robot(res.params)
    df = res.df
    g = np.array([0.0, 0.0, -res.params.gravity])
    for k in range(len(res.t)):
        q, v, a = res.q[k], res.v[k], res.a[k]
        base = base_motion_from_pinocchio(q, v, a)
        for arm in res.params.arms:
            ref = robot.arms[arm.name]
            w = arm_wrenches(arm_geometry_from_params(arm), base, arm_motion_from_pinocchio(ref.idx_q, ref.idx_v, q, v, a), gravity=g)
            f1 = df.loc[k, [f"{arm.name}_f1_{c}" for c in "xyz"]].to_numpy(float)
            n1 = df.loc[k, [f"{arm.name}_n1_{c}" for c in "xyz"]].to_numpy(float)
            np.testing.assert_allclose(f1, w.f[0], rtol=0, atol=1e-9 * np.abs(w.f[0]).max())
            np.testing.assert_allclose(n1, w.n[0], rtol=0, atol=1e-9 * np.abs(w.n[0]).max())
            tau = df.loc[k, [f"{arm.name}_tau{j + 1}" for j in range(arm.n_joints)]].to_numpy(float)
            np.testing.assert_allclose(tau, w.tau, rtol=0, atol=1e-9 * np.abs(w.tau).max())


# --- the command line -------------------------------------------------------------------------


def test_cli_random_states():
    result = CliRunner().invoke(main, ["verify", "wrench", "--states", "5", "--seed", "2"])
    assert result.exit_code == 0, result.output
    assert "worst case: sample" in result.output and "OK" in result.output
    assert "armL_q3" in result.output


def test_cli_exits_non_zero_above_tolerance():
    result = CliRunner().invoke(main, ["verify", "wrench", "--states", "2", "--tolerance", "1e-30"])
    assert result.exit_code == 1
    assert "FAILED: above tolerance" in result.output


def test_cli_trajectory(short_paper_run, tmp_path):
    """``--trajectory DIR`` checks every sample of a saved result."""
    short_paper_run.save(tmp_path / "run")
    csv = tmp_path / "errors.csv"
    result = CliRunner().invoke(main, ["verify", "wrench", "--trajectory", str(tmp_path / "run"), "--csv", str(csv)])
    assert result.exit_code == 0, result.output
    import pandas as pd

    table = pd.read_csv(csv)
    assert table["sample"].nunique() == len(short_paper_run.t)
    assert table["rel_err"].max() < TOLERANCE
