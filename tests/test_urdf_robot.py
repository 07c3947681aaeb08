"""Robots with arms from URDF files, through the whole of swmr: model, simulation, closed form,
data contract, scenario files."""

from __future__ import annotations

import dataclasses
import math
import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario
from swmr.model import build_robot, write_urdf
from swmr.params import PAPER
from swmr.simulate import simulate
from swmr.urdf_arm import ArmSpec
from swmr.verify.wrench import check_random_states, verdict

ROBOTS = Path(str(importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots")))
UR5 = ROBOTS / "ur_description/urdf/ur5_robot.urdf"
PANDA = ROBOTS / "panda_description/urdf/panda.urdf"


def _paper_through_urdf(tmp_path) -> tuple:
    """The paper's robot written to a URDF file, its two arms read back from it as ArmSpecs."""
    path = write_urdf(PAPER, tmp_path / "paper.urdf")
    arms = tuple(
        ArmSpec.from_urdf(path, root=f"{a.name}_mount", tip=f"{a.name}_tip", mount=a.mount, mount_rpy=a.mount_rpy,
                          name=a.name, home=a.home)
        for a in PAPER.arms
    )
    return dataclasses.replace(PAPER, arms=arms)


def test_the_paper_robot_through_its_own_urdf_simulates_the_same(tmp_path):
    """Round trip: PAPER written to a URDF, its arms loaded back through the URDF path, simulates the
    paper manoeuvre (first 3 s, the arms lifting from 2 s) with every contract column equal to the
    PAPER path's to 1e-12 (the same model up to the joints' names; columns are matched by name)."""
    params = _paper_through_urdf(tmp_path)
    paper = Scenario.paper().replace(duration=3.0)
    maneuver = Maneuver(arms=dict(paper.maneuver.arms), speed=paper.maneuver.speed, keeper=paper.maneuver.keeper)
    ref = simulate(paper)
    res = simulate(paper.replace(robot=params, maneuver=maneuver))
    assert list(res.df.columns) == list(ref.df.columns)
    for c in ref.df.columns:
        if c == "stab_edge":
            assert (res.df[c] == ref.df[c]).all()
            continue
        a, b = ref.df[c].to_numpy(float), res.df[c].to_numpy(float)
        scale = max(1.0, float(np.max(np.abs(a))))
        # the same model assembled from the same numbers: round-off of reordered sums at most
        assert np.max(np.abs(a - b)) <= 1e-12 * scale, c


def _ur5_and_panda():
    ur5 = ArmSpec.from_urdf(UR5, root="base_link", tip="tool0", mount=(-1.5, -0.9, 0.5), name="ur5")
    panda = ArmSpec.from_urdf(PANDA, root="panda_link0", tip="panda_link8", mount=(-1.5, 0.9, 0.5), name="panda")
    return dataclasses.replace(PAPER, arms=(ur5, panda))


def test_ur5_and_panda_on_the_paper_base_match_their_files():
    """example-robot-data's UR5 and Panda on the paper's base: the model's arm joints, masses and tip
    poses (relative to the mount) equal Pinocchio on each file alone, at random joint values."""
    params = _ur5_and_panda()
    robot = build_robot(params)
    rng = np.random.default_rng(3)
    for spec, path in zip(params.arms, (UR5, PANDA)):
        alone = pin.buildModelFromUrdf(str(path))
        ref = robot.arms[spec.name]
        assert [j.name for j in ref.joints] == list(spec.joint_names) and len(ref.joints) == spec.n_joints
        data_a, data = alone.createData(), robot.model.createData()
        for _ in range(5):
            qa = pin.randomConfiguration(alone)
            q = robot.home_configuration()
            names = [n[len(spec.name) + 1:] for n in spec.joint_names]
            for j, n in zip(ref.joints, names):
                q[j.idx_q] = qa[alone.idx_qs[alone.getJointId(n)]]
            pin.framesForwardKinematics(alone, data_a, qa)
            pin.framesForwardKinematics(robot.model, data, q)
            root_a = data_a.oMf[alone.getFrameId(spec.root)]
            tip_a = data_a.oMf[alone.getFrameId(spec.tip)]
            mount, tip = data.oMf[ref.mount_frame_id], data.oMf[ref.tip_frame_id]
            rel_a, rel = root_a.actInv(tip_a), mount.actInv(tip)
            # the same kinematic chain in two models: round-off
            np.testing.assert_allclose(rel.translation, rel_a.translation, atol=1e-12)
            np.testing.assert_allclose(rel.rotation, rel_a.rotation, atol=1e-12)
        assert spec.total_mass > 0.0
    assert robot.total_mass == pytest.approx(PAPER.base.mass + 4 * PAPER.wheel.mass
                                             + sum(a.total_mass for a in params.arms), rel=1e-12)


def test_ur5_and_panda_closed_form_equals_rnea_and_a_run_completes():
    """The paper's closed-form wrench at each URDF arm (geometry from the Pinocchio model) equals
    Pinocchio's RNEA joint forces at 200 random states (1e-9 relative, as for the paper's arms), and
    3 s of the paper's terrain with both arms moving complete with their columns."""
    params = _ur5_and_panda()
    robot = build_robot(params)
    table = check_random_states(robot, 200, seed=8)
    passed, worst = verdict(table, 1e-9)  # the closed form is exact: round-off of ~1e3 N m terms
    assert passed, worst
    moves = {"ur5": (0.5, -0.8, 0.9, 0.0, 0.3, 0.0), "panda": (0.3, 0.4, 0.0, -1.2, 0.0, 1.0, 0.0)}
    trajectories = {
        a.name: QuinticTrajectory(times=(0.5, 2.5), positions=(a.home, tuple(np.add(a.home, moves[a.name]))))
        for a in params.arms
    }
    sc = Scenario.paper().replace(robot=params, duration=3.0, maneuver=Maneuver(arms=trajectories))
    res = simulate(sc)
    assert res.info["status"] == "ok"
    for c in ("ur5_q6", "ur5_tau6", "panda_q7", "panda_tau7", "ur5_f1_z", "panda_n1_x"):
        assert c in res.df and np.all(np.isfinite(res.df[c]))


def test_the_ur5_panda_scenario_file_loads_and_runs(tmp_path):
    """scenarios/ur5_panda.toml: two arms from example-robot-data (package:// paths) on the paper's
    base; a relative urdf path is relative to the scenario file; 0.5 s run with the arms' columns."""
    from swmr.scenario_file import load_scenario

    sc = load_scenario(Path(__file__).parents[1] / "scenarios" / "ur5_panda.toml")
    assert [a.name for a in sc.robot.arms] == ["ur5", "panda"]
    assert [a.n_joints for a in sc.robot.arms] == [6, 7] and Path(sc.robot.arms[0].urdf) == UR5.resolve()
    res = simulate(sc, duration=0.5)
    assert res.info["status"] == "ok" and "panda_tau7" in res.df and "ur5_n1_z" in res.df
    here = Path(__file__).parent / "urdf" / "fixed_middle.urdf"
    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / "mine.urdf").write_text(here.read_text())
    (tmp_path / "s.toml").write_text(
        'name = "mine"\nduration_s = 0.1\n[robot]\n[[robot.arms]]\nname = "mine"\nurdf = "arms/mine.urdf"\n'
        'root = "root_link"\ntip = "tip"\nmount = [0.0, 0.0, 0.5]\n')
    mine = load_scenario(tmp_path / "s.toml")
    assert Path(mine.robot.arms[0].urdf) == (tmp_path / "arms" / "mine.urdf").resolve()


@pytest.mark.slow
def test_urdf_arms_torque_driven_and_verified_against_mujoco(tmp_path):
    """The UR5 + Panda scenario, torque-driven (computed torque through ABA) for 1 s, completes; and the
    three-model verification (A and C: model B has swmr's own arms only) agrees over 1 s, the arms'
    wrenches and torques within the gate as for the paper's robot (measured over 3 s: nRMS <= 4.2e-5 on
    the wrenches, 3.5e-4 on the tire forces at 5 ms)."""
    from swmr.scenario_file import load_scenario
    from swmr.verify.compare import run_verification

    sc = load_scenario(Path(__file__).parents[1] / "scenarios" / "ur5_panda.toml")
    res = simulate(sc.replace(prescribed_arms=False), duration=1.0)
    assert res.info["status"] == "ok" and np.all(np.isfinite(res.df["panda_tau4"]))
    table, verdict_ = run_verification(sc, tmp_path / "v", duration=1.0)
    assert bool(verdict_) and set(table["model"]) == {"C"}
    wrench = table[table["channel"].str.contains("_f1_|_n1_")]
    assert len(wrench) and wrench["nrms_diff"].max() < 1e-3


TIAGO = ROBOTS / "tiago_description/robots/tiago.urdf"


@pytest.mark.slow
def test_tiago_whole_robot_from_its_urdf_drives_the_paper_manoeuvre():
    """scenarios/tiago.toml: Tiago's base and arm from its one URDF (wheels and suspension from the
    TOML). The base and the arm carry every link of the file once (masses sum to Pinocchio's on the
    file); the arm is mounted where the file puts it; it drives over the paper's (scaled) terrain with
    the arm moving, and the wrench at its arm base equals the paper's closed form at every sample."""
    from swmr.scenario_file import load_scenario
    from swmr.verify.wrench import check_trajectory

    sc = load_scenario(Path(__file__).parents[1] / "scenarios" / "tiago.toml")
    base, (arm,) = sc.robot.base, sc.robot.arms
    alone = pin.buildModelFromUrdf(str(TIAGO))
    file_mass = sum(inertia.mass for inertia in alone.inertias)
    assert base.mass + arm.total_mass == pytest.approx(file_mass, rel=1e-12)  # every link once
    assert arm.n_joints == 7 and any("torso_lift_joint" in n for n in base.notes)
    # the arm's root where the file puts it: at neutral, relative to base_footprint
    data = alone.createData()
    pin.framesForwardKinematics(alone, data, pin.neutral(alone))
    root = data.oMf[alone.getFrameId("torso_lift_link")]
    np.testing.assert_allclose(np.array(arm.mount) + np.array(base.com), root.translation, atol=1e-12)
    res = simulate(sc)
    assert res.info["status"] == "ok" and res.df["base_z"].max() - res.df["base_z"].min() > 0.02  # over the rise
    robot = build_robot(sc.robot)
    table = check_trajectory(robot, res.q, res.v, res.a)
    passed, worst = verdict(table, 1e-9)  # exact closed form: round-off
    assert passed, worst


def test_the_combined_urdf_references_the_meshes_and_rebuilds_the_same_model(tmp_path):
    """swmr model --urdf of a robot with URDF arms (and of Tiago's whole robot): the file written
    references every visual mesh by an existing absolute path, and Pinocchio on it gives the model
    swmr builds (DOF, masses)."""
    from swmr.scenario_file import load_scenario

    for params in (_ur5_and_panda(), load_scenario(Path(__file__).parents[1] / "scenarios" / "tiago.toml").robot):
        path = write_urdf(params, tmp_path / f"{params.name}.urdf")
        text = path.read_text()
        meshes = [m.split('"')[1] for m in text.split("filename=")[1:]]
        assert meshes and all(Path(m).is_absolute() and Path(m).is_file() for m in meshes)
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        ref = build_robot(params).model
        assert (model.nq, model.nv) == (ref.nq, ref.nv)
        np.testing.assert_allclose([i.mass for i in model.inertias], [i.mass for i in ref.inertias], rtol=1e-12)


def test_a_urdf_arm_past_its_velocity_or_effort_limit_is_warned():
    """The UR5's URDF velocity limits (3.15 rad/s) are kept and checked: a 0.3 s swing of its
    shoulder through 2 rad peaks at 1.875 x 2 / 0.3 = 12.5 rad/s, and the joint_rates check warns,
    naming the joint; the slow Panda reach of the scenario file stays within its limits."""
    from swmr.scenario_file import load_scenario

    params = _ur5_and_panda()
    ur5 = params.arms[0]
    fast = QuinticTrajectory(times=(0.2, 0.5), positions=(ur5.home, tuple(np.add(ur5.home, (0.0, -2.0, 0.0, 0.0, 0.0, 0.0)))))
    res = simulate(Scenario.paper().replace(robot=params, duration=0.6, maneuver=Maneuver(arms={"ur5": fast})))
    entry = next(c for c in res.info["checks"] if c["name"] == "joint_rates")
    assert not entry["ok"] and entry["value"] == pytest.approx(12.5 / 3.15, rel=0.01) and "ur5_shoulder_lift_joint" in entry["detail"]
    calm = simulate(load_scenario(Path(__file__).parents[1] / "scenarios" / "ur5_panda.toml"), duration=1.0)
    assert next(c for c in calm.info["checks"] if c["name"] == "joint_rates")["ok"]


def _arm_file(tmp_path, name: str, *, axis="0 0 1", inertia="0.01 0.01 0.01", limit='effort="10" velocity="2"') -> Path:
    """A one-joint arm URDF with the given axis, principal moments and limit attributes."""
    ixx, iyy, izz = inertia.split()
    path = tmp_path / f"{name}.urdf"
    path.write_text(f"""<?xml version="1.0"?>
<robot name="{name}">
  <link name="root_link"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="root_link"/><child link="l1"/><axis xyz="{axis}"/>
    <limit lower="-1" upper="1" {limit}/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>
</robot>""")
    return path


def test_urdf_arm_mistakes_the_review_found_are_refused_by_name(tmp_path):
    """A zero joint axis, principal moments that no rigid body has, two arms owning one link, and
    names that meet swmr's own are refused naming the joint, link or arm; a CAD exporter's limits of
    0 mean 'none given' (not a locked joint, not a division by zero)."""
    from swmr.errors import InputFileError, ParameterError

    with pytest.raises(InputFileError, match=r"zero_axis.urdf: joint 'j1': axis \[0.0, 0.0, 0.0\] must be a non-zero"):
        ArmSpec.from_urdf(_arm_file(tmp_path, "zero_axis", axis="0 0 0"), root="root_link", tip="l1", mount=(0, 0, 0.5))
    with pytest.raises(InputFileError, match=r"triangle.urdf: link 'l1': principal moments .* break the triangle"):
        ArmSpec.from_urdf(_arm_file(tmp_path, "triangle", inertia="1 1 5"), root="root_link", tip="l1", mount=(0, 0, 0.5))
    cad = ArmSpec.from_urdf(_arm_file(tmp_path, "cad", limit='effort="0" velocity="0"'), root="root_link", tip="l1",
                            mount=(0, 0, 0.5), name="cad")
    assert cad.velocity_limits == (math.inf,) and cad.effort_limits == (math.inf,)
    res = simulate(Scenario.paper().replace(robot=dataclasses.replace(PAPER, arms=(cad,)), duration=0.05,
                                            maneuver=Maneuver()))
    assert next(c for c in res.info["checks"] if c["name"] == "joint_rates")["ok"]
    one = _arm_file(tmp_path, "one")
    a = ArmSpec.from_urdf(one, root="root_link", tip="l1", mount=(0, 0, 0.5), name="a")
    b = ArmSpec.from_urdf(one, root="root_link", tip="l1", mount=(0, 1, 0.5), name="b")
    dataclasses.replace(PAPER, arms=(a, b))  # one arm's file, two copies side by side: fine (prefixed names)
    from swmr.urdf_base import BaseSpec  # one whole robot whose two arms hang from one link: refused

    dual = BaseSpec(ROBOTS / "tiago_description/robots/tiago_dual.urdf", link="base_footprint",
                    arm_roots=("torso_lift_link",))
    left, right = (dual.arm("torso_lift_link", f"arm_{side}_7_link", name=side) for side in ("left", "right"))
    with pytest.raises(ParameterError, match=r"^arms\[1\].root = 'torso_lift_link' gives arm 'right' links that arm 'left'"):
        dataclasses.replace(PAPER, base=dual, arms=(left, right))
    wheel = ArmSpec.from_urdf(one, root="root_link", tip="l1", mount=(0, 0, 0.5), name="wheel")
    assert wheel.mount_link == "wheel_root_link"
    clash = _arm_file(tmp_path, "clash")
    clash.write_text(clash.read_text().replace('"l1"', '"FR"'))
    wheel_fr = ArmSpec.from_urdf(clash, root="root_link", tip="FR", mount=(0, 0, 0.5), name="wheel")
    with pytest.raises(ParameterError, match=r"^arms = 'wheel_FR' is the name of two links of the robot"):
        build_robot(dataclasses.replace(PAPER, arms=(wheel_fr,)))


def test_a_result_with_a_urdf_arm_reloads_and_refuses_a_changed_or_missing_file(tmp_path):
    """A result's robot.json records each URDF's SHA-256: the folder reloads equal while the file is
    as it was, and is refused naming robot.json when the file changed or is gone."""
    from swmr.errors import ResultFileError
    from swmr.result import Result

    here = Path(__file__).parent / "urdf" / "fixed_middle.urdf"
    mine = tmp_path / "mine.urdf"
    mine.write_text(here.read_text())
    arm = ArmSpec.from_urdf(mine, root="root_link", tip="tip", mount=(0.0, 0.0, 0.5), name="mine")
    assert len(arm.sha256) == 64
    res = simulate(Scenario.paper().replace(robot=dataclasses.replace(PAPER, arms=(arm,)), duration=0.05,
                                            maneuver=Maneuver()))
    folder = res.save(tmp_path / "res")
    assert Result.load(folder).params == res.params
    mine.write_text(here.read_text().replace('<mass value="1.5"/>', '<mass value="1.6"/>', 1))
    with pytest.raises(ResultFileError, match=r"robot.json: .*mine.urdf: has changed since it was recorded"):
        Result.load(folder)
    mine.unlink()
    with pytest.raises(ResultFileError, match=r"robot.json: names a file swmr cannot read"):
        Result.load(folder)


def test_view_of_a_result_whose_scenario_names_a_relative_urdf(tmp_path):
    """swmr simulate of a scenario with an arm at a relative urdf path, then swmr view of its folder:
    the page is written (the saved scenario copy gives the terrain alone; the robot comes from
    robot.json, whose URDF path is absolute)."""
    from click.testing import CliRunner

    from swmr.cli import main

    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / "mine.urdf").write_text((Path(__file__).parent / "urdf" / "fixed_middle.urdf").read_text())
    (tmp_path / "s.toml").write_text(
        'name = "mine"\nduration_s = 0.1\n[robot]\n[[robot.arms]]\nname = "mine"\nurdf = "arms/mine.urdf"\n'
        'root = "root_link"\ntip = "tip"\nmount = [0.0, 0.0, 0.5]\n')
    out = CliRunner().invoke(main, ["simulate", str(tmp_path / "s.toml"), "--no-plot", "--out", str(tmp_path / "res")])
    assert out.exit_code == 0, out.output
    page = CliRunner().invoke(main, ["view", str(tmp_path / "res"), "--html", str(tmp_path / "v.html")])
    assert page.exit_code == 0, page.output
    assert (tmp_path / "v.html").stat().st_size > 10_000


def test_a_whole_robot_locks_base_joints_where_the_file_says_and_refuses_a_base_table(tmp_path):
    """[robot] base_locked lifts Tiago's torso (the arm's mount rises by the lift); a [robot.base]
    table beside [robot] urdf is refused naming it (the base comes from the file)."""
    from swmr.errors import ParameterError
    from swmr.scenario_file import load_scenario

    text = (Path(__file__).parents[1] / "scenarios" / "tiago.toml").read_text()
    low = load_scenario(Path(__file__).parents[1] / "scenarios" / "tiago.toml").robot
    (tmp_path / "t.toml").write_text(text.replace('base_link = "base_footprint"',
                                                  'base_link = "base_footprint"\nbase_locked = {torso_lift_joint = 0.2}'))
    high = load_scenario(tmp_path / "t.toml").robot
    # the torso lift is a prismatic joint along z: 0.2 m up (the CM moves with nothing else: the torso
    # link is the arm's root, not the base's)
    assert high.arms[0].mount[2] - low.arms[0].mount[2] == pytest.approx(0.2, abs=1e-12)
    (tmp_path / "b.toml").write_text(text.replace("[robot.wheel]", "[robot.base]\nmass = 3.0\n\n[robot.wheel]"))
    with pytest.raises(ParameterError, match=r"robot.base = .* cannot be given with robot.urdf"):
        load_scenario(tmp_path / "b.toml")


def test_a_vehicle_urdf_with_its_own_suspensions_and_wheels(tmp_path):
    """Deliver 2(a): a URDF with prismatic suspension joints and wheels ([robot.urdf_wheels]). The base
    is the chassis and deck (45 kg); each wheel the 4 kg below its suspension joint, at the joint's
    child origin (one joint written along -z is taken); masses sum to the file's; the arm is mounted
    where the file puts it (its yaw 0.3 rad kept); a 1 s run over the paper's terrain completes and
    its arm wrench equals the closed form; a [robot.wheel] table beside it is refused."""
    from swmr.errors import ParameterError
    from swmr.scenario_file import load_scenario
    from swmr.verify.wrench import check_trajectory

    urdf = Path(__file__).parent / "urdf" / "vehicle.urdf"
    text = f"""name = "vehicle"
duration_s = 1.0
[robot]
urdf = "{urdf}"
[robot.urdf_wheels]
FR = "sfr"
FL = "sfl"
BR = "sbr"
BL = "sbl"
radius = 0.1
[robot.suspension]
stiffness = 2.0e4
damping = 400.0
[robot.tire]
stiffness = 1.0e5
[[robot.arms]]
name = "arm"
root = "arm_base"
tip = "a_tool"
[terrain]
kind = "paper"
[terrain.right]
rise = 0.05
[terrain.left]
rise = 0.03
[speed]
times_s = [0.0]
speeds_m_s = [2.0]
start_x = 10.0
"""
    (tmp_path / "v.toml").write_text(text)
    sc = load_scenario(tmp_path / "v.toml")
    robot, alone = sc.robot, pin.buildModelFromUrdf(str(urdf))
    assert robot.base.mass == pytest.approx(45.0, rel=1e-12) and robot.wheel.mass == pytest.approx(4.0, rel=1e-12)
    assert robot.total_mass == pytest.approx(sum(i.mass for i in alone.inertias), rel=1e-12)
    com = np.array(robot.base.com)
    np.testing.assert_allclose(robot.wheel.position("FL"), np.array([0.4, 0.3, -0.05]) - com, atol=1e-12)
    assert robot.arms[0].mount_rpy[2] == pytest.approx(0.3, abs=1e-12)
    res = simulate(sc)
    assert res.info["status"] == "ok"
    passed, worst = verdict(check_trajectory(build_robot(robot), res.q, res.v, res.a), 1e-9)
    assert passed, worst
    (tmp_path / "w.toml").write_text(text.replace("[robot.suspension]", "[robot.wheel]\nmass = 3.0\n[robot.suspension]"))
    with pytest.raises(ParameterError, match=r"robot.wheel = .* cannot be given with robot.urdf_wheels"):
        load_scenario(tmp_path / "w.toml")
