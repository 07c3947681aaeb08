"""Result folders: the manifest, the validating reader, replacing without merging, rescue on failure,
streamed and in-memory saves giving the same bytes, the heightmap kept with the result."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import swmr
from swmr.cli import main
from swmr.errors import ResultFileError
from swmr.result import Result
from swmr.result_files import MANIFEST, FolderLock, manifest_bytes
from swmr.simulate import simulate


@pytest.fixture(scope="module")
def run():
    """A short paper run, in memory."""
    return simulate(swmr.Scenario.paper(), duration=0.3)


@pytest.fixture
def saved(run, tmp_path):
    return run.save(tmp_path / "paper")


def resign(folder: Path) -> None:
    """Rewrite the manifest's sizes and hashes after a test altered files (to reach the deeper checks)."""
    m = json.loads((folder / MANIFEST).read_text())
    m["files"] = [{"name": n, "size": (folder / n).stat().st_size,
                   "sha256": hashlib.sha256((folder / n).read_bytes()).hexdigest()}
                  for n in sorted(os.listdir(folder)) if n != MANIFEST]
    (folder / MANIFEST).write_bytes(manifest_bytes(m))


def rewrite_state(folder: Path, **changes) -> None:
    with np.load(folder / "state.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    np.savez(folder / "state.npz", **arrays)
    resign(folder)


def test_manifest_lists_every_file_with_size_and_hash(saved, run):
    """manifest.json: format, versions, the API call, the run's times (ISO 8601 UTC), the status and
    every other file with its exact size and SHA-256."""
    m = json.loads((saved / MANIFEST).read_text())
    assert m["format"] == "swmr-result" and m["status"] == "ok" and m["command"] == "swmr.Result.save"
    assert set(m["versions"]) == {"swmr", "pinocchio", "numpy", "python"}
    assert m["versions"]["numpy"] == np.__version__
    for key in ("start_time", "end_time"):
        assert m[key].endswith("Z") and datetime.fromisoformat(m[key].replace("Z", "+00:00"))
    assert m["start_time"] == run.info["start_time"] <= m["end_time"] == run.info["end_time"]
    names = sorted(os.listdir(saved))
    assert [f["name"] for f in m["files"]] == [n for n in names if n != MANIFEST]
    assert {"state.npz", "robot.json", "summary.json", "timeseries.csv"} <= set(names)
    for f in m["files"]:
        data = (saved / f["name"]).read_bytes()
        assert f["size"] == len(data) and f["sha256"] == hashlib.sha256(data).hexdigest()


def test_load_round_trips_exactly(saved, run):
    """What Result.load reads back is what was saved, bit for bit."""
    back = Result.load(saved)
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.a, run.a)
    assert back.df.equals(run.df) and back.params == run.params and back.info["status"] == "ok"


def _no_manifest(d):
    (d / MANIFEST).unlink()


def _manifest_not_json(d):
    (d / MANIFEST).write_text("{not json")


def _manifest_wrong_shape(d):
    m = json.loads((d / MANIFEST).read_text())
    m["files"][0]["size"] = "12"
    (d / MANIFEST).write_bytes(manifest_bytes(m))


def _manifest_edited(d):
    m = json.loads((d / MANIFEST).read_text())
    m["status"] = "interrupted"
    (d / MANIFEST).write_text(json.dumps(m, indent=2) + "\n")


def _manifest_space_appended(d):
    (d / MANIFEST).write_bytes((d / MANIFEST).read_bytes() + b" ")


def _altered_byte(d):
    data = bytearray((d / "timeseries.csv").read_bytes())
    data[-5] = ord("7") if data[-5] != ord("7") else ord("8")
    (d / "timeseries.csv").write_bytes(bytes(data))


def _extra_file(d):
    (d / "timeseries.parquet").write_bytes(b"stale")


def _missing_file(d):
    (d / "robot.json").unlink()


def _symlinked_file(d):
    target = d.parent / "elsewhere.json"
    shutil.move(d / "robot.json", target)
    (d / "robot.json").symlink_to(target)


def _fifo_file(d):
    (d / "state.npz").unlink()
    os.mkfifo(d / "state.npz")  # opening it for reading would wait for a writer forever


def _truncated_npz(d):
    data = (d / "state.npz").read_bytes()
    (d / "state.npz").write_bytes(data[: len(data) // 2])


def _truncated_npz_resigned(d):
    _truncated_npz(d)
    resign(d)


def _wrong_shape(d):
    with np.load(d / "state.npz") as z:
        q = z["q"]
    rewrite_state(d, q=q[:, :-1])


def _wrong_length(d):
    with np.load(d / "state.npz") as z:
        v = z["v"]
    rewrite_state(d, v=v[:-1])


def _wrong_dtype(d):
    with np.load(d / "state.npz") as z:
        t = z["t"]
    rewrite_state(d, t=t.astype(np.float32))


def _nan_in_state(d):
    with np.load(d / "state.npz") as z:
        v = z["v"].copy()
    v[3, 2] = np.nan
    rewrite_state(d, v=v)


def _nan_in_table(d):
    lines = (d / "timeseries.csv").read_text().splitlines()
    cells = lines[4].split(",")
    cells[5] = "nan"
    lines[4] = ",".join(cells)
    (d / "timeseries.csv").write_text("\n".join(lines) + "\n")
    resign(d)


def _csv_cell(d, row: int, column: str, value: str) -> None:
    """Put ``value`` into the CSV cell (``row``, ``column``) and re-sign the folder."""
    lines = (d / "timeseries.csv").read_text().splitlines()
    k = lines[0].split(",").index(column)
    cells = lines[row + 1].split(",")
    cells[k] = value
    lines[row + 1] = ",".join(cells)
    (d / "timeseries.csv").write_text("\n".join(lines) + "\n")
    resign(d)


def _unknown_edge(d):
    _csv_cell(d, 3, "stab_edge", "FR-XX")


def _edge_where_undefined(d):
    _csv_cell(d, 3, "stab_edge", "")  # four wheels on the ground: the edge is defined


def _nan_measure_on_four_wheels(d):
    _csv_cell(d, 3, "stab_margin", "nan")


def _wrong_contact_count(d):
    _csv_cell(d, 3, "wheels_in_contact", "3")


def _fractional_contact_count(d):
    _csv_cell(d, 3, "wheels_in_contact", "3.5")


def _pickled_member(d):
    with np.load(d / "state.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["q"] = np.array([object()] * len(arrays["t"]), dtype=object)
    np.savez(d / "state.npz", **arrays)
    resign(d)


def _status_mismatch(d):
    s = json.loads((d / "summary.json").read_text())
    s["status"] = "interrupted"
    (d / "summary.json").write_text(json.dumps(s))
    resign(d)


def _not_a_robot(d):
    r = json.loads((d / "robot.json").read_text())
    r["base"]["mass"] = -1.0
    (d / "robot.json").write_text(json.dumps(r))
    resign(d)


@pytest.mark.parametrize("spoil, file, reason", [
    (_no_manifest, MANIFEST, "is missing"),
    (_manifest_not_json, MANIFEST, "not valid JSON"),
    (_manifest_wrong_shape, MANIFEST, r"files\[0\] must be"),
    (_manifest_edited, MANIFEST, "manifest_sha256 does not match"),
    (_manifest_space_appended, MANIFEST, "manifest_sha256 does not match"),
    (_altered_byte, "timeseries.csv", "SHA-256 differs"),
    (_extra_file, "timeseries.parquet", "is not listed"),
    (_missing_file, "robot.json", "listed in manifest.json but missing"),
    (_symlinked_file, "robot.json", "symbolic link"),
    (_fifo_file, "state.npz", "not a regular file"),
    (_truncated_npz, "state.npz", "bytes, manifest.json says"),
    (_truncated_npz_resigned, "state.npz", "not a readable npz"),
    (_wrong_shape, "state.npz", r"q has shape \(31, 16\), must be \(31, 17\)"),
    (_wrong_length, "state.npz", r"v has shape \(30, 16\), must be \(31, 16\)"),
    (_wrong_dtype, "state.npz", "t has dtype float32, must be float64"),
    (_nan_in_state, "state.npz", "v has NaN or inf in row 3"),
    (_nan_in_table, "timeseries.csv", "NaN or inf in row 3"),
    (_unknown_edge, "timeseries.csv", r"stab_edge\[3\] = 'FR-XX' must be one of"),
    (_edge_where_undefined, "timeseries.csv", "stab_edge = '' in row 3 with 4 wheels in contact"),
    (_nan_measure_on_four_wheels, "timeseries.csv", "stab_margin has NaN or inf in row 3"),
    (_wrong_contact_count, "timeseries.csv", "wheels_in_contact = 3 in row 3, but 4 tire forces are > 0"),
    (_fractional_contact_count, "timeseries.csv", "wheels_in_contact has 3.5 in row 3, must be an integer"),
    (_pickled_member, "state.npz", "not a readable npz"),
    (_status_mismatch, "summary.json", "differs from manifest.json"),
    (_not_a_robot, "robot.json", "robot parameters swmr refuses"),
])  # fmt: skip
def test_load_refuses_a_spoiled_folder(saved, spoil, file, reason):
    """Every way a folder can be incomplete, altered or inconsistent is refused with ResultFileError
    naming the file and the reason."""
    spoil(saved)
    with pytest.raises(ResultFileError) as info:
        Result.load(saved)
    assert Path(info.value.path).name == file, str(info.value)
    assert re.search(reason, info.value.reason), str(info.value)


def test_a_csv_save_over_a_parquet_result_leaves_no_parquet(run, tmp_path):
    """Replacing never merges: the Parquet table of an earlier save does not survive a CSV save."""
    d = run.save(tmp_path / "r", format="parquet")
    assert (d / "timeseries.parquet").exists()
    run.save(d, format="csv")
    assert sorted(os.listdir(d)) == [MANIFEST, "robot.json", "state.npz", "summary.json", "timeseries.csv"]
    Result.load(d)
    assert sorted(os.listdir(tmp_path)) == ["r"]  # no temporary sibling, no lock file left


def test_a_folder_that_is_not_a_result_is_not_replaced(run, tmp_path):
    """`--out ~` must not lose the home folder: a folder of other files is refused, untouched."""
    home = tmp_path / "home"
    (home / "docs").mkdir(parents=True)
    (home / "thesis.tex").write_text("years of work")
    with pytest.raises(ResultFileError, match="not a swmr result folder.*refusing to replace"):
        run.save(home)
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.1", "--no-plot", "--out", str(home)])
    assert res.exit_code == 1 and "is not a swmr result folder" in res.output
    assert (home / "thesis.tex").read_text() == "years of work" and (home / "docs").is_dir()
    assert sorted(os.listdir(tmp_path)) == ["home"]


def test_a_second_writer_is_refused_with_the_holders_pid(run, tmp_path):
    """While one writer holds a folder's lock, another is refused at once, naming the folder and the pid."""
    with FolderLock(tmp_path / "r"):
        with pytest.raises(ResultFileError, match=rf"another swmr run is writing this folder \(pid {os.getpid()}"):
            run.save(tmp_path / "r")
    run.save(tmp_path / "r")  # released: fine now


def test_stale_temporary_folders_of_dead_writers_are_removed(run, tmp_path):
    """Taking the lock removes the temporary siblings left by a killed writer (its pid is dead)."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".r.tmp-{pid}-0badcafe"
    stale.mkdir()
    (stale / "timeseries.csv").write_text("half")
    mine = tmp_path / f".r.tmp-{os.getpid()}-12345678"  # a live writer's: kept
    mine.mkdir()
    run.save(tmp_path / "r")
    assert not stale.exists() and mine.exists()


def test_a_path_under_a_file_is_rescued_to_a_named_folder(tmp_path, monkeypatch):
    """`--out` under a regular file: swmr says why, saves to ./swmr-rescued-<scenario>-<time>/ and exits 1."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.1", "--no-plot", "--out", str(tmp_path / "a_file" / "r")])
    assert res.exit_code == 1, res.output
    m = re.search(r"saved in (\S*swmr-rescued-paper-\d{8}T\d{6}Z-\d+-[0-9a-f]{6})/ instead", res.output)
    assert m and "Not a directory" in res.output, res.output
    assert len(Result.load(m.group(1))) == 11 and Path(m.group(1)).parent == tmp_path


def test_a_full_disk_is_rescued_with_every_sample(tmp_path, monkeypatch):
    """ENOSPC while streaming (simulated): the samples written so far move to the rescue folder, the run
    completes there, and the exit status is 1 with both folders named."""
    import swmr.result_writer as rw

    disk = tmp_path / "disk"
    real = rw.write_at
    calls = []

    def full_disk(fd, data, offset):
        calls.append(fd)
        if os.readlink(f"/proc/self/fd/{fd}").startswith(str(disk)) and len(calls) > 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data, offset)

    monkeypatch.setattr(rw, "write_at", full_disk)
    monkeypatch.setattr(rw, "BLOCK", 8)  # several blocks: some written before the disk fills
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.3", "--no-plot", "--out", str(disk / "r")])
    assert res.exit_code == 1, res.output
    assert f"could not save to {disk / 'r'}/ (No space left on device)" in res.output
    rescued = next(tmp_path.glob("swmr-rescued-paper-*"))
    back = Result.load(rescued)
    np.testing.assert_array_equal(back.t, np.arange(31) * 0.01)
    assert os.listdir(disk) == []  # nothing half-written left behind


def test_the_api_save_fails_clearly_and_keeps_the_old_result(run, tmp_path, monkeypatch):
    """Without a fallback (the API), a full disk is a ResultFileError with the reason; the old folder stays."""
    import swmr.result_writer as rw

    d = run.save(tmp_path / "r")
    before = (d / MANIFEST).read_bytes()

    def full_disk(fd, data, offset):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(rw, "write_at", full_disk)
    with pytest.raises(ResultFileError, match="No space left on device"):
        run.save(d)
    assert (d / MANIFEST).read_bytes() == before and len(Result.load(d)) == len(run)
    assert sorted(os.listdir(tmp_path)) == ["r"]


def test_streamed_cli_files_equal_the_api_save(tmp_path, monkeypatch):
    """The CLI (samples streamed in blocks while running) and the API (one Result saved from memory)
    write identical bytes for the same run; small blocks make both cross many block boundaries."""
    import swmr.result as result_module
    import swmr.result_writer as rw
    import swmr.simulate as sim

    monkeypatch.setattr(sim, "SINK_BLOCK", 7)
    monkeypatch.setattr(rw, "BLOCK", 16)
    monkeypatch.setattr(result_module, "BLOCK", 5)  # the API feeds blocks of another size: re-cut to 16
    for fmt in ("csv", "parquet"):
        args = ["simulate", "--duration", "0.5", "--no-plot", "--format", fmt, "--out", str(tmp_path / f"cli_{fmt}")]
        monkeypatch.setattr(sys, "argv", ["swmr", *args])  # as the console script would see it
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, res.output
        api = simulate(swmr.Scenario.paper(), duration=0.5).save(tmp_path / f"api_{fmt}", format=fmt)
        for name in (f"timeseries.{fmt}", "state.npz", "robot.json"):
            assert (tmp_path / f"cli_{fmt}" / name).read_bytes() == (api / name).read_bytes(), name
        a, b = (json.loads((d / "summary.json").read_text()) for d in (tmp_path / f"cli_{fmt}", api))
        for timing in ("wall_time", "real_time_factor", "us_per_step", "start_time", "end_time", "compile_seconds",
                       "error_estimate_wall_time"):  # clock readings
            a.pop(timing), b.pop(timing)
        assert a == b
        assert json.loads((tmp_path / f"cli_{fmt}" / MANIFEST).read_text())["command"] == ["swmr", *args]
    with zipfile.ZipFile(api / "state.npz") as z:  # uncompressed members, as the size limit of load assumes
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}


@pytest.mark.slow
def test_the_heightmap_travels_with_the_result(tmp_path):
    """A heightmap scenario's grid is saved in the result (hashed in the manifest); `swmr view --html`
    draws it after the folder is moved and the original heightmap file is gone."""
    x, y = np.linspace(-20.0, 30.0, 51), np.linspace(-6.0, 6.0, 13)
    z = 0.05 * np.sin(x / 3.0)[:, None] * np.ones_like(y)
    src = tmp_path / "src"
    src.mkdir()
    np.savez(src / "hill.npz", x=x, y=y, z=z)
    (src / "hilly.toml").write_text('name = "hilly"\nduration_s = 0.2\n[terrain]\nkind = "heightmap"\nfile = "hill.npz"\n')
    res = CliRunner().invoke(main, ["simulate", str(src / "hilly.toml"), "--no-plot", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    names = [f["name"] for f in json.loads((tmp_path / "r" / MANIFEST).read_text())["files"]]
    assert "heightmap.npz" in names and "scenario.toml" in names
    assert json.loads((tmp_path / "r" / MANIFEST).read_text())["heightmap_source"] == str(src / "hill.npz")
    moved = tmp_path / "elsewhere" / "r"
    moved.parent.mkdir()
    shutil.move(tmp_path / "r", moved)
    shutil.rmtree(src)
    with np.load(moved / "heightmap.npz") as hm:
        np.testing.assert_array_equal(hm["z"], z)
    out = CliRunner().invoke(main, ["view", str(moved), "--html", str(tmp_path / "v.html")])
    assert out.exit_code == 0, out.output
    assert "the heightmap saved with the result" in out.output and (tmp_path / "v.html").stat().st_size > 0


def test_without_an_atomic_swap_the_old_folder_is_still_replaced_whole(run, tmp_path, monkeypatch):
    """Where renameat2(RENAME_EXCHANGE) is missing, the fallback (old aside, new in, old deleted) also
    replaces the folder whole, and leaves nothing beside it."""
    import swmr.result_files as rf

    d = run.save(tmp_path / "r", format="parquet")
    monkeypatch.setattr(rf, "exchange", lambda a, b: False)
    run.save(d)
    assert not (d / "timeseries.parquet").exists() and len(Result.load(d)) == len(run)
    assert sorted(os.listdir(tmp_path)) == ["r"]


def test_save_refuses_a_complex_state(run, tmp_path):
    """A complex state is refused by name, not silently cast to its real part."""
    import dataclasses

    from swmr.errors import ParameterError

    spoiled = dataclasses.replace(run, q=run.q + 1e-3j)
    with pytest.raises(ParameterError, match=r"^q = .*complex"):
        spoiled.save(tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("manifest", [
    '{"name": "My web app", "start_url": "/", "icons": []}',  # a web app's manifest.json
    '{"format": "swmr-result"}',  # swmr's format name but not a manifest's shape
    "not json at all",
])
def test_a_folder_with_a_foreign_manifest_json_is_not_replaced(run, tmp_path, manifest):
    """A file named manifest.json does not make a folder a result: only a manifest that read_manifest
    accepts does. The folder is refused by name (API and CLI) and left untouched."""
    app = tmp_path / "app"
    app.mkdir()
    (app / MANIFEST).write_text(manifest)
    (app / "thesis.tex").write_text("years of work")
    with pytest.raises(ResultFileError, match=r"exists and is not a swmr result folder \(its manifest.json"):
        run.save(app)
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.1", "--no-plot", "--out", str(app)])
    assert res.exit_code == 1 and "is not a swmr result folder" in res.output, res.output
    assert sorted(os.listdir(app)) == [MANIFEST, "thesis.tex"] and (app / "thesis.tex").read_text() == "years of work"
    assert sorted(os.listdir(tmp_path)) == ["app"]


def open_fds() -> set[str]:
    """This process's open descriptors and what they point at (to see a leak)."""
    out = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            out.add(f"{fd} {os.readlink(f'/proc/self/fd/{fd}')}")
        except OSError:  # the descriptor listdir itself used
            pass
    return out


def write_through(run, target: Path, fallbacks, block: int = 8):
    """Save ``run`` as the CLI does (streamed in blocks, finish, then commit) with rescue folders."""
    from swmr.result_writer import ResultWriter

    w = ResultWriter(target, params=run.params, scenario_name=run.scenario_name, fallbacks=fallbacks)
    for i in range(0, len(run.t), block):
        rows = slice(i, i + block)
        w.write(run.t[rows], run.q[rows], run.v[rows], run.a[rows], run.df.iloc[rows])
    w.finish(run.info)
    return w, w.commit(run.info)


@pytest.mark.parametrize("stage", ["streaming", "finish", "manifest", "swap"])
def test_a_rescue_at_any_stage_gives_a_loadable_folder_and_leaks_nothing(run, tmp_path, monkeypatch, stage):
    """The destination fails (EACCES / ENOSPC, simulated) while the samples stream, while finish() writes
    the data files, while commit() writes the manifest, or at the swap into place: the rescue folder is
    a complete result with every sample that Result.load accepts, no descriptor is left open, nothing is
    left beside the destination, and the previous result there is intact."""
    import swmr.result_files as rf
    import swmr.result_writer as rw

    monkeypatch.setattr(rw, "BLOCK", 8)  # several blocks: some written before the failure
    disk = tmp_path / "disk"
    target = run.save(disk / "r")
    before = {n: (target / n).read_bytes() for n in os.listdir(target)}

    def under_disk(p) -> bool:
        return str(p).startswith(str(disk))

    def fail(*args):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(args[0]))

    if stage == "streaming":
        real_write = rw.write_at
        monkeypatch.setattr(rw, "write_at", lambda fd, data, off: fail(disk) if (
            under_disk(os.readlink(f"/proc/self/fd/{fd}")) and off > 0) else real_write(fd, data, off))
    elif stage == "finish":
        real_text = rw.write_text
        monkeypatch.setattr(rw, "write_text", lambda p, text: fail(p) if under_disk(p) else real_text(p, text))
    elif stage == "manifest":
        real_manifest = rw.write_manifest
        monkeypatch.setattr(rw, "write_manifest", lambda s, **kw: fail(s) if under_disk(s) else real_manifest(s, **kw))
    else:
        real_exchange = rf.exchange
        monkeypatch.setattr(rf, "exchange", lambda a, b: fail(b) if Path(b) == target else real_exchange(a, b))
    fds = open_fds()
    rescue = tmp_path / "rescue"
    w, final = write_through(run, target, [rescue])
    assert open_fds() == fds
    assert final == rescue and w.failures == [(target, "Permission denied")]
    back = Result.load(rescue)
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.df.to_numpy(), run.df.to_numpy())
    assert sorted(os.listdir(disk)) == ["r"] and sorted(os.listdir(tmp_path)) == ["disk", "rescue"]
    assert {n: (target / n).read_bytes() for n in os.listdir(target)} == before


@pytest.mark.parametrize("spoil", ["locked", "a foreign folder", "another rescued result"])
def test_a_fallback_that_fails_in_any_way_passes_to_the_next(run, tmp_path, spoil):
    """The first rescue folder is locked by another run, is a folder of other files, or already holds
    another run's rescued result: it is left as it is (a rescue never replaces anything), the next one
    gets the complete result, and no descriptor or temporary folder is left."""
    (tmp_path / "a_file").write_text("x")
    target = tmp_path / "a_file" / "r"  # cannot be written: a path under a file
    first, second = tmp_path / "rescue1", tmp_path / "rescue2"
    fds = open_fds()
    lock = None
    if spoil == "locked":
        lock = FolderLock(first)
    elif spoil == "a foreign folder":
        first.mkdir()
        (first / "notes.txt").write_text("mine")
    else:
        run.save(first)
    kept = sorted(n for n in os.listdir(tmp_path) if not n.endswith(".lock"))  # the holder removes its own
    try:
        w, final = write_through(run, target, [first, second])
    finally:
        if lock is not None:
            lock.release()
    assert open_fds() == fds
    assert final == second and [p for p, _ in w.failures] == [target, first]
    np.testing.assert_array_equal(Result.load(second).q, run.q)
    assert sorted(os.listdir(tmp_path)) == sorted([*kept, "rescue2"])
    if spoil == "a foreign folder":
        assert os.listdir(first) == ["notes.txt"]


def test_rescue_folders_of_two_runs_in_the_same_second_differ():
    """The rescue folder's name carries the time, the pid and a random part: two runs rescued in the
    same second (in one process or two) never share a folder."""
    from swmr.cli.simulate_cmd import rescue_folders

    a, b = rescue_folders("paper"), rescue_folders("paper")
    assert a[0] != b[0] and a[1] != b[1] and a[0].name == a[1].name
    assert re.fullmatch(rf"swmr-rescued-paper-\d{{8}}T\d{{6}}Z-{os.getpid()}-[0-9a-f]{{6}}", a[0].name)


@pytest.mark.parametrize("out", [".", "./"])
def test_out_dot_replaces_the_current_folder_whole(run, tmp_path, monkeypatch, out):
    """`--out .` (a path with no name of its own) is the current folder, resolved: the lock and the
    temporary folder go beside it, not inside, and the previous result there is replaced whole."""
    here = run.save(tmp_path / "r", format="parquet")
    monkeypatch.chdir(here)
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.1", "--no-plot", "--out", out])
    assert res.exit_code == 0, res.output
    back = Result.load(tmp_path / "r")
    assert len(back) == 11 and not (tmp_path / "r" / "timeseries.parquet").exists()
    assert sorted(os.listdir(tmp_path)) == ["r"]


def test_a_folder_that_became_a_non_result_during_the_run_is_rescued(run, tmp_path):
    """The destination was free at the start; during the run someone made it a folder of their own
    files. At commit it is refused (untouched), and the complete run goes to the rescue folder."""
    from swmr.result_writer import ResultWriter

    target, rescue = tmp_path / "r", tmp_path / "rescue"
    w = ResultWriter(target, params=run.params, scenario_name=run.scenario_name, fallbacks=[rescue])
    w.write(run.t, run.q, run.v, run.a, run.df)
    target.mkdir()
    (target / "thesis.tex").write_text("years of work")
    fds = open_fds()
    assert w.commit(run.info) == rescue
    assert w.failures[0][0] == target and "not a swmr result folder" in w.failures[0][1]
    np.testing.assert_array_equal(Result.load(rescue).q, run.q)
    assert os.listdir(target) == ["thesis.tex"] and sorted(os.listdir(tmp_path)) == ["r", "rescue"]
    assert open_fds() <= fds  # the spools are closed too


@pytest.mark.parametrize("error", [RuntimeError("the backend broke"), OSError(errno.ENOENT, "no font cache")])
def test_a_failed_figure_is_a_warning_and_the_data_are_saved(tmp_path, monkeypatch, error):
    """Figures are best-effort: a figure that raises (here after writing half a PNG), an OSError
    included, is one warning line; the data are saved whole, exit 0, and no half-written figure is
    left in the folder."""
    import swmr.plots

    def broken(table, folder, *args, **kwargs):  # plot_responses' signature
        (Path(folder) / "base_motion.png").write_bytes(b"\x89PNG half")
        raise error

    monkeypatch.setattr(swmr.plots, "plot_responses", broken)
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.1", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    assert f"warning: figures not written: {type(error).__name__}: {error}" in res.output
    assert len(Result.load(tmp_path / "r")) == 11
    assert "base_motion.png" not in os.listdir(tmp_path / "r")


def test_load_parses_the_bytes_it_verified_even_if_the_folder_is_swapped(run, tmp_path, monkeypatch):
    """Another writer replaces the folder while Result.load runs (here: swapped just after the files
    were verified, before the arrays are parsed). The load returns the data that matched the manifest
    it checked or refuses naming the file, never the other folder's arrays under the first folder's
    summary (as it did when it parsed through a second open)."""
    import dataclasses

    import swmr.model

    q = run.q.copy()
    q[:, 0] += 1.0  # another result of the same shape: the base 1 m further along x
    a = run.save(tmp_path / "r")
    b = dataclasses.replace(run, q=q).save(tmp_path / "b")
    real = swmr.model.build_robot
    swapped = []

    def swap_then_build(params):
        if not swapped:  # the writer's swap: b takes r's place
            os.rename(a, tmp_path / "r.old")
            os.rename(b, a)
            swapped.append(True)
        return real(params)

    monkeypatch.setattr(swmr.model, "build_robot", swap_then_build)
    try:
        back = Result.load(a)
    except ResultFileError as err:  # b's state.npz is not the one r's manifest lists
        assert str(err).startswith(f"{a / 'state.npz'}: SHA-256 differs from manifest.json"), err
    else:  # pragma: no cover - the other honest outcome
        np.testing.assert_array_equal(back.q, run.q)  # what r held when it was verified, not b's q
        np.testing.assert_array_equal(back.df.to_numpy(), run.df.to_numpy())
    assert swapped


def _strip_derived_channels(folder: Path, params) -> list[str]:
    """Make ``folder`` one written before issue 15: its table without the derived channels (the
    text of timeseries.csv, other columns untouched byte for byte), the manifest re-signed."""
    import pandas as pd

    from swmr.result import channel_columns

    path = folder / "timeseries.csv"
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    derived = [c for c in channel_columns(params.arm_names, params.traction) if c in table.columns]
    table.drop(columns=derived).to_csv(path, index=False)
    resign(folder)
    return derived


def _assert_rebuilt(back, result, derived) -> None:
    """Every rebuilt column equals the recorded one to 1e-12 of its scale (the larger of its peak and
    1 in its unit, so that a column near 0 is held to 1e-12 m, rad, m/s^2, ...): the inputs are the
    same numbers, the wheel centres come from Pinocchio's placements instead of the dynamics' sums
    (~1e-16 m apart) and the deflection of tire traction from the contact geometry (~1e-16 m)."""
    assert back.info["derived_on_load"] == derived
    assert list(back.df.columns) == list(result.df.columns)
    for c in derived:
        old, new = result.df[c].to_numpy(), back.df[c].to_numpy()
        scale = max(float(np.nanmax(np.abs(old))), 1.0)
        np.testing.assert_allclose(new, old, rtol=0, atol=1e-12 * scale, err_msg=c)
        np.testing.assert_array_equal(np.isnan(new), np.isnan(old), err_msg=c)
    kept = [c for c in result.df.columns if c not in derived]
    assert back.df[kept].equals(result.df[kept])  # the columns the folder had: bit for bit


def test_a_folder_written_before_the_derived_channels_loads_with_them_rebuilt(run, tmp_path):
    """Paper traction: the travel and rate, deflection, contact flag and point, base acceleration,
    angular velocity and acceleration, and the arms' tip poses, rebuilt on load from state.npz and the
    table's wheel_z / terrain / tire_force columns; info says which columns were rebuilt."""
    folder = run.save(tmp_path / "old")
    derived = _strip_derived_channels(folder, run.params)
    assert "susp_travel_FR" in derived and "contact_x_BL" in derived and "armL_tip_yaw" in derived
    back = Result.load(folder)
    _assert_rebuilt(back, run, derived)
    assert "derived_on_load" not in Result.load(run.save(tmp_path / "new")).info  # a folder of today: nothing rebuilt


def test_a_tire_traction_folder_without_the_derived_channels_loads_with_them_rebuilt(tmp_path):
    """Tire traction: the deflection is the disc's depth below the terrain plane, rebuilt from the
    recorded contact point and the wheel's placement and axle (swmr.channels.disc_deflection): no terrain
    needed. The brake maneuver loads all four wheels."""
    from swmr import standard_maneuvers

    result = simulate(standard_maneuvers.brake(duration=0.2, brake_time=0.05))
    assert result.df["tire_deflection_FR"].min() > 0.01
    folder = result.save(tmp_path / "old")
    derived = _strip_derived_channels(folder, result.params)
    assert "tire_deflection_FR" in derived and "contact_x_FR" not in derived  # the tire's own contact point stays
    _assert_rebuilt(Result.load(folder), result, derived)


def test_a_folder_lacking_a_column_that_cannot_be_rebuilt_is_refused_naming_it(run, tmp_path):
    import pandas as pd

    folder = run.save(tmp_path / "old")
    _strip_derived_channels(folder, run.params)
    path = folder / "timeseries.csv"
    pd.read_csv(path, dtype=str, keep_default_na=False).drop(columns=["tire_force_FR"]).to_csv(path, index=False)
    resign(folder)
    with pytest.raises(ResultFileError, match=r"lacks the column\(s\) \['tire_force_FR'\].*only the derived channels"):
        Result.load(folder)


def test_a_table_lacking_some_derived_channels_is_refused_not_rebuilt(run, tmp_path):
    """A table with some of the derived channels but not all was changed (a writer that records them
    writes every one; an old one none): refused naming the missing ones, never quietly filled in."""
    import pandas as pd

    folder = run.save(tmp_path / "edited")
    path = folder / "timeseries.csv"
    pd.read_csv(path, dtype=str, keep_default_na=False).drop(columns=["armL_tip_yaw"]).to_csv(path, index=False)
    resign(folder)
    with pytest.raises(ResultFileError, match=r"lacks the column\(s\) \['armL_tip_yaw'\] but has the other derived"):
        Result.load(folder)
