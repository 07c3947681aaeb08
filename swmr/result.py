"""A simulation's result: state arrays, the data-contract table, summary, files.

The table (:attr:`Result.df`, ``timeseries.csv`` / ``.parquet``) follows the
data contract of the design document; :data:`CONTRACT_COLUMNS` lists the
columns (with units) that every full simulation writes. ``state.npz`` beside
it holds ``t, q, v, a`` (Pinocchio's conventions) so that a saved result can be
re-examined exactly, ``robot.json`` the robot parameters and ``summary.json``
the headline numbers; ``manifest.json``, written last, lists every file with its
size and SHA-256 (:mod:`swmr.result_files`). :meth:`Result.save` writes a folder
whole or not at all (streamed by :class:`swmr.result_writer.ResultWriter`), and
:meth:`Result.load` is the one reader that validates one.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from swmr.errors import ResultFileError, SwmrError
from swmr.metrics import run_metrics
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.params_io import params_from_dict
from swmr.result_files import VerifiedStream, verified_bytes, verified_files
from swmr.result_writer import (
    BLOCK,
    INT_COLUMNS,
    STABILITY_MEASURES,
    TEXT_COLUMNS,
    ResultWriter,
    decode_text,
    encode_text,
    stability_stats,
    table_stats,
)
from swmr.stability.measures import STABILITY_COLUMNS


_TIRE_WHEEL_COLUMNS = (
    ("wheel_speed", "[rad/s] wheel spin rate about its axle, positive rolling forward"),
    ("slip_ratio", "[-] longitudinal slip ratio kappa (the relaxed state; steady: (omega r - Vx) / |Vx|)"),
    ("slip_angle", "[rad] slip angle (the relaxed state; steady: atan(Vsy / |Vx|)), positive sliding left"),
    ("tire_long", "[N] tire force along the rolling direction (contact frame)"),
    ("tire_lat", "[N] tire force along the lateral direction, normal x rolling (contact frame)"),
    ("tire_normal", "[N] tire force along the terrain normal (contact frame), >= 0"),
    ("tire_Fx", "[N] ground force on the wheel, world x"),
    ("tire_Fy", "[N] ground force on the wheel, world y"),
    ("tire_Fz", "[N] ground force on the wheel, world z"),
    ("contact_x", "[m] contact point (the wheel disc's lowest point on the terrain), world x"),
    ("contact_y", "[m] contact point, world y"),
    ("contact_z", "[m] contact point, world z (on the terrain)"),
    ("steer", "[rad] steering angle about the base z axis, positive left (0 on unsteered wheels)"),
)


def tire_columns() -> dict[str, str]:
    """Column name -> unit and meaning of the tire-traction columns (``traction = "tire"``),
    in the order the simulation writes them: each quantity for FR, FL, BR, BL, then the path errors."""
    cols = {f"{name}_{w}": meaning for name, meaning in _TIRE_WHEEL_COLUMNS for w in WHEEL_NAMES}
    cols["path_lateral_error"] = "[m] base CM's distance from the reference path, positive left of it"
    cols["path_heading_error"] = "[rad] base yaw minus the path heading at the nearest point, in (-pi, pi]"
    return cols


def contract_columns(arm_names=("armR", "armL"), n_joints=(3, 3), traction: str = "paper",
                     base_points=()) -> dict[str, str]:
    """Column name -> unit and meaning, for a robot with these arms (and the named base points
    ``base_points`` of :attr:`swmr.maneuver.Scenario.base_points`: their names, or the dict).

    Every column holds float64 numbers, but ``stab_edge`` (strings: an edge ``"BR-FR"``, or ``""``)
    and ``wheels_in_contact`` (int64). The stability columns (``STABILITY_COLUMNS`` of
    :mod:`swmr.stability.measures`, :func:`swmr.stability.stability_row` at every sample): each measure
    is positive when stable, 0 at the onset of tip-over, negative beyond, and NaN exactly where fewer
    than three wheels touch the ground (tipping or airborne: undefined), where ``stab_edge`` is ``""``.
    NaN nowhere else, but in the last row of a diverged run.
    """
    cols = {"t": "[s] time"}
    for c in ("x", "y", "z"):
        cols[f"base_{c}"] = "[m] base CM position, world"
    for c in ("roll", "pitch", "yaw"):
        cols[f"base_{c}"] = "[rad] base orientation, R = Rx(roll) Ry(pitch) Rz(yaw)"
    for c in ("vx", "vy", "vz"):
        cols[f"base_{c}"] = "[m/s] base CM velocity, world"
    for w in WHEEL_NAMES:
        cols[f"wheel_z_{w}"] = "[m] wheel-centre height, world"
        cols[f"terrain_{w}"] = "[m] ground height under the wheel centre"
        cols[f"susp_force_{w}"] = "[N] suspension force on the base, positive up"
        cols[f"tire_force_{w}"] = "[N] ground force on the wheel, positive up, 0 in the air"
    for arm, n in zip(arm_names, n_joints):
        for j in range(1, n + 1):
            cols[f"{arm}_q{j}"] = "[rad] or [m] joint value"
            cols[f"{arm}_tau{j}"] = "[N m] or [N] joint torque (force)"
        for c in ("x", "y", "z"):
            cols[f"{arm}_f1_{c}"] = "[N] force of the base on link 1, world"
        for c in ("x", "y", "z"):
            cols[f"{arm}_n1_{c}"] = "[N m] moment of the base on link 1 about joint 1, world"
    cols["drive_FT"] = "[N] course keeper: traction along the heading"
    cols["drive_Ffric"] = "[N] course keeper: lateral force"
    cols["drive_Nn"] = "[N m] course keeper: heading moment about world z"
    cols.update(STABILITY_COLUMNS)
    if traction == "tire":
        cols.update(tire_columns())
    cols.update(channel_columns(arm_names, traction, base_points))  # last: the older columns keep their places
    return cols


def channel_columns(arm_names=("armR", "armL"), traction: str = "paper", base_points=()) -> dict[str, str]:
    """Column name -> unit and meaning of the derived channels (issue 15): suspension travel and
    rate, tire deflection, contact flag and (paper traction) contact point per wheel; the base's
    acceleration, angular velocity and angular acceleration; each arm's tip pose; each named base
    point's acceleration. A part of :func:`contract_columns`, in the order the table has them.

    With tire traction the contact point columns ``contact_x_W``.. are those of
    :func:`tire_columns` (the real contact point) and are not repeated here.
    """
    cols = {}
    for w in WHEEL_NAMES:
        cols[f"susp_travel_{w}"] = "[m] suspension travel s, along the base z axis, positive up (compression), 0 at the design position"
        cols[f"susp_rate_{w}"] = "[m/s] ds/dt"
        cols[f"tire_deflection_{w}"] = ("[m] tire compression of the force law (paper: ground + radius - wheel-centre height; "
                                        "tire: the disc's depth below the terrain plane), 0 in the air (never negative)")
        cols[f"contact_{w}"] = "[-] 1.0 when the tire force is > 0 (the wheel touches), else 0.0"
    if traction != "tire":
        for w in WHEEL_NAMES:
            cols[f"contact_x_{w}"] = "[m] contact point (the ground point under the wheel centre, where the ground and drive forces act), world x"
            cols[f"contact_y_{w}"] = "[m] contact point, world y"
            cols[f"contact_z_{w}"] = "[m] contact point, world z (the ground height under the wheel centre)"
    for c in "xyz":
        cols[f"base_a{c}"] = "[m/s^2] base CM acceleration, world"
    for c in "xyz":
        cols[f"base_w{c}"] = "[rad/s] base angular velocity, world"
    for c in "xyz":
        cols[f"base_alpha{c}"] = "[rad/s^2] base angular acceleration, world"
    for arm in arm_names:
        for c in "xyz":
            cols[f"{arm}_tip_{c}"] = "[m] arm tip (frame <arm>_tip) position, world"
        for c in ("roll", "pitch", "yaw"):
            cols[f"{arm}_tip_{c}"] = "[rad] arm tip orientation in the world, R = Rx(roll) Ry(pitch) Rz(yaw)"
    for name in base_points:
        for c in "xyz":
            cols[f"{name}_a{c}"] = f"[m/s^2] acceleration of the base point {name}, world"
    return cols


CONTRACT_COLUMNS: dict[str, str] = contract_columns()
"""The data contract for the paper's robot (two 3-joint arms armR, armL)."""


@dataclass
class Result:
    """Output of a simulation.

    Attributes:
        t: Sample times, ``(n,)``, [s].
        q: Configurations, ``(n, nq)``.
        v: Velocities, ``(n, nv)`` (Pinocchio: base part in the base frame).
        a: Accelerations, ``(n, nv)``.
        df: The data-contract table, one row per sample.
        params: Robot parameters.
        scenario_name: Name of the scenario.
        info: Run facts: steps, dt, wall time, status.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    df: pd.DataFrame
    params: RobotParams
    scenario_name: str = "custom"
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)

    def summary(self) -> dict:
        """Headline numbers: run facts and peak / RMS / min / max of the main channels.

        The statistics are accumulated in blocks of :data:`swmr.result_writer.BLOCK` rows, as
        the streamed writer does, so ``summary.json`` is the same however the run was saved.
        """
        return {
            "scenario": self.scenario_name,
            "duration": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "samples": int(len(self.t)),
            **self.info,
            "channels": table_stats(self.df),
            **stability_stats(self.df),
            "metrics": self._metrics(),
        }

    def _metrics(self) -> dict:
        """:func:`swmr.metrics.run_metrics`, or ``{"error": why}`` (as the streamed writer writes it)."""
        if not len(self.t):
            return {}
        try:
            return run_metrics(self)
        except Exception as err:  # noqa: BLE001 - a summary must not fail on a metric
            return {"error": f"{type(err).__name__}: {err}"}

    def save(self, directory: str | Path, format: str = "csv", *, command=None, terrain=None) -> Path:
        """Write the result folder ``directory``, complete or not at all; returns it.

        The folder gets ``timeseries.csv`` (or ``.parquet``), ``state.npz``, ``robot.json``,
        ``summary.json`` (and ``heightmap.npz`` if ``terrain`` is a heightmap), then
        ``manifest.json`` with every file's size and SHA-256. They are written into a
        temporary sibling, which then replaces an old result folder in one step
        (:mod:`swmr.result_files`): no file of the old folder survives.

        Args:
            directory: The result folder.
            format: ``"csv"`` or ``"parquet"`` for the table.
            command: What made the result, for the manifest (default ``"swmr.Result.save"``).
            terrain: The run's terrain; a :class:`swmr.terrain.Heightmap` is saved with the result.

        Raises:
            ResultFileError: If ``directory`` exists and is not a result folder, another run
                is writing it, or it cannot be written (the reason from the system).
        """
        from swmr.terrain import Heightmap

        with ResultWriter(directory, params=self.params, scenario_name=self.scenario_name, format=format,
                          command=command if command is not None else "swmr.Result.save") as writer:
            for i in range(0, max(len(self.t), 1), BLOCK):
                rows = slice(i, i + BLOCK)
                writer.write(self.t[rows], self.q[rows], self.v[rows], self.a[rows], self.df.iloc[rows])
            if isinstance(terrain, Heightmap):
                writer.add_heightmap(terrain)
            return writer.commit(self.info)

    @classmethod
    def load(cls, directory: str | Path) -> "Result":
        """Read and validate a result folder written by :meth:`save` (or ``swmr simulate``).

        The one reader of result folders. It refuses, naming the file and the reason: a
        folder without ``manifest.json`` or with a malformed one; a file whose size or
        SHA-256 differs from the manifest, a file missing, or one it does not list; a
        symlink; robot parameters swmr refuses; arrays that are not float64 of the robot's
        sizes (``t (n,)``, ``q (n, nq)``, ``v, a (n, nv)``, as many rows as the table);
        times not increasing; NaN or inf (allowed only in the last row of a diverged run's
        accelerations and table).

        A table written before swmr recorded the derived channels (:func:`channel_columns`) gets
        them rebuilt from the folder (:func:`swmr.channels.channels_of_table`: the state, the
        wheel heights, ground heights and tire forces, forward kinematics); their names are then
        in ``info["derived_on_load"]``. Base points are not rebuilt: such a folder names none. A table
        with some derived channels but not all was changed, and is refused.
        Any other column missing is refused.

        Raises:
            ResultFileError: On any of the above.
        """
        d = Path(directory)
        manifest = verified_files(d)
        # every file is parsed from the bytes whose SHA-256 was checked (verified_bytes: read once,
        # hashed again): a folder replaced meanwhile cannot slip other data under this manifest
        raw = lambda name, bound=None: verified_bytes(d, manifest, name, bound)  # noqa: E731
        names = {f["name"] for f in manifest["files"]}
        status = manifest["status"]
        for name in ("state.npz", "robot.json", "summary.json"):
            if name not in names:
                raise ResultFileError(d / name, "is missing (a result folder holds it)")
        tables = sorted(names & {"timeseries.csv", "timeseries.parquet"})
        if len(tables) != 1:
            raise ResultFileError(d, f"must hold one of timeseries.csv, timeseries.parquet (holds {tables})")
        params = _read_params(d / "robot.json", raw("robot.json", JSON_MAX_BYTES))
        summary = _read_json(d / "summary.json", raw("summary.json", JSON_MAX_BYTES))
        if not isinstance(summary, dict) or not isinstance(summary.get("scenario"), str):
            raise ResultFileError(d / "summary.json", "must be a JSON object with a \"scenario\" name")
        if summary.get("status") != status:
            raise ResultFileError(d / "summary.json", f"status {summary.get('status')!r} differs from "
                                  f"manifest.json's {status!r}")
        from swmr.model import build_robot

        try:
            robot = build_robot(params)
            model = robot.model
        except SwmrError as err:
            raise ResultFileError(d / "robot.json", f"describes no buildable robot: {err}") from None
        lenient = status in ("diverged", "stopped")  # the last row may hold the NaN that stopped it
        t, q, v, a = _read_state(d / "state.npz", raw("state.npz"), model.nq, model.nv, lenient)
        if tables[0].endswith(".csv"):  # read front to back: hashed as it is parsed, never held whole
            df = _read_table(d / tables[0], VerifiedStream(d, manifest, tables[0]), len(t), params, lenient)
        else:  # Parquet is read at random offsets: from its verified bytes
            df = _read_table(d / tables[0], io.BytesIO(raw(tables[0])), len(t), params, lenient)
        if not np.array_equal(df["t"].to_numpy(), t):
            raise ResultFileError(d / tables[0], "column t differs from state.npz's t")
        df, derived = _with_derived_channels(robot, params, t, q, v, a, df)
        if summary.get("samples") != len(t):
            raise ResultFileError(d / "summary.json", f"samples = {summary.get('samples')!r}, state.npz has {len(t)}")
        info = {k: v for k, v in summary.items()
                if k not in ("scenario", "duration", "samples", "channels", "stability", "metrics")}
        if derived:
            info["derived_on_load"] = derived
        return cls(t, q, v, a, df, params, summary["scenario"], info)


def _with_derived_channels(robot, params: RobotParams, t, q, v, a, df: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """``df`` with the derived channels it lacks (a folder written before swmr recorded them) rebuilt
    from the folder's state and columns (:func:`swmr.channels.channels_of_table`), in the contract's
    order, and the names of the rebuilt columns (``[]``: the table had them all)."""
    from swmr.channels import channels_of_table

    missing = [c for c in channel_columns(params.arm_names, params.traction) if c not in df.columns]
    if not missing:
        return df, []
    rebuilt = channels_of_table(robot, q, v, a, df)
    df = pd.concat([df, pd.DataFrame({c: rebuilt[c] for c in missing}, index=df.index)], axis=1)
    expected = contract_columns(params.arm_names, [arm.n_joints for arm in params.arms], params.traction)
    return df[list(expected) + [c for c in df.columns if c not in expected]], missing


JSON_MAX_BYTES = 16 << 20
"""robot.json / summary.json larger than this [bytes] are refused unread."""


def _read_json(path: Path, raw: bytes):
    """The JSON document of ``path``, parsed from its verified bytes ``raw``."""
    if len(raw) > JSON_MAX_BYTES:
        raise ResultFileError(path, f"is larger than {JSON_MAX_BYTES} bytes")
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise ResultFileError(path, f"is not valid JSON ({err})") from None


def _read_params(path: Path, raw: bytes) -> RobotParams:
    try:
        return params_from_dict(_read_json(path, raw))
    except ResultFileError:
        raise
    except (SwmrError, ValueError, TypeError, KeyError, AttributeError) as err:
        raise ResultFileError(path, f"holds robot parameters swmr refuses: {err}") from None
    except OSError as err:  # a URDF file its arms or base name is gone or unreadable
        raise ResultFileError(path, f"names a file swmr cannot read: {err}") from None


def _check_finite(path: Path, name: str, x: np.ndarray, lenient: bool) -> None:
    body = x[:-1] if lenient else x
    bad = np.flatnonzero(~np.isfinite(body.reshape(len(body), -1)).all(axis=1)) if len(body) else []
    if len(bad):
        raise ResultFileError(path, f"{name} has NaN or inf in row {int(bad[0])}")


NPZ_MAX_RATIO = 20
"""An npz member may not unpack to more than this times the npz file's size (zip bombs)."""


def _read_state(path: Path, raw: bytes, nq: int, nv: int, lenient: bool):
    """``t, q, v, a`` of ``state.npz`` (``path``), parsed from its verified bytes ``raw``."""
    size = len(raw)
    with io.BytesIO(raw) as fh:
        try:
            with zipfile.ZipFile(fh) as zf:
                members = {i.filename: i for i in zf.infolist()}
                if sorted(members) != ["a.npy", "q.npy", "t.npy", "v.npy"]:
                    raise ResultFileError(path, f"must hold exactly t, q, v, a (holds {sorted(members)})")
                if sum(i.file_size for i in members.values()) > NPZ_MAX_RATIO * size + (1 << 16):
                    raise ResultFileError(path, "unpacks to far more than its size (refused unread)")
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as z:
                arrays = {k: z[k] for k in ("t", "q", "v", "a")}
        except ResultFileError:
            raise
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as err:
            raise ResultFileError(path, f"is not a readable npz of t, q, v, a ({err})") from None
    t = arrays["t"]
    n = t.shape[0] if t.ndim == 1 else -1
    expected = {"t": (n,), "q": (n, nq), "v": (n, nv), "a": (n, nv)}
    for k, x in arrays.items():
        if x.dtype != np.float64:
            raise ResultFileError(path, f"{k} has dtype {x.dtype}, must be float64")
        if n < 1 or x.shape != expected[k]:
            raise ResultFileError(path, f"{k} has shape {x.shape}, must be {expected[k] if n >= 1 else '(n >= 1,)'} "
                                  f"(nq = {nq}, nv = {nv} of robot.json)")
    for k in ("t", "q", "v"):
        _check_finite(path, k, arrays[k], False)
    _check_finite(path, "a", arrays["a"], lenient)
    if np.any(np.diff(t) <= 0):
        raise ResultFileError(path, f"t is not increasing at row {int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1}")
    norms = np.linalg.norm(arrays["q"][:, 3:7], axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-6):  # RK4 on the Lie group keeps it to ~1e-15
        raise ResultFileError(path, f"q[{int(np.argmax(np.abs(norms - 1.0)))}, 3:7] (the base quaternion) "
                              "is not of unit norm")
    return t, arrays["q"], arrays["v"], arrays["a"]


def _read_table(path: Path, source, n: int, params: RobotParams, lenient: bool) -> pd.DataFrame:
    """The table of ``path`` (CSV or Parquet), parsed from ``source``: its verified bytes (a
    BytesIO), or a :class:`~swmr.result_files.VerifiedStream`, checked when the parse ends."""
    stream = source if isinstance(source, VerifiedStream) else None
    with source as fh:
        try:
            if path.suffix == ".parquet":
                import pyarrow.parquet as pq

                rows = pq.ParquetFile(fh).metadata.num_rows
                if rows != n:
                    raise ResultFileError(path, f"has {rows} rows, state.npz {n}")
                fh.seek(0)
                df = pd.read_parquet(fh)
            else:
                # numbers are float64 ("8" is a float here too), the text columns strings
                df = pd.read_csv(fh, dtype=defaultdict(lambda: np.float64, {c: str for c in TEXT_COLUMNS}))
        except ResultFileError:
            raise
        except ImportError:
            raise ResultFileError(path, "needs pyarrow to be read: pip install 'swmr[parquet]'") from None
        except (ValueError, OSError, pd.errors.ParserError, UnicodeDecodeError) as err:
            if stream is not None:
                stream.verify()  # other bytes than the manifest's are named as such, not as a parse error
            raise ResultFileError(path, f"is not a readable table ({err})") from None
        if stream is not None:
            stream.verify()
    if len(df) != n:
        raise ResultFileError(path, f"has {len(df)} rows, state.npz {n}")
    expected = contract_columns(params.arm_names, [a.n_joints for a in params.arms], params.traction)
    missing = [c for c in expected if c not in df.columns]
    channels = channel_columns(params.arm_names, params.traction)
    if any(c not in channels for c in missing):  # the derived channels alone are rebuilt (Result.load)
        raise ResultFileError(path, f"lacks the column(s) {[c for c in missing if c not in channels][:5]} of the data "
                              "contract (only the derived channels, susp_travel_W .. <arm>_tip_yaw, can be rebuilt "
                              "from the rest of a folder)")
    if missing and len(missing) < len(channels):  # an swmr that records them writes them all
        raise ResultFileError(path, f"lacks the column(s) {missing[:5]} but has the other derived channels: a "
                              "table written before they were recorded lacks all of them (rebuilt on load), one "
                              "written since has all; this one was changed")
    df = _typed_columns(path, df)
    numbers = [c for c in df.columns if c not in TEXT_COLUMNS and c not in INT_COLUMNS and c not in STABILITY_MEASURES]
    _check_finite(path, "the table", df[numbers].to_numpy(), lenient)
    _check_stability(path, df, lenient)
    return df


def _typed_columns(path: Path, df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with its text columns as strings of their tables and its integer columns as int64, as
    :func:`swmr.simulate.contract_table` makes them; every other column must be float64."""
    for c in df.columns:
        if c in TEXT_COLUMNS:
            x = df[c]
            if not (pd.api.types.is_string_dtype(x.dtype) or x.dtype == object):
                raise ResultFileError(path, f"column {c} has dtype {x.dtype}, must be strings")
            values = ["" if v is None or (isinstance(v, float) and math.isnan(v)) else v for v in x.tolist()]  # CSV: "" is NaN
            try:
                df[c] = decode_text(c, encode_text(c, values))
            except SwmrError as err:
                raise ResultFileError(path, f"column {c}: {err}") from None
        elif c in INT_COLUMNS:  # a count the recorder always writes, even in a diverged run's last row
            x = df[c].to_numpy()
            if not (x.dtype == np.float64 or np.issubdtype(x.dtype, np.integer)):
                raise ResultFileError(path, f"column {c} has dtype {df[c].dtype}, must be integers")
            bad = np.flatnonzero(~np.isfinite(x) | (x != np.round(x))) if x.dtype == np.float64 else []
            if len(bad):
                raise ResultFileError(path, f"column {c} has {float(x[bad[0]])!r} in row {int(bad[0])}, must be an integer")
            df[c] = x.astype(np.int64)
        elif df[c].dtype != np.float64:
            raise ResultFileError(path, f"column {c} has dtype {df[c].dtype}, must be float64 numbers")
    return df


def _check_stability(path: Path, df: pd.DataFrame, lenient: bool) -> None:
    """The stability columns agree with each other and with the tire forces (a NaN, an edge or a
    count that the simulation cannot have written is refused, naming the row)."""
    n = len(df) - 1 if lenient and len(df) else len(df)  # a diverged run's last row: anything goes
    count = df["wheels_in_contact"].to_numpy()[:n]
    tires = np.stack([df[f"tire_force_{w}"].to_numpy()[:n] for w in WHEEL_NAMES], axis=1)
    bad = np.flatnonzero(count != np.sum(tires > 0.0, axis=1))
    if bad.size:
        r = int(bad[0])
        raise ResultFileError(path, f"wheels_in_contact = {count[r]} in row {r}, but {int(np.sum(tires[r] > 0))} "
                              "tire forces are > 0")
    undefined = count < 3
    for c in STABILITY_MEASURES:
        x = df[c].to_numpy()[:n]
        bad = np.flatnonzero(np.where(undefined, ~np.isnan(x), ~np.isfinite(x)))
        if bad.size:
            r = int(bad[0])
            what = "must be NaN (fewer than 3 wheels on the ground)" if undefined[r] else "has NaN or inf"
            raise ResultFileError(path, f"{c} {what} in row {r}")
    edge = df["stab_edge"].to_numpy()[:n]
    bad = np.flatnonzero(undefined != (edge == ""))
    if bad.size:
        r = int(bad[0])
        raise ResultFileError(path, f"stab_edge = {edge[r]!r} in row {r} with {count[r]} wheels in contact "
                              "(empty exactly when fewer than 3 are)")
