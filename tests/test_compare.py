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


def test_run_verification_passes_and_covers_the_channels(verification):
    """A, B and C all compared, per channel; A-C passes the gate."""
    _, table, passed = verification
    assert passed
    assert set(table["model"]) == {"B", "C"}
    for ch in ("base_z", "base_roll", "base_pitch", "base_yaw", "base_x", "tire_force_FL",
               "susp_force_BR", "armR_f1_y", "armL_n1_z", "armL_tau3"):
        assert (table["channel"] == ch).sum() == 2, ch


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
    assert (tmp_path / "ok" / "report.md").exists()

    monkeypatch.setattr(cm, "simulate_mujoco", _perturbed_c(cm.simulate_mujoco))
    monkeypatch.setattr(swmr.analytical, "simulate_analytical", lambda sc, **kw: copy.deepcopy(simulate(sc, **kw)))
    bad = runner.invoke(main, ["verify", "sim", "--duration", "2.5", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 1, bad.output
    assert "FAILED" in bad.output and "susp_force" in bad.output
    assert "FAILED" in (tmp_path / "bad" / "report.md").read_text()


def test_check_tolerances_needs_gated_rows():
    """A table without the gated model's rows is an error, not a pass."""
    t = np.linspace(0, 1, 11)
    table = compare_results({"A": _result(t, base_z=t), "B": _result(t, base_z=t)})
    with pytest.raises(ValueError, match="no gated channels"):
        check_tolerances(table, model="C")
    assert compare.TOLERANCES["*_f1_*"] == 0.02
