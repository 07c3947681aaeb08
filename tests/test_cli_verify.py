"""``swmr verify`` on bad input: a one-line error and a non-zero exit, never a traceback."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from swmr.cli import main


def _fails_cleanly(args, *, code=1):
    result = CliRunner().invoke(main, args)
    assert result.exit_code == code, result.output
    assert isinstance(result.exception, SystemExit)  # click's exit, not an uncaught exception
    assert "Traceback" not in result.output
    return result.output


@pytest.mark.parametrize(
    "text, message",
    [
        ("duration_s = \n", r"cannot read the scenario .*s.toml: s.toml: is not valid TOML"),
        ('[terrain.left]\nwavelength = -16.0\n', r"s.toml:2: terrain.left.wavelength = -16.0 must be > 0 \[m\]"),
        ('[terrain]\nkind = "heightmap"\nfile = "nope.npz"\n', r"s.toml:3: terrain.file = 'nope.npz' names no file"),
    ],
)
def test_verify_sim_bad_scenario_file(tmp_path, text, message):
    """A scenario file that does not load ends in ``Error: <the ParameterError>``, exit 1."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    output = _fails_cleanly(["verify", "sim", str(path), "--out", str(tmp_path / "out")])
    assert re.search(message, " ".join(output.split())), output
    assert not (tmp_path / "out").exists()


def test_verify_wrench_trajectory_without_a_result(tmp_path):
    """--trajectory on an empty directory, a half-written one, or none at all: a clear error
    (Result.load refuses a folder without its manifest)."""
    empty = tmp_path / "empty"
    empty.mkdir()
    output = _fails_cleanly(["verify", "wrench", "--trajectory", str(empty)])
    assert "cannot read a saved result in" in output and "manifest.json" in output
    (empty / "timeseries.csv").write_text("t\n0.0\n")
    output = _fails_cleanly(["verify", "wrench", "--trajectory", str(empty)])
    assert "manifest.json" in output and "not a complete swmr result" in output
    output = _fails_cleanly(["verify", "wrench", "--trajectory", str(tmp_path / "missing")], code=2)
    assert "does not exist" in output


def _synthetic_result(t, phase):
    """A result with every channel that ``verify sim`` compares (sines of plausible size) and the
    info that ``run_verification`` reads; ``phase`` [rad] makes models differ slightly."""
    import numpy as np
    import pandas as pd

    from swmr import PAPER
    from swmr.result import Result
    from swmr.verify.compare import channel_list

    s = np.sin(2 * np.pi * t + phase)
    chans = channel_list(PAPER.arm_names, [a.n_joints for a in PAPER.arms])
    size = {"m": 0.02, "rad": 0.01, "N": 1e3, "N m": 1e3}
    cols = {c: size[u] * s for c, _, u in chans}
    cols["base_yaw"] = 1e-12 * s  # near zero
    n = len(t)
    res = Result(t=t, q=np.zeros((n, 1)), v=np.zeros((n, 1)), a=np.zeros((n, 1)),
                 df=pd.DataFrame({"t": t, **cols}), params=PAPER)
    res.info.update(wall_time=0.0, max_tracking_error=0.0)
    return res


def test_verify_sim_prints_one_progress_line_per_model_in_order(tmp_path, monkeypatch):
    """Three models (synthetic results in place of the simulations, no figures, to keep it quick):
    stderr has one line per model, A, B, C in that order, each `running ... done in X s`, and
    nothing of them on stdout; stdout's table states the normalizer and flags the near-zero yaw;
    report.md carries the same flag."""
    import numpy as np

    import swmr.analytical
    import swmr.crosscheck.mujoco as cm
    import swmr.simulate
    from swmr.verify import compare

    t = np.linspace(0.0, 1.0, 101)[:-1]  # one whole period: a sine's RMS is its amplitude / sqrt(2)
    calls = []

    def fake(name, phase):
        def run(scenario, **kw):
            calls.append(name)
            return _synthetic_result(t, phase)
        return run

    monkeypatch.setattr(swmr.simulate, "simulate", fake("A", 0.0))
    monkeypatch.setattr(swmr.analytical, "simulate_analytical", fake("B", 1e-2))
    monkeypatch.setattr(cm, "simulate_mujoco", fake("C", 1e-6))
    monkeypatch.setattr(compare, "plot_overlays", lambda results, out_dir: [])
    result = CliRunner().invoke(main, ["verify", "sim", "--duration", "1", "--out", str(tmp_path / "v")])
    assert result.exit_code == 0, result.output
    assert calls == ["A", "B", "C"]
    progress = [line for line in result.stderr.splitlines() if line.startswith("model ")]
    assert len(progress) == 3, result.stderr
    for line, (name, what) in zip(progress, [("A", "Pinocchio"), ("B", "the paper's analytical model"),
                                             ("C", "MuJoCo, same force laws")]):
        assert re.fullmatch(rf"model {name} \({re.escape(what)}.*\): running \.\.\. done in \d+\.\d s", line), line
    assert "running ..." not in result.stdout
    assert "nRMS = RMS(model - A) / normalizer" in result.stdout
    yaw = next(line for line in result.stdout.splitlines() if line.startswith("base_yaw"))
    assert "near-zero signal: compare the absolute difference" in yaw and "floor 1e-06" in yaw
    roll = next(line for line in result.stdout.splitlines() if line.startswith("base_roll"))
    assert "near-zero" not in roll and "RMS(A-mean) 0.00707" in roll  # 0.01 / sqrt(2)
    report = (tmp_path / "v" / "report.md").read_text()
    flagged = [line for line in report.splitlines() if "near-zero signal" in line and line.startswith("| `")]
    assert [line.split("|")[1].strip() for line in flagged] == ["`base_yaw`"]
