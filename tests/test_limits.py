"""Size limits (swmr.limits): each is refused with the numbers, before the memory is taken,
and inputs finer than the step are refused (or warned about) with the numbers."""

from __future__ import annotations

import dataclasses
import logging
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import swmr
from swmr import limits
from swmr.errors import InputFileError, ParameterError
from swmr.maneuver import Maneuver, QuinticTrajectory, Scenario, SpeedProfile
from swmr.params import ArmParams
from swmr.scenario_file import load_scenario
from swmr.terrain import Bump, Heightmap, PaperTerrain, TrackProfile

PAPER = swmr.PAPER


def _arm(n: int, name: str = "a") -> ArmParams:
    return ArmParams(name=name, mount=(0.0, 0.0, 0.5), link_masses=(10.0,) * n, link_lengths=(0.1,) * n)


# --- the robot ------------------------------------------------------------------------------------


def test_dof_limit_is_what_four_pinocchio_data_fit_in_the_budget():
    """MAX_DOF is derived, not guessed: four Data of 32 nv^3 bytes fit the budget at MAX_DOF."""
    assert 4 * limits.PIN_DATA_BYTES_PER_NV3 * limits.MAX_DOF**3 <= limits.PIN_DATA_MEMORY_BUDGET
    assert 4 * limits.PIN_DATA_BYTES_PER_NV3 * (limits.MAX_DOF + 10) ** 3 > limits.PIN_DATA_MEMORY_BUDGET
    assert limits.MAX_ARM_JOINTS == limits.MAX_DOF - 10


def test_a_1000_link_arm_is_refused_before_anything_is_built():
    """The issue's 1000-link arm (all 24 GB, in pinocchio.Data's nv^3 tensors) is refused at once,
    from the length of link_masses, with the limit and why."""
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"^link_masses = '1000 entries' has more than 190 entries \(swmr.limits.MAX_ARM_JOINTS"):
        _arm(1000)
    with pytest.raises(ParameterError, match=r"^arms\[0\].link_masses = '1000 entries'"):
        swmr.with_value(PAPER, "arms[0].link_masses", (10.0,) * 1000)
    assert time.perf_counter() - t0 < 1.0  # nothing built: milliseconds


def test_the_joint_limit_counts_all_arms():
    """Two arms of 100 links (200 > 190 in all) are refused naming the count and nv; 190 pass."""
    with pytest.raises(ParameterError, match=r"^arms = '200 joints in 2 arms' is more than 190 arm joints in all, i.e. nv = 210 > 200"):
        dataclasses.replace(PAPER, arms=(_arm(100, "a"), _arm(100, "b")))
    assert len(dataclasses.replace(PAPER, arms=(_arm(95, "a"), _arm(95, "b"))).arms) == 2


# --- time -----------------------------------------------------------------------------------------


def test_step_count_is_bounded_with_the_numbers():
    """duration / dt above MAX_STEPS (24 h at 200 us/step) is refused, naming the step count."""
    with pytest.raises(ParameterError, match=r"^duration = 10000000.0 at dt = 0.005 s is 2e\+09 steps, more than 4.32e\+08 \(swmr.limits.MAX_STEPS"):
        Scenario(duration=1e7, output_dt=100.0)
    Scenario(duration=2e6, output_dt=100.0)  # 4e8 steps: within the limit


def test_dt_floor():
    with pytest.raises(ParameterError, match=r"^dt = 1e-08 must be >= 1e-07 s \(swmr.limits.MIN_DT"):
        Scenario(dt=1e-8, output_dt=1e-8, duration=1e-6)


def test_output_samples_are_bounded_by_memory():
    """A run whose samples would not fit OUTPUT_MEMORY_BUDGET is refused with the sizes.

    104 values per recorded sample of the paper robot: 92 before issue 15, and per wheel its tire
    deflection and wheel-centre x, y (the sources of the tire_deflection_W and contact_x/y_W columns)."""
    with pytest.raises(ParameterError, match=r"^output_dt = 0.005 gives 2e\+07 output samples of 104 values .* 49.9 GB"):
        Scenario(duration=1e5, output_dt=0.005)


def test_huge_and_non_finite_numbers_are_refused_not_overflowed():
    """An int beyond float range, or inf, in a duration is refused naming the field."""
    with pytest.raises(ParameterError, match=r"^duration = .* must be finite \[s\]"):
        Scenario(duration=10**400)
    with pytest.raises(ParameterError, match=r"^duration = inf must be > 0 \[s\]"):
        Scenario(duration=float("inf"))


# --- names ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, why",
    [
        ("", "must not be empty"),
        ("..", "must not be '.' or '..'"),
        (".", "must not be '.' or '..'"),
        ("../escape", "must not contain '/'"),
        ("/etc", "must not contain '/'"),
        ("a\\b", "must not contain '/'"),
        ("a\0b", "control characters"),
        ("a\nb", "control characters"),
        ("-rf", "must not start with '-'"),
        (".paper.tmp-4000000-ab", "must not start with '.'"),  # would look like a stale temporary folder
        (".hidden", "must not start with '.'"),
        (" pad", "white space"),
        ("x" * 101, "at most 100 characters"),
        (b"paper", "must be a string"),
        (None, "must be a string"),
    ],
)
def test_scenario_name_is_one_safe_path_component(name, why):
    """The name becomes results/<name>/: anything but one ordinary folder name is refused."""
    with pytest.raises(ParameterError, match="^name = ") as info:
        Scenario(name=name)
    assert why in str(info.value)


def test_ordinary_names_pass():
    for name in ("paper", "run 2", "bump_0.3m", "é"):
        assert Scenario(name=name).name == name


# --- inputs finer than the step -------------------------------------------------------------------


def test_a_bump_shorter_than_a_few_steps_is_refused_with_the_numbers():
    """At 8 m/s and dt = 5 ms a step travels 4 cm: a 5 cm bump lasts 1.25 steps (< 3): refused."""
    with pytest.raises(ParameterError) as info:
        Scenario(terrain=Bump(length=0.05))
    assert str(info.value) == (
        "terrain.length = 0.05 is crossed in only 1.25 steps, fewer than 3 (swmr.limits.MIN_FEATURE_STEPS): the "
        "step cannot resolve it; at the top speed 8 m/s and dt = 0.005 s a step travels 0.04 m: make it at least "
        "0.12 m long, or dt at most 0.00208 s"
    )
    Scenario(terrain=Bump(length=0.05), maneuver=Maneuver(speed=SpeedProfile.constant(0.0)))  # never crossed


def test_a_bump_of_a_few_steps_is_warned_about(caplog):
    """A 30 cm bump at 4 cm a step (7.5 steps, < 10) is accepted with a warning giving the numbers."""
    with caplog.at_level(logging.WARNING, logger="swmr.maneuver"):
        Scenario(terrain=Bump(length=0.3))
    assert "terrain.length = 0.3 is crossed in only 7.5 steps" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="swmr.maneuver"):
        Scenario.paper()
    assert caplog.text == ""  # the paper's features are 200-400 steps long


def test_a_short_wavelength_is_refused():
    short = PaperTerrain(left=TrackProfile(0.16, wavelength=0.1))
    with pytest.raises(ParameterError, match=r"^terrain.left.wavelength = 0.1 is crossed in only 2.5 steps"):
        Scenario(terrain=short)


def test_a_bump_with_y_min_above_y_max_is_refused():
    with pytest.raises(ParameterError, match=r"^y_min = 1.0 must be < y_max = -1.0 \[m\]"):
        Bump(y_min=1.0, y_max=-1.0)
    with pytest.raises(ParameterError, match=r"^y_max = nan must be a number or \+-inf"):
        Bump(y_max=float("nan"))


def test_an_arm_segment_of_two_steps_is_refused():
    """A 10 ms segment at dt = 5 ms is 2 steps: refused, naming the arm and the segment."""
    traj = QuinticTrajectory((1.0, 1.01), ((0.0, 0.0, 0.0), (0.0, 0.5, 0.0)))
    with pytest.raises(ParameterError, match=r"^maneuver.arms.armL.times = \[1.0, 1.01\] has a segment of only 2 steps.* from 1 s to 1.01 s"):
        Scenario(maneuver=Maneuver(arms={"armL": traj}))
    with pytest.raises(ParameterError, match=r"^maneuver.speed.times = \[0.0, 0.01\] has a segment of only 2 steps"):
        Scenario(maneuver=Maneuver(speed=SpeedProfile(times=(0.0, 0.01), speeds=(0.0, 1.0))))


def test_a_short_segment_in_a_file_names_the_key_and_line(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[[arms]]\nname = "armL"\ntimes_s = [1.0, 1.01]\npositions_deg = [[0, 0, 0], [0, 30, 0]]\n')
    with pytest.raises(ParameterError, match=r"^s.toml:3: arms\[0\].times_s = \[1.0, 1.01\] has a segment of only 2 steps"):
        load_scenario(path)


# --- scenario files -------------------------------------------------------------------------------


def test_special_files_are_refused_before_reading(tmp_path):
    """A directory, a FIFO (which would block) and /dev/zero (endless) are refused by stat."""
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    for path, kind in ((tmp_path, "a directory"), (fifo, "a FIFO"), (Path("/dev/zero"), "a character device")):
        with pytest.raises(InputFileError, match=f"^{path}: is {kind}") as info:
            load_scenario(path)
        assert "not a regular file" in str(info.value)


def test_scenario_file_size_limit(tmp_path):
    path = tmp_path / "big.toml"
    path.write_bytes(b"# " + b"x" * limits.MAX_SCENARIO_BYTES + b"\n")
    with pytest.raises(ParameterError, match=r"big.toml: has 1000003 bytes, more than 1000000"):
        load_scenario(path)


@pytest.mark.parametrize(
    "content, pattern",
    [
        (b'\xef\xbb\xbfname = "x"\n', r"s.toml: starts with a UTF-8 byte-order mark"),
        ('name = "x"\n'.encode("utf-16"), r"s.toml: is UTF-16 text"),
        (b'name = "x"\n# caf\xe9\n', r"s.toml:2: is not UTF-8 text \(invalid continuation byte at byte 16: b'\\xe9\\n'\)"),
        (b"a = " + b"[" * 100_000 + b"]" * 100_000 + b"\n", r"s.toml: nests tables and arrays deeper than 32 .*: 100000 brackets deep"),
        (b"a = " + b"{b = " * 40 + b"1" + b"}" * 40 + b"\n", r"s.toml: nests .*: 40 brackets deep"),
        (b"a" + b".a" * 40 + b" = 1\n", r"s.toml: nests tables and arrays deeper than 32 levels"),
        (b'a = "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["\n', r"s.toml:1: a = .* is not a known key"),  # brackets in a string
    ],
)
def test_undecodable_or_too_deep_files_are_refused(tmp_path, content, pattern):
    """Encoding and nesting are checked before the TOML parser recurses; strings are no brackets."""
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=pattern):
        load_scenario(path)
    assert time.perf_counter() - t0 < 5.0  # a scan of 200 kB: well under a second


@pytest.mark.slow
def test_swmr_simulate_dev_zero_ends_at_once():
    """`swmr simulate /dev/zero` neither reads forever nor prints a traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "swmr", "simulate", "/dev/zero", "--no-plot"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode != 0
    assert "is a character device, not a regular file" in proc.stderr and "Traceback" not in proc.stderr


# --- heightmaps -----------------------------------------------------------------------------------


def _npy_header_only(path: Path, shape, dtype="<f8") -> None:
    """An .npy file whose header claims ``shape`` but which holds no data."""
    with path.open("wb") as fh:
        np.lib.format.write_array_header_1_0(fh, {"descr": dtype, "fortran_order": False, "shape": shape})


def test_a_huge_npy_grid_is_refused_from_its_header(tmp_path):
    """A 100 kB-header file claiming 1e5 x 1e5 cells (80 GB) is refused from the header alone."""
    path = tmp_path / "huge.npy"
    _npy_header_only(path, (100_001, 100_001))
    with pytest.raises(ParameterError, match=r"^huge.npy = \(100001, 100001\) has 10000000000 grid cells, more than 50000000"):
        Heightmap.load(path)


def _zip(path: Path, members: dict[str, bytes], method=zipfile.ZIP_STORED) -> None:
    with zipfile.ZipFile(path, "w", compression=method) as zf:
        for name, data in members.items():
            zf.writestr(name, data)


def _npy_bytes(a: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def test_a_huge_npz_member_is_refused_from_its_header(tmp_path):
    axis = _npy_bytes(np.arange(2.0))
    header = tmp_path / "h.npy"
    _npy_header_only(header, (20_000, 20_000))  # 4e8 cells
    path = tmp_path / "huge.npz"
    _zip(path, {"x.npy": axis, "y.npy": axis, "z.npy": header.read_bytes()})
    with pytest.raises(ParameterError, match=r"^huge.npz:z = \(20000, 20000\) has 400000000 grid cells"):
        Heightmap.load(path)


def test_a_zip_bomb_is_refused_from_the_directory(tmp_path):
    """A member that decompresses 10 MB from a few hundred bytes (bzip2: far past deflate's
    1032:1) is refused before it is decompressed."""
    axis = _npy_bytes(np.arange(2.0))
    path = tmp_path / "bomb.npz"
    _zip(path, {"x.npy": axis, "y.npy": axis, "z.npy": b"\0" * 10_000_000}, method=zipfile.ZIP_BZIP2)
    with pytest.raises(ParameterError, match=r"^bomb.npz:z.npy = '10000000 bytes from \d+' decompresses more than 1100:1"):
        Heightmap.load(path)


def test_decompressed_size_limit(tmp_path, monkeypatch):
    """A member larger, decompressed, than MAX_HEIGHTMAP_ARRAY_BYTES (here lowered to 1 kB) is refused
    from the zip directory."""
    monkeypatch.setattr(limits, "MAX_HEIGHTMAP_ARRAY_BYTES", 1000)
    axis = _npy_bytes(np.arange(2.0))
    path = tmp_path / "big.npz"
    _zip(path, {"x.npy": axis, "y.npy": axis, "z.npy": _npy_bytes(np.zeros((2, 1000)))})
    with pytest.raises(ParameterError, match=r"^big.npz:z.npy = '16128 bytes decompressed' is larger than 1000 bytes"):
        Heightmap.load(path)


def test_an_npz_with_many_members_is_refused(tmp_path):
    path = tmp_path / "many.npz"
    _zip(path, {f"m{i}.npy": b"" for i in range(100)})
    with pytest.raises(ParameterError, match=r"^many.npz = '100 members' is not a heightmap: at most 64 members"):
        Heightmap.load(path)


def test_heightmap_files_that_are_no_files_or_too_big(tmp_path, monkeypatch):
    """A directory named .npz, a FIFO named .csv, and a CSV over MAX_CSV_BYTES: refused by stat."""
    (tmp_path / "d.npz").mkdir()
    with pytest.raises(ParameterError, match=r"d.npz: is a directory, not a regular file"):
        Heightmap.load(tmp_path / "d.npz")
    os.mkfifo(tmp_path / "p.csv")
    with pytest.raises(ParameterError, match=r"p.csv: is a FIFO \(named pipe\), not a regular file"):
        Heightmap.load(tmp_path / "p.csv")
    monkeypatch.setattr(limits, "MAX_CSV_BYTES", 100)
    (tmp_path / "g.csv").write_text("x,y,z\n" + "0,0,0\n" * 20)
    with pytest.raises(ParameterError, match=r"g.csv: has 126 bytes, more than 100, the limit of a .csv heightmap \(swmr.limits.MAX_CSV_BYTES\)"):
        Heightmap.load(tmp_path / "g.csv")


def test_a_csv_that_is_not_utf8_is_refused(tmp_path):
    (tmp_path / "g.csv").write_bytes(b"x,y,z\n0,0,\xff\n")
    with pytest.raises(ParameterError, match=r"g.csv = 'csv' is not UTF-8 text"):
        Heightmap.load(tmp_path / "g.csv")


def test_heightmap_in_memory_cell_limit(monkeypatch):
    monkeypatch.setattr(limits, "MAX_HEIGHTMAP_CELLS", 10)
    with pytest.raises(ParameterError, match=r"^heightmap.z = \(4, 4\) has 16 grid cells, more than 10"):
        Heightmap(np.arange(4.0), np.arange(4.0), np.zeros((4, 4)))
