"""A simulation's result: state arrays, the data-contract table, summary, files.

The table (:attr:`Result.df`, ``timeseries.csv`` / ``.parquet``) follows the
data contract of the design document; :data:`CONTRACT_COLUMNS` lists the
columns (with units) that every full simulation writes. ``state.npz`` beside
it holds ``t, q, v, a`` (Pinocchio's conventions) so that a saved result can be
re-examined exactly, ``robot.json`` the robot parameters and ``summary.json``
the headline numbers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from swmr.errors import ParameterError
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.params_io import params_from_dict, params_to_dict


def contract_columns(arm_names=("armR", "armL"), n_joints=(3, 3)) -> dict[str, str]:
    """Column name -> unit and meaning, for a robot with these arms."""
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
        """Headline numbers: run facts and peak / RMS of the main channels."""
        df = self.df
        out = {
            "scenario": self.scenario_name,
            "duration": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "samples": int(len(self.t)),
            **self.info,
        }
        channels = {}
        for col in df.columns:
            if col == "t" or not np.issubdtype(df[col].dtype, np.number):
                continue
            x = df[col].to_numpy()
            channels[col] = {
                "peak": float(np.max(np.abs(x))) if len(x) else 0.0,
                "rms": float(np.sqrt(np.mean(x * x))) if len(x) else 0.0,
                "min": float(np.min(x)) if len(x) else 0.0,
                "max": float(np.max(x)) if len(x) else 0.0,
            }
        out["channels"] = channels
        return out

    def save(self, directory: str | Path, format: str = "csv") -> Path:
        """Write ``timeseries.csv`` (or ``.parquet``), ``state.npz``, ``robot.json``
        and ``summary.json`` into ``directory`` (created). Returns the directory."""
        if format not in ("csv", "parquet"):
            raise ParameterError("format", format, "must be 'csv' or 'parquet'")
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        if format == "csv":
            self.df.to_csv(d / "timeseries.csv", index=False, float_format="%.17g")
        else:
            self.df.to_parquet(d / "timeseries.parquet", index=False)
        np.savez(d / "state.npz", t=self.t, q=self.q, v=self.v, a=self.a)
        (d / "robot.json").write_text(json.dumps(params_to_dict(self.params), indent=2))
        (d / "summary.json").write_text(json.dumps(_jsonable(self.summary()), indent=2))
        return d

    @classmethod
    def load(cls, directory: str | Path) -> "Result":
        """Read a result written by :meth:`save`."""
        d = Path(directory)
        if (d / "timeseries.parquet").exists():
            df = pd.read_parquet(d / "timeseries.parquet")
        elif (d / "timeseries.csv").exists():
            df = pd.read_csv(d / "timeseries.csv")
        else:
            raise FileNotFoundError(f"{d} holds no timeseries.csv or timeseries.parquet")
        with np.load(d / "state.npz") as z:
            t, q, v, a = z["t"], z["q"], z["v"], z["a"]
        params = params_from_dict(json.loads((d / "robot.json").read_text()))
        summary = json.loads((d / "summary.json").read_text())
        info = {k: v for k, v in summary.items() if k not in ("scenario", "duration", "samples", "channels")}
        return cls(t, q, v, a, df, params, summary.get("scenario", "custom"), info)


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x
