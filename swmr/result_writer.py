"""Streamed writing of a result folder: bounded memory whatever the run's length.

:class:`ResultWriter` receives the samples of a run in blocks (from
:func:`swmr.simulate.simulate` as they are computed, or from
:meth:`swmr.result.Result.save`), keeps them in two spool files inside the
folder's temporary sibling, keeps running statistics for the summary and a
decimated copy of the table for the figures, and at :meth:`~ResultWriter.commit`
writes the final files from the spools, block by block:

- ``timeseries.csv`` (or ``.parquet``): the data-contract table;
- ``state.npz``: ``t, q, v, a`` (uncompressed ``.npy`` members, fixed zip dates);
- ``robot.json``, ``summary.json``, and last ``manifest.json``
  (:mod:`swmr.result_files`), then puts the folder in place.

The bytes written depend only on the rows, not on how they were split into
blocks: the writer re-cuts them into blocks of :data:`BLOCK` rows, so a run
streamed by the CLI and the same run saved from memory give identical files.

If the destination cannot be written (read-only, a path under a file, disk full),
the writer moves to the first of its ``fallbacks`` that works, copying what it had
written, and carries on; :attr:`ResultWriter.failures` says where and why.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from swmr.errors import ParameterError, ResultFileError
from swmr.metrics import MetricsAccumulator
from swmr.params import RobotParams
from swmr.params_io import params_to_dict
from swmr.result_files import (
    CHUNK,
    FolderLock,
    check_replaceable,
    folder_path,
    fsync_path,
    make_staging,
    replace_folder,
    save_delay_hook,
    utc_now,
    write_manifest,
)
from swmr.stability.measures import EDGE_ORDER, MEASURE_COLUMNS
from swmr.validate import float_array

BLOCK = 2000
"""Rows per block: spool writes, statistics, CSV chunks and Parquet row groups."""
PLOT_ROWS = 4000
"""At most about this many rows of the table are kept for the figures (every k-th, k a power of 2)."""

STATE_SPOOL, TABLE_SPOOL = ".state.spool", ".table.spool"
HEIGHTMAP = "heightmap.npz"
"""The heightmap grid a run used (arrays x, y, z [m]), when its terrain is a heightmap."""
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed member dates: the same data gives the same bytes

EDGE_NAMES = ("",) + tuple(f"{a}-{b}" for a in EDGE_ORDER for b in EDGE_ORDER if a != b)
"""Every value ``stab_edge`` can take: "" (undefined: fewer than three wheels on the ground) or
two wheels ``"A-B"`` (the four sides of the support polygon, and the diagonals of a three-wheel one)."""
TEXT_COLUMNS: dict[str, tuple[str, ...]] = {"stab_edge": EDGE_NAMES}
"""Table columns of strings, each with its table of values. The spool files hold floats only: such a
column is spooled as the index of its value in the table (a code that never leaves the writer), and
written back as the string into the CSV / Parquet file and the figures' table."""
INT_COLUMNS = ("wheels_in_contact",)
"""Table columns of integers (spooled as floats, exact; written back as integers)."""


def encode_text(column: str, values) -> np.ndarray:
    """The codes (float64) of the strings ``values`` of the text column ``column``.

    Raises:
        ParameterError: For a value that is not a string of the column's table, naming it and its row.
    """
    names = TEXT_COLUMNS[column]
    index = {name: float(k) for k, name in enumerate(names)}
    values = list(values)
    try:
        return np.array([index[v] for v in values], dtype=float)
    except (KeyError, TypeError):
        row = next(i for i, v in enumerate(values) if not isinstance(v, str) or v not in index)
        raise ParameterError(f"{column}[{row}]", values[row], f"must be one of {list(names)}") from None


def decode_text(column: str, codes) -> pd.Series:
    """The strings of the codes ``codes`` (from :func:`encode_text`) of the text column ``column``,
    as a column of Python strings, dtype object (the same whoever builds the table; numpy code that
    asks ``np.issubdtype(dtype, np.number)`` of every column understands it)."""
    names = np.array(TEXT_COLUMNS[column], dtype=object)
    return pd.Series(names[np.asarray(codes).astype(np.intp)], dtype=object)


def typed_table(block: np.ndarray, columns: list[str]) -> pd.DataFrame:
    """The table of the float rows ``block`` (text columns as codes): text columns decoded to
    strings, integer columns to int64, the rest float64 as they are."""
    df = pd.DataFrame(block, columns=columns)
    for c in columns:
        if c in TEXT_COLUMNS:
            df[c] = decode_text(c, df[c].to_numpy())
        elif c in INT_COLUMNS:
            df[c] = df[c].to_numpy().astype(np.int64)
    return df


def float_table(df: pd.DataFrame) -> np.ndarray:
    """The rows of ``df`` as float64, text columns as their codes (:func:`encode_text`).

    Raises:
        ParameterError: If a column is neither numbers nor a text column of known strings.
    """
    if not any(c in TEXT_COLUMNS for c in df.columns):
        try:
            return df.to_numpy(dtype=float)
        except (TypeError, ValueError) as err:
            raise ParameterError("df", "non-numeric columns", f"must be numbers ({err})") from None
    out = np.empty((len(df), len(df.columns)))
    for k, c in enumerate(df.columns):
        if c in TEXT_COLUMNS:
            out[:, k] = encode_text(c, df[c].to_numpy())
            continue
        try:
            out[:, k] = df[c].to_numpy(dtype=float)
        except (TypeError, ValueError) as err:
            raise ParameterError(f"df.{c}", "non-numeric column", f"must be numbers ({err})") from None
    return out


def jsonable(x):
    """``x`` with numpy scalars as Python numbers and non-finite floats as None (JSON null)."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


class ChannelStats:
    """Running min, max, peak ``|x|``, RMS, mean and the RMS of the deviation from the first sample
    of every column of a table, fed in blocks.

    The deviation sums are of ``x - x_start`` (``x_start`` the column's first row: the run's static
    equilibrium, where :func:`swmr.simulate.simulate` starts), summed directly rather than derived
    from the sums of ``x`` and ``x^2``: a channel that never moves from its start (zero deviation in
    exact arithmetic) then gets an RMS deviation of exactly 0, not the ``sqrt(eps) |x|`` of the
    cancelling difference ``mean(x^2) - mean(x)^2``. NaN propagates (a channel with a NaN reports
    NaN, written as null).
    """

    def __init__(self):
        self.columns: list[str] | None = None
        self.n = 0

    def update(self, columns: list[str], data: np.ndarray) -> None:
        """Add the rows ``data`` ``(n, len(columns))``."""
        if not len(data):
            return
        if self.columns is None:
            self.start = data[0].astype(float, copy=True)
        dev = data - self.start
        mins, maxs = data.min(axis=0), data.max(axis=0)
        sq, dsum, dsq = np.einsum("ij,ij->j", data, data), dev.sum(axis=0), np.einsum("ij,ij->j", dev, dev)
        if self.columns is None:
            self.columns, self.min, self.max, self.sumsq = list(columns), mins, maxs, sq
            self.dev_sum, self.dev_sumsq = dsum, dsq
        else:
            self.min, self.max, self.sumsq = np.minimum(self.min, mins), np.maximum(self.max, maxs), self.sumsq + sq
            self.dev_sum, self.dev_sumsq = self.dev_sum + dsum, self.dev_sumsq + dsq
        self.n += len(data)

    def channels(self) -> dict:
        """``{column: {"peak", "rms", "min", "max", "start", "mean", "rms_from_start"}}`` (all 0 with no
        rows): ``start`` the first sample's value, ``mean`` the mean (``start`` + the mean deviation),
        ``rms_from_start`` the RMS of ``x - start``, in the column's unit."""
        if self.columns is None:
            return {}
        out = {}
        for k, col in enumerate(self.columns):
            lo, hi = float(self.min[k]), float(self.max[k])
            start = float(self.start[k])
            out[col] = {"peak": max(abs(lo), abs(hi)) if not (math.isnan(lo) or math.isnan(hi)) else math.nan,
                        "rms": math.sqrt(float(self.sumsq[k]) / self.n), "min": lo, "max": hi,
                        "start": start, "mean": start + float(self.dev_sum[k]) / self.n,
                        "rms_from_start": math.sqrt(float(self.dev_sumsq[k]) / self.n)}
        return out


STABILITY_MEASURES = MEASURE_COLUMNS
"""The tip-over stability measures of the table (positive stable, 0 onset, negative beyond; NaN undefined)."""


class StabilityStats:
    """Running minimum of each stability measure, with its time and the critical edge, fed in blocks.

    For ``summary.json``'s ``stability`` section. The minimum is over the samples where the measure is
    defined (NaN, fewer than three wheels on the ground, is skipped and counted apart); of equal
    minima the first is kept, so the section does not depend on how the rows were cut into blocks.
    ``edge`` is the sample's ``stab_edge``: the edge of least support-moment margin.
    """

    def __init__(self):
        self.present = False
        self.best: dict[str, tuple[float, float, float]] = {}  # column -> (min, t, edge code)
        self.contact: tuple[float, float] | None = None  # (fewest wheels in contact, t)
        self.undefined = 0
        self.first_undefined_t: float | None = None

    def update(self, columns: list[str], table: np.ndarray) -> None:
        """Add the float rows ``table`` (text columns as codes) of the table with ``columns``."""
        need = ("t", *STABILITY_MEASURES, "stab_edge", "wheels_in_contact")
        if not len(table) or not all(c in columns for c in need):
            return
        self.present = True
        col = {c: table[:, columns.index(c)] for c in need}
        t = col["t"]
        for name in STABILITY_MEASURES:
            x = col[name]
            ok = ~np.isnan(x)
            if not ok.any():
                continue
            k = int(np.flatnonzero(ok)[np.argmin(x[ok])])
            if name not in self.best or x[k] < self.best[name][0]:
                self.best[name] = (float(x[k]), float(t[k]), float(col["stab_edge"][k]))
        k = int(np.argmin(col["wheels_in_contact"]))
        if self.contact is None or col["wheels_in_contact"][k] < self.contact[0]:
            self.contact = (float(col["wheels_in_contact"][k]), float(t[k]))
        bad = np.flatnonzero(np.isnan(col["stab_margin"]))
        if bad.size:
            if self.first_undefined_t is None:
                self.first_undefined_t = float(t[bad[0]])
            self.undefined += int(bad.size)

    def section(self) -> dict:
        """``{"stability": {measure: {"min", "t", "edge"}, "wheels_in_contact": {"min", "t"},
        "undefined": {"samples", "first_t"}}}``; None where no sample gives a value; ``{}`` for a
        table without the stability columns."""
        if not self.present:
            return {}
        out = {}
        for name in STABILITY_MEASURES:
            if name in self.best:
                lo, t, code = self.best[name]
                out[name] = {"min": lo, "t": t, "edge": EDGE_NAMES[int(code)]}
            else:
                out[name] = {"min": None, "t": None, "edge": None}
        lo, t = self.contact
        out["wheels_in_contact"] = {"min": int(lo), "t": t}
        out["undefined"] = {"samples": self.undefined, "first_t": self.first_undefined_t}
        return {"stability": out}


def stability_stats(df: pd.DataFrame) -> dict:
    """:meth:`StabilityStats.section` of a whole table, cut in blocks as the writer does."""
    stats = StabilityStats()
    columns = [str(c) for c in df.columns]
    if all(c in columns for c in (*STABILITY_MEASURES, "stab_edge")):
        data = float_table(df)
        for i in range(0, len(df), BLOCK):
            stats.update(columns, data[i:i + BLOCK])
    return stats.section()


def empty_channels(columns) -> dict:
    """The channel statistics of a table with no rows: all 0 for every column but ``t``."""
    return {c: {"peak": 0.0, "rms": 0.0, "min": 0.0, "max": 0.0, "start": 0.0, "mean": 0.0, "rms_from_start": 0.0}
            for c in columns if c != "t"}


def table_stats(df: pd.DataFrame) -> dict:
    """:meth:`ChannelStats.channels` of a whole table, cut in blocks as the writer does."""
    cols = [c for c in df.columns if c != "t" and c not in TEXT_COLUMNS and pd.api.types.is_numeric_dtype(df[c].dtype)]
    stats = ChannelStats()
    data = df[cols].to_numpy(dtype=float)
    for i in range(0, len(df), BLOCK):
        stats.update(cols, data[i:i + BLOCK])
    return stats.channels() if len(df) else empty_channels(cols)


def write_npz(path: Path, members: list[tuple[str, tuple[int, ...], object]]) -> None:
    """Write an uncompressed ``.npz`` of float64 arrays, each given as an iterable of row blocks.

    Args:
        path: The file to write.
        members: ``(name, shape, blocks)``: ``blocks`` yields C-ordered float64 arrays whose
            rows, in order, make up the array of ``shape``.
    """
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name, shape, blocks in members:
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_STORED
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array_header_1_0(
                    fh, {"descr": "<f8", "fortran_order": False, "shape": tuple(int(s) for s in shape)})
                for block in blocks:
                    fh.write(np.ascontiguousarray(block, dtype="<f8").tobytes())
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())


def _spool_blocks(fd: int, width: int, rows: int, cols: slice | None = None):
    """Rows ``[0, rows)`` of a spool of float64 rows of ``width``, in blocks (of ``cols``)."""
    step = max(1, CHUNK // (8 * max(width, 1)))
    for start in range(0, rows, step):
        n = min(step, rows - start)
        buf = os.pread(fd, 8 * width * n, 8 * width * start)
        block = np.frombuffer(buf, dtype="<f8").reshape(n, width)
        yield block if cols is None else block[:, cols]


class ResultWriter:
    """Writes one result folder from blocks of samples; see the module docstring.

    Args:
        directory: The result folder to write (replaced atomically at :meth:`commit`).
        params: The robot (written as ``robot.json``).
        scenario_name: The scenario's name.
        format: ``"csv"`` or ``"parquet"`` for the table.
        command: The command line (list of str) or the API call (str), for the manifest.
        lock: A :class:`~swmr.result_files.FolderLock` of ``directory`` already held (else taken here).
        fallbacks: Folders to use, in order, if ``directory`` cannot be written.

    Raises:
        ResultFileError: If ``directory`` is not a result folder, another run holds its
            lock, or neither it nor any fallback can be written.
    """

    def __init__(self, directory, *, params: RobotParams, scenario_name: str, format: str = "csv",
                 command=None, lock: FolderLock | None = None, fallbacks=()):
        if format not in ("csv", "parquet"):
            raise ParameterError("format", format, "must be 'csv' or 'parquet'")
        self.params, self.scenario_name, self.format, self.command = params, scenario_name, format, command
        self.target = folder_path(directory)
        self.destination = self.target
        self.failures: list[tuple[Path, str]] = []
        self._fallbacks = [folder_path(f) for f in fallbacks]
        self.rows = 0
        self._state_width = self._table_width = None
        self.columns: list[str] | None = None
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []
        self._pending_rows = 0
        self.stats = ChannelStats()
        self.stability = StabilityStats()
        self.metrics: MetricsAccumulator | None = None  # summary.json's "metrics" (swmr.metrics), from the first block
        self._metrics_error: str | None = None  # why the metrics could not be computed (the files are written anyway)
        self._plot: list[pd.DataFrame] = []
        self._plot_rows, self._stride, self._last_row = 0, 1, None
        self._extras: list[str] = []
        self._manifest_extra: dict = {"scenario": scenario_name}
        self._complete = False  # the staging folder is the whole result, manifest included
        self._data_done = False  # the data files are written (from the spools)
        self.staging: Path | None = None
        self._fds: dict[str, int] = {}
        self.lock: FolderLock | None = None
        check_replaceable(self.target)  # a folder that is not a result is refused, not rescued
        try:
            self._open(self.target, lock)
        except OSError as err:
            self._relocate(err)

    # --- destination and relocation ---

    def _open(self, dest: Path, lock: FolderLock | None = None) -> None:
        self.lock = lock if lock is not None else FolderLock(dest)
        self.staging = make_staging(dest)
        if not self._complete:  # a complete folder has its data files: no spool is needed any more
            for name in (STATE_SPOOL, TABLE_SPOOL):
                self._fds[name] = os.open(self.staging / name, os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC,
                                          0o644)
        self.destination = dest

    def _close(self) -> None:
        for fd in self._fds.values():
            os.close(fd)
        self._fds = {}

    def _relocate(self, err: Exception) -> None:
        """Carry on in the next fallback folder, bringing what was written; ResultFileError if none works.

        A fallback is skipped, whatever the reason, if it exists already (a rescue never replaces
        a folder), or if anything fails there: its lock, its folder, copying into it.
        """
        self.failures.append((self.destination, _why(err)))
        old, old_fds = self.staging, self._fds
        self._fds = {}
        self._release()
        try:
            while True:
                if not self._fallbacks:
                    self.staging = old  # abort() removes it
                    tried = "; ".join(f"{p}: {why}" for p, why in self.failures)
                    raise ResultFileError(self.target, f"cannot be written, nor any fallback folder ({tried})") from err
                dest = self._fallbacks.pop(0)
                try:
                    if os.path.lexists(dest):
                        raise ResultFileError(dest, "exists already (a rescue never replaces a folder)")
                    self._open(dest)
                    self._bring(old, old_fds)
                    break
                except (OSError, ResultFileError) as err2:
                    self._close()
                    if self.staging is not None and self.staging != old:
                        shutil.rmtree(self.staging, ignore_errors=True)
                    self.staging = old
                    self._release()
                    self.failures.append((dest, _why(err2)))
        finally:
            for fd in old_fds.values():
                os.close(fd)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _bring(self, old: Path | None, old_fds: dict[str, int]) -> None:
        """Copy into the new staging folder what the old one holds (the good part of the spools)."""
        if old is None:
            return
        if self._complete:  # the whole folder, manifest included (its spools are gone)
            for name in os.listdir(old):
                if name not in (STATE_SPOOL, TABLE_SPOOL):
                    shutil.copyfile(old / name, self.staging / name)
            return
        self._data_done = False  # written again from the spools, in the new folder
        for name, width in ((STATE_SPOOL, self._state_width), (TABLE_SPOOL, self._table_width)):
            if width is None or name not in old_fds:
                continue
            at = 0
            for block in _spool_blocks(old_fds[name], width, self.rows):
                self._append(name, block, at)
                at += len(block)
        for name in self._extras:
            shutil.copyfile(old / name, self.staging / name)

    def _guarded(self, op):
        """Run ``op()``; if the folder fails it (an OSError, or a ResultFileError: e.g. the destination
        became a folder that is not a result during the run) move to a fallback and run it again there."""
        while True:
            try:
                return op()
            except (OSError, ResultFileError) as err:
                self._relocate(err)

    # --- samples ---

    def _append(self, name: str, rows: np.ndarray, at_row: int) -> None:
        data = np.ascontiguousarray(rows, dtype="<f8").tobytes()
        offset = 8 * rows.shape[1] * at_row
        view = memoryview(data)
        while view:
            n = write_at(self._fds[name], view, offset)
            view, offset = view[n:], offset + n

    def write(self, t, q, v, a, df: pd.DataFrame) -> None:
        """Add samples: times ``t`` ``(n,)`` [s], states ``q (n, nq)``, ``v, a (n, nv)``, their table rows."""
        # a complex or non-numeric state is refused (astype(float) would drop an imaginary part)
        t, q, v, a = (float_array(name, x) for name, x in (("t", t), ("q", q), ("v", v), ("a", a)))
        n = len(t)
        if not (q.shape[0] == v.shape[0] == a.shape[0] == len(df) == n):
            raise ParameterError("samples", (n, q.shape, v.shape, a.shape, len(df)), "must all have the same length")
        if self.columns is None:
            self.columns = [str(c) for c in df.columns]
        elif list(df.columns) != self.columns:
            raise ParameterError("df.columns", list(df.columns), f"must be {self.columns}")
        table = float_table(df)
        state = np.column_stack((t, q, v, a)) if n else np.empty((0, 1 + q.shape[1] + 2 * v.shape[1]))
        if self._state_width is None:
            self._nq, self._nv = q.shape[1], v.shape[1]
            self._state_width, self._table_width = state.shape[1], table.shape[1]
        elif state.shape[1] != self._state_width:
            raise ParameterError("q, v, a", state.shape[1], f"must have {self._state_width} columns in all")
        self._pending.append((state, table))
        self._pending_rows += n
        while self._pending_rows >= BLOCK:
            self._flush(BLOCK)

    def _flush(self, n: int) -> None:
        state = np.concatenate([s for s, _ in self._pending])
        table = np.concatenate([tb for _, tb in self._pending])
        self._pending = [(state[n:], table[n:])] if len(state) > n else []
        self._pending_rows = len(state) - n
        state, table = state[:n], table[:n]
        self._guarded(lambda: (self._append(STATE_SPOOL, state, self.rows),
                               self._append(TABLE_SPOOL, table, self.rows)))
        cols = [c for c in self.columns if c != "t" and c not in TEXT_COLUMNS]
        keep = [k for k, c in enumerate(self.columns) if c != "t" and c not in TEXT_COLUMNS]
        self.stats.update(cols, table[:, keep])
        self.stability.update(self.columns, table)
        if self._metrics_error is None:
            try:
                self.metrics = self.metrics or MetricsAccumulator(self.params)
                nq, nv = self._nq, self._nv
                self.metrics.update(state[:, 0], state[:, 1:1 + nq], state[:, 1 + nq:1 + nq + nv],
                                    state[:, 1 + nq + nv:], self.columns, table)
            except Exception as err:  # noqa: BLE001 - a metric must never cost the run its files
                self._metrics_error = f"{type(err).__name__}: {err}"
        self._keep_for_plot(table)
        if not self.rows:
            self._t0 = float(state[0, 0])
        self._t1 = float(state[-1, 0])
        self.rows += n

    def _keep_for_plot(self, table: np.ndarray) -> None:
        idx = np.arange(self.rows, self.rows + len(table))
        sel = table[idx % self._stride == 0]
        self._plot.append(pd.DataFrame(sel, columns=self.columns, index=idx[idx % self._stride == 0]))
        self._plot_rows += len(sel)
        self._last_row = (self.rows + len(table) - 1, table[-1])
        if self._plot_rows > PLOT_ROWS:
            self._stride *= 2
            df = pd.concat(self._plot)
            df = df[df.index % self._stride == 0]
            self._plot, self._plot_rows = [df], len(df)

    @property
    def samples(self) -> int:
        """Samples received so far."""
        return self.rows + self._pending_rows

    def _finish_blocks(self) -> None:
        while self._pending_rows:
            self._flush(min(BLOCK, self._pending_rows))

    def plot_table(self) -> pd.DataFrame:
        """The table for the figures: every row, or every k-th (k a power of 2) of a long run, and the last."""
        self._finish_blocks()
        if not self._plot:
            return pd.DataFrame(columns=self.columns or [])
        df = pd.concat(self._plot)
        last_i, last = self._last_row
        if df.index[-1] != last_i:
            df = pd.concat([df, pd.DataFrame([last], columns=self.columns, index=[last_i])])
        return typed_table(df.to_numpy(), self.columns)

    # --- other files ---

    def add(self, produce, *, optional: bool = False) -> Exception | None:
        """Add files made by ``produce(folder) -> iterable of paths written in folder``.

        All or nothing: if ``produce`` fails, the files it wrote are removed. An OSError moves
        the writer to a fallback, where ``produce`` runs again; any other exception is raised
        again. With ``optional`` (the figures), any Exception of ``produce`` is returned
        instead, and the result is saved without its files.
        """
        failed = []

        def op():
            before = set(os.listdir(self.staging))
            try:
                names = [Path(p).name for p in produce(self.staging)]
            except BaseException as err:
                for name in set(os.listdir(self.staging)) - before:
                    (self.staging / name).unlink(missing_ok=True)
                if optional and isinstance(err, Exception):
                    failed.append(err)
                    return
                raise
            for name in names:
                if name in self._extras or name.startswith("."):
                    continue
                self._extras.append(name)
        self._guarded(op)
        return failed[0] if failed else None

    def add_copy(self, name: str, source: str | Path) -> None:
        """Add a copy of the (small) file ``source`` as ``name``.

        ``source`` is read first, outside the folder's failure handling: a source that cannot be
        read raises its OSError here, and does not send the writer to a fallback.
        """
        data = Path(source).read_bytes()

        def copy(folder):
            (folder / name).write_bytes(data)
            return [folder / name]
        self.add(copy)

    def add_heightmap(self, terrain) -> None:
        """Add the grid of a :class:`swmr.terrain.Heightmap` as ``heightmap.npz`` (x, y, z, [m]).

        The grid in memory is the one the run used, to the bit (a copy of its file, read again
        at the end, might not be: the file may have changed meanwhile, and a CSV is parsed); the
        manifest names the file it came from (``heightmap_source``).
        """
        source = getattr(terrain, "path", None)
        self._manifest_extra["heightmap_source"] = str(source) if source is not None else terrain.source

        def write(folder):
            members = [(k, getattr(terrain, k).shape, [getattr(terrain, k)]) for k in ("x", "y", "z")]
            write_npz(folder / HEIGHTMAP, members)
            return [folder / HEIGHTMAP]
        self.add(write)

    # --- the end ---

    def summary(self, info: dict) -> dict:
        """The summary: scenario, duration [s], samples, ``info``, and the channels' statistics."""
        self._finish_blocks()
        duration = self._t1 - self._t0 if self.rows else 0.0
        channels = self.stats.channels()
        if not self.rows and self.columns:
            channels = empty_channels(self.columns)
        return {"scenario": self.scenario_name, "duration": duration, "samples": int(self.rows), **info,
                "channels": channels, **self.stability.section(),
                "metrics": self._metrics_section()}

    def _metrics_section(self) -> dict:
        """summary.json's ``metrics``: :func:`swmr.metrics.run_metrics`'s values, or ``{"error": why}``."""
        if self._metrics_error is not None:
            return {"error": self._metrics_error}
        try:
            return self.metrics.values() if self.metrics is not None else {}
        except Exception as err:  # noqa: BLE001 - as in _flush: the files come first
            return {"error": f"{type(err).__name__}: {err}"}

    def _no_samples(self) -> None:
        if self.columns is None:  # checked outside _guarded: no fallback would do better
            raise ResultFileError(self.target, "no samples were given: nothing to save")

    def _write_data_files(self, info: dict) -> None:
        d, rows = self.staging, self.rows
        table_blocks = lambda: (typed_table(b, self.columns)  # noqa: E731
                                for b in _chunks(_spool_blocks(self._fds[TABLE_SPOOL], self._table_width, rows)))
        if self.format == "csv":
            with open(d / "timeseries.csv", "w", newline="") as fh:
                first = True
                for df in table_blocks():
                    df.to_csv(fh, header=first, index=False, float_format="%.17g", lineterminator="\n")
                    first = False
                if first:
                    fh.write(",".join(self.columns) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            writer = None
            empty = typed_table(np.empty((0, len(self.columns))), self.columns)
            for df in table_blocks():
                tab = pa.Table.from_pandas(df, preserve_index=False)
                writer = writer or pq.ParquetWriter(d / "timeseries.parquet", tab.schema)
                writer.write_table(tab)
            if writer is None:
                tab = pa.Table.from_pandas(empty, preserve_index=False)
                writer = pq.ParquetWriter(d / "timeseries.parquet", tab.schema)
                writer.write_table(tab)
            writer.close()
            fsync_path(d / "timeseries.parquet")
        save_delay_hook()
        nq, nv, fd, w = self._nq, self._nv, self._fds[STATE_SPOOL], self._state_width
        parts = {"t": (slice(0, 1), (rows,)), "q": (slice(1, 1 + nq), (rows, nq)),
                 "v": (slice(1 + nq, 1 + nq + nv), (rows, nv)), "a": (slice(1 + nq + nv, w), (rows, nv))}
        write_npz(d / "state.npz", [(k, shape, _spool_blocks(fd, w, rows, cols)) for k, (cols, shape) in parts.items()])
        save_delay_hook()
        write_text(d / "robot.json", json.dumps(params_to_dict(self.params), indent=2))
        save_delay_hook()
        write_text(d / "summary.json", json.dumps(jsonable(self.summary(info)), indent=2))
        save_delay_hook()
        for name in (STATE_SPOOL, TABLE_SPOOL):
            (d / name).unlink()  # their open descriptors keep them readable, should a fallback need them
        self._data_done = True

    def finish(self, info: dict) -> None:
        """Write the data files from the spools (``commit`` does it if not done yet).

        Call it before making the figures: the memory the conversion used is then free again.
        """
        self._finish_blocks()
        self._no_samples()
        self._guarded(lambda: None if self._data_done else self._write_data_files(info))

    def commit(self, info: dict) -> Path:
        """Write the data files (unless :meth:`finish` did) and the manifest, put the folder in place;
        returns where it went.

        Args:
            info: The run's facts (``status``, ``start_time``, ``end_time``, ...), written into
                ``summary.json``.
        """
        def complete():
            if self._complete:
                return
            if not self._data_done:
                self._write_data_files(info)
            write_manifest(self.staging, status=str(info.get("status", "unknown")), command=self.command,
                           start_time=info.get("start_time"), end_time=info.get("end_time"),
                           extra=self._manifest_extra)
            self._complete = True

        self._finish_blocks()
        self._no_samples()
        self._guarded(complete)
        self._close()
        self._guarded(lambda: replace_folder(self.staging, self.destination))
        self.staging = None
        self._release()
        return self.destination

    def abort(self) -> None:
        """Give up: delete the temporary folder, release the lock (idempotent)."""
        self._close()
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        self._release()

    def _release(self) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    def __enter__(self) -> "ResultWriter":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None or self.staging is not None:
            self.abort()


def _chunks(blocks):
    """Re-cut spool read blocks into blocks of :data:`BLOCK` rows (so CSV chunks and row groups match)."""
    pending, n = [], 0
    for b in blocks:
        pending.append(b)
        n += len(b)
        while n >= BLOCK:
            cat = np.concatenate(pending)
            yield cat[:BLOCK]
            pending, n = ([cat[BLOCK:]] if len(cat) > BLOCK else []), len(cat) - BLOCK
    if n:
        yield np.concatenate(pending)


def _why(err: Exception) -> str:
    """The reason of an OSError or a ResultFileError, for :attr:`ResultWriter.failures`."""
    if isinstance(err, ResultFileError):
        return err.reason
    return getattr(err, "strerror", None) or str(err)


def write_at(fd: int, data, offset: int) -> int:
    """``os.pwrite`` (a seam for tests that simulate a full disk)."""
    return os.pwrite(fd, data, offset)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` and fsync it."""
    with open(path, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


__all__ = ["BLOCK", "EDGE_NAMES", "HEIGHTMAP", "INT_COLUMNS", "STABILITY_MEASURES", "TEXT_COLUMNS", "ChannelStats",
           "ResultWriter", "StabilityStats", "decode_text", "encode_text", "float_table", "jsonable", "stability_stats",
           "table_stats", "typed_table", "utc_now", "write_npz"]
