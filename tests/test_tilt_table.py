"""The tilt-table test (swmr.stability.tilt): paper robot, arms at home, against hand statics."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from click.testing import CliRunner

import swmr
from swmr.cli import main
from swmr.errors import ParameterError
from swmr.stability.tilt import MEASURES, tilt_table


@pytest.fixture(scope="module")
def roll(paper_robot):
    return tilt_table(paper_robot, direction="roll")


@pytest.fixture(scope="module")
def pitch(paper_robot):
    return tilt_table(paper_robot, direction="pitch")


def tip_by_hand(params, b: float, h0: float) -> tuple[float, float]:
    """Tilt [deg] and base roll (or pitch) [deg] at the onset of tip-over, by hand statics.

    At the onset the uphill tires carry nothing and each downhill tire ``F = W cos(theta) / 2``
    (W = total weight). Then everything is known in closed form, given theta:

    - the series corner rate ``k = ks kt / (ks + kt)`` and the roll stiffness
      ``K_roll = 4 k b^2`` (two corners per side, ``b`` the half track; the half wheelbase in
      pitch) set the body's roll at the onset, to first order ``phi ~ W b cos(theta) / K_roll``
      (4.1 deg in roll); exactly, from the corner geometry: the downhill wheel centres sit
      ``F / kt`` lower than the uphill ones, and the suspension travels differ by
      ``s_dn - s_up``, so ``2 b sin(phi) = F / kt + (s_dn - s_up) cos(phi)``;
    - the travels: along the base z axis each suspension carries the tire force's component
      ``F cos(phi)``, minus that of the table's friction (the keeper's equal shares,
      ``f = W sin(theta) / 4`` per wheel, pulling the wheel down along the rolled base z:
      ``f sin(phi)``), minus the wheel's weight ``mw g cos(theta + phi)``, less the preload
      ``F0 = m_sprung g / 4``: ``s = (F cos(phi) - f sin(phi) - mw g cos(theta + phi) - F0) / ks``
      (``F = 0`` uphill);
    - the wheels roll with the body (the suspension slides along the base z axis) and each
      contact point lies below its wheel centre, so the CM moves relative to the downhill
      contact line by the CM height above the downhill wheel centre, ``hc = hc0 - s_dn`` (plus
      the wheels' own shift, ``2 mw (s_dn + s_up) / M``): the lever is
      ``L = b cos(phi) - hc sin(phi)`` (not ``h sin(phi)``: the ground is not what rolls);
    - the unloaded springs lift the CM: ``h = (r - F / kt) + b sin(phi) + hc cos(phi)``.

    The onset is where the tilted gravity through the CM meets the downhill contact line:
    ``tan(theta) = L / h``, solved for theta by bisection. ``h0`` is the CM height above the
    ground at rest, ``hc0 = h0 - (r - W / (4 kt))``.
    """
    g, M = params.gravity, params.total_mass
    W, mw, F0 = M * g, params.wheel.mass, params.sprung_mass * g / 4
    ks, kt, r = params.suspension.stiffness, params.tire.stiffness, params.wheel.radius
    hc0 = h0 - (r - W / (4 * kt))

    def onset(theta):
        F, f = W * math.cos(theta) / 2, W * math.sin(theta) / 4
        phi = 0.0
        for _ in range(60):  # fixed point: phi changes the travels by ~1e-3 of themselves
            s_dn = (F * math.cos(phi) - f * math.sin(phi) - mw * g * math.cos(theta + phi) - F0) / ks
            s_up = (-f * math.sin(phi) - mw * g * math.cos(theta + phi) - F0) / ks
            phi = math.asin((F / kt + (s_dn - s_up) * math.cos(phi)) / (2 * b))
        hc = hc0 + 2 * mw * (s_dn + s_up) / M - s_dn
        lever = b * math.cos(phi) - hc * math.sin(phi)
        height = (r - F / kt) + b * math.sin(phi) + hc * math.cos(phi)
        return math.tan(theta) - lever / height, phi

    lo, hi = 0.1, 1.5
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if onset(mid)[0] < 0 else (lo, mid)
    return math.degrees(lo), math.degrees(onset(lo)[1])


def rest_com_height(robot) -> float:
    """CM height [m] at rest on level ground, from swmr.equilibrium.static_equilibrium (not the tilt code)."""
    from swmr.dynamics import RobotDynamics
    from swmr.equilibrium import static_equilibrium
    from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
    from swmr.terrain import Flat

    params = robot.params
    arms = {a.name: QuinticTrajectory.hold(a.home) for a in params.arms}
    sc = Scenario(name="rest", robot=params, terrain=Flat(0.0),
                  maneuver=Maneuver(arms=arms, speed=SpeedProfile.constant(0.0)))
    q, _ = static_equilibrium(RobotDynamics(robot, sc))
    return float(pin.centerOfMass(robot.model, robot.model.createData(), q)[2])


@pytest.mark.slow
@pytest.mark.parametrize("which", ["roll", "pitch"])
def test_every_measure_reaches_zero_where_the_uphill_tires_unload(which, roll, pitch):
    """Each measure (stab_fa, stab_mhs, stab_margin) reaches 0 within 0.2 deg of the tilt at which
    the uphill wheels' tire forces reach 0, is positive on the way there, and the uphill tires
    really are (nearly) unloaded at the last equilibrium while the downhill ones carry the weight."""
    res = {"roll": roll, "pitch": pitch}[which]
    assert res.uphill_wheels == (("FL", "BL") if which == "roll" else ("BR", "BL"))
    assert math.isfinite(res.tire_zero_deg)
    for m in MEASURES:
        zero = res.measure_zero_deg[m]
        assert abs(zero - res.tire_zero_deg) < 0.2, (m, zero, res.tire_zero_deg)  # the tolerance
        assert np.all(res.measures[m] > 0.0), m  # stable on the whole branch up to the onset
    up = [swmr.WHEEL_NAMES.index(w) for w in res.uphill_wheels]
    last = res.tire_forces[-1]
    weight = swmr.PAPER.total_mass * swmr.PAPER.gravity
    assert np.max(last[up]) < 1e-4 * weight  # 27 N: the bisection ends within 1e-4 deg of lift-off
    # the downhill pair carries the normal load W cos(theta) (rest: tire forces balance gravity)
    assert np.sum(last) == pytest.approx(weight * math.cos(math.radians(res.angles_deg[-1])), rel=1e-6)


@pytest.mark.parametrize("which, half", [("roll", 1.7), ("pitch", 2.0)])
def test_tilt_lies_below_the_rigid_estimate_as_the_compliance_explains(which, half, roll, pitch, paper_robot):
    """The tilt at which the uphill tires unload lies below the rigid estimate atan(d / h) (d half
    the track 3.4 m in roll, half the wheelbase 4 m in pitch; h the CM height at rest, taken from
    static_equilibrium), by as much as the suspension and tire compliance explain: it equals the
    hand statics of :func:`tip_by_hand` (formula in its docstring) to 0.01 deg, and so does the
    body's roll (pitch) there.

    Tolerance 0.01 deg: the hand statics neglect nothing of the model but the wheels' small
    lateral shift with their travel (cm over 1.7 m, below 1e-4 deg); the measured difference is
    ~1e-6 deg. The compliance moves the onset by 2.3 deg (roll) and 1.9 deg (pitch), and leaving
    out its smaller parts is caught: the table's friction jacking the suspensions shifts the hand
    value by 0.12 deg (0.10 in pitch), the cruder lever ``h sin(phi)`` by ~0.4 deg."""
    res = {"roll": roll, "pitch": pitch}[which]
    h0 = rest_com_height(paper_robot)
    assert res.com_height == pytest.approx(h0, abs=1e-9)  # tilt 0 is static_equilibrium's rest (its 1e-9 tol)
    rigid = math.degrees(math.atan(half / h0))
    assert res.edge_distance == pytest.approx(half, abs=1e-9)  # wheels centred under the CM (params)
    assert res.rigid_deg == pytest.approx(rigid, abs=1e-9)
    hand, phi = tip_by_hand(swmr.PAPER, half, h0)
    assert rigid - res.tire_zero_deg > 1.5  # the compliance matters
    assert res.tire_zero_deg == pytest.approx(hand, abs=0.01)
    body = res.base_roll_deg if which == "roll" else res.base_pitch_deg
    assert abs(body[-1]) == pytest.approx(phi, abs=0.01)  # [deg] same budget as the tilt


@pytest.mark.slow
def test_stiff_suspension_and_tires_tip_near_the_rigid_estimate():
    """With suspension and tires 100 times stiffer the robot is nearly rigid: the onset moves to
    within 0.03 deg below atan(half track / h) (the compliance drop scales with the compliance:
    2.25 deg / 100 = 0.023 deg), and every measure with it (0.03 deg: that drop plus the
    force-angle measure's secant, 0.01 deg where it meets 0 tangentially)."""
    p = swmr.with_value(swmr.PAPER, "suspension.stiffness", 45e6)
    p = swmr.with_value(p, "tire.stiffness", 45e7)
    res = tilt_table(p, direction="roll", step_deg=2.0)
    assert 0.0 < res.rigid_deg - res.tire_zero_deg < 0.03
    for m in MEASURES:
        assert res.measure_zero_deg[m] == pytest.approx(res.rigid_deg, abs=0.03), m


def test_left_downhill_mirrors_roll_and_the_robot_is_not_modified(paper_robot, roll):
    """Tilting towards +y (azimuth 90 deg) gives the roll result mirrored (the paper robot is
    symmetric about its x-z plane) to 1e-6 deg, with the left edge; the caller's robot keeps its
    gravity."""
    before = np.array(paper_robot.model.gravity.linear)
    left = tilt_table(paper_robot, direction=90.0)
    assert np.array_equal(paper_robot.model.gravity.linear, before)
    assert left.edge == "FL-BL" and left.uphill_wheels == ("FR", "BR")
    assert left.tire_zero_deg == pytest.approx(roll.tire_zero_deg, abs=1e-6)  # mirror: rounding of the solves


def test_bad_inputs_are_refused_naming_the_field():
    """A bad direction, range or arm pose raises ParameterError naming it."""
    cases = [
        ({"direction": "sideways"}, "direction"),
        ({"direction": float("nan")}, "direction"),
        ({"max_deg": 90.0}, "max_deg"),
        ({"step_deg": 0.0}, "step_deg"),
        ({"arm_pose": {"armX": (0, 0, 0)}}, "arm_pose.armX"),
        ({"arm_pose": {"armR": (0.0, 0.1)}}, "arm_pose.armR"),
    ]
    for kwargs, field in cases:
        with pytest.raises(ParameterError) as err:
            tilt_table(swmr.PAPER, **kwargs)
        assert err.value.field == field, kwargs


@pytest.mark.slow
def test_cli_writes_the_table_and_the_figure_and_prints_the_angles(tmp_path, roll):
    """`swmr stability tilt --out DIR` writes tilt-roll.csv (the same table as the API), .png and
    .json, and prints every angle; a bad --direction or --arm-pose is a usage error (exit 2)."""
    out = tmp_path / "tilt"
    runner = CliRunner()
    res = runner.invoke(main, ["stability", "tilt", "--out", str(out)])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "tilt-roll.csv")
    assert np.allclose(table["tilt_deg"], roll.angles_deg, rtol=1e-9)  # the CSV's 10 digits
    assert np.allclose(table["tire_force_FL"], roll.tire_forces[:, 1], rtol=1e-9, atol=1e-6)
    assert (out / "tilt-roll.png").stat().st_size > 10_000  # a drawn figure, not an empty file
    summary = json.loads((out / "tilt-roll.json").read_text())
    assert summary["tire_zero_deg"] == pytest.approx(roll.tire_zero_deg, abs=1e-12)
    assert f"uphill tire forces reach 0 at {roll.tire_zero_deg:8.3f} deg" in res.output
    for m in MEASURES:
        assert f"{m:<11} reaches 0 at {roll.measure_zero_deg[m]:8.3f} deg" in res.output
    assert f"atan(d / h) = {roll.rigid_deg:8.3f} deg" in res.output
    for bad in (["--direction", "up"], ["--arm-pose", "armR=0,30"], ["--arm-pose", "armQ=0,0,0"]):
        res = runner.invoke(main, ["stability", "tilt", "--out", str(tmp_path / "bad"), *bad])
        assert res.exit_code == 2, (bad, res.output)
        assert "Invalid value" in res.output, bad
    assert not (tmp_path / "bad").exists()  # refused before anything is written


@pytest.mark.slow
def test_arms_swung_downhill_bring_the_onset_forward(tmp_path, paper_robot, roll):
    """Both arms swung to the right (waist -90 deg, over the downhill side) move the CM towards the
    downhill edge: the edge distance is the CM's (from static_equilibrium's rest, its own
    solver) to the right contact line, the rigid estimate atan(d / h) and the onset drop below
    the home pose's, every measure still meets 0 within 0.2 deg of the tire crossing, and
    `--arm-pose armR=-90,0,0 --arm-pose armL=-90,0,0` (degrees) gives the API's result."""
    from swmr.dynamics import RobotDynamics
    from swmr.equilibrium import static_equilibrium
    from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
    from swmr.terrain import Flat

    pose = {"armR": (-math.pi / 2, 0.0, 0.0), "armL": (-math.pi / 2, 0.0, 0.0)}
    res = tilt_table(paper_robot, direction="roll", arm_pose=pose)
    arms = {name: QuinticTrajectory.hold(v) for name, v in pose.items()}
    sc = Scenario(name="rest", robot=swmr.PAPER, terrain=Flat(0.0),
                  maneuver=Maneuver(arms=arms, speed=SpeedProfile.constant(0.0)))
    dyn = RobotDynamics(paper_robot, sc)
    q, v = static_equilibrium(dyn)
    com = pin.centerOfMass(paper_robot.model, paper_robot.model.createData(), q)
    fr, _, br, _ = dyn.evaluate(0.0, q, v).wheel_centre  # the contact points are below the centres
    # the right edge (the body pitches and rolls at rest, so FR and BR differ in y) at the CM's x
    right_y = br[1] + (fr[1] - br[1]) * (com[0] - br[0]) / (fr[0] - br[0])
    # 1e-6 m: the two solvers' equilibria agree to their tolerance (1e-9 of g), scaled by the compliance
    assert res.edge_distance == pytest.approx(com[1] - right_y, abs=1e-6)
    assert res.com_height == pytest.approx(com[2], abs=1e-6)
    assert res.edge_distance < 1.1  # the arms' CM reach: about 0.65 m of the 1.7 m half track
    assert res.rigid_deg == pytest.approx(math.degrees(math.atan2(res.edge_distance, res.com_height)), abs=1e-12)
    assert res.tire_zero_deg < res.rigid_deg < roll.rigid_deg - 10.0
    for m in MEASURES:
        assert abs(res.measure_zero_deg[m] - res.tire_zero_deg) < 0.2, m  # the tolerance
    out = tmp_path / "arms"
    cli = CliRunner().invoke(main, ["stability", "tilt", "--arm-pose", "armR=-90,0,0", "--arm-pose", "armL=-90,0,0",
                                    "--out", str(out)])
    assert cli.exit_code == 0, cli.output
    summary = json.loads((out / "tilt-roll.json").read_text())
    assert summary["tire_zero_deg"] == pytest.approx(res.tire_zero_deg, abs=1e-9)  # deg -> rad of the CLI


@pytest.mark.slow
def test_diagonal_tilt_stands_on_three_wheels_before_it_tips(paper_robot):
    """Downhill towards the front-right corner (azimuth -45 deg): the far corner BL lifts first
    (its tire force 0 from then on, the three others loaded), the robot stands on three wheels,
    and tips later over the right edge when FL unloads too; every measure, on the three-wheel
    polygon by then, meets 0 within 0.2 deg of that onset (the issue's tolerance)."""
    res = tilt_table(paper_robot, direction=-45.0)
    assert res.edge == "BR-FR" and res.uphill_wheels == ("FL", "BL")
    assert set(res.lift_off_deg) == {"BL"}
    lift = res.lift_off_deg["BL"]
    assert 0.0 < lift < res.tire_zero_deg - 5.0
    bl = swmr.WHEEL_NAMES.index("BL")
    after = res.angles_deg > lift + 1e-3  # past the bisection's bracket (1e-4 deg)
    assert np.all(res.tire_forces[after, bl] == 0.0)
    others = np.delete(res.tire_forces[after], bl, axis=1)
    assert np.all(others > 0.0)
    for m in MEASURES:
        assert abs(res.measure_zero_deg[m] - res.tire_zero_deg) < 0.2, m


def test_cli_output_files_are_complete_or_absent(tmp_path, monkeypatch):
    """A failure while writing the figure leaves no partial file and no temporary file behind
    (each output is written beside its name and renamed into place)."""
    from click.testing import CliRunner

    import swmr.stability.tilt as tilt
    from swmr.cli import main

    def broken(result, path):
        path.write_bytes(b"half a PNG")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(tilt, "plot_tilt", broken)  # the command imports it when it runs
    out = tmp_path / "tilt"
    res = CliRunner().invoke(main, ["stability", "tilt", "--step", "5", "--out", str(out)])
    assert res.exit_code == 1 and "No space left" in res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["tilt-roll.csv", "tilt-roll.json"]  # written whole before the failure; no .png, no .tmp
