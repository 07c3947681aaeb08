"""`swmr simulate` as processes really end: two runs into one folder, SIGKILL at random moments while
simulating and while saving, SIGTERM and Ctrl-C. The out folder is always one complete result (its
manifest's hashes match), the previous one, or absent -- never a mix.

Each case is a subprocess of the installed console script (each imports Pinocchio: ~1-2 s), run a few
at a time in threads to keep the file's time bounded.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import swmr
from swmr.errors import ResultFileError
from swmr.result import Result
from swmr.result_files import MANIFEST
from swmr.simulate import simulate

SCRIPT = Path(sys.executable).with_name("swmr")  # the console script pip installed
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "swmr"]
PARALLEL = 4  # processes at once (2 cores): enough overlap, bounded memory (~250 MB each)


def start(out: Path, *args: str, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(COMMAND + ["simulate", "--no-plot", "--out", str(out), *args], cwd=out.parent,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})})


def wait_for(predicate, timeout: float = 60.0) -> None:
    """Poll ``predicate`` every 5 ms until it holds (the moment to kill is measured from there)."""
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise TimeoutError("the process never reached the state waited for")
        time.sleep(0.005)


def staging(out: Path) -> list[Path]:
    return sorted(out.parent.glob(f".{out.name}.tmp-*"))


@pytest.fixture(scope="module")
def previous():
    """A complete earlier result (0.3 s) that each kill case starts from."""
    return simulate(swmr.Scenario.paper(), duration=0.3)


TIMINGS = ("wall_time", "real_time_factor", "us_per_step", "start_time", "end_time", "compile_seconds",
           "error_estimate_wall_time")  # clock readings
"""summary.json entries that differ between two runs of the same simulation (clock readings)."""


def files_of(folder: Path) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in sorted(os.listdir(folder))}


def atomic_swap_available(tmp_path: Path) -> bool:
    """Whether renameat2(RENAME_EXCHANGE) works here, tried as swmr.result_files.replace_folder tries it."""
    from swmr.result_files import exchange

    a, b = tmp_path / "swap_a", tmp_path / "swap_b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    try:
        works = exchange(a, b)
    except OSError:
        works = False
    assert not works or (b / "x").read_text() == "a"  # it did swap
    shutil.rmtree(a)
    shutil.rmtree(b)
    return works


def same_result(folder: Path, reference: Path) -> bool:
    """``folder`` holds the same files as ``reference`` (an API save of the same run), bit for bit
    but for the clock readings of the summary and the manifest's own times and hashes."""
    if sorted(os.listdir(folder)) != sorted(os.listdir(reference)):
        return False
    for name in os.listdir(reference):
        if name in (MANIFEST, "summary.json"):
            continue
        if (folder / name).read_bytes() != (reference / name).read_bytes():
            return False
    a, b = (json.loads((d / "summary.json").read_text()) for d in (folder, reference))
    return {k: v for k, v in a.items() if k not in TIMINGS} == {k: v for k, v in b.items() if k not in TIMINGS}


def state_of(out: Path, before: dict[str, bytes] | None = None, reference=None) -> str:
    """``absent``, ``previous`` (every file bit-identical to ``before``) or ``new`` (a complete result,
    status ok, bit-identical to ``reference()``, an API save of the same run); else the test fails.
    Any folder present must pass Result.load."""
    if not os.path.lexists(out):
        return "absent"
    try:
        Result.load(out)
    except ResultFileError as err:  # pragma: no cover - the failure this file exists to catch
        pytest.fail(f"{out} is neither absent nor a complete result: {err}")
    if before is not None and files_of(out) == before:
        return "previous"
    status = json.loads((out / MANIFEST).read_text())["status"]
    if status != "ok" or (reference is not None and not same_result(out, reference())):
        pytest.fail(f"{out} passes Result.load but is neither the previous result nor the new run's ({status})")
    return "new"


@pytest.mark.slow
def test_two_runs_into_one_folder_leave_one_complete_result(tmp_path):
    """Two `swmr simulate --out SAME` at once, 10 times: each run either finished or was refused at once
    with the lock message naming the holder's pid; the folder is always one complete result, written by
    a run that finished."""

    def pair(i):
        out = tmp_path / f"pair{i}" / "r"
        out.parent.mkdir()
        procs = [start(out, "--duration", "1.0") for _ in range(2)]
        done = [(p.pid, p.wait(timeout=120), p.stderr.read()) for p in procs]
        return out, done

    with ThreadPoolExecutor(PARALLEL // 2) as pool:
        pairs = list(pool.map(pair, range(10)))
    reference = simulate(swmr.Scenario.paper(), duration=1.0).save(tmp_path / "reference")
    refused = 0
    for out, done in pairs:
        finished = [pid for pid, rc, _ in done if rc == 0]
        assert finished, done
        for pid, rc, err in done:
            if rc != 0:
                refused += 1
                holder = finished[0]
                assert rc == 1 and f"another swmr run is writing this folder (pid {holder}" in err, err
                assert str(out) in err
        assert state_of(out, reference=lambda: reference) == "new" and len(Result.load(out)) == 101
        assert sorted(os.listdir(out.parent)) == ["r"]  # no temporary folder, no lock file left
    print(f"refused: {refused} of 10 pairs")
    assert refused >= 1  # the runs did overlap at least once (measured: 6-10 of 10 pairs)


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["simulate", "save"])
def test_sigkill_leaves_the_previous_result_the_new_one_or_nothing(tmp_path, previous, moment):
    """SIGKILL at a random moment (seeded) of the run or of the save (slowed by the test hook
    SWMR_TEST_SAVE_DELAY), 10 times: the folder is the previous complete result, the new complete one,
    or absent; never mixed. The next writer removes what the killed one left."""
    rng = np.random.default_rng(9 if moment == "simulate" else 90)
    delays = rng.uniform(0.0, 0.8 if moment == "simulate" else 1.6, size=10)  # save: swap at ~0.8 s

    duration = 20.0 if moment == "simulate" else 0.5
    references = {}

    def reference() -> Path:  # the new run's complete result, as the API saves it (made once, if needed)
        if not references:
            references["r"] = simulate(swmr.Scenario.paper(), duration=duration).save(tmp_path / "reference")
        return references["r"]

    def case(i):
        out = previous.save(tmp_path / f"case{i}" / "r")
        before = files_of(out)
        if moment == "simulate":  # 20 s simulated: ~1 s of stepping, killed in it
            proc = start(out, "--duration", str(duration))
            wait_for(lambda: staging(out) or proc.poll() is not None)
        else:  # saving takes >= 5 x 0.15 s with the hook; killed in it
            proc = start(out, "--duration", str(duration), env={"SWMR_TEST_SAVE_DELAY": "0.15"})
            wait_for(lambda: any((s / "timeseries.csv").exists() for s in staging(out)) or proc.poll() is not None)
        time.sleep(delays[i])
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        return out, before, proc.returncode

    with ThreadPoolExecutor(PARALLEL) as pool:
        cases = list(pool.map(case, range(10)))
    seen = []
    for out, before, rc in cases:
        seen.append(state_of(out, before, reference))  # fails the test on anything but these three
        if rc == -signal.SIGKILL and seen[-1] != "previous":
            assert moment == "save"  # only a save can have put a new folder in place before the kill
        previous.save(out)  # the next writer: takes the lock, removes the stale temporary folder
        assert sorted(os.listdir(out.parent)) == ["r"]
    atomic = atomic_swap_available(tmp_path)
    print(f"SIGKILL during {moment}: {seen} (atomic swap: {atomic})")
    if atomic:  # one renameat2 swaps the folders: there is no moment without one
        assert "absent" not in seen
    assert seen.count("previous") >= 1  # killed before the swap at least once


@pytest.mark.slow
def test_sigterm_and_ctrl_c_save_an_interrupted_result(tmp_path):
    """SIGTERM (exit 143) and SIGINT (130) stop the run at the next step; the samples so far are
    saved, marked "interrupted" in the manifest and the summary."""
    runs = {}
    for sig in (signal.SIGTERM, signal.SIGINT):
        out = tmp_path / sig.name / "r"
        out.parent.mkdir()
        runs[sig] = (out, start(out, "--duration", "600"))  # 120 000 steps: ~10 s compiled, stopped well before
    for sig, (out, proc) in runs.items():
        wait_for(lambda: staging(out) or proc.poll() is not None)
        time.sleep(0.5)
        proc.send_signal(sig)
    for sig, (out, proc) in runs.items():
        rc, err = proc.wait(timeout=60), proc.stderr.read()
        assert rc == 128 + sig, err
        assert f"interrupted by {sig.name} at t = " in err and "(status interrupted)" in err
        res = Result.load(out)
        assert 1 <= len(res) < 6001 and res.info["status"] == "interrupted"
        assert json.loads((out / MANIFEST).read_text())["status"] == "interrupted"
        assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
        assert res.info["checks"] and res.t[-1] == pytest.approx((len(res) - 1) * 0.01)


def test_progress_off_a_terminal_is_a_line_every_few_seconds(capsys, monkeypatch):
    """progress="lines" (the CLI's choice when stderr is not a TTY) prints sim time, steps, percent and
    wall time to stderr, at most once per PROGRESS_SECONDS (here 0: every 256 steps)."""
    import swmr.simulate as sim

    monkeypatch.setattr(sim, "PROGRESS_SECONDS", 0.0)
    sim.simulate(swmr.Scenario.paper(), duration=3.0, progress="lines")
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 3  # steps 0, 256 and 512 of 600
    assert lines[1].startswith("paper: t = 1.28 / 3 s (42.7 %), step 256 / 600, wall ")


def test_a_physically_invalid_run_is_saved_and_exits_1_with_the_check(tmp_path):
    """A 5 m wall: the CLI exits 1 naming the hard check and its time, the samples up to it are saved
    with status physically_invalid and the checks in summary.json, and the soft finding before it
    (the bump stop reached) is a warning line of the summary."""
    from click.testing import CliRunner

    from swmr.cli import main

    wall = tmp_path / "wall.toml"
    wall.write_text('name = "wall"\nduration_s = 2.0\n[terrain]\nkind = "bump"\nstart = 6.0\nlength = 1.0\n'
                    "bump_height = 5.0\n")
    res = CliRunner().invoke(main, ["simulate", str(wall), "--no-plot", "--out", str(tmp_path / "r")])
    assert res.exit_code == 1, res.output
    assert "physically invalid at t = 0.5 s: below_ground: the wheel centre FR is" in res.output
    assert re.search(r"^warning: suspension FR reached its stroke \(on its bump stop\) at t = 0\.5 s", res.output, re.M)
    back = Result.load(tmp_path / "r")
    assert back.info["status"] == "physically_invalid" and len(back) == 51 and back.t[-1] == pytest.approx(0.5)
    checks = {c["name"]: c for c in json.loads((tmp_path / "r" / "summary.json").read_text())["checks"]}
    assert not checks["below_ground"]["ok"] and checks["below_ground"]["first_failure_t"] == pytest.approx(0.5)


def test_ctrl_c_in_the_api_raises_interrupted_with_the_samples(monkeypatch):
    """simulate() turns SIGINT into SimulationInterrupted at the next step; .partial holds the samples
    so far (status interrupted, checks included), and the previous SIGINT handler is back afterwards."""
    from swmr.errors import SimulationInterrupted
    from tests.helpers import send_sigint_at_sample

    before = signal.getsignal(signal.SIGINT)
    send_sigint_at_sample(monkeypatch, 30)  # in the loop: at t = 0.30 s of the run
    with pytest.raises(SimulationInterrupted, match="interrupted by SIGINT at t = ") as info:
        simulate(swmr.Scenario.paper(), duration=60.0)
    partial = info.value.partial
    # the signal arrives while sample 30 is recorded; the loop stops at its next step (t = 0.305 s)
    assert len(partial) == 31 and partial.info["status"] == "interrupted" and partial.info["checks"]
    assert info.value.time == partial.t[-1]
    assert signal.getsignal(signal.SIGINT) is before


def test_a_refused_run_waits_for_the_holders_pid(tmp_path, monkeypatch):
    """A run refused in the instant between the holder's flock and its pid write names the pid (it
    waits for it up to PID_WAIT), and a lock without a pid after that is named "unknown"."""
    import fcntl
    import threading

    import swmr.result_files as rf

    out = tmp_path / "r"
    fd = os.open(tmp_path / ".r.lock", os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the holder, before it writes its pid
    writer = threading.Timer(0.1, lambda: os.pwrite(fd, b"4242\n", 0))
    writer.start()
    with pytest.raises(ResultFileError, match=r"another swmr run is writing this folder \(pid 4242, lock"):
        rf.FolderLock(out)
    writer.join()
    os.ftruncate(fd, 0)
    monkeypatch.setattr(rf, "PID_WAIT", 0.05)
    t0 = time.monotonic()
    with pytest.raises(ResultFileError, match=r"\(pid unknown, lock"):
        rf.FolderLock(out)
    assert time.monotonic() - t0 >= 0.05
    os.close(fd)
