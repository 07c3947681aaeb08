"""swmr.sweep_report: heat map, Pareto front and report.md of a sweep dataset.

Every dataset here is synthetic, written in the sweep's layout (``runs/<run_id>.parquet``, one row
each, and ``spec.toml``), and every figure is checked against an independent computation: dominance
by a brute-force double loop over the designs, the heat map against a pivot by hand over the rows.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swmr.errors import ParameterError
from swmr.sweep_report import HeatMap, Pareto, heatmap_table, non_dominated, pareto_table, read_dataset, write_report

K = "param.robot.suspension.stiffness"
C = "param.robot.suspension.damping"
V = "param.speed"
ROAD = "param.terrain.road_class"


def _run_id(i: int) -> str:
    return hashlib.sha256(f"run {i}".encode()).hexdigest()[:16]


def _rows(seed=0, fail=(), nan=()) -> pd.DataFrame:
    """3 k x 2 C x 3 speeds x 2 road classes = 36 runs with random metrics; rows in ``fail`` diverged
    (their metrics set to values that would win every aggregate, so that counting them shows), rows
    in ``nan`` ok with a NaN margin."""
    rng = np.random.default_rng(seed)
    rows = []
    for i, (k, c, v, road) in enumerate(itertools.product([2e5, 4.5e5, 9e5], [5e3, 15e3], [0.5, 1.0, 2.0], ["C", "D"])):
        failed = i in fail
        rows.append({
            "run_id": _run_id(i), "status": "diverged" if failed else "ok",
            "message": "state not finite at t = 0.1 s" if failed else "", "wall_time_s": 0.5,
            K: k, C: c, V: v, ROAD: road,
            "metric.min_stability_margin": (-50.0 if failed else math.nan if i in nan else rng.uniform(0, 1)),
            "metric.aw_z": 1e-6 if failed else rng.uniform(0.1, 2.0),
            "metric.dlc_rms": 1e-6 if failed else rng.uniform(0.0, 0.5),
            "swmr_version": "0", "pinocchio_version": "0", "numpy_version": np.__version__, "engine": "compiled",
        })
    return pd.DataFrame(rows)


def _write(tmp_path, df: pd.DataFrame, params=(K, C, V, ROAD)):
    """The dataset directory of the sweep's contract: spec.toml and one Parquet file per run."""
    root = tmp_path / "dataset"
    (root / "runs").mkdir(parents=True)
    spec = ['[base]', 'scenario = "paper.toml"', ""]
    for p in params:
        spec += ["[[parameter]]", f'path = "{p.removeprefix("param.")}"', "values = []", ""]
    (root / "spec.toml").write_text("\n".join(spec))
    for _, row in df.iterrows():
        row.to_frame().T.astype(df.dtypes.to_dict()).to_parquet(root / "runs" / f"{row['run_id']}.parquet", index=False)
    return root


def _brute_front(points) -> set[int]:
    """Indices of the points that no other point dominates (all minimized), by a double loop."""
    front = set()
    for i, a in enumerate(points):
        if not any(all(b[m] <= a[m] for m in range(len(a))) and any(b[m] < a[m] for m in range(len(a)))
                   for j, b in enumerate(points) if j != i):
            front.add(i)
    return front


# ---------------------------------------------------------------------------------------- Pareto


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 3).flatmap(
    lambda m: st.lists(st.tuples(*[st.integers(0, 4)] * m), min_size=1, max_size=40)))
def test_non_dominated_matches_brute_force(points):
    """Two and three objectives, small integers so that ties and duplicate points are common: the
    mask is exactly the brute-force non-dominated set (equal points both kept)."""
    mask = non_dominated(np.array(points, dtype=float))
    assert set(np.flatnonzero(mask)) == _brute_front(points)


def test_non_dominated_random_continuous_and_blocks():
    """1300 random points in 3 objectives (more than one block of 512): the same set as brute force."""
    rng = np.random.default_rng(4)
    p = rng.normal(size=(1300, 3))
    p[:, 2] = -p[:, 0] - p[:, 1] + 0.3 * rng.normal(size=1300)  # a trade-off, so the front has many points
    mask = non_dominated(p)
    assert set(np.flatnonzero(mask)) == _brute_front(p.tolist())
    assert 20 < mask.sum() < 1300


@pytest.mark.parametrize("objectives", [
    (("aw_z", "min"), ("dlc_rms", "min")),
    (("aw_z", "min"), ("min_stability_margin", "max")),
    (("aw_z", "min"), ("dlc_rms", "min"), ("min_stability_margin", "max")),
])
def test_pareto_table_is_brute_force_front_of_worst_cases(objectives):
    """Designs (k, C) take each metric's worst case over speed and road class (max for a minimized
    metric, min for a maximized one), computed here by a loop over the rows; the front is the
    brute-force non-dominated set of those, a design with a failed run left off."""
    df = _rows(seed=1, fail={5})
    designs, _, design = pareto_table(df, Pareto(objectives), [K, C, V, ROAD])
    assert design == [K, C]
    hand = {}
    for _, r in df.iterrows():
        d = hand.setdefault((r[K], r[C]), {"failed": 0, **{m: [] for m, _ in objectives}})
        if r["status"] != "ok":
            d["failed"] += 1
            continue
        for m, _ in objectives:
            d[m].append(r["metric." + m])
    keys = sorted(hand)
    worst = {key: [max(hand[key][m]) if s == "min" else min(hand[key][m]) for m, s in objectives] for key in keys}
    eligible = [key for key in keys if hand[key]["failed"] == 0]
    signed = [[w if s == "min" else -w for w, (_, s) in zip(worst[key], objectives)] for key in eligible]
    expected = {eligible[i] for i in _brute_front(signed)}
    got = {(r[K], r[C]) for _, r in designs[designs["pareto"]].iterrows()}
    assert got == expected and len(expected) >= 1
    for _, r in designs.iterrows():
        assert r["failed"] == hand[(r[K], r[C])]["failed"]
        for (m, _), w in zip(objectives, worst[(r[K], r[C])]):
            assert r["metric." + m] == w  # the same floats selected, so exact


def test_pareto_design_parameters_can_be_chosen():
    """design=[speed]: one design per speed, worst case over k, C and road class."""
    df = _rows(seed=2)
    designs, _, design = pareto_table(df, Pareto(("aw_z", "dlc_rms"), design=("speed",)), [K, C, V, ROAD])
    assert design == [V] and sorted(designs[V]) == [0.5, 1.0, 2.0]
    for _, r in designs.iterrows():
        assert r["metric.aw_z"] == df.loc[df[V] == r[V], "metric.aw_z"].max()


# -------------------------------------------------------------------------------------- heat map


def test_heatmap_matches_hand_pivot_and_counts_failures():
    """Margin over speed x road class, min over k and C by default, failed runs excluded (their
    margin of -50 would be the min) and counted per cell; a NaN margin in an ok run is skipped."""
    fail, nan = {0, 7, 11}, {2}
    df = _rows(seed=3, fail=fail, nan=nan)
    values, failed, agg = heatmap_table(df, HeatMap("min_stability_margin", "speed", "terrain.road_class"))
    assert agg == "min"
    assert list(values.columns) == [0.5, 1.0, 2.0] and list(values.index) == ["C", "D"]
    for v in (0.5, 1.0, 2.0):
        for road in ("C", "D"):
            cell = df[(df[V] == v) & (df[ROAD] == road)]
            ok = [m for s, m in zip(cell["status"], cell["metric.min_stability_margin"]) if s == "ok" and not math.isnan(m)]
            assert values.at[road, v] == min(ok)
            assert failed.at[road, v] == sum(s != "ok" for s in cell["status"])
    assert failed.to_numpy().sum() == len(fail) and (values.to_numpy() > -50).all()


def test_heatmap_other_aggregate_and_all_failed_cell():
    """agg='mean' is the mean of the cell's ok runs; a cell whose runs all failed is NaN."""
    df = _rows(seed=5)
    cell = (df[V] == 2.0) & (df[ROAD] == "D")
    df.loc[cell, "status"] = "physically_invalid"
    values, failed, agg = heatmap_table(df, HeatMap("aw_z", "speed", "terrain.road_class", "mean"))
    assert agg == "mean" and math.isnan(values.at["D", 2.0]) and failed.at["D", 2.0] == cell.sum() == 6
    sel = df[(df[V] == 1.0) & (df[ROAD] == "C")]["metric.aw_z"]
    assert values.at["C", 1.0] == pytest.approx(sum(sel) / len(sel), rel=1e-14)  # float summation order only
    # aw_z is minimized: its default aggregate is the worst case, max
    assert heatmap_table(df, HeatMap("aw_z", "speed", "terrain.road_class"))[2] == "max"


def test_heatmap_bins_many_numeric_values():
    """Latin-hypercube-like draws (60 distinct speeds) go into 8 bins; every ok run is in one."""
    rng = np.random.default_rng(6)
    df = pd.DataFrame({"run_id": [_run_id(i) for i in range(60)], "status": "ok",
                       V: rng.uniform(0.2, 3.0, 60), ROAD: rng.choice(["C", "D"], 60),
                       "metric.aw_z": rng.uniform(size=60)})
    values, _, _ = heatmap_table(df, HeatMap("aw_z", "speed", "terrain.road_class"))
    assert values.shape == (2, 8) and np.nanmax(values.to_numpy()) == df["metric.aw_z"].max()


# ---------------------------------------------------------------------------------------- report


@pytest.mark.slow
def test_report_from_dataset_directory(tmp_path):
    """report.md from the directory: the status counts, the metric statistics over the ok runs, the
    heat map values and the Pareto table, and a link to each figure, which exists beside it."""
    df = _rows(seed=7, fail={4, 9})
    root = _write(tmp_path, df)
    path = write_report(root, heatmap=("min_stability_margin", "speed", "terrain.road_class"),
                        pareto=[("aw_z", "min"), ("dlc_rms", "min"), ("min_stability_margin", "max")])
    assert path == root / "report.md"
    text = path.read_text()
    assert "| ok | 34 |" in text and "| diverged | 2 |" in text and "| total | 36 |" in text
    ok = df[df["status"] == "ok"]
    m = ok["metric.aw_z"]
    assert f"| aw_z | min | 34 | 0 | {m.min():.4g} | {m.median():.4g} | {m.max():.4g} |" in text
    assert "**min**" in text and "`robot.suspension.stiffness`, `robot.suspension.damping`" in text
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert sorted(links) == ["heatmap_min_stability_margin_speed_terrain-road_class.png", "pareto.png"]
    for link in links:
        assert (root / link).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    designs, _, _ = pareto_table(df, Pareto(PARETO3), [K, C, V, ROAD])
    assert f"Non-dominated: {int(designs['pareto'].sum())} of 6 designs; 2 with failed runs" in text
    best = ok.loc[ok["metric.min_stability_margin"].idxmax()]
    assert f"| min_stability_margin | max | {best['metric.min_stability_margin']:.4g} |" in text and best["run_id"] in text


PARETO3 = (("aw_z", "min"), ("dlc_rms", "min"), ("min_stability_margin", "max"))


@pytest.mark.slow
def test_report_defaults_and_dataframe_input(tmp_path):
    """No heatmap/pareto given: the margin over the first two parameters in the spec's order, the
    Pareto front of the default metrics present; a DataFrame gives the same report as its directory."""
    df = _rows(seed=8)
    root = _write(tmp_path, df, params=(V, ROAD, K, C))  # spec order: speed first
    text = write_report(root).read_text()
    assert "`min_stability_margin` over `speed` x `terrain.road_class`" in text
    assert "Objectives: `aw_z` (minimized), `dlc_rms` (minimized), `min_stability_margin` (maximized)" in text
    rows, params, _ = read_dataset(root)
    assert params == [V, ROAD, K, C] and list(rows["run_id"]) == sorted(df["run_id"])
    in_spec_order = [c for c in rows.columns if not c.startswith("param.")][:4] + [V, ROAD, K, C] + \
        [c for c in rows.columns if not c.startswith("param.")][4:]
    assert in_spec_order[:4] == ["run_id", "status", "message", "wall_time_s"]
    text_df = write_report(rows[in_spec_order], tmp_path / "from_df",
                           heatmap=("min_stability_margin", "speed", "terrain.road_class")).read_text()
    assert text_df.split("\n", 1)[1] == text.split("\n", 1)[1]  # all but the title (the folder's name)


def test_report_with_one_parameter_has_no_heat_map(tmp_path):
    """One swept parameter: the report says there is no heat map and links no heat-map figure."""
    df = _rows(seed=9)[["run_id", "status", V, "metric.aw_z", "metric.dlc_rms"]]
    text = write_report(df, tmp_path).read_text()
    assert "No heat map" in text and "heatmap" not in "".join(re.findall(r"\]\(([^)]+)\)", text))
    assert (tmp_path / "pareto.png").exists() and not list(tmp_path.glob("heatmap*.png"))


@pytest.mark.parametrize("kwargs, field, fragment", [
    ({"heatmap": ("aw_x", "speed", "terrain.road_class")}, "heatmap.metric", "known: ['aw_z'"),
    ({"heatmap": ("aw_z", "payload", "terrain.road_class")}, "heatmap.x", "not a swept parameter"),
    ({"heatmap": ("aw_z", "speed", "speed")}, "heatmap.y", "same parameter"),
    ({"heatmap": ("aw_z", "speed", "terrain.road_class", "sum")}, "heatmap.agg", "must be one of"),
    ({"heatmap": ("aw_z", "speed")}, "heatmap", "(metric, param_x, param_y"),
    ({"pareto": ["aw_z"]}, "pareto.objectives", "2 or 3 metrics"),
    ({"pareto": ["aw_z", "peak_arm_torque_Nm"]}, "pareto.objectives[1]", "not a metric"),
    ({"pareto": [("aw_z", "lowest"), "dlc_rms"]}, "pareto.objectives[0].sense", "'min' or 'max'"),
    ({"pareto": ["aw_z", "aw_z"]}, "pareto.objectives", "twice"),
    ({"pareto": {"objectives": ["aw_z", "dlc_rms"], "design": ["robot.mass"]}}, "pareto.design[0]", "not a swept"),
])
def test_bad_requests_name_the_problem(tmp_path, kwargs, field, fragment):
    """A missing metric or parameter, a bad sense or aggregate: ParameterError naming the field, and
    nothing written."""
    with pytest.raises(ParameterError) as e:
        write_report(_rows(), tmp_path / "out", **kwargs)
    assert e.value.field == field and fragment in str(e.value)
    assert not (tmp_path / "out").exists()


def test_bad_datasets(tmp_path):
    """Not a directory, an empty dataset, a DataFrame without out_dir: named errors."""
    with pytest.raises(ParameterError, match="is not a directory"):
        write_report(tmp_path / "nowhere")
    (tmp_path / "empty" / "runs").mkdir(parents=True)
    with pytest.raises(ParameterError, match="holds no runs|no 'run_id'"):
        write_report(tmp_path / "empty")
    with pytest.raises(ParameterError, match="out_dir"):
        write_report(_rows())
    with pytest.raises(ParameterError, match="no 'status'"):
        write_report(pd.DataFrame({"run_id": ["a"]}), tmp_path)


def test_several_heat_maps_and_unranked_metrics(tmp_path):
    """A list of maps gives one figure each, all linked; a metric that is no figure of merit (the
    time of the minimum margin) has no best run, and min_wheels_in_contact is maximized."""
    df = _rows(seed=10)
    df["metric.min_stability_margin_t_s"] = np.linspace(0.0, 1.0, len(df))
    df["metric.min_wheels_in_contact"] = 4.0
    text = write_report(df, tmp_path, heatmap=[("min_stability_margin", "speed", "terrain.road_class"),
                                               HeatMap("aw_z", "robot.suspension.stiffness", "robot.suspension.damping")],
                        pareto=("aw_z", "dlc_rms")).read_text()
    links = sorted(re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text))
    assert links == ["heatmap_aw_z_robot-suspension-stiffness_robot-suspension-damping.png",
                     "heatmap_min_stability_margin_speed_terrain-road_class.png", "pareto.png"]
    assert all((tmp_path / link).is_file() for link in links)
    assert "| min_stability_margin_t_s | - |" in text and "| min_stability_margin_t_s | - | 0 |" not in text
    best = text.split("## Best run per metric")[1].split("## Heat maps")[0]
    assert "min_stability_margin_t_s" not in best and "| min_wheels_in_contact | max | 4 |" in best
    with pytest.raises(ParameterError, match="a list of them"):
        write_report(df, tmp_path, heatmap=[("aw_z", "speed")])


def test_array_valued_parameter_is_grouped_by_its_text(tmp_path):
    """A swept array (an arm's target posture) is one level per array, written as a list."""
    df = _rows(seed=11)
    posture = {0.5: [0.0, 30.0, 40.0], 1.0: [0.0, 45.0, 60.0], 2.0: [0.0, 60.0, 80.0]}
    df["param.arms[0].positions_deg[1]"] = [np.array(posture[v]) for v in df[V]]
    text = write_report(df, tmp_path, heatmap=("aw_z", "arms[0].positions_deg[1]", "terrain.road_class"),
                        pareto={"objectives": ["aw_z", "dlc_rms"], "design": ["arms[0].positions_deg[1]"]}).read_text()
    assert "| [0.0, 45.0, 60.0] |" in text
    values, _, _ = heatmap_table(read_dataset(df)[0], HeatMap("aw_z", "arms[0].positions_deg[1]", "terrain.road_class"))
    assert values.at["C", "[0.0, 45.0, 60.0]"] == df.loc[(df[V] == 1.0) & (df[ROAD] == "C"), "metric.aw_z"].max()


def test_parameter_order_of_a_spec_given_as_a_dict(tmp_path):
    """spec.toml of a spec given as a dict (its JSON in ``spec_json``): the same parameter order."""
    import json

    df = _rows(seed=12)
    root = _write(tmp_path, df)
    spec = {"base": {"scenario": "x.toml"}, "parameter": [{"path": p.removeprefix("param."), "values": [0]} for p in (ROAD, V, C, K)]}
    (root / "spec.toml").write_text("spec_json = " + json.dumps(json.dumps(spec)) + "\n")
    assert read_dataset(root)[1] == [ROAD, V, C, K]


def test_report_of_a_real_sweep(tmp_path):
    """End to end on swmr.sweep's own dataset: 4 runs of 0.1 s (k x speed on the paper's quintic
    rise); the report's heat map is the pivot of the rows that swmr.sweep.run returned."""
    from pathlib import Path

    import swmr
    from swmr import sweep

    scenario = Path(swmr.__file__).resolve().parents[1] / "scenarios" / "paper.toml"
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[base]\nscenario = "{scenario}"\nduration_s = 0.1\nspeed.start_x = 14.0\n\n'
                    '[[parameter]]\npath = "robot.suspension.stiffness"\nvalues = [3e5, 9e5]\n\n'
                    '[[parameter]]\npath = "speed"\nvalues = [4.0, 12.0]\n')
    rows = sweep.run(spec, out=tmp_path / "dataset", processes=1)
    text = write_report(tmp_path / "dataset", heatmap=("peak_suspension_travel_m", "speed", "robot.suspension.stiffness"),
                        pareto=("peak_suspension_travel_m", "dlc_rms")).read_text()
    assert f"| ok | {int((rows['status'] == 'ok').sum())} |" in text and "| total | 4 |" in text
    values, _, agg = heatmap_table(rows, HeatMap("peak_suspension_travel_m", "speed", "robot.suspension.stiffness"))
    assert agg == "max"
    for _, r in rows[rows["status"] == "ok"].iterrows():  # one run per cell: the cell is that run's value
        assert values.at[r[K], r[V]] == r["metric.peak_suspension_travel_m"]
    assert (tmp_path / "dataset" / "heatmap_peak_suspension_travel_m_speed_robot-suspension-stiffness.png").is_file()
