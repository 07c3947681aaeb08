"""Scenario TOML files: the paper's file is the paper's scenario; bad keys are named."""

from __future__ import annotations

from pathlib import Path

import pytest

from swmr.errors import ParameterError
from swmr.maneuver import QuinticTrajectory, Scenario, SpeedProfile
from swmr.scenario_file import load_scenario

PAPER_TOML = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"


def test_paper_toml_is_the_paper_scenario():
    assert load_scenario(PAPER_TOML) == Scenario.paper()


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_unknown_key_names_key_and_line(tmp_path):
    path = _write(tmp_path, 'name = "x"\nduration_s = 1.0\n\n[terrain]\nkind = "flat"\nlevle = 0.0\n')
    with pytest.raises(ParameterError, match=r"s.toml:6: terrain.levle .* not a known key"):
        load_scenario(path)


def test_wrong_type_names_key_and_line(tmp_path):
    path = _write(tmp_path, 'name = "x"\nduration_s = "long"\n')
    with pytest.raises(ParameterError, match=r"s.toml:2: duration_s = 'long' must be a finite number"):
        load_scenario(path)


def test_robot_overrides_and_bad_robot_values(tmp_path):
    good = _write(tmp_path, '[robot.suspension]\nstiffness = 6e5\n')
    assert load_scenario(good).robot.suspension.stiffness == 6e5
    bad = _write(tmp_path, '[robot.suspension]\nstiffness = -6e5\n')
    with pytest.raises(ParameterError, match=r"s.toml:2: robot.suspension.stiffness = -600000.0 must be > 0"):
        load_scenario(bad)


def test_arm_trajectory_in_degrees(tmp_path):
    path = _write(tmp_path, '[[arms]]\nname = "armL"\ntimes_s = [0.0, 1.0]\npositions_deg = [[0, 0, 0], [90, 0, 0]]\n')
    sc = load_scenario(path)
    q, qd, qdd = sc.arm_trajectory("armL")(1.0)
    assert q[0] == pytest.approx(3.141592653589793 / 2, rel=1e-15)
    with pytest.raises(ParameterError, match=r"arms\[0\].name"):
        load_scenario(_write(tmp_path, '[[arms]]\nname = "armX"\ntimes_s = [0.0]\npositions_deg = [[0, 0, 0]]\n'))


def test_quintic_is_smooth_and_hits_waypoints():
    """Position, velocity and acceleration continuous; rest at waypoints; derivatives consistent."""
    traj = QuinticTrajectory((1.0, 2.0, 4.0), ((0.0,), (1.0,), (-0.5,)))
    for t, expected in ((1.0, 0.0), (2.0, 1.0), (4.0, -0.5)):
        q, qd, qdd = traj(t)
        assert q[0] == pytest.approx(expected, abs=1e-15)
        assert abs(qd[0]) < 1e-12 and abs(qdd[0]) < 1e-12
    h = 1e-6
    for t in (1.3, 2.7, 3.9):
        qp, qdp, _ = traj(t + h)
        qm, qdm, _ = traj(t - h)
        _, qd, qdd = traj(t)
        # central differences of a quintic: truncation ~h^2, round-off ~1e-16/h
        assert (qp - qm)[0] / (2 * h) == pytest.approx(qd[0], abs=1e-8)
        assert (qdp - qdm)[0] / (2 * h) == pytest.approx(qdd[0], abs=1e-7)


def test_speed_profile_position_is_the_integral_of_speed():
    sp = SpeedProfile(times=(1.0, 3.0), speeds=(2.0, 6.0))
    h = 1e-6
    for t in (0.5, 1.5, 2.2, 3.5):
        assert (sp(t + h)[0] - sp(t - h)[0]) / (2 * h) == pytest.approx(sp(t)[1], abs=1e-8)
        assert (sp(t + h)[1] - sp(t - h)[1]) / (2 * h) == pytest.approx(sp(t)[2], abs=1e-7)
    assert sp(3.0)[0] == pytest.approx(2.0 * 1.0 + 2.0 * 4.0, abs=1e-12)  # 1 s at 2 m/s, mean 4 m/s for 2 s
