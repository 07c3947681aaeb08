"""Bad scenario files: every refusal names the file, the line and the TOML key path."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from swmr.errors import ParameterError, SwmrError
from swmr.params import JointType
from swmr.scenario_file import load_scenario

PAPER_TOML = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"
PAPER_LINES = PAPER_TOML.read_text().splitlines()

PRISMATIC_ROBOT = """
[[robot.arms]]
name = "armP"
mount = [-1.5, -0.9, 0.5]
link_masses = [900.0, 600.0]
link_lengths = [0.8, 3.0]
joint_types = ["revolute", "prismatic"]

[[arms]]
name = "armP"
times_s = [0.0, 1.0]
"""


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _paper_with(tmp_path, line: int, text: str) -> Path:
    """scenarios/paper.toml with its line ``line`` (from 1) replaced by ``text``."""
    lines = list(PAPER_LINES)
    assert lines[line - 1].split("=")[0].strip() == text.split("=")[0].strip()  # same key, new value
    lines[line - 1] = text
    return _write(tmp_path, "\n".join(lines) + "\n")


def _refused(path, pattern):
    with pytest.raises(ParameterError, match=pattern) as info:
        load_scenario(path)
    assert isinstance(info.value, SwmrError) and isinstance(info.value, ValueError)
    return str(info.value)


@pytest.mark.parametrize(
    "text, pattern",
    [
        ('[keeper]\nenabled = "false"\n', r"^s.toml:2: keeper.enabled = 'false' must be true or false$"),
        ("[keeper]\nspeed_frequency = true\n", r"^s.toml:2: keeper.speed_frequency = True must be a finite number$"),
        ('[speed]\ntimes_s = ["0"]\n', r"^s.toml:2: speed.times_s = \['0'\] must be an array of finite numbers \[s\]$"),
        ("[speed]\nspeeds_m_s = [true]\n", r"^s.toml:2: speed.speeds_m_s = \[True\] must be an array"),
        ("[speed]\nstart_x = false\n", r"^s.toml:2: speed.start_x = False must be a finite number$"),
        ("prescribed_arms = 1\n", r"^s.toml:1: prescribed_arms = 1 must be true or false$"),
        ("dt_s = true\n", r"^s.toml:1: dt_s = True must be a finite number$"),
        ('[[arms]]\nname = "armL"\ntimes_s = ["0"]\npositions_deg = [[0, 0, 0]]\n', r"^s.toml:3: arms\[0\].times_s = \['0'\]"),
        (
            '[[arms]]\nname = "armL"\ntimes_s = [0, 1]\npositions_deg = [[0, 0, 0], [0, "30", 0]]\n',
            r"^s.toml:4: arms\[0\].positions_deg\[1\] = \[0, '30', 0\] must be an array of finite numbers$",
        ),
        ('[[arms]]\nname = "armL"\ntimes_s = [0]\npositions = [[true, 0, 0]]\n', r"^s.toml:4: arms\[0\].positions\[0\]"),
    ],
)
def test_values_of_the_wrong_toml_type_are_refused(tmp_path, text, pattern):
    """Booleans must be TOML booleans, numbers numbers (not booleans, not strings)."""
    _refused(_write(tmp_path, text), pattern)


def test_the_key_of_the_right_table_is_named(tmp_path):
    """terrain.left.rise is line 26 of paper.toml, not the right track's rise (line 20)."""
    assert PAPER_LINES[19].startswith("rise") and PAPER_LINES[25].startswith("rise")
    _refused(_paper_with(tmp_path, 26, 'rise = "x"'), r"^s.toml:26: terrain.left.rise = 'x' must be a finite number$")
    _refused(_paper_with(tmp_path, 20, "rise = nan"), r"^s.toml:20: terrain.right.rise = nan")


def test_the_second_array_of_tables_element_is_named(tmp_path):
    """The second [[arms]] (armL, line 52 of paper.toml) is reported at its own line."""
    _refused(_paper_with(tmp_path, 52, 'times_s = [2.0, "6"]'), r"^s.toml:52: arms\[1\].times_s")
    _refused(_paper_with(tmp_path, 46, 'name = "armX"'), r"^s.toml:46: arms\[0\].name = 'armX'")
    _refused(_paper_with(tmp_path, 51, 'name = "armR"'), r"^s.toml:51: arms\[1\].name = 'armR' is given twice \(also arms\[0\]\)")


def test_lines_inside_multi_line_values_are_no_tables(tmp_path):
    """A multi-line array's rows (``[0, 0, 0],``) do not open a table; a dotted key is found too."""
    text = (
        '[[arms]]\nname = "armL"\ntimes_s = [0.0, 1.0]\npositions_deg = [\n    [0, 0, 0],\n    [0],\n]\n'
        "[terrain]\nkind = \"flat\"\nlevel = 0.0\n"
    )
    _refused(_write(tmp_path, text), r"^s.toml:4: arms\[0\].positions_deg\[1\] = \[0\] must have 3 values \(one per joint of armL\)$")
    _refused(_write(tmp_path, 'name = "x"\nrobot.suspension.stiffness = -1.0\n'), r"^s.toml:2: robot.suspension.stiffness = -1.0")


@pytest.mark.parametrize(
    "line, text, pattern",
    [
        (29, "wavelength = -16.0", r"^s.toml:29: terrain.left.wavelength = -16.0 must be > 0 \[m\]$"),
        (22, "quintic_length = 0.0", r"^s.toml:22: terrain.right.quintic_length = 0.0 must be > 0 \[m\]$"),
        (17, "blend = -2.0", r"^s.toml:17: terrain.blend = -2.0 must be > 0 \[m\]$"),
    ],
)
def test_terrain_errors_name_the_toml_key(tmp_path, line, text, pattern):
    """What TrackProfile / PaperTerrain refuse is reported at the file's key and line."""
    _refused(_paper_with(tmp_path, line, text), pattern)


def test_bump_errors_name_the_toml_key(tmp_path):
    path = _write(tmp_path, '[terrain]\nkind = "bump"\nlength = -1.0\n')
    _refused(path, r"^s.toml:3: terrain.length = -1.0 must be > 0 \[m\]$")


def test_missing_heightmap_file_is_named(tmp_path):
    """A heightmap that is not there: a ParameterError naming the key and the path looked for."""
    path = _write(tmp_path, '[terrain]\nkind = "heightmap"\nfile = "nope.npz"\n')
    message = _refused(path, r"^s.toml:3: terrain.file = 'nope.npz' names no file")
    assert str(tmp_path / "nope.npz") in message


def test_bad_heightmap_file_is_named(tmp_path):
    """A heightmap the loader refuses (NaN on line 4 of the CSV): both files and lines are named."""
    (tmp_path / "bad.csv").write_text("x,y,z\n0,0,0\n0,1,0\n1,0,nan\n1,1,0\n")
    path = _write(tmp_path, '[terrain]\nkind = "heightmap"\nfile = "bad.csv"\n')
    _refused(path, r"^s.toml:3: terrain.file = 'bad.csv' is not a valid heightmap: bad.csv:4 ")
    np.savez(tmp_path / "good.npz", x=[0.0, 1.0], y=[0.0, 1.0], z=np.zeros((2, 2)))
    good = _write(tmp_path, '[terrain]\nkind = "heightmap"\nfile = "good.npz"\n', name="g.toml")
    assert load_scenario(good).terrain.z.shape == (2, 2)


def test_positions_deg_is_refused_on_an_arm_with_a_prismatic_joint(tmp_path):
    """Degrees of a prismatic joint would be metres scaled by pi/180: refused; SI positions work."""
    path = _write(tmp_path, PRISMATIC_ROBOT + "positions_deg = [[0, 0], [30, 0.5]]\n")
    message = _refused(path, r"^s.toml:12: arms\[0\].positions_deg = .* prismatic")
    assert "use positions in SI units" in message
    sc = load_scenario(_write(tmp_path, PRISMATIC_ROBOT + "positions = [[0, 0], [0.5, 0.25]]\n", name="si.toml"))
    assert sc.robot.arm("armP").joint_types[1] is JointType.PRISMATIC
    q, _, _ = sc.arm_trajectory("armP")(1.0)
    np.testing.assert_array_equal(q, [0.5, 0.25])


@pytest.mark.parametrize(
    "text, pattern",
    [
        ('name = "x"\nduration_s = -1.0\n', r"^s.toml:2: duration_s = -1.0 must be > 0 \[s\]$"),
        ("dt_s = 0.0\n", r"^s.toml:1: dt_s = 0.0 must be > 0 \[s\]$"),
        ("dt_s = 0.004\noutput_dt_s = 0.01\n", r"^s.toml:2: output_dt_s = 0.01 must be a multiple of dt"),
        ('[[arms]]\nname = "armL"\ntimes_s = [0.0]\npositions_deg = [[0, 0]]\n', r"^s.toml:4: arms\[0\].positions_deg\[0\] = \[0, 0\] must have 3 values"),
        ('[[arms]]\nname = "armL"\ntimes_s = [1.0, 0.0]\npositions = [[0, 0, 0], [0, 0, 0]]\n', r"^s.toml:3: arms\[0\].times_s = .* strictly increasing"),
        ("[speed]\ntimes_s = [0.0, 2.0]\n", r"^s.toml:1: speed.speeds_m_s = .* must be 2 finite speeds"),
        ("[speed]\ntimes_s = [2.0, 1.0]\nspeeds_m_s = [1.0, 2.0]\n", r"^s.toml:2: speed.times_s = .* strictly increasing"),
    ],
)
def test_scenario_errors_name_the_toml_key(tmp_path, text, pattern):
    """Scenario's fields (duration, dt, output_dt, ...) are reported as the file's keys, with the line."""
    _refused(_write(tmp_path, text), pattern)


def test_paper_toml_still_loads():
    assert load_scenario(PAPER_TOML).duration == 8.0
    assert re.search(r"wavelength = 16.0", PAPER_LINES[28])
