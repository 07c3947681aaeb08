"""The figures of ``swmr simulate`` (swmr.plots): joints named by role (ArmParams.joint_labels),
legends that hide no curve, the wrench frame in the titles, the suspension-travel and wheel-height
figures (their curves are the table's columns, their shading the contact flag's runs), and no
switch of the user's matplotlib backend on import."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from swmr.errors import ParameterError
from swmr.maneuver import Scenario
from swmr.params import PAPER, WHEEL_NAMES, ArmParams, JointType, is_prismatic, puma_arm, with_value
from swmr.params_io import params_from_dict, params_to_dict
from swmr.plots import (
    WRENCH_FRAME,
    lift_off_intervals,
    response_figures,
    suspension_travel_figure,
    wheel_height_figure,
    write_run_figures,
)
from swmr.scenario_file import load_scenario
from swmr.simulate import simulate

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
UR5 = (importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots") / "ur_description/urdf/ur5_robot.urdf")


# --- joint_labels ---------------------------------------------------------------------------------


def test_the_paper_arms_are_waist_shoulder_elbow():
    assert [a.labels for a in PAPER.arms] == [("waist", "shoulder", "elbow")] * 2
    assert puma_arm("x", (0.0, 0.0, 0.0)).labels == ("waist", "shoulder", "elbow")
    assert [a.joint_labels for a in PAPER.arms] == [None, None]  # not set: derived by .labels


@pytest.mark.parametrize("arm, labels", [
    (dict(link_masses=(1.0, 1.0), link_lengths=(1.0, 1.0)), ("joint1", "joint2")),  # 2 joints: no PUMA
    (dict(link_masses=(1.0,) * 3, link_lengths=(1.0,) * 3,  # a prismatic joint: no PUMA
          joint_types=("revolute", "prismatic", "revolute")), ("joint1", "joint2", "joint3")),
    (dict(link_masses=(1.0,) * 3, link_lengths=(1.0,) * 3,  # three parallel axes (a planar arm): no waist
          joint_axes=((0.0, 0.0, 1.0),) * 3), ("joint1", "joint2", "joint3")),
    (dict(link_masses=(1.0,) * 3, link_lengths=(1.0,) * 3,  # a PUMA with its shoulder about +x
          joint_axes=((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0))), ("waist", "shoulder", "elbow")),
])
def test_default_labels_of_other_arms(arm, labels):
    assert ArmParams(name="a", mount=(0.0, 0.0, 0.0), **arm).labels == labels


def test_the_default_labels_follow_a_replaced_arm():
    """The default is derived from the arm as it is, not frozen at construction: a replace() (or
    with_value) of the joint types relabels, and a 2-link arm made from the paper's 3-link one is
    not refused for the 3 default labels it never set. A label the user gave is kept."""
    arm = PAPER.arms[0]
    slider = dataclasses.replace(arm, joint_types=("prismatic", "revolute", "revolute"))
    assert slider.joint_labels is None and slider.labels == ("joint1", "joint2", "joint3")
    assert with_value(PAPER, "arms[0].joint_types", ("prismatic", "revolute", "revolute")).arms[0].labels == (
        "joint1", "joint2", "joint3")
    two = dataclasses.replace(arm, link_masses=(900.0, 600.0), link_lengths=(0.8, 3.0), link_radii=(0.2, 0.1),
                              joint_types=None, joint_axes=None, link_directions=None, home=None)
    assert two.labels == ("joint1", "joint2")
    named = dataclasses.replace(arm, joint_labels=("yaw", "lift", "reach"))
    assert dataclasses.replace(named, joint_types=("prismatic", "revolute", "revolute")).labels == (
        "yaw", "lift", "reach")
    with pytest.raises(ParameterError, match=r"arms\[0\]\.joint_labels\[1\].*not set: give the whole list"):
        with_value(PAPER, "arms[0].joint_labels[1]", "lift")
    assert with_value(PAPER, "arms[0].joint_labels", ["yaw", "lift", "reach"]).arms[0].labels == (
        "yaw", "lift", "reach")


@pytest.mark.parametrize("labels, field, why", [
    (("waist", "shoulder"), "joint_labels", "must have 3 entries, got 2"),
    (("waist", "", "elbow"), "joint_labels[1]", "must be a non-empty string"),
    (("waist", "  ", "elbow"), "joint_labels[1]", "must be a non-empty string"),
    (("waist", 2, "elbow"), "joint_labels[1]", "must be a non-empty string"),
    (("waist", "elbow", "elbow"), "joint_labels", "must be distinct: entries 1 and 2 are 'elbow'"),
    ("waist", "joint_labels", "must be a sequence"),
])
def test_bad_labels_are_refused_naming_the_entry(labels, field, why):
    with pytest.raises(ParameterError) as err:
        dataclasses.replace(PAPER.arms[0], joint_labels=labels)
    assert err.value.field == field and why in str(err.value)


def test_labels_round_trip_through_the_params_files_and_old_files_load():
    arm = dataclasses.replace(PAPER.arms[0], joint_labels=("yaw", "lift", "reach"))
    robot = dataclasses.replace(PAPER, arms=(arm, PAPER.arms[1]))
    data = json.loads(json.dumps(params_to_dict(robot)))  # as robot.json stores it
    assert data["arms"][0]["joint_labels"] == ["yaw", "lift", "reach"]
    assert data["arms"][1]["joint_labels"] is None  # not set: written as not set, the default derived on load
    assert params_from_dict(data) == robot
    assert params_from_dict(data).arms[1].labels == ("waist", "shoulder", "elbow")
    for a in data["arms"]:  # a file written before joint_labels existed
        del a["joint_labels"]
    assert [a.labels for a in params_from_dict(data).arms] == [("waist", "shoulder", "elbow")] * 2


def test_labels_in_a_scenario_file_and_a_urdf_arm_default(tmp_path):
    """``joint_labels`` of a ``[[robot.arms]]`` table, for swmr's own arm and a URDF one; the URDF
    arm's default is the file's joint names (ur5_robot.urdf's, proximal first)."""
    path = tmp_path / "s.toml"
    path.write_text(
        '[[robot.arms]]\nname = "armP"\nmount = [-1.5, -0.9, 0.5]\nlink_masses = [900.0, 600.0]\n'
        'link_lengths = [0.8, 3.0]\njoint_labels = ["turret", "boom"]\n'
        f'[[robot.arms]]\nname = "ur5"\nurdf = "{UR5}"\nroot = "base_link"\ntip = "tool0"\nmount = [1.0, 0.0, 0.5]\n')
    armP, ur5 = load_scenario(path).robot.arms
    assert armP.labels == ("turret", "boom")
    assert ur5.joint_labels is None and ur5.labels == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                                       "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    # the default follows the chain: cut at the forearm, the arm has the first three joints
    assert dataclasses.replace(ur5, tip="forearm_link", home=None).labels == (
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")
    assert dataclasses.replace(ur5, name="other").labels == ur5.labels  # the file's names, whatever the prefix
    assert params_from_dict(params_to_dict(load_scenario(path).robot)).arms == (armP, ur5)
    path.write_text(path.read_text().replace('joint_labels = ["turret", "boom"]', 'joint_labels = ["turret"]'))
    with pytest.raises(ParameterError, match=r"arms\[0\]\.joint_labels"):
        load_scenario(path)


# --- the response figures -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_run(paper_robot):
    """0.3 s of the paper's run (30 output samples), the compiled engine."""
    return simulate(Scenario.paper(), duration=0.3, robot=paper_robot)


@pytest.fixture(scope="module")
def figures(paper_run):
    labels = {a.name: a.labels for a in PAPER.arms}
    return response_figures(paper_run.df, PAPER.arm_names, labels)


def _legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    return [] if legend is None else [t.get_text() for t in legend.get_texts()]


def test_arm_legends_name_the_joints_by_role(figures):
    axes = figures["arms.png"].axes
    for arm in PAPER.arm_names:
        for what in ("joint angles", "joint torques"):
            (ax,) = [a for a in axes if a.get_title() == f"{arm} {what}"]
            assert _legend_texts(ax) == [f"{arm} waist", f"{arm} shoulder", f"{arm} elbow"]


def test_arm_curves_are_the_joint_columns_by_label(paper_run, figures):
    """Each labelled curve is its own column: ``armR shoulder`` is ``armR_q2`` [deg] and
    ``armR_tau2`` [kN m] (exact: the same numpy conversion of the same floats)."""
    df = paper_run.df
    axes = {a.get_title(): a for a in figures["arms.png"].axes}
    for arm in PAPER.arm_names:
        for j, label in enumerate(("waist", "shoulder", "elbow")):
            (q,) = [ln for ln in axes[f"{arm} joint angles"].get_lines() if ln.get_label() == f"{arm} {label}"]
            (tau,) = [ln for ln in axes[f"{arm} joint torques"].get_lines() if ln.get_label() == f"{arm} {label}"]
            np.testing.assert_array_equal(q.get_ydata(), np.degrees(df[f"{arm}_q{j + 1}"].to_numpy()))
            np.testing.assert_array_equal(tau.get_ydata(), df[f"{arm}_tau{j + 1}"].to_numpy() / 1e3)


@pytest.mark.slow  # renders 4 figures: about 1 s
def test_legends_are_outside_the_axes_and_inside_the_figure(figures):
    """No legend overlaps its axes (so it hides no curve), and none is cut off by the figure's edge:
    the rendered bounding boxes, in pixels."""
    n = 0
    for name, fig in figures.items():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is None:
                continue
            n += 1
            box, frame = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
            assert box.x0 >= frame.x1, (name, ax.get_title())
            assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1
    assert n == 2 + 4 + 4  # wheel forces 2, arms 2 x 2, wrench 2 x 2


def test_wrench_titles_name_the_frame(figures):
    fig = figures["interaction_wrench.png"]
    assert WRENCH_FRAME == "world frame, at joint 1"  # README: world frame, about joint 1
    assert WRENCH_FRAME in fig.get_suptitle()
    titles = [a.get_title() for a in fig.axes]
    assert len(titles) == 4 and all(WRENCH_FRAME in t for t in titles)


# --- suspension travel, wheel height ---------------------------------------------------------------


@pytest.mark.slow  # writes the 8 PNG files: 2-5 s
def test_simulate_writes_the_new_figures(paper_run, tmp_path):
    paths = write_run_figures(paper_run.df, Scenario.paper(), tmp_path, paper_run.info)
    names = {p.name for p in paths}
    assert {"suspension_travel.png", "wheel_height.png", "arms.png", "interaction_wrench.png"} <= names
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


@pytest.mark.slow  # writes 7 PNG files: about 2 s
def test_a_terrain_that_cannot_be_drawn_is_one_note_and_the_other_figures_are_written(paper_run, tmp_path):
    """A terrain figure that fails (a heightmap smaller than the plotted range, say) is skipped with
    one line to ``note`` (the CLI's stderr); the run's other figures are written."""
    from types import SimpleNamespace

    from swmr.errors import SwmrError

    class Unplottable:
        def height(self, x, y):
            raise SwmrError("x = 12 m is off the heightmap")

    notes = []
    scenario = SimpleNamespace(robot=PAPER, terrain=Unplottable())
    paths = write_run_figures(paper_run.df, scenario, tmp_path, paper_run.info, note=notes.append)
    assert notes == ["terrain figure skipped: x = 12 m is off the heightmap"]
    assert "terrain.png" not in {p.name for p in paths} and len(paths) == 7


def test_suspension_travel_curves_are_the_columns(paper_run):
    df = paper_run.df
    fig = suspension_travel_figure(df, PAPER.suspension_stroke)
    assert len(fig.axes) == 4
    for ax, w in zip(fig.axes, WHEEL_NAMES):
        (line,) = [ln for ln in ax.get_lines() if ln.get_label() == f"susp_travel_{w}"]
        np.testing.assert_array_equal(line.get_xdata(), df["t"].to_numpy())
        np.testing.assert_array_equal(line.get_ydata(), df[f"susp_travel_{w}"].to_numpy())
        assert ax.get_title().startswith(f"{w} suspension travel") and "stroke 0.5 m" in ax.get_title()


def test_wheel_height_curves_are_the_columns(paper_run):
    df = paper_run.df
    r = PAPER.wheel.radius
    fig = wheel_height_figure(df, r)
    for ax, w in zip(fig.axes, WHEEL_NAMES):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        np.testing.assert_array_equal(lines[f"wheel_z_{w} (centre)"].get_ydata(), df[f"wheel_z_{w}"].to_numpy())
        np.testing.assert_array_equal(lines[f"terrain_{w}"].get_ydata(), df[f"terrain_{w}"].to_numpy())
        np.testing.assert_array_equal(lines["wheel bottom"].get_ydata(), df[f"wheel_z_{w}"].to_numpy() - r)


def _spans(ax, gid: str) -> list[list[float]]:
    """The x extents [s] of the axes' shading patches with gid ``gid``, in time order."""
    return sorted([p.get_x(), p.get_x() + p.get_width()] for p in ax.patches if p.get_gid() == gid)


def _zero_runs(t: np.ndarray, flag: np.ndarray) -> list[list[float]]:
    """The intervals where ``flag`` is 0, counted sample by sample: from the first 0 to the next 1
    (or the last sample). Independent of swmr.checks.intervals."""
    out, start = [], None
    for k, f in enumerate(flag):
        if f == 0.0 and start is None:
            start = k
        elif f == 1.0 and start is not None:
            out.append([t[start], t[k]])
            start = None
    if start is not None:
        out.append([t[start], t[-1]])
    return out


def test_wheel_height_shading_on_a_synthetic_table():
    """Shading from the contact flag alone: a wheel in the air at samples 2-3 and from 7 to the end."""
    t = np.arange(10) * 0.1
    df = pd.DataFrame({"t": t})
    for w in WHEEL_NAMES:
        df[f"wheel_z_{w}"], df[f"terrain_{w}"], df[f"contact_{w}"] = 0.5 + 0.01 * t, 0.0 * t, 1.0
    df["contact_BL"] = [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    fig = wheel_height_figure(df)
    bl = fig.axes[WHEEL_NAMES.index("BL")]
    assert _spans(bl, "lift-off BL") == [[t[2], t[4]], [t[7], t[9]]]
    assert _spans(bl, "contact BL") == [[t[0], t[2]], [t[4], t[7]]]
    assert _spans(fig.axes[0], "lift-off FR") == [] and _spans(fig.axes[0], "contact FR") == [[t[0], t[9]]]
    assert "2 lift-off(s), 0.4 s in the air" in bl.get_title()


def test_wheel_height_shades_nothing_at_a_diverged_last_row():
    """A diverged run's last row is NaN: it is neither in contact nor in the air, so no false
    lift-off is shaded at the end; the wheel in contact up to it is shaded green up to that row's
    time (the last known state lasts to the next sample), and one that lifted off before it stays
    in the air to the end."""
    t = np.arange(6) * 0.1
    df = pd.DataFrame({"t": t})
    for w in WHEEL_NAMES:
        df[f"wheel_z_{w}"], df[f"terrain_{w}"], df[f"contact_{w}"] = 0.5 + 0.01 * t, 0.0 * t, 1.0
        df.loc[5, [f"wheel_z_{w}", f"terrain_{w}", f"contact_{w}"]] = np.nan
    df["contact_BL"] = [1.0, 1.0, 1.0, 0.0, 0.0, np.nan]
    fig = wheel_height_figure(df, PAPER.wheel.radius)
    for ax, w in zip(fig.axes, WHEEL_NAMES):
        if w == "BL":
            assert _spans(ax, "lift-off BL") == [[t[3], t[5]]] and _spans(ax, "contact BL") == [[t[0], t[3]]]
        else:
            assert _spans(ax, f"lift-off {w}") == [] and _spans(ax, f"contact {w}") == [[t[0], t[5]]]
            assert "0 lift-off(s), 0 s in the air" in ax.get_title()


@pytest.mark.slow  # 7 s of the tip-over scenario: about 1 s
def test_lift_off_shading_is_where_the_contact_flag_is_zero(paper_robot):
    """scenarios/tipover.toml up to 7 s: BR lifts off and lands again (6.29 to 6.56 s), FL and BL
    lift off for good (from 6.63 and 6.58 s). Each wheel's red spans are exactly the runs of
    ``contact_W == 0``; FR never leaves the ground."""
    run = simulate(load_scenario(SCENARIOS / "tipover.toml"), duration=7.0, robot=paper_robot)
    df = run.df
    t = df["t"].to_numpy()
    # stability.png's default shading (from the table) is the wheel_lift_off check's, to the bit
    (check,) = [c for c in run.info["checks"] if c["name"] == "wheel_lift_off"]
    assert lift_off_intervals(df) == check["intervals"]
    fig = wheel_height_figure(df, PAPER.wheel.radius)
    found = {}
    for ax, w in zip(fig.axes, WHEEL_NAMES):
        expected = _zero_runs(t, df[f"contact_{w}"].to_numpy())
        assert _spans(ax, f"lift-off {w}") == expected
        found[w] = expected
    assert found["FR"] == [] and len(found["BR"]) == 1 and found["BR"][0][1] < t[-1]
    assert found["FL"] and found["BL"] and found["FL"][-1][1] == found["BL"][-1][1] == t[-1]


# --- the user's backend ---------------------------------------------------------------------------


@pytest.mark.slow  # a subprocess importing swmr
def test_importing_swmr_leaves_the_matplotlib_backend_alone(tmp_path):
    """With the svg backend chosen (as a notebook chooses its own), importing swmr and its figure
    modules and writing a figure leaves the backend svg, and never imports pyplot."""
    code = (
        "import sys, matplotlib\n"
        "import swmr, swmr.plots, swmr.sweep_report, swmr.cli.simulate_cmd\n"
        "from swmr.plots import new_figure, save_figure\n"
        "fig = new_figure(2, 2); fig.subplots().plot([0, 1])\n"
        f"save_figure(fig, {str(tmp_path / 'x.png')!r})\n"
        "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)\n"
    )
    env = {"MPLBACKEND": "svg", "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["svg", "False"]
    assert (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # parses every module of the package: about 0.8 s
def test_no_module_switches_the_backend_or_uses_pyplot():
    """Every figure of the package (simulate's, the tilt table's, verify's, the sweep report's) is
    built on its own canvas (swmr.plots.new_figure): no module calls matplotlib.use or imports pyplot,
    whose global state is the user's."""
    import ast

    import swmr

    offenders = []
    for path in sorted(Path(swmr.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use"
                  and isinstance(node.func.value, ast.Name) and node.func.value.id == "matplotlib"):
                names = ["matplotlib.use"]
            offenders += [f"{path.name}:{node.lineno} {n}" for n in names
                          if n in ("matplotlib.pyplot", "matplotlib.use")]
    assert offenders == []


def test_a_prismatic_joint_is_drawn_in_metres_and_kilonewtons(paper_run):
    """A slide's value is metres, not radians to turn into degrees, and its effort a force [kN]:
    the curve is the column itself (m) and the column / 1e3 (kN), marked so in its legend entry; the
    revolute joints beside it stay in deg and kN m."""
    slider = dataclasses.replace(PAPER.arms[0], joint_types=(JointType.REVOLUTE, JointType.PRISMATIC,
                                                              JointType.REVOLUTE))
    slides = tuple(map(is_prismatic, slider.joint_types))
    assert slides == (False, True, False)
    df = paper_run.df
    arm = slider.name
    fig = response_figures(df, [arm], {arm: slider.labels}, {arm: slides})["arms.png"]
    axes = {a.get_title(): a for a in fig.axes}
    lines = {ln.get_label(): ln for ln in axes[f"{arm} joint values"].get_lines()}
    np.testing.assert_array_equal(lines[f"{arm} joint2 [m]"].get_ydata(), df[f"{arm}_q2"].to_numpy())
    np.testing.assert_array_equal(lines[f"{arm} joint1"].get_ydata(), np.degrees(df[f"{arm}_q1"].to_numpy()))
    forces = {ln.get_label(): ln for ln in axes[f"{arm} joint torques and forces"].get_lines()}
    np.testing.assert_array_equal(forces[f"{arm} joint2 [kN]"].get_ydata(), df[f"{arm}_tau2"].to_numpy() / 1e3)
    with pytest.raises(ValueError, match=r"prismatic\['armR'\] has 2 entries for the 3 joints"):
        response_figures(df, [arm], None, {arm: (False, True)})
