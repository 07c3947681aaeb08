"""swmr.sweep and ``swmr sweep``: specs, run ids, resumption after SIGKILL, Dask, failed runs."""

from __future__ import annotations

import copy
import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from swmr import sweep
from swmr.errors import ParameterError
from swmr.scenario_file import read_toml

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "scenarios" / "sweeps" / "quick.toml"  # 8 stiffnesses x 5 speeds = 40 runs of 0.2 s
PAPER = ROOT / "scenarios" / "paper.toml"
VARYING = ["wall_time_s"]  # the one column that depends on the machine and the moment


def _write_spec(folder: Path, text: str, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(text + f'\n[base]\nscenario = "{PAPER}"\nduration_s = 0.1\n')  # top-level keys first
    return path


def _same_rows(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """The same run_ids, statuses, messages, parameters, versions and engines; metrics to 1e-12
    relative (the same runs of a deterministic integrator: only the file's float64 round trip
    could differ, and Parquet stores float64 exactly)."""
    assert list(a["run_id"]) == list(b["run_id"])
    assert sorted(a.columns) == sorted(b.columns)
    metrics = [c for c in a.columns if c.startswith("metric.")]
    assert metrics, "no metric columns"
    rest = [c for c in a.columns if c not in metrics and c not in VARYING]
    pd.testing.assert_frame_equal(a[rest], b[rest])
    np.testing.assert_allclose(a[metrics].to_numpy(float), b[metrics].to_numpy(float), rtol=1e-12, atol=0,
                               equal_nan=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The quick 40-run sweep, uninterrupted, run here one after the other."""
    out = tmp_path_factory.mktemp("ref") / "ds"
    df = sweep.run(QUICK, out=out, processes=1)
    return df


@pytest.mark.slow
def test_run_ids_are_the_hash_of_the_resolved_scenario_document(reference):
    """Each row's run_id is the SHA-256 (first 16 hex) of the paper's TOML document with the spec's
    overrides and the row's parameters written in by hand, as canonical JSON."""
    assert len(reference) == 40 and (reference["status"] == "ok").all()
    assert reference["run_id"].is_unique and list(reference["run_id"]) == sorted(reference["run_id"])
    _, paper = read_toml(PAPER)
    grid = {(k, v) for k in (3e5, 4e5, 4.5e5, 5e5, 6e5, 7e5, 8e5, 9e5) for v in (4.0, 6.0, 8.0, 10.0, 12.0)}
    assert set(zip(reference["param.robot.suspension.stiffness"], reference["param.speed"])) == grid
    for _, row in reference.iterrows():
        doc = copy.deepcopy(paper)
        doc["duration_s"] = 0.2
        doc["speed"] = {"times_s": [0.0], "speeds_m_s": [row["param.speed"]], "start_x": 14.0}
        doc["robot"] = {"suspension": {"stiffness": row["param.robot.suspension.stiffness"]}}
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
        assert row["run_id"] == hashlib.sha256(text.encode()).hexdigest()[:16]
    assert reference["metric.dlc_peak"].nunique() > 30  # the runs differ (on the quintic rise)
    assert set(reference["engine"]) == {"compiled"}
    assert {"swmr_version", "pinocchio_version", "numpy_version", "message", "wall_time_s"} <= set(reference.columns)


def test_a_resolved_document_is_the_scenario_with_those_values():
    """The loader reads the resolved document as it would the file with those keys."""
    spec = sweep.Spec.load(QUICK)
    task = next(t for t in spec.tasks() if t["params"] == {"robot.suspension.stiffness": 6e5, "speed": 10.0})
    sc = sweep.scenario_from_document(task["document"], task["base_path"])
    assert sc.robot.suspension.stiffness == 6e5 and sc.duration == 0.2
    assert sc.maneuver.speed.speeds == (10.0,) and sc.maneuver.speed.start_x == 14.0
    assert sc.robot.suspension.damping == 15e3 and sc.name == "paper"  # the rest is the paper's


def test_arm_posture_and_terrain_paths():
    """``arms[0].positions_deg[1][2]`` (the right arm's final elbow angle, deg) and
    ``terrain.left.rise`` [m] land where the loader reads them; the base document is unchanged."""
    import math

    _, paper = read_toml(PAPER)
    doc = sweep.set_path(paper, "arms[0].positions_deg[1][2]", 55.0)
    doc = sweep.set_path(doc, "terrain.left.rise", 0.3)
    sc = sweep.scenario_from_document(doc, PAPER)
    assert sc.maneuver.arms["armR"].positions[1][2] == pytest.approx(math.radians(55.0), rel=1e-15)
    assert sc.maneuver.arms["armL"].positions[1][2] == pytest.approx(math.radians(40.0), rel=1e-15)
    assert sc.terrain.left.rise == 0.3 and sc.terrain.right.rise == 0.24
    assert paper["arms"][0]["positions_deg"][1][2] == 40.0 and paper["terrain"]["left"]["rise"] == 0.16
    with pytest.raises(ParameterError, match=r"indexes arms\[0\].positions_deg\[1\] at \[3\], which has 3 elements"):
        sweep.set_path(paper, "arms[0].positions_deg[1][3]", 1.0)


@pytest.mark.slow
def test_sigkilled_sweep_resumes_to_the_uninterrupted_rows(reference, tmp_path):
    """Resumption: the CLI sweep (2 worker processes, each run held 0.1 s by the test hook) is
    SIGKILLed with its workers at a random number of rows, a half-written row file is left behind,
    and the sweep started again ends with exactly the 40 rows of the uninterrupted sweep; the rows
    written before the kill are not rewritten, and the temporary file is gone. Its progress bar
    counts done, failed and remaining runs."""
    out = tmp_path / "ds"
    runs = out / "runs"
    seed = int.from_bytes(os.urandom(4), "little")
    kill_at = random.Random(seed).randint(3, 30)
    cmd = [sys.executable, "-m", "swmr", "sweep", str(QUICK), "--out", str(out), "--processes", "2", "--no-progress"]
    env = dict(os.environ, SWMR_TEST_SWEEP_DELAY="0.1")
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while (not runs.is_dir() or len(list(runs.glob("*.parquet"))) < kill_at) and proc.poll() is None:
            assert time.monotonic() < deadline, "the sweep wrote no rows"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker processes (its session)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, f"the sweep ended before the kill (seed {seed})"
    before = {p.name: p.stat().st_ino for p in runs.glob("*.parquet")}
    assert kill_at <= len(before) < 40, f"seed {seed}"
    (runs / ".0123456789abcdef.parquet.x1y2.tmp").write_bytes(b"PAR1 half a row")  # a kill mid-write
    done = subprocess.run(cmd[:-1], check=False, capture_output=True, text=True, timeout=300)  # with its bar
    assert done.returncode == 0, done.stderr
    assert "40 runs (40 ok)" in done.stdout
    assert "40/40" in done.stderr and "done 40, failed 0, remaining 0" in done.stderr  # the progress bar
    files = sorted(p.name for p in runs.iterdir())
    assert len(files) == 40 and all(not f.startswith(".") for f in files), files
    assert {p.name: p.stat().st_ino for p in runs.glob("*.parquet") if p.name in before} == before
    _same_rows(sweep.load_dataset(out), reference)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_rows_of_the_local_default(reference, tmp_path):
    """Dask: the same 40 runs through a distributed.LocalCluster of 2 worker processes started
    here (``scheduler=`` its address) give the rows of the local default."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        df = sweep.run(QUICK, out=tmp_path / "ds", scheduler=cluster.scheduler_address)
    _same_rows(df, reference)


@pytest.mark.parametrize("address, words", [
    ("not-an-address", "ValueError"),
    ("tcp://127.0.0.1:1", "could be reached within 2 s"),  # port 1: nothing listens there
])
@pytest.mark.slow
def test_a_bad_scheduler_address_is_refused_by_name(tmp_path, monkeypatch, address, words):
    """A scheduler address that is no address, or one where no scheduler answers (the connect
    timeout shortened to 2 s here), is a ParameterError naming it, and no dataset folder is made."""
    pytest.importorskip("distributed")
    monkeypatch.setattr(sweep, "_CONNECT_TIMEOUT_S", 2.0)
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [4.0]\n')
    with pytest.raises(ParameterError) as err:
        sweep.run(spec, out=tmp_path / "ds", scheduler=address)
    assert err.value.field == "scheduler" and words in str(err.value)
    assert not (tmp_path / "ds").exists()


@pytest.mark.slow
def test_workers_start_a_local_cluster(tmp_path):
    """``--workers 2`` starts its own LocalCluster; its rows are those of the local processes."""
    pytest.importorskip("distributed")
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "robot.suspension.stiffness"\nvalues = [4e5, 5e5, 6e5]\n')
    done = subprocess.run([sys.executable, "-m", "swmr", "sweep", str(spec), "--out", str(tmp_path / "a"),
                           "--workers", "2", "--no-progress"], check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    _same_rows(sweep.load_dataset(tmp_path / "a"), sweep.run(spec, out=tmp_path / "b", processes=2))


@pytest.mark.slow
def test_failed_runs_are_rows_and_the_others_complete(tmp_path, monkeypatch):
    """Failures: a negative stiffness (refused by the parameters), a stiffness whose bump stops the
    step check refuses at dt = 5 ms, a gravity that pushes the wheels into the ground at once
    (physically invalid) and an unexpected exception in the worker are rows with their status and
    message; the runs beside them are ok. No real run here diverges: the step check refuses, before
    integrating, every divergence found (the 1e9 N/m stiffness is such a refusal, a "failed" row), so
    the "diverged" and "stopped" statuses are shown in the next test, raised by a stand-in simulate."""
    spec = _write_spec(tmp_path, (
        '[[parameter]]\npath = "robot.suspension.stiffness"\nvalues = [-1.0, 4.5e5, 1e9]\n'
        '[[parameter]]\npath = "robot.gravity"\nvalues = [9.81, 500.0]\n'
    ))
    df = sweep.run(spec, out=tmp_path / "ds", processes=2)
    rows = {(r["param.robot.suspension.stiffness"], r["param.robot.gravity"]): r for _, r in df.iterrows()}
    assert len(rows) == 6
    for g in (9.81, 500.0):
        assert rows[-1.0, g]["status"] == "failed"
        assert "robot.suspension.stiffness = -1.0 must be > 0 [N/m]" in rows[-1.0, g]["message"]
        assert rows[1e9, g]["status"] == "failed" and "too large for the bump stops" in rows[1e9, g]["message"]
        assert np.isnan(rows[-1.0, g]["metric.dlc_peak"])  # no samples, no metrics
    assert rows[4.5e5, 9.81]["status"] == "ok" and rows[4.5e5, 9.81]["message"] == ""
    bad = rows[4.5e5, 500.0]
    assert bad["status"] == "physically_invalid" and "below_ground" in bad["message"]

    victim = df["run_id"][df["status"] == "ok"].iloc[0]
    real = sweep.scenario_from_document

    def flaky(document, base_path):
        if sweep.run_id(document) == victim:
            raise ZeroDivisionError("a bug")
        return real(document, base_path)

    monkeypatch.setattr(sweep, "scenario_from_document", flaky)
    (tmp_path / "ds" / "runs" / f"{victim}.parquet").unlink()
    again = sweep.run(spec, out=tmp_path / "ds", processes=1).set_index("run_id")
    assert again.loc[victim, "status"] == "failed"
    assert again.loc[victim, "message"] == "internal error: ZeroDivisionError: a bug"
    assert len(again) == 6


def test_diverged_and_stopped_runs_are_told_apart(tmp_path, monkeypatch):
    """The "diverged" and "stopped" rows here come from a stand-in simulate, not from a real run:
    the step check refuses every divergence found so far before it happens (a "failed" row, above),
    so no real scenario is known that diverges. The stand-in raises simulate's SimulationDiverged
    (for the stop, with a partial whose status is "stopped", e.g. off a heightmap's edge): the rows
    say diverged and stopped, with the error's message and, for the stop, the metrics of the samples
    it kept (those of run_metrics on them). What this checks is the sweep's mapping of the errors
    to statuses and metrics, not that a divergence is detected."""
    import swmr.simulate
    from swmr.errors import SimulationDiverged
    from swmr.metrics import run_metrics

    spec = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [4.0, 5.0, 6.0]\n')
    real = swmr.simulate.simulate
    kept = real(sweep.scenario_from_document(sweep.Spec.load(spec).tasks()[0]["document"], PAPER))
    kept.info["status"] = "stopped"

    def stand_in(scenario, engine=None):
        speed = scenario.maneuver.speed.speeds[0]
        if speed == 4.0:
            raise SimulationDiverged("simulation diverged at t = 0.05 s: v[3]", time=0.05, channel="v[3]",
                                     last_good_q=None, last_good_v=None)
        if speed == 5.0:
            raise SimulationDiverged("simulation stopped at t = 0.1 s: off the map", time=0.1, channel="x",
                                     last_good_q=None, last_good_v=None, partial=kept)
        return real(scenario, engine=engine)

    monkeypatch.setattr(swmr.simulate, "simulate", stand_in)
    df = sweep.run(spec, out=tmp_path / "ds", processes=1).set_index("param.speed")
    assert df.loc[4.0, "status"] == "diverged" and df.loc[4.0, "message"] == "simulation diverged at t = 0.05 s: v[3]"
    assert df.loc[5.0, "status"] == "stopped" and "off the map" in df.loc[5.0, "message"]
    assert df.loc[5.0, "metric.dlc_peak"] == run_metrics(kept)["dlc_peak"]
    assert df.loc[6.0, "status"] == "ok"


@pytest.mark.slow
def test_a_worker_killed_by_a_signal_is_its_runs_row(tmp_path, monkeypatch):
    """A run whose worker process dies (SIGKILL from inside the run, by the test hook
    SWMR_TEST_SWEEP_KILL read in the worker) breaks the pool; that run becomes a failed row
    ("worker lost") and every other run completes in a new pool, with the rows of a clean sweep.
    The sweep started again (the worker no longer killed) runs that run again, and only it: its row
    is now the clean sweep's, the other row files are not rewritten."""
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [3.0, 4.0, 5.0, 6.0, 7.0, 8.0]\n')
    clean = sweep.run(spec, out=tmp_path / "clean", processes=1).set_index("run_id")
    victim = clean.index[2]
    monkeypatch.setenv("SWMR_TEST_SWEEP_KILL", victim)
    df = sweep.run(spec, out=tmp_path / "ds", processes=2).set_index("run_id")
    assert sorted(df.index) == sorted(clean.index)
    assert df.loc[victim, "status"] == "failed" and df.loc[victim, "message"].startswith("worker lost: BrokenProcessPool")
    others = df.drop(index=victim)
    assert (others["status"] == "ok").all()
    _same_rows(others.reset_index(), clean.drop(index=victim).reset_index())
    monkeypatch.delenv("SWMR_TEST_SWEEP_KILL")
    runs = tmp_path / "ds" / "runs"
    before = {p.name: p.stat().st_ino for p in runs.glob("*.parquet") if p.stem != victim}
    again = sweep.run(spec, out=tmp_path / "ds", processes=2)
    _same_rows(again, clean.reset_index())
    assert {p.name: p.stat().st_ino for p in runs.glob("*.parquet") if p.stem != victim} == before
    assert sorted(p.name for p in runs.iterdir()) == sorted(f"{r}.parquet" for r in clean.index)


def test_road_class_sweep_scales_the_response_by_the_class_step(tmp_path):
    """``terrain.road_class`` on the ISO 8608 road: one class up multiplies Gd(n0) by 4 (ISO 8608
    Table 1), i.e. the same seed's profile by 2; the robot is linear at these amplitudes, so the
    suspension travel and the tire-load variation double from class B to C to D. Tolerance 2%:
    the measured departure from linearity is <= 1% up to class D at 4 m/s (2% at class E)."""
    spec = tmp_path / "roads.toml"
    spec.write_text(f'[base]\nscenario = "{ROOT / "scenarios" / "iso8608_class_c.toml"}"\nduration_s = 2.0\n'
                    '[[parameter]]\npath = "terrain.road_class"\nvalues = ["B", "C", "D"]\n')
    df = sweep.run(spec, out=tmp_path / "ds", processes=1).set_index("param.terrain.road_class")
    assert (df["status"] == "ok").all()
    for metric in ("metric.peak_suspension_travel_m", "metric.dlc_rms"):
        for low, high in (("B", "C"), ("C", "D")):
            assert df.loc[high, metric] / df.loc[low, metric] == pytest.approx(2.0, rel=0.02), (metric, low, high)


def test_series_beside_the_rows(tmp_path):
    """``series = true``: each run's time series in ``series/<run_id>.parquet``, the samples of
    simulate() on that scenario (the same data contract table, to the bit)."""
    from swmr.simulate import simulate

    spec = _write_spec(tmp_path, 'series = true\n[[parameter]]\npath = "speed"\nvalues = [4.0, 8.0]\n')
    df = sweep.run(spec, out=tmp_path / "ds", processes=1)
    assert "__series__" not in df.columns
    task = next(t for t in sweep.Spec.load(spec).tasks() if t["params"] == {"speed": 8.0})
    series = pd.read_parquet(tmp_path / "ds" / "series" / f"{task['run_id']}.parquet")
    ref = simulate(sweep.scenario_from_document(task["document"], task["base_path"])).df.reset_index(drop=True)
    pd.testing.assert_frame_equal(series, ref, check_dtype=False, check_exact=True)  # str columns come back as Arrow strings
    assert sorted(p.stem for p in (tmp_path / "ds" / "series").iterdir()) == sorted(df["run_id"])


def test_latin_hypercube_and_random_designs(tmp_path):
    """lhs: every one of the n equal strata of each parameter holds exactly one point (the Latin
    property, counted here), within [low, high]; the same seed gives the same points, another
    seed others; random: uniform draws within the bounds."""
    body = ('samples = 12\nseed = 3\n[[parameter]]\npath = "robot.suspension.stiffness"\nlow = 3e5\nhigh = 9e5\n'
            '[[parameter]]\npath = "speed"\nlow = 2.0\nhigh = 10.0\n')
    lhs = sweep.Spec.load(_write_spec(tmp_path, 'design = "lhs"\n' + body, "lhs.toml"))
    points = lhs.points()
    assert len(points) == 12 and len(lhs.tasks()) == 12
    for path, lo, hi in (("robot.suspension.stiffness", 3e5, 9e5), ("speed", 2.0, 10.0)):
        x = np.array([p[path] for p in points])
        assert ((x >= lo) & (x <= hi)).all()
        assert sorted(np.floor((x - lo) / (hi - lo) * 12).astype(int)) == list(range(12))
    assert sweep.Spec.load(_write_spec(tmp_path, 'design = "lhs"\n' + body, "again.toml")).points() == points
    other = sweep.Spec.load(_write_spec(tmp_path, 'design = "lhs"\n' + body.replace("seed = 3", "seed = 4"), "o.toml"))
    assert other.points() != points
    rnd = sweep.Spec.load(_write_spec(tmp_path, 'design = "random"\n' + body, "rnd.toml")).points()
    x = np.random.default_rng(3).random((12, 2))
    assert [p["speed"] for p in rnd] == list(2.0 + x[:, 1] * 8.0)


@pytest.mark.parametrize("text, field, words", [
    ('[[parameter]]\npath = "robot.suspension.stifness"\nvalues = [1e5]\n', "parameter[0].path", "'stifness' is not one of"),
    ('[[parameter]]\npath = "speeed"\nvalues = [1.0]\n', "parameter[0].path", "'speeed' is not one of the top level"),
    ('[[parameter]]\npath = "terrain.road_class"\nvalues = ["C"]\n', "parameter[0].path", "'road_class' is not one of"),
    ('[[parameter]]\npath = "arms[5].times_s"\nvalues = [[0.0, 1.0]]\n', "parameter[0].path", "has 2 elements"),
    ('[[parameter]]\npath = "robot..x"\nvalues = [1]\n', "parameter[0].path", "is not a key path"),
    ('[[parameter]]\npath = "robot.suspension.stiffness.x"\nvalues = [1.0]\n', "parameter[0].path",
     "continues below robot.suspension.stiffness, which is a value in the scenario"),
    ('[[parameter]]\npath = "terrain.left.rise.x"\nvalues = [1.0]\n', "parameter[0].path",
     "continues below terrain.left.rise, which is the value 0.16 in the scenario"),
    ('[[parameter]]\npath = "duration_s.x"\nvalues = [1.0]\n', "parameter[0].path",
     "continues below duration_s, which is the value 0.1"),
    ('[[parameter]]\npath = "robot.suspension.stiffness"\nvalues = [-1.0, -2.0]\n', "parameter",
     "gives no run whose scenario can be read (all 2 refused); the first: paper.toml: robot.suspension.stiffness = -1.0 must be > 0"),
    ('[[parameter]]\npath = "speed"\nvalues = [1.0]\nlow = 0.0\nhigh = 2.0\n', "parameter[0]", "both values (grid) and low/high"),
    ('[[parameter]]\npath = "speed"\nlow = 0.0\nhigh = 2.0\n', "parameter[0].values", "is required for design = \"grid\""),
    ('design = "lhs"\nsamples = 4\n[[parameter]]\npath = "speed"\nvalues = [1.0]\n', "parameter[0].values", "is for design"),
    ('design = "lhs"\n[[parameter]]\npath = "speed"\nlow = 0.0\nhigh = 2.0\n', "samples", "is required"),
    ('design = "lhs"\nsamples = 4\n[[parameter]]\npath = "speed"\nlow = 2.0\nhigh = 2.0\n', "parameter[0].high", "must be > low"),
    ('design = "sobol"\n[[parameter]]\npath = "speed"\nvalues = [1.0]\n', "design", "must be one of"),
    ('[[parameter]]\npath = "speed"\nvalues = [1.0, 1.0]\n', "parameter[0].values", "the same value twice"),
    ('[[parameter]]\npath = "speed"\nvalue = [1.0]\n', "parameter[0].value", "is not a key of a parameter"),
    ('[[parameter]]\npath = "speed"\nvalues = [1.0]\n[[parameter]]\npath = "speed"\nvalues = [2.0]\n',
     "parameter[1].path", "is given twice"),
    ('series = 1\n[[parameter]]\npath = "speed"\nvalues = [1.0]\n', "series", "must be true or false"),
    ('seeds = 1\n[[parameter]]\npath = "speed"\nvalues = [1.0]\n', "seeds", "is not a key of a sweep spec"),
    ('', "parameter", "must be one or more [[parameter]] tables"),
])
def test_spec_errors_name_the_key(tmp_path, text, field, words):
    """Spec errors: each bad spec is refused before any run, naming the spec file and the key."""
    spec = _write_spec(tmp_path, text)
    with pytest.raises(ParameterError) as err:
        sweep.run(spec, out=tmp_path / "ds")
    assert err.value.field == f"spec.toml: {field}"
    assert words in str(err.value)
    assert not (tmp_path / "ds").exists()


@pytest.mark.slow
def test_bad_base_and_another_spec_in_the_dataset(tmp_path):
    """A base override the scenario refuses, a base scenario that is missing and a dataset of
    another spec are refused by name; the CLI says so in one line."""
    bad = tmp_path / "bad.toml"
    bad.write_text(f'[base]\nscenario = "{PAPER}"\nduration_s = -1.0\n[[parameter]]\npath = "speed"\nvalues = [1.0]\n')
    with pytest.raises(ParameterError, match=r"duration_s = -1.0 must be > 0"):
        sweep.run(bad, out=tmp_path / "x")
    missing = tmp_path / "missing.toml"
    missing.write_text('[base]\nscenario = "nowhere.toml"\n[[parameter]]\npath = "speed"\nvalues = [1.0]\n')
    with pytest.raises(ParameterError, match=r"missing.toml: base.scenario = 'nowhere.toml' names no file"):
        sweep.Spec.load(missing)
    a = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [4.0]\n', "a.toml")
    b = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [5.0]\n', "b.toml")
    sweep.run(a, out=tmp_path / "ds", processes=1)
    with pytest.raises(ParameterError, match="another sweep spec"):
        sweep.run(b, out=tmp_path / "ds", processes=1)
    done = subprocess.run([sys.executable, "-m", "swmr", "sweep", str(b), "--out", str(tmp_path / "ds")],
                          check=False, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and done.stderr.count("\n") == 1 and "another sweep spec" in done.stderr


def test_spec_toml_is_written_before_runs(tmp_path, monkeypatch):
    """A new dataset gets its spec.toml (atomically) before its runs/ folder, so that a kill between
    the two leaves a folder the sweep started again takes for its own (spec.toml, no runs/) and
    completes, not one it refuses as "not a sweep dataset" (runs/, no spec.toml)."""
    import swmr.result_files

    real, seen = swmr.result_files.write_text_atomically, []

    def write(path, text, *args, **kwargs):
        seen.append((Path(path).name, (Path(path).parent / "runs").exists()))
        return real(path, text, *args, **kwargs)

    monkeypatch.setattr(swmr.result_files, "write_text_atomically", write)
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [4.0, 6.0]\n')
    sweep.run(spec, out=tmp_path / "ds", processes=1)
    assert seen == [("spec.toml", False)]
    (tmp_path / "ds" / "runs" / (sweep.load_dataset(tmp_path / "ds").run_id[0] + ".parquet")).unlink()
    (tmp_path / "ds" / "runs" / (sweep.load_dataset(tmp_path / "ds").run_id[0] + ".parquet")).unlink()
    (tmp_path / "ds" / "runs").rmdir()  # the state a kill between the two leaves
    df = sweep.run(spec, out=tmp_path / "ds", processes=1)
    assert len(df) == 2 and (df.status == "ok").all()


def test_without_pyarrow_the_sweep_is_refused_before_any_run(tmp_path, monkeypatch):
    """Without pyarrow (its import failing) the sweep is refused at once, saying how to install it:
    no run is computed (execute is not called) and no dataset folder is made."""
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [4.0]\n')
    calls = []
    monkeypatch.setattr(sweep, "execute", lambda task: calls.append(task))
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(ParameterError, match=r'needs pyarrow: pip install "swmr\[parquet\]"'):
        sweep.run(spec, out=tmp_path / "ds", processes=1)
    assert calls == [] and not (tmp_path / "ds").exists()


def test_the_sweep_reads_the_scenario_schema_by_its_public_function():
    """swmr.scenario_file.schema_keys: the tables' keys the loader allows, as copies (changing them
    changes no loader), and the sweep uses no private name of swmr.scenario_file."""
    import ast

    from swmr import scenario_file

    keys = scenario_file.schema_keys()
    assert {"duration_s", "robot", "terrain", "maneuver"} <= keys["top"]
    assert {"road_class", "seed"} <= keys["terrain"]["iso8608"] and keys["track"] == {"rise", "flat_end",
                                                                                       "quintic_length", "wavelength"}
    assert "speed_m_s" in keys["maneuver"]["double_lane_change"] and keys["maneuver"]["straight"] == set()
    keys["top"].clear()
    keys["terrain"]["iso8608"].clear()
    assert scenario_file.schema_keys()["top"] and scenario_file.schema_keys()["terrain"]["iso8608"]
    tree = ast.parse(Path(sweep.__file__).read_text())
    private = [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr.startswith("_")
               and isinstance(n.value, ast.Name) and n.value.id == "sf"]
    private += [a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "swmr.scenario_file"
                for a in n.names if a.name.startswith("_")]
    assert private == []


def test_the_spec_point_is_where_the_comfort_metrics_are_taken(tmp_path):
    """``point = [x, y, z]`` [m, base frame]: the rows' ISO 2631-1 metrics are run_metrics' at that
    point (the same run_ids, another aw_z: 0.6 m ahead of the base origin the pitch on the class C
    road adds to the vertical acceleration, measured 0.0735 against 0.0754 m/s^2 in 0.5 s at 4 m/s;
    the test asks > 1%), equal to run_metrics at that point; the other metrics do not change. A bad
    point is refused by name. (The paper's scenario in 0.1 s gives aw_z ~ 5e-15: no test there.)"""
    from swmr.metrics import run_metrics
    from swmr.simulate import simulate

    body = (f'[base]\nscenario = "{ROOT / "scenarios" / "iso8608_class_c.toml"}"\nduration_s = 0.5\n'
            '[[parameter]]\npath = "speed"\nvalues = [4.0]\n')
    (tmp_path / "a.toml").write_text(body)
    (tmp_path / "b.toml").write_text("point = [0.6, 0.0, 0.0]\n" + body)
    here = sweep.run(tmp_path / "a.toml", out=tmp_path / "a", processes=1)
    ahead = sweep.run(tmp_path / "b.toml", out=tmp_path / "b", processes=1)
    assert list(here.run_id) == list(ahead.run_id)
    task = sweep.Spec.load(tmp_path / "b.toml").tasks()[0]
    ref = run_metrics(simulate(sweep.scenario_from_document(task["document"], task["base_path"])), point=(0.6, 0.0, 0.0))
    assert ahead["metric.aw_z"][0] == ref["aw_z"]  # the same computation: to the bit
    assert np.isfinite(here["metric.aw_z"][0]) and abs(ahead["metric.aw_z"][0] / here["metric.aw_z"][0] - 1) > 0.01
    assert ahead["metric.dlc_peak"][0] == here["metric.dlc_peak"][0]
    for bad in ("[0.6, 0.0]", '["a", 0.0, 0.0]', "[0.0, 0.0, nan]", "0.6"):
        with pytest.raises(ParameterError, match=r"spec.toml: point = .* must be \[x, y, z\]: 3 finite numbers"):
            (tmp_path / "spec.toml").write_text(f"point = {bad}\n" + body)
            sweep.Spec.load(tmp_path / "spec.toml")


@pytest.mark.slow
def test_sweep_report_calls_the_report(tmp_path):
    """``swmr sweep report DATASET`` writes the report of swmr.sweep_report beside the dataset."""
    pytest.importorskip("swmr.sweep_report")
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "robot.suspension.stiffness"\nvalues = [4e5, 5e5]\n'
                                 '[[parameter]]\npath = "speed"\nvalues = [4.0, 6.0]\n')
    sweep.run(spec, out=tmp_path / "ds", processes=1)
    done = subprocess.run([sys.executable, "-m", "swmr", "sweep", "report", str(tmp_path / "ds"),
                           "--out", str(tmp_path / "rep")], check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()).is_file() and Path(done.stdout.strip()).name == "report.md"


def test_sweep_report_without_the_report_module(tmp_path, monkeypatch):
    """Without swmr.sweep_report, ``swmr sweep report`` ends in one clear error line."""
    from click.testing import CliRunner

    from swmr.cli import main

    (tmp_path / "ds" / "runs").mkdir(parents=True)
    monkeypatch.setitem(sys.modules, "swmr.sweep_report", None)  # import fails
    res = CliRunner().invoke(main, ["sweep", "report", str(tmp_path / "ds")])
    assert res.exit_code == 1
    assert "needs swmr.sweep_report.write_report, which is missing" in res.output


def test_a_spec_given_as_a_dict_resumes_on_its_dataset(tmp_path):
    """spec.toml of a dict spec is valid TOML (the spec's JSON as a string): the sweep started again
    on the dataset finds it its own and runs nothing more."""
    spec = {"design": "grid", "base": {"scenario": str(ROOT / "scenarios" / "paper.toml"), "duration_s": 0.05},
            "parameter": [{"path": "speed", "values": [4.0, 6.0]}]}
    first = sweep.run(spec, out=tmp_path / "d", processes=1)
    again = sweep.run(spec, out=tmp_path / "d", processes=1)
    assert list(again.run_id) == list(first.run_id) and len(again) == 2
    assert (again.status == "ok").all()


@pytest.mark.slow
def test_a_sweep_whose_parent_alone_is_killed_resumes(tmp_path):
    """Only the sweep's own process SIGKILLed (not its process group, as a job manager or the OOM
    killer may do): its worker processes exit by themselves (none is left a few seconds later, so
    none holds the dataset's lock) and the sweep started again completes to all 6 rows."""
    psutil = pytest.importorskip("psutil")
    spec = _write_spec(tmp_path, '[[parameter]]\npath = "speed"\nvalues = [3.0, 4.0, 5.0, 6.0, 7.0, 8.0]\n')
    out = tmp_path / "ds"
    cmd = [sys.executable, "-m", "swmr", "sweep", str(spec), "--out", str(out), "--processes", "2", "--no-progress"]
    env = dict(os.environ, SWMR_TEST_SWEEP_DELAY="3")
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while len(parent.children(recursive=True)) < 2:  # the workers are running (each run sleeps 3 s)
            assert proc.poll() is None and time.monotonic() < deadline, "the sweep started no workers"
            time.sleep(0.05)
        time.sleep(1.0)
        children = parent.children(recursive=True)
        os.kill(proc.pid, signal.SIGKILL)  # the parent alone
        proc.wait(timeout=30)
        gone, alive = psutil.wait_procs(children, timeout=10)
        assert not alive, f"worker processes left behind: {alive}"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of its session (after a failure)
        except ProcessLookupError:
            pass
    assert len(list((out / "runs").glob("*.parquet"))) < 6
    done = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "6 runs (6 ok)" in done.stdout
