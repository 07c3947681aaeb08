"""`swmr simulate` as a user runs it, and Result files round-tripping."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from swmr.cli import main
from swmr.errors import SimulationDiverged
from swmr.result import CONTRACT_COLUMNS, Result


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "paper"
    script = Path(sys.executable).with_name("swmr")  # the console script pip installed
    command = [str(script)] if script.exists() else [sys.executable, "-m", "swmr"]
    proc = subprocess.run(
        command + ["simulate", "--duration", "2", "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return out, proc.stdout


@pytest.mark.slow
def test_cli_writes_every_contract_column(cli_run):
    out, stdout = cli_run
    for name in ("timeseries.csv", "summary.json", "state.npz", "robot.json", "manifest.json", "base_motion.png",
                 "terrain.png", "stability.png"):
        assert (out / name).exists(), name
    df = pd.read_csv(out / "timeseries.csv", keep_default_na=False)  # stab_edge "" stays ""
    assert set(CONTRACT_COLUMNS) <= set(df.columns)
    # every number finite (the paper's run keeps four wheels on the ground: the measures are defined)
    assert np.isfinite(df.drop(columns="stab_edge").to_numpy(dtype=float)).all()
    assert set(df["stab_edge"]) <= {"FR-FL", "FL-BL", "BL-BR", "BR-FR"}
    assert df["t"].iloc[-1] == pytest.approx(2.0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "paper" and summary["real_time_factor"] > 0
    assert "real-time factor" in stdout and "tire FR" in stdout
    m = summary["stability"]["stab_margin"]  # the minimum margin, when and about which edge, on the screen too
    assert 0 < m["min"] < 1 and m["edge"] in df["stab_edge"].to_list()
    assert df["stab_margin"].min() == m["min"] and df["t"][df["stab_margin"].idxmin()] == m["t"]
    assert f"{'support-moment margin':<22}{m['min']:>12.4g}{m['t']:>12.4g}  {m['edge']}" in stdout


@pytest.mark.slow
def test_result_load_round_trips(cli_run):
    out, _ = cli_run
    res = Result.load(out)
    with np.load(out / "state.npz") as z:
        np.testing.assert_array_equal(res.q, z["q"])
    again = Result.load(res.save(out.parent / "copy"))
    np.testing.assert_array_equal(again.q, res.q)
    np.testing.assert_array_equal(again.a, res.a)
    # CSV keeps 17 significant digits: doubles survive exactly
    pd.testing.assert_frame_equal(again.df, res.df, check_exact=True)
    assert again.params == res.params


def test_parquet_round_trips(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.2", "--out", str(tmp_path), "--format", "parquet", "--no-plot"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "timeseries.parquet").exists() and not (tmp_path / "base_motion.png").exists()
    loaded = Result.load(tmp_path)
    assert set(CONTRACT_COLUMNS) <= set(loaded.df.columns)


def test_cli_saves_the_samples_before_a_divergence(tmp_path, monkeypatch):
    """A diverging run exits non-zero with the reason, and its samples are on disk."""
    import swmr.simulate as sim

    real = sim.simulate

    def diverging(scenario, **kw):  # the first 0.1 s streamed to the CLI's writer, then a divergence
        good = real(scenario, duration=0.1, sink=kw["sink"], stop=kw["stop"])
        good.info["status"] = "diverged"
        raise SimulationDiverged("simulation diverged at t = 0.105 s: v[2] (root_joint) = nan",
                                 time=0.105, channel="v[2]", last_good_q=None, last_good_v=None,
                                 partial=good)

    monkeypatch.setattr(sim, "simulate", diverging)
    res = CliRunner().invoke(main, ["simulate", "--out", str(tmp_path), "--no-plot"])
    assert res.exit_code != 0
    assert "diverged at t = 0.105 s" in res.output
    loaded = Result.load(tmp_path)
    assert len(loaded) == 11 and loaded.info["status"] == "diverged"


def test_bad_scenario_file_is_reported(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration_s = -1.0\n")
    res = CliRunner().invoke(main, ["simulate", str(bad), "--no-plot", "--out", str(tmp_path / "o")])
    assert res.exit_code != 0 and "duration" in res.output


def test_model_command_json():
    res = CliRunner().invoke(main, ["model", "--json"])
    data = json.loads(res.output)
    assert data["nq"] == 17 and data["nv"] == 16 and data["total_mass"] == 27_436.0
    assert "susp_FR" in data["joints"] and "armL_q3" in data["joints"]


def test_scenario_file_is_kept_and_viewed_with_its_terrain(tmp_path):
    """`swmr simulate FILE.toml` keeps the file with the results; `swmr view` draws its terrain."""
    from swmr.cli.view_cmd import result_terrain
    from swmr.terrain import Bump

    scenario = tmp_path / "bumpy.toml"
    scenario.write_text('name = "bumpy"\nduration_s = 0.2\n[terrain]\nkind = "bump"\nstart = 5.0\n'
                        'length = 1.0\nbump_height = 0.1\n')
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["simulate", str(scenario), "--out", str(out), "--no-plot"])
    assert res.exit_code == 0, res.output
    assert (out / "scenario.toml").read_text() == scenario.read_text()
    terrain, where = result_terrain(Result.load(out), None, out)
    assert isinstance(terrain, Bump) and "scenario.toml" in where


def test_parquet_without_pyarrow_is_refused_before_the_run(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow now raises ImportError
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.1", "--out", str(tmp_path), "--format", "parquet"])
    assert res.exit_code != 0 and "needs pyarrow" in res.output
    assert not (tmp_path / "state.npz").exists()


def test_model_command_reads_a_scenario(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text("[robot.base]\nmass = 20000.0\n")
    data = json.loads(CliRunner().invoke(main, ["model", str(path), "--json"]).output)
    assert data["total_mass"] == 29_436.0


def test_view_with_trails_plays_the_result_with_the_tip_trails(tmp_path, monkeypatch):
    """`swmr simulate --view --trails` plays the saved result with trails; --trails alone is refused."""
    import swmr.cli.view_cmd as view_cmd

    played = []
    monkeypatch.setattr(view_cmd, "play_result", lambda result, terrain, **kw: played.append((result, kw)))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.05", "--no-plot", "--out", str(out),
                                    "--view", "--trails"])
    assert res.exit_code == 0, res.output
    assert len(played) == 1 and played[0][1] == {"trails": True}
    assert len(played[0][0].t) == len(Result.load(out).t)
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.05", "--no-plot", "--out", str(tmp_path / "o2"),
                                    "--trails"])
    assert res.exit_code == 2 and "--trails draws in the viewer" in res.output
    assert not (tmp_path / "o2").exists()
