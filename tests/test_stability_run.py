"""Tip-over stability along simulated runs: the stability columns, the summary's minima, the figure,
and the two scenarios of scenarios/: one that overturns, one that just survives."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import swmr
from swmr.cli import main
from swmr.cli.simulate_cmd import summary_text
from swmr.errors import PhysicallyInvalid
from swmr.params import WHEEL_NAMES
from swmr.plots import lift_off_intervals, plot_stability
from swmr.result import Result
from swmr.scenario_file import load_scenario
from swmr.simulate import simulate

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
SIDE_EDGES = {"FR-FL": ("FR", "FL"), "FL-BL": ("FL", "BL"), "BL-BR": ("BL", "BR"), "BR-FR": ("BR", "FR")}


@pytest.fixture(scope="module")
def tipover(paper_robot):
    """The tip-over run (it ends with PhysicallyInvalid) and the error."""
    with pytest.raises(PhysicallyInvalid) as info:
        simulate(load_scenario(SCENARIOS / "tipover.toml"), robot=paper_robot)
    return info.value.partial, info.value


@pytest.fixture(scope="module")
def survivor(paper_robot):
    return simulate(load_scenario(SCENARIOS / "tipover_survivor.toml"), robot=paper_robot)


@pytest.fixture(scope="module")
def paper(paper_robot):
    return simulate(swmr.Scenario.paper(), robot=paper_robot)


def _loaded(df) -> np.ndarray:
    """``(n, 4)`` bool: which wheels (WHEEL_NAMES order) carry load at each sample."""
    return np.stack([df[f"tire_force_{w}"].to_numpy() > 0.0 for w in WHEEL_NAMES], axis=1)


def test_tipover_ends_overturned(tipover):
    """The tip-over scenario overturns: the run stops at the base_overturned check, status physically_invalid."""
    res, err = tipover
    assert err.check == "base_overturned" and res.info["status"] == "physically_invalid"
    assert res.t[-1] == pytest.approx(err.time) and 7.0 < err.time < 10.0  # measured 7.74 s
    entry = next(c for c in res.info["checks"] if c["name"] == "base_overturned")
    assert not entry["ok"] and entry["value"] > 90.0


def test_tipover_margin_reaches_zero_within_one_sample_of_two_wheel_support(tipover):
    """The margin is positive until it reaches <= 0 (or, where the crossing falls between two samples,
    until its last value on three wheels is below 2 % of the standing 0.87), within one output sample
    of the first sample where only the two wheels of one edge carry load, and that edge is the margin's
    critical edge."""
    res, _ = tipover
    df = res.df
    loaded = _loaded(df)
    two = [k for k in range(len(df)) if loaded[k].sum() == 2]
    assert two, "no sample on two wheels"
    k2 = two[0]
    pair = {w for w, on in zip(WHEEL_NAMES, loaded[k2]) if on}
    edge = next(name for name, wheels in SIDE_EDGES.items() if set(wheels) == pair)  # StopIteration: a diagonal
    margin = df["stab_margin"].to_numpy()
    k0 = int(np.flatnonzero(~(margin > 0.0))[0])  # first sample not positive (<= 0, or NaN: undefined)
    assert np.all(margin[:k0] > 0.0)
    # measured: 0.0133 at 6.62 s on three wheels (BL lifted), FL lifts by the next sample (6.63 s)
    assert margin[k0] <= 0.0 or margin[k0 - 1] < 0.02 * 0.87, "the margin became undefined far from 0"
    assert abs(k0 - k2) <= 1, (df["t"][k0], df["t"][k2])
    critical = k0 if margin[k0] <= 0.0 else k0 - 1
    assert df["stab_edge"][critical] == edge == "BR-FR"  # the downhill (right) side
    assert np.isnan(margin[k2]) and df["stab_edge"][k2] == "" and df["wheels_in_contact"][k2] == 2


def test_survivor_keeps_every_wheel_loaded_and_a_positive_margin(survivor):
    """The companion survives: every wheel keeps load at every sample, the margin stays positive; the
    slower swing still costs it margin (so the scenario tests something)."""
    df = survivor.df
    assert survivor.info["status"] == "ok"
    assert _loaded(df).all() and (df["wheels_in_contact"] == 4).all()
    assert (df["stab_margin"] > 0.0).all() and (df["stab_fa"] > 0.0).all() and (df["stab_mhs"] > 0.0).all()
    before = float(df.loc[df["t"] == 6.0, "stab_margin"].iloc[0])  # standing, arms forward: 0.87
    swing = df[(df["t"] > 6.0) & (df["t"] <= 11.0)]
    assert swing["stab_margin"].min() < before - 0.3  # measured 0.37 at 7.94 s about BR-FR
    assert swing["stab_edge"][swing["stab_margin"].idxmin()] == "BR-FR"


def test_paper_manoeuvre_minima_are_in_summary_json(paper, tmp_path):
    """summary.json's stability section gives each measure's minimum over the run, its time and the
    edge of least margin then, equal to the table's; the one-screen summary prints them."""
    d = paper.save(tmp_path / "paper")
    summary = json.loads((d / "summary.json").read_text())
    section = summary["stability"]
    df = paper.df
    for col in ("stab_fa", "stab_mhs", "stab_margin"):
        k = int(np.argmin(df[col].to_numpy()))
        assert section[col] == {"min": float(df[col][k]), "t": float(df["t"][k]), "edge": df["stab_edge"][k]}
    assert section["undefined"] == {"samples": 0, "first_t": None}
    assert section["wheels_in_contact"] == {"min": 4, "t": 0.0}
    m = section["stab_margin"]  # the README quotes these
    print(f"paper manoeuvre: {json.dumps(section)}", file=sys.stderr)
    assert 0.0 < m["min"] < 1.0 and m["edge"] in SIDE_EDGES
    text = summary_text(summary, paper.params.arm_names, d)
    assert f"{'support-moment margin':<22}{m['min']:>12.4g}{m['t']:>12.4g}  {m['edge']}" in text
    assert Result.load(d).summary()["stability"] == section


def test_a_tipping_run_round_trips_with_its_undefined_samples(tipover, tmp_path):
    """NaN measures and empty edges (two wheels or fewer) survive CSV and Parquet exactly, and the
    summary counts the undefined samples from the first one on."""
    res, _ = tipover
    for fmt in ("csv", "parquet"):
        back = Result.load(res.save(tmp_path / fmt, format=fmt))
        assert back.df.equals(res.df) and list(back.df.dtypes) == list(res.df.dtypes)
    undefined = res.df["wheels_in_contact"] < 3
    section = back.summary()["stability"]
    assert section["undefined"] == {"samples": int(undefined.sum()), "first_t": float(res.df["t"][undefined].iloc[0])}
    # the smallest defined margin: the last sample on three wheels, about the downhill edge (0.0133)
    assert section["stab_margin"]["min"] < 0.02 and section["stab_margin"]["edge"] == "BR-FR"


@pytest.mark.slow
def test_streamed_tipover_files_equal_the_api_save(tipover, tmp_path, monkeypatch):
    """swmr simulate (streamed, blocks crossing the undefined samples) writes the same table bytes and
    summary as the API's save of the same run; it shows the minima and the undefined stretch."""
    import swmr.result_writer as rw
    import swmr.simulate as sim

    monkeypatch.setattr(sim, "SINK_BLOCK", 7)
    monkeypatch.setattr(rw, "BLOCK", 16)
    res, _ = tipover
    out = CliRunner().invoke(main, ["simulate", str(SCENARIOS / "tipover.toml"), "--no-plot", "--out",
                                    str(tmp_path / "cli")])
    assert out.exit_code == 1 and "base_overturned" in out.output
    first = float(res.df["t"][res.df["wheels_in_contact"] < 3].iloc[0])  # measured 6.63 s
    assert f"fewer than 3 wheels on the ground from t = {first:.4g} s" in out.output
    api = res.save(tmp_path / "api")
    assert (tmp_path / "cli" / "timeseries.csv").read_bytes() == (api / "timeseries.csv").read_bytes()
    a, b = (json.loads((d / "summary.json").read_text())["stability"] for d in (tmp_path / "cli", api))
    assert a == b


def test_stability_figure_shades_the_check_lift_off_intervals(tipover, tmp_path):
    """The figure's default shading (zero tire forces of the table) is the wheel_lift_off check's
    intervals; the figure is written with them."""
    res, _ = tipover
    check = next(c for c in res.info["checks"] if c["name"] == "wheel_lift_off")
    assert lift_off_intervals(res.df) == check["intervals"]
    assert any(check["intervals"].values())
    path = plot_stability(res.df, tmp_path / "stability.png", check["intervals"])
    assert path.stat().st_size > 10_000  # a real PNG of four panels, not an empty file
