"""Run metrics (swmr.metrics): a synthetic Result whose answers are known by hand, and a real bump run
checked metric by metric against independent computations (the table's columns, the suspension law,
Pinocchio's frame acceleration), on both engines; summary.json carries the same numbers."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

import swmr
from swmr import iso2631
from swmr.dynamics import RobotDynamics
from swmr.errors import ParameterError
from swmr.maneuver import Maneuver, Scenario, SpeedProfile
from swmr.metrics import run_metrics
from swmr.model import build_robot
from swmr.params import WHEEL_NAMES
from swmr.result import Result, contract_columns
from swmr.simulate import simulate
from swmr.terrain import Bump

FS, N = 100.0, 400  # 4 s at the default output rate: whole periods of 1, 2, 2.5 and 4 Hz
U, OMEGA, RX, H, B, AZ = 2.0, 0.5, 0.4, 0.5, 3.0, 2.0  # the synthetic base motion, see _synthetic


def _synthetic() -> Result:
    """A Result made by hand (not a simulation): the paper's robot standing at home, with
    - tire forces FR = 1000 + 100 sin(2 pi 2.5 t), FL = 800 but 0 on samples 100-119, BR = 1200,
      BL = 900 but 0 on samples 110-129 [N]; the margin 0.5 + 0.3 cos(2 pi 0.25 t), NaN where < 3 wheels;
    - suspension travel FR 0.05 sin(2 pi 2.5 t), BL -0.08 on sample 70 [m];
    - armR tau2 = -300 N m on sample 50, armL tau3 = 250; armR f1 = (300, 400, 0) N on sample 60,
      armL n1 = (0, 6, 8) N m on sample 80;
    - base velocity v_lin = (U, 0, 0), w = (0, 0, OMEGA sin(2 pi 2 t)); acceleration a_lin = (0, 0,
      AZ sin(2 pi 4 t)), a_ang = (0, B sin(2 pi t), 0) (not a consistent motion: the formula is what is tested).
    """
    robot = build_robot(swmr.PAPER)
    t = np.arange(N) / FS
    q = np.tile(robot.home_configuration(), (N, 1))
    v, a = np.zeros((N, robot.model.nv)), np.zeros((N, robot.model.nv))
    iq = robot.suspension_idx_q
    q[:, iq[0]] = 0.05 * np.sin(2 * np.pi * 2.5 * t)
    q[70, iq[3]] = -0.08
    v[:, 0] = U
    v[:, 5] = OMEGA * np.sin(2 * np.pi * 2.0 * t)
    a[:, 2] = AZ * np.sin(2 * np.pi * 4.0 * t)
    a[:, 4] = B * np.sin(2 * np.pi * 1.0 * t)
    p = swmr.PAPER
    cols = contract_columns(p.arm_names, [arm.n_joints for arm in p.arms], p.traction)
    df = pd.DataFrame({c: np.zeros(N) for c in cols})
    df["t"] = t
    tires = {"FR": 1000 + 100 * np.sin(2 * np.pi * 2.5 * t), "FL": np.full(N, 800.0), "BR": np.full(N, 1200.0),
             "BL": np.full(N, 900.0)}
    tires["FL"][100:120] = 0.0
    tires["BL"][110:130] = 0.0
    for w in WHEEL_NAMES:
        df[f"tire_force_{w}"] = tires[w]
    contact = sum((tires[w] > 0).astype(int) for w in WHEEL_NAMES)
    margin = 0.5 + 0.3 * np.cos(2 * np.pi * 0.25 * t)
    for c in ("stab_fa", "stab_mhs", "stab_margin"):
        df[c] = np.where(contact < 3, np.nan, margin)
    df["stab_edge"] = np.where(contact < 3, "", "BL-BR")
    df["wheels_in_contact"] = contact.astype(np.int64)
    df.loc[50, "armR_tau2"] = -300.0
    df.loc[:, "armL_tau3"] = 250.0
    df.loc[60, ["armR_f1_x", "armR_f1_y"]] = [300.0, 400.0]
    df.loc[80, ["armL_n1_y", "armL_n1_z"]] = [6.0, 8.0]
    return Result(t, q, v, a, df, p, "synthetic")


def test_synthetic_result_gives_the_hand_computed_metrics():
    """Every metric of the hand-made Result (see _synthetic) against its value by hand. Tolerances:
    1e-12 relative (rounding only; the weighting is exact on whole periods, swmr.iso2631)."""
    m = run_metrics(_synthetic(), point=(RX, 0.0, H))
    dt = 0.01
    # samples 110-119 stand on two wheels (FL and BL unloaded): they count as margin 0, the first at 1.10 s;
    # elsewhere the smallest margin is 0.2 at 2.0 s
    assert m["min_stability_margin"] == 0.0 and m["min_stability_margin_t_s"] == pytest.approx(1.10, abs=1e-12)
    assert m["stability_undefined_time_s"] == pytest.approx(10 * dt, rel=1e-12)  # samples 110-119: two wheels
    assert m["min_wheels_in_contact"] == 2.0 and m["lowest_tire_load_N"] == 0.0
    assert m["liftoff_time_s_FL"] == pytest.approx(20 * dt) and m["liftoff_time_s_BL"] == pytest.approx(20 * dt)
    assert m["liftoff_time_s"] == pytest.approx(30 * dt, rel=1e-12)  # samples 100-129: at least one wheel up
    assert m["liftoff_time_s_FR"] == m["liftoff_time_s_BR"] == 0.0
    # DLC: FR a sine of 100 N on 1000 N; FL 800 N with 5 % of the samples at 0 (mean 760 N)
    assert m["static_tire_load_N_FR"] == pytest.approx(1000.0, rel=1e-12)
    assert m["dlc_FR"] == pytest.approx(0.1 / math.sqrt(2), rel=1e-12)
    assert m["dlc_peak_FR"] == pytest.approx(0.1, rel=1e-12)
    assert m["static_tire_load_N_FL"] == pytest.approx(760.0, rel=1e-12)
    assert m["dlc_FL"] == pytest.approx(math.sqrt(0.95 * 0.05) / 0.95, rel=1e-12)
    assert m["dlc_peak_FL"] == pytest.approx(1.0, rel=1e-12)
    assert m["dlc_BR"] == 0.0 and m["dlc_peak_BR"] == 0.0
    assert m["dlc_rms"] == m["dlc_FL"] and m["dlc_peak"] == pytest.approx(1.0, rel=1e-12)
    assert m["peak_suspension_travel_m_FR"] == pytest.approx(0.05, rel=1e-12)
    assert m["peak_suspension_travel_m"] == 0.08 and m["peak_suspension_travel_m_BL"] == 0.08
    assert m["peak_arm_torque_Nm"] == 300.0 and m["peak_arm_torque_Nm_armR_2"] == 300.0
    assert m["peak_arm_torque_Nm_armL_3"] == 250.0 and m["peak_arm_torque_Nm_armR_1"] == 0.0
    assert m["peak_interaction_force_N"] == pytest.approx(500.0, rel=1e-15) and m["peak_interaction_force_N_armL"] == 0.0
    assert m["peak_interaction_moment_Nm"] == pytest.approx(10.0, rel=1e-15)
    # comfort at r = (RX, 0, H): B_a_p = a_lin + w x v_lin + alpha x r + w x (w x r), by hand:
    #   x: B H sin(2 pi t) + (OMEGA^2 RX / 2) cos(2 pi 4 t) (+ a constant, which the weighting removes)
    #   y: U OMEGA sin(2 pi 2 t)
    #   z: AZ sin(2 pi 4 t) - B RX sin(2 pi t)
    wd, wk = (lambda f: float(iso2631.gain("Wd", f))), (lambda f: float(iso2631.gain("Wk", f)))
    s2 = math.sqrt(2)
    aw_x = math.hypot(B * H / s2 * wd(1.0), OMEGA**2 * RX / 2 / s2 * wd(4.0))
    aw_y = U * OMEGA / s2 * wd(2.0)
    aw_z = math.hypot(AZ / s2 * wk(4.0), B * RX / s2 * wk(1.0))
    assert m["aw_x"] == pytest.approx(aw_x, rel=1e-12)
    assert m["aw_y"] == pytest.approx(aw_y, rel=1e-12)
    assert m["aw_z"] == pytest.approx(aw_z, rel=1e-12)
    assert m["aw_total"] == pytest.approx(math.sqrt(aw_x**2 + aw_y**2 + aw_z**2), rel=1e-12)
    assert m["aw_band_hz"] == pytest.approx(FS / 2, rel=1e-12)
    # at the base origin: no lever arm, only the w x v_lin term and a_lin remain
    m0 = run_metrics(_synthetic())
    assert m0["aw_x"] < 1e-12 and m0["aw_z"] == pytest.approx(AZ / s2 * wk(4.0), rel=1e-12)


def test_metrics_are_floats_and_nan_where_undefined():
    """All values are floats; a robot that never touches the ground (all tire forces 0) has no DLC and
    no defined margin: NaN, not a number made up."""
    res = _synthetic()
    for w in WHEEL_NAMES:
        res.df[f"tire_force_{w}"] = 0.0
    res.df["stab_margin"] = np.nan
    m = run_metrics(res)
    assert all(type(x) is float for x in m.values())
    assert math.isnan(m["min_stability_margin"]) and math.isnan(m["dlc_rms"]) and math.isnan(m["dlc_FR"])
    assert m["liftoff_time_s"] == pytest.approx((N - 1) * 0.01 + 0.01, rel=1e-12)  # every sample, N dt


@pytest.mark.parametrize("point", [(1.0, 2.0), "here", (0.0, np.nan, 1.0)])
def test_a_bad_point_is_named(point):
    with pytest.raises(ParameterError, match="point"):
        run_metrics(_synthetic(), point=point)


# --- a real run: a bump under the left track throws FL and BL -----------------------------------------

def _bump_scenario() -> Scenario:
    """The paper's robot at 5 m/s over a 0.25 m, 0.3 m long bump under its left track, 1 s: FL and BL
    leave the ground (measured: 0.03 s and 0.04 s), all four are back by the end."""
    return Scenario.paper().replace(terrain=Bump(start=2.4, length=0.3, bump_height=0.25, y_min=0.0),
                                    maneuver=Maneuver(speed=SpeedProfile.constant(5.0)), duration=1.0)


@pytest.fixture(scope="module", params=["compiled", "python"])
def bump_run(request):
    res = simulate(_bump_scenario(), engine=request.param)
    assert res.info["status"] == "ok"
    return res


POINT = (0.8, -0.3, 0.6)  # [m], base frame: a seat ahead of and above the base CM


def _pinocchio_point_acceleration(res: Result, point) -> np.ndarray:
    """The point's classical acceleration on the base axes, from Pinocchio: a frame added at ``point``
    on the free flyer, pin.getFrameClassicalAcceleration(..., LOCAL) at every sample (independent of
    the metric's cross products)."""
    robot = build_robot(res.params)
    model = robot.model.copy() if hasattr(robot.model, "copy") else pin.Model(robot.model)
    base = model.frames[robot.base_frame_id]
    fid = model.addFrame(pin.Frame("seat", base.parentJoint, robot.base_frame_id,
                                   pin.SE3(np.eye(3), np.asarray(point, float)), pin.FrameType.OP_FRAME))
    data = model.createData()
    out = np.empty((len(res.t), 3))
    for k in range(len(res.t)):
        pin.forwardKinematics(model, data, res.q[k], res.v[k], res.a[k])
        pin.updateFramePlacement(model, data, fid)
        out[k] = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL).linear
    return out


def test_bump_run_metrics_against_independent_computations(bump_run):
    """On both engines, each metric against a computation from other data:
    - lift-off time per wheel and for any wheel: the samples whose tire_force column is 0, times the
      output interval (a wheel does lift: FL);
    - peak suspension travel: the travel solved from the suspension_force column and the force law
      (F - preload - C sdot) / k (inside the stroke: no bump stop), to 1e-9 m (the force's rounding);
    - DLC: numpy's std and mean of the tire columns, to 1e-12 relative;
    - margin, lowest load, arm torques, wrench norms: numpy over the columns, exactly;
    - aw at a seat point: Pinocchio's classical frame acceleration weighted by swmr.iso2631, to 1e-9
      relative (the two differ by rounding)."""
    res, df = bump_run, bump_run.df
    m = run_metrics(res, point=POINT)
    dt = float(res.t[1] - res.t[0])
    tires = df[[f"tire_force_{w}" for w in WHEEL_NAMES]].to_numpy()
    assert (tires[:, 1] == 0).sum() >= 2, "the bump must throw FL"
    for i, w in enumerate(WHEEL_NAMES):
        assert m[f"liftoff_time_s_{w}"] == pytest.approx((tires[:, i] == 0).sum() * dt, rel=1e-9, abs=1e-15)
    assert m["liftoff_time_s"] == pytest.approx((tires == 0).any(axis=1).sum() * dt, rel=1e-9)
    assert m["lowest_tire_load_N"] == tires.min() == 0.0
    # suspension travel from the force law
    robot = build_robot(res.params)
    preload = RobotDynamics(robot, _bump_scenario()).preload
    sp = res.params.suspension
    sdot = res.v[:, robot.suspension_idx_v]
    force = df[[f"susp_force_{w}" for w in WHEEL_NAMES]].to_numpy()
    travel = (force - preload - sp.damping * sdot) / sp.stiffness
    assert np.max(np.abs(travel)) < res.params.suspension_stroke  # no bump stop in the law
    assert m["peak_suspension_travel_m"] == pytest.approx(np.max(np.abs(travel)), abs=1e-9)
    for i, w in enumerate(WHEEL_NAMES):
        assert m[f"peak_suspension_travel_m_{w}"] == pytest.approx(np.max(np.abs(travel[:, i])), abs=1e-9)
        mean = tires[:, i].mean()
        assert m[f"dlc_{w}"] == pytest.approx(tires[:, i].std() / mean, rel=1e-12)
        assert m[f"dlc_peak_{w}"] == pytest.approx(np.max(np.abs(tires[:, i] - mean)) / mean, rel=1e-12)
    assert m["dlc_peak_FL"] >= 1.0  # a lifted wheel: its load falls by all of it (and rises more on impact)
    margin = df["stab_margin"].to_numpy()
    assert m["min_stability_margin"] == np.nanmin(margin)
    assert m["min_stability_margin_t_s"] == res.t[np.nanargmin(margin)]
    assert m["stability_undefined_time_s"] == pytest.approx((df["wheels_in_contact"] < 3).sum() * dt, abs=1e-15)
    taus = [c for c in df.columns if "_tau" in c]
    assert m["peak_arm_torque_Nm"] == df[taus].abs().to_numpy().max()
    for kind, key in (("f1", "peak_interaction_force_N"), ("n1", "peak_interaction_moment_Nm")):
        peak = max(np.linalg.norm(df[[f"{a}_{kind}_{c}" for c in "xyz"]].to_numpy(), axis=1).max()
                   for a in res.params.arm_names)
        assert m[key] == pytest.approx(peak, rel=1e-15)
    acc = _pinocchio_point_acceleration(res, POINT)
    fs = 1.0 / dt
    for k, (axis, weighting) in enumerate((("x", "Wd"), ("y", "Wd"), ("z", "Wk"))):
        assert m[f"aw_{axis}"] == pytest.approx(iso2631.weighted_rms(acc[:, k], fs, weighting), rel=1e-9)
    assert 0.0 < m["aw_z"] < 50.0


def test_summary_json_carries_the_metrics(bump_run, tmp_path):
    """Result.save writes run_metrics (default point) into summary.json's "metrics" (NaN as null), the
    same numbers to the bit; the loaded Result gives them again (CSV keeps every float exactly)."""
    res = bump_run
    m = run_metrics(res)
    d = res.save(tmp_path / "bump")
    saved = json.loads((d / "summary.json").read_text())["metrics"]
    assert saved == {k: (None if math.isnan(x) else x) for k, x in m.items()}
    assert run_metrics(Result.load(d)) == m
    assert res.summary()["metrics"] == m


def test_short_and_partial_results():
    """No sample, or one: every metric NaN (no interval, no spectrum) but the peaks of that one sample;
    a diverged run's last row (NaN accelerations and table entries) is left out, not propagated."""
    res = _synthetic()
    empty = Result(res.t[:0], res.q[:0], res.v[:0], res.a[:0], res.df.iloc[:0], res.params, "empty")
    assert all(math.isnan(x) for x in run_metrics(empty).values())
    one = run_metrics(Result(res.t[:1], res.q[:1], res.v[:1], res.a[:1], res.df.iloc[:1], res.params, "one"))
    assert math.isnan(one["aw_z"]) and math.isnan(one["liftoff_time_s"]) and one["lowest_tire_load_N"] == 800.0
    a, df = res.a.copy(), res.df.copy()
    a[-1, :] = np.nan
    df.loc[N - 1, "tire_force_FR"] = np.nan
    cut = run_metrics(Result(res.t, res.q, res.v, a, df, res.params, "diverged"))
    head = run_metrics(Result(res.t[:-1], res.q[:-1], res.v[:-1], res.a[:-1], res.df.iloc[:-1], res.params, "head"))
    assert cut == head
    with pytest.raises(ParameterError, match="tire_force_FR"):
        run_metrics(Result(res.t, res.q, res.v, res.a, res.df.drop(columns=["tire_force_FR"]), res.params, "x"))


def test_streamed_cli_summary_has_the_api_metrics(tmp_path, monkeypatch):
    """`swmr simulate` streams the run into the writer in blocks (here 7 rows, re-cut to 16): its
    summary.json's metrics are run_metrics of the same run simulated in memory, to the bit."""
    from click.testing import CliRunner

    import swmr.result_writer as rw
    import swmr.simulate as sim
    from swmr.cli import main

    monkeypatch.setattr(sim, "SINK_BLOCK", 7)
    monkeypatch.setattr(rw, "BLOCK", 16)
    out = tmp_path / "cli"
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.5", "--no-plot", "--out", str(out)])
    assert res.exit_code == 0, res.output
    streamed = json.loads((out / "summary.json").read_text())["metrics"]
    m = run_metrics(simulate(swmr.Scenario.paper(), duration=0.5))
    assert streamed == {k: (None if math.isnan(x) else x) for k, x in m.items()}
    assert streamed["min_wheels_in_contact"] == 4.0 and streamed["aw_z"] > 0.0


def test_a_metric_that_fails_costs_the_result_nothing(tmp_path, monkeypatch):
    """A metrics error is written into summary.json's metrics section; every file is still saved
    and the result reloads (a metric must never lose a run)."""
    from swmr import result_writer

    def broken(self, *args, **kwargs):
        raise RuntimeError("a broken metric")

    monkeypatch.setattr(result_writer.MetricsAccumulator, "update", broken)
    res = simulate(Scenario.paper(), duration=0.2)
    out = res.save(tmp_path / "r")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["metrics"] == {"error": "RuntimeError: a broken metric"}
    assert len(Result.load(out)) == len(res)
