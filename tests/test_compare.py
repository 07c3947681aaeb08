"""Comparison of whole simulations: alignment, metrics, report, the `swmr verify sim` gate."""

from __future__ import annotations

import copy
import re

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import swmr
from swmr import PAPER
from swmr.cli import main
from swmr.result import Result
from swmr.verify import compare
from swmr.verify.compare import (
    align,
    check_tolerances,
    compare_results,
    run_verification,
    shortened_paper_scenario,
    tolerance_of,
)


def _result(t, **cols) -> Result:
    df = pd.DataFrame({"t": t, **cols})
    n = len(t)
    return Result(t=np.asarray(t), q=np.zeros((n, 1)), v=np.zeros((n, 1)), a=np.zeros((n, 1)), df=df, params=PAPER)


def test_normalized_rms_by_hand():
    """A sine of amplitude 2 about 5 (variation RMS sqrt(2)) against the same plus 0.1:
    max abs 0.1, nRMS 0.1 / sqrt(2)."""
    t = np.linspace(0.0, 1.0, 1001)[:-1]
    x = 5.0 + 2.0 * np.sin(2 * np.pi * t)
    table = compare_results({"A": _result(t, base_z=x), "C": _result(t, base_z=x + 0.1)})
    row = table.set_index("channel").loc["base_z"]
    assert row["max_abs_diff"] == pytest.approx(0.1, rel=1e-12)
    assert row["nrms_diff"] == pytest.approx(0.1 / np.sqrt(2.0), rel=1e-9)
    assert row["tolerance"] == 0.01


def test_align_interpolates_onto_the_reference_times():
    """A result sampled twice as often, and longer, is interpolated onto the reference's times;
    a linear signal is reproduced exactly, so its difference is zero."""
    t_ref = np.arange(0.0, 1.0 + 1e-9, 0.1)
    t_fine = np.arange(0.0, 1.5 + 1e-9, 0.05)
    tables = align({"A": _result(t_ref, base_x=3 * t_ref), "C": _result(t_fine, base_x=3 * t_fine)})
    np.testing.assert_allclose(tables["C"]["t"], t_ref)
    np.testing.assert_allclose(tables["C"]["base_x"], 3 * t_ref, atol=1e-12)
    with pytest.raises(ValueError, match="at least two"):
        align({"A": _result(t_ref, base_x=t_ref)})


def test_tolerances_follow_the_issue():
    """1% on base z, roll, pitch and suspension forces, 2% on wrenches, no gate elsewhere."""
    assert tolerance_of("base_roll") == 0.01 and tolerance_of("susp_force_BL") == 0.01
    assert tolerance_of("armL_n1_z") == 0.02 and tolerance_of("armR_f1_x") == 0.02
    assert tolerance_of("base_yaw") is None and tolerance_of("tire_force_FR") is None


@pytest.fixture(scope="module")
def verification(tmp_path_factory):
    """`run_verification` on a 2 s shortened paper manoeuvre (terrain and arm lift both act)."""
    out = tmp_path_factory.mktemp("verify")
    table, passed = run_verification(shortened_paper_scenario(2.0, lift=(0.3, 1.8)), out)
    return out, table, passed


@pytest.mark.slow
def test_run_verification_passes_and_covers_the_channels(verification):
    """A, B and C all compared, per channel; A-C passes the gate."""
    _, table, passed = verification
    assert passed
    assert set(table["model"]) == {"B", "C"}
    for ch in ("base_z", "base_roll", "base_pitch", "base_yaw", "base_x", "tire_force_FL",
               "susp_force_BR", "armR_f1_y", "armL_n1_z", "armL_tau3"):
        assert (table["channel"] == ch).sum() == 2, ch


@pytest.mark.slow
def test_report_opens_with_the_table_and_embeds_the_figures(verification):
    """report.md: a title, then the table; every figure is named and embedded, and exists."""
    out, _, _ = verification
    text = (out / "report.md").read_text()
    lines = text.splitlines()
    assert lines[0].startswith("# ")
    assert lines[2].startswith("| channel | unit |") and lines[3].startswith("|---")
    figures = re.findall(r"!\[([^\]]+)\]\(([^)]+)\)", text)
    names = {f[1] for f in figures}
    assert {"base_motion.png", "suspension_forces.png", "tire_forces.png", "armR_interaction_wrench.png",
            "armL_joint_torques.png"} <= names
    for name in names:
        assert (out / name).stat().st_size > 10_000
        assert f"`{name}`" in text  # named in the list of figures too
    assert "PASSED" in text
    assert (out / "comparison.csv").exists()


@pytest.mark.slow
def test_the_yaw_caveat_of_model_b_is_flagged_on_the_real_run(verification):
    """On the shortened paper manoeuvre A's yaw varies by ~3.5e-5 rad against pitch's 2.5e-2 rad
    (0.14%, below the 1% of its peers): base_yaw is the one near-zero channel, B's nRMS of it
    (~0.6) is flagged in report.md with its absolute difference; no other channel is flagged."""
    out, table, _ = verification
    assert sorted(set(table.loc[table["near_zero"], "channel"])) == ["base_yaw"]
    yaw_b = table[(table["channel"] == "base_yaw") & (table["model"] == "B")].iloc[0]
    assert yaw_b["nrms_diff"] > 0.1  # large, and meaningless: the flag is what a reader needs
    flagged = [line for line in (out / "report.md").read_text().splitlines()
               if line.startswith("| `") and "near-zero signal: compare the absolute difference" in line]
    assert len(flagged) == 1 and flagged[0].startswith("| `base_yaw` |")
    assert f"max abs B {yaw_b['max_abs_diff']:.3g}" in flagged[0]


def _perturbed_c(original):
    """simulate_mujoco on a robot whose base is 1% heavier (a modelling error in C only)."""

    def fake(scenario, **kw):
        heavy = scenario.replace(robot=swmr.with_value(scenario.robot, "base.mass", 1.01 * 18_000.0))
        from swmr.dynamics import RobotDynamics
        from swmr.model import build_robot
        from swmr.simulate import static_equilibrium

        q, v = static_equilibrium(RobotDynamics(build_robot(scenario.robot), scenario), 0.0)
        return original(heavy, initial_state=(q, v), **kw)

    return fake


@pytest.mark.slow
def test_cli_passes_and_fails(tmp_path, monkeypatch):
    """`swmr verify sim --duration` exits 0 when A and C agree and 1 when C carries a 1% heavier
    base (B is replaced by a copy of A in the failing run, to keep the test quick)."""
    import swmr.analytical
    import swmr.crosscheck.mujoco as cm
    from swmr.simulate import simulate

    runner = CliRunner()
    ok = runner.invoke(main, ["verify", "sim", "--duration", "1.5", "--out", str(tmp_path / "ok")])
    assert ok.exit_code == 0, ok.output
    assert "OK: A and C agree" in ok.output
    progress = [line for line in ok.stderr.splitlines() if line.startswith("model ")]
    assert [line.split()[1] for line in progress] == ["A", "B", "C"], ok.stderr  # one line per model, in order
    assert all(re.search(r": running \.\.\. done in \d+\.\d s$", line) for line in progress), progress
    assert re.search(r"deciding channel: A vs C: \S+ nRMS .* vs tolerance .*: the gated channel closest to its tolerance", ok.output)
    assert (tmp_path / "ok" / "report.md").exists()

    monkeypatch.setattr(cm, "simulate_mujoco", _perturbed_c(cm.simulate_mujoco))
    monkeypatch.setattr(swmr.analytical, "simulate_analytical", lambda sc, **kw: copy.deepcopy(simulate(sc, **kw)))
    bad = runner.invoke(main, ["verify", "sim", "--duration", "2.5", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 1, bad.output
    assert "FAILED" in bad.output and "susp_force" in bad.output
    assert re.search(r"deciding channel: A vs C: susp_force_\w+ nRMS .*: above its tolerance", bad.output), bad.output
    assert "FAILED" in (tmp_path / "bad" / "report.md").read_text()


def test_check_tolerances_needs_gated_rows():
    """A table without the gated model's rows is an error, not a pass."""
    t = np.linspace(0, 1, 11)
    table = compare_results({"A": _result(t, base_z=t), "B": _result(t, base_z=t)})
    with pytest.raises(ValueError, match="no gated channels"):
        check_tolerances(table, model="C")
    assert compare.TOLERANCES["*_f1_*"] == 0.02


# --- honest verdicts: floors for still signals, NaN anywhere fails --------------------------


def _gated_pair(t, *, roll_noise=0.0, z_offset=0.0):
    """A (reference) and C with base_z moving (a sine) and base_roll, base_pitch held at zero."""
    z = 1.0 + 0.02 * np.sin(2 * np.pi * t)
    zero = np.zeros_like(t)
    noise = roll_noise * np.random.default_rng(5).standard_normal(len(t))
    a = _result(t, base_z=z, base_roll=zero, base_pitch=zero)
    c = _result(t, base_z=z + z_offset, base_roll=noise, base_pitch=zero)
    return {"A": a, "C": c}


def test_a_still_channel_with_round_off_passes_and_the_deciding_channel_is_named():
    """base_roll identically 0 in A, 1e-17 rad noise in C: its variation is 0, so without a floor
    nRMS would be inf (or 1e15 for a variation of 1e-32); with the 1e-6 rad floor it is ~1e-11
    and passes. The verdict names the deciding channel: base_z, offset by 0.1 mm (nRMS 7e-3,
    the gated channel closest to its 1% tolerance)."""
    t = np.linspace(0.0, 2.0, 201)
    table = compare_results(_gated_pair(t, roll_noise=1e-17, z_offset=1e-4))
    roll = table.set_index("channel").loc["base_roll"]
    assert roll["ref_variation_rms"] == 0.0 and roll["floor"] == 1e-6 and roll["scale"] == 1e-6
    assert roll["nrms_diff"] < 1e-10  # 1e-17 / 1e-6
    assert roll["nrms_diff"] == pytest.approx(roll["max_abs_diff"] / 1e-6, rel=1)  # RMS ~ max for noise
    verdict = compare.sim_verdict(table, model="C")
    assert verdict and verdict.passed
    assert (verdict.model, verdict.channel, verdict.tolerance) == ("C", "base_z", 0.01)
    assert verdict.value == pytest.approx(1e-4 / (0.02 / np.sqrt(2)), rel=1e-2)  # offset / RMS of the sine
    assert re.search(r"base_z nRMS 7\.\d+e-03 \(RMS difference over the reference's variation 0\.0141 m\) vs "
                     r"tolerance 1e-02: the gated channel closest to its tolerance", verdict.reason), verdict.reason


def test_a_still_channel_decides_by_its_floor_and_fails_when_the_difference_is_physical():
    """Only still channels: round-off passes, deciding channel base_roll judged against its floor;
    a 1e-7 rad offset (10% of the 1 urad floor) fails, and the reason says the floor was used."""
    t = np.linspace(0.0, 1.0, 101)
    zero = np.zeros_like(t)
    still = {"A": _result(t, base_roll=zero), "C": _result(t, base_roll=zero + 1e-17)}
    verdict = compare.sim_verdict(compare_results(still))
    assert verdict and verdict.channel == "base_roll" and "floor 1e-06 rad" in verdict.reason
    off = {"A": _result(t, base_roll=zero), "C": _result(t, base_roll=zero + 1e-7)}
    verdict = compare.sim_verdict(compare_results(off))
    assert not verdict and verdict.channel == "base_roll" and verdict.value == pytest.approx(0.1)
    assert "above its tolerance" in verdict.reason


def test_the_floor_leaves_moving_channels_unchanged():
    """A channel that moves (variation far above its floor) has exactly the nRMS of the formula
    without the floor."""
    t = np.linspace(0.0, 1.0, 1001)[:-1]
    x = 5.0 + 2.0 * np.sin(2 * np.pi * t)
    table = compare_results({"A": _result(t, base_z=x), "C": _result(t, base_z=x + 0.1)})
    row = table.set_index("channel").loc["base_z"]
    assert row["scale"] == row["ref_variation_rms"]  # exactly: the floor is not used
    assert row["nrms_diff"] == pytest.approx(0.1 / np.sqrt(2.0), rel=1e-9)  # as test_normalized_rms_by_hand


@pytest.mark.parametrize("model, channel", [("C", "base_z"), ("C", "base_yaw"), ("B", "tire_force_FL")])
def test_one_nan_in_any_compared_channel_fails_and_is_named(model, channel):
    """One NaN at t = 0.5 s in C's base_z (gated), C's base_yaw (not gated) or B's tire force: the
    verdict fails, naming the model, the channel and the time; the row's max abs diff and nRMS
    are NaN (not a reduction that skipped the NaN)."""
    t = np.linspace(0.0, 1.0, 101)
    z = 1.0 + 0.02 * np.sin(2 * np.pi * t)
    cols = {"base_z": z, "base_roll": 0 * t, "base_yaw": 0 * t, "tire_force_FL": 6e4 + 0 * t}
    results = {name: _result(t, **{k: v.copy() for k, v in cols.items()}) for name in ("A", "B", "C")}
    results[model].df.loc[50, channel] = np.nan
    table = compare_results(results)
    row = table[(table["model"] == model) & (table["channel"] == channel)].iloc[0]
    assert np.isnan(row["max_abs_diff"]) and np.isnan(row["nrms_diff"]) and row["non_finite_t"] == 0.5
    verdict = compare.sim_verdict(table, model="C")
    assert not verdict
    assert (verdict.model, verdict.channel) == (model, channel)
    assert f"A vs {model}: {channel} is not finite at t = 0.5 s" in verdict.reason


def test_a_nan_in_a_state_fails_and_is_named(paper_robot):
    """A NaN in C's v at sample 7 (the state, not a compared channel): non_finite_states names
    the model, the entry, its joint and the time, and the verdict fails on it."""
    t = np.linspace(0.0, 1.0, 11)
    z = 1.0 + 0.02 * np.sin(2 * np.pi * t)
    n, nq, nv = len(t), paper_robot.model.nq, paper_robot.model.nv
    results = {}
    for name in ("A", "C"):
        df = pd.DataFrame({"t": t, "base_z": z})
        results[name] = Result(t=t, q=np.zeros((n, nq)), v=np.zeros((n, nv)), a=np.zeros((n, nv)), df=df, params=PAPER)
    i = int(paper_robot.arms["armL"].joints[0].idx_v)
    results["C"].v[7, i] = np.inf
    states = compare.non_finite_states(results)
    assert states == [f"model C: state v[7, {i}] (armL_q1) = inf at t = 0.7 s (sample 7; 1 non-finite entries in v)"]
    verdict = compare.sim_verdict(compare_results(results), states=states)
    assert not verdict and verdict.channel == "state" and "armL_q1" in verdict.reason
    assert compare.non_finite_states({"A": results["A"]}) == []


@pytest.mark.slow
def test_cli_fails_on_a_nan_and_names_it(tmp_path, monkeypatch):
    """`swmr verify sim` with a C whose base_z has one NaN (a copy of A, B too, to keep it quick):
    exit 1, the deciding channel and its time printed, and the group maximum shows nan (not the
    largest finite value)."""
    import swmr.analytical
    import swmr.crosscheck.mujoco as cm
    from swmr.simulate import simulate

    def c_with_nan(scenario, **kw):
        res = copy.deepcopy(simulate(scenario, **kw))
        res.df.loc[20, "base_z"] = np.nan
        res.info["max_tracking_error"] = 0.0
        return res

    monkeypatch.setattr(cm, "simulate_mujoco", c_with_nan)
    monkeypatch.setattr(swmr.analytical, "simulate_analytical", lambda sc, **kw: copy.deepcopy(simulate(sc, **kw)))
    out = CliRunner().invoke(main, ["verify", "sim", "--duration", "0.4", "--out", str(tmp_path / "v")])
    assert out.exit_code == 1, out.output
    assert "deciding channel: A vs C: base_z is not finite at t = 0.2 s" in out.output
    assert "FAILED: a non-finite value (NaN or inf)" in out.output
    base_row = next(line for line in out.stdout.splitlines() if line.startswith("base_z "))
    assert base_row.split()[6:8] == ["nan", "nan"]  # A-C max abs and nRMS: nan, not the largest finite value
    assert "Decided by: A vs C: base_z is not finite" in (tmp_path / "v" / "report.md").read_text()


# --- what each nRMS is relative to; near-zero channels flagged (issue 15) -------------------


def _angles_pair(t, *, roll_amplitude, yaw_amplitude=0.0):
    """A and C with base_z and base_pitch moving (sines of 2 cm and 0.03 rad), base_roll of
    ``roll_amplitude`` [rad] and base_yaw of ``yaw_amplitude`` [rad]; C differs from A by a
    small phase error, so every difference is non-zero."""
    def channels(phase):
        s = np.sin(2 * np.pi * t + phase)
        return {"base_z": 1.0 + 0.02 * s, "base_roll": roll_amplitude * s, "base_pitch": 0.03 * s,
                "base_yaw": yaw_amplitude * s}
    return {"A": _result(t, **channels(0.0)), "C": _result(t, **channels(1e-3))}


def test_a_channel_whose_reference_is_1e_12_is_flagged_and_a_moving_one_is_not():
    """base_roll of amplitude 1e-12 rad (far below the 1 urad floor): near zero, and flagged on
    the console with its absolute difference; base_z and base_pitch (2 cm, 0.03 rad) are not."""
    from swmr.verify.channel_table import NEAR_ZERO_FLAG, console_text

    t = np.linspace(0.0, 1.0, 501)
    table = compare_results(_angles_pair(t, roll_amplitude=1e-12, yaw_amplitude=0.01))
    near = table.set_index("channel")["near_zero"]
    assert near["base_roll"] and not near["base_z"] and not near["base_pitch"] and not near["base_yaw"]
    rows = {line.split()[0]: line for line in console_text(table).splitlines() if line.startswith("base_")}
    assert NEAR_ZERO_FLAG in rows["base_roll"]
    roll = table.set_index("channel").loc["base_roll"]
    assert f"max abs C {roll['max_abs_diff']:.3g} rad" in rows["base_roll"]  # the absolute difference, printed
    assert "below the floor" in rows["base_roll"]
    for ch in ("base_z", "base_pitch", "base_yaw"):
        assert NEAR_ZERO_FLAG not in rows[ch], rows[ch]


@pytest.mark.parametrize("yaw_amplitude, flagged", [(2.9e-4, True), (3.1e-4, False)])
def test_near_zero_is_one_percent_of_the_peers(yaw_amplitude, flagged):
    """Yaw above the 1 urad floor is near zero when its variation is below 1% of the largest of
    the base angles' (pitch: 0.03 rad amplitude, so the threshold is at 3e-4 rad amplitude; sines
    of one period share the factor 1/sqrt(2) between amplitude and RMS). Base height is its own
    peer set: 2 cm is not judged against anything else."""
    t = np.linspace(0.0, 1.0, 1001)[:-1]  # whole periods: RMS = amplitude / sqrt(2) exactly
    table = compare_results(_angles_pair(t, roll_amplitude=0.01, yaw_amplitude=yaw_amplitude)).set_index("channel")
    assert table.loc["base_yaw", "peer_scale"] == pytest.approx(0.03 / np.sqrt(2), rel=1e-12)
    assert table.loc["base_yaw", "near_zero"] == flagged
    assert table.loc["base_z", "peer_scale"] == table.loc["base_z", "ref_variation_rms"]
    assert not table.loc["base_z", "near_zero"]


def test_the_table_states_what_each_nrms_is_relative_to():
    """The header gives the formula and names the reference model; each row gives its normalizer:
    A's variation where A moves (here base_z: 0.02 / sqrt(2) m), the floor where it does not
    (base_roll 1e-12 rad: the 1e-06 rad floor)."""
    from swmr.verify.channel_table import console_text

    t = np.linspace(0.0, 1.0, 1001)[:-1]
    table = compare_results(_angles_pair(t, roll_amplitude=1e-12))
    text = console_text(table)
    assert "nRMS = RMS(model - A) / normalizer" in text and "reference model: A (Pinocchio" in text
    assert "nRMS relative to" in text.splitlines()[text.splitlines().index("") + 1]  # a column of the table
    rows = {line.split()[0]: line for line in text.splitlines() if line.startswith("base_")}
    assert f"RMS(A-mean) {0.02 / np.sqrt(2):.3g}" in rows["base_z"]
    assert "floor 1e-06" in rows["base_roll"]


def test_report_md_carries_the_consoles_rows_and_flags():
    """report.md's table has the console's cells row for row (normalizer, differences, flag) and
    the same header lines."""
    from swmr.verify.channel_table import NEAR_ZERO_FLAG, channel_table, header_lines

    t = np.linspace(0.0, 1.0, 501)
    table = compare_results(_angles_pair(t, roll_amplitude=1e-12, yaw_amplitude=0.01))
    text = compare.report_markdown(table, [], scenario_name="synthetic", passed=True)
    md_rows = [line for line in text.splitlines() if line.startswith("| `")]
    cells = channel_table(table)
    assert len(md_rows) == len(cells)
    for md, (_, row) in zip(md_rows, cells.iterrows()):
        md_cells = [c.strip() for c in md.strip("|").split("|")]
        assert md_cells == [f"`{row['channel']}`"] + [str(v) for v in row.iloc[1:]], md
    flagged = [r for r in md_rows if NEAR_ZERO_FLAG in r]
    assert len(flagged) == 1 and flagged[0].startswith("| `base_roll` |")
    for line in header_lines(table):
        assert line in text


def test_a_prismatic_joints_effort_is_compared_in_newtons():
    """The compared channels carry each joint effort's unit: N m for a revolute joint, N for a
    prismatic one (its tau column is a force)."""
    import dataclasses

    from swmr.params import JointType, is_prismatic
    from swmr.verify.compare import channel_list

    slider = dataclasses.replace(PAPER.arms[0], joint_types=(JointType.REVOLUTE, JointType.PRISMATIC,
                                                              JointType.REVOLUTE))
    arms = (slider, PAPER.arms[1])
    slides = [tuple(map(is_prismatic, a.joint_types)) for a in arms]
    units = {c: u for c, _, u in channel_list([a.name for a in arms], [3, 3], slides)}
    assert [units[f"{slider.name}_tau{j}"] for j in (1, 2, 3)] == ["N m", "N", "N m"]
    assert {units[f"{PAPER.arms[1].name}_tau{j}"] for j in (1, 2, 3)} == {"N m"}
    assert units == {c: u for c, _, u in channel_list(PAPER.arm_names, [3, 3])} | {f"{slider.name}_tau2": "N"}
