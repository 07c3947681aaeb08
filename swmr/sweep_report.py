"""Maps and a report of a sweep dataset: heat map, Pareto front, summary table (``report.md``).

The dataset is the sweep's (``swmr.sweep``): one row per run with ``run_id``, ``status``,
``param.<path>`` per swept parameter and ``metric.<name>`` per run metric (``swmr.metrics``).
:func:`write_report` writes, beside ``report.md``:

- ``heatmap_<metric>_<x>_<y>.png`` (dots as dashes): a metric over two swept parameters, e.g. the stability map (the
  minimum tip-over margin over speed x road class). Where other parameters vary too, each cell
  aggregates the runs at that (x, y): by default the worst case (``min`` for a metric to maximize,
  such as a margin; ``max`` for one to minimize, such as a peak or an RMS), and the report says
  which. Cells holding failed runs are marked with their number; a cell whose runs all failed is
  hatched.
- ``pareto.png``: the non-dominated designs for two or three metrics, each with a sense
  (minimize or maximize). A *design* is one combination of the design parameters (by default the
  ``robot.*`` parameters, e.g. suspension stiffness k and damping C); its value of each metric is
  its worst case over the other parameters (speed, road class, ...), so the front is that of
  robust designs. A design with a failed run is left off the front and listed as such.

Only runs with status ``ok`` enter a map or a statistic; the others (``diverged``,
``physically_invalid``, ``stopped``, ``failed``) are counted by status. A metric that is NaN in an
``ok`` run (undefined there, see ``swmr.metrics``) is skipped by the aggregates and counted.

Pareto dominance (minimization after negating the metrics to maximize): design a dominates b when
a is no worse in every metric and better in at least one; the front is the set of designs that no
design dominates, so designs with identical metrics are all kept (Deb, *Multi-Objective
Optimization using Evolutionary Algorithms*, 2001, def. 2.5).
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.patches import Rectangle

from swmr.errors import ParameterError
from swmr.plots import new_figure
from swmr.sweep import load_dataset

PARAM = "param."
METRIC = "metric."
STATUSES = ("ok", "diverged", "physically_invalid", "stopped", "failed")
"""The statuses of a sweep row, in the order the report lists them."""

MAXIMIZE_METRICS = frozenset({"min_stability_margin", "lowest_tire_load_N", "min_wheels_in_contact"})
"""Metrics where larger is better (a margin, a load that must stay above zero); every other metric
(peaks, RMS values, lift-off time, weighted accelerations) is better smaller."""


def is_ranked(metric: str) -> bool:
    """False for a metric that is no figure of merit: the time of an event (``*_t_s``, e.g.
    ``min_stability_margin_t_s``) or a static load (``static_*``); the summary's best-run table
    leaves them out (a Pareto front or a heat map still takes them when asked by name)."""
    name = _strip(metric, METRIC)
    return not (name.endswith("_t_s") or name.startswith("static_"))

AGGREGATES = ("min", "max", "mean", "median")
MAX_LEVELS = 12
"""A numeric parameter with more distinct values than this (random or Latin-hypercube draws) is
binned into :data:`BINS` equal-width intervals on a heat map's axis."""
BINS = 8
PARETO_DEFAULT = (("aw_z", "min"), ("dlc_rms", "min"), ("min_stability_margin", "max"))
"""Default Pareto metrics, the ones present: comfort, tire-load variation, stability."""
HEATMAP_DEFAULT_METRICS = ("min_stability_margin", "lowest_tire_load_N")


def default_sense(metric: str) -> str:
    """``"max"`` for a metric to maximize (:data:`MAXIMIZE_METRICS`, or a name holding ``margin``),
    else ``"min"``."""
    name = _strip(metric, METRIC)
    return "max" if name in MAXIMIZE_METRICS or "margin" in name else "min"


def worst_case(metric: str) -> str:
    """The aggregate that keeps a metric's worst value: ``min`` for one to maximize, else ``max``."""
    return "min" if default_sense(metric) == "max" else "max"


@dataclass(frozen=True)
class HeatMap:
    """A metric over two swept parameters.

    Attributes:
        metric: Metric name, with or without ``metric.`` (e.g. ``min_stability_margin``).
        x: Parameter path on the horizontal axis, with or without ``param.`` (e.g. ``speed``).
        y: Parameter path on the vertical axis (e.g. ``terrain.road_class``).
        agg: ``min``, ``max``, ``mean`` or ``median`` over the runs of a cell; None: the worst case
            (:func:`worst_case`).
    """

    metric: str
    x: str
    y: str
    agg: str | None = None


@dataclass(frozen=True)
class Pareto:
    """The Pareto front of two or three metrics over the design parameters.

    Attributes:
        objectives: ``(metric, sense)`` pairs, sense ``"min"`` or ``"max"``; a bare name takes
            :func:`default_sense`.
        design: Parameter paths that make a design; None: the ``robot.*`` parameters (all of them
            if none is a ``robot.`` path).
    """

    objectives: tuple = ()
    design: tuple | None = field(default=None)


# --------------------------------------------------------------------------------------- reading


def read_dataset(dataset) -> tuple[pd.DataFrame, list[str], Path | None]:
    """The rows of a dataset, its parameter columns in the spec's order, and its directory.

    Args:
        dataset: A sweep dataset directory (read by ``swmr.sweep.load_dataset``) or its
            DataFrame (e.g. what ``swmr.sweep.run`` returned).

    Returns:
        ``(rows, param_columns, directory)``; directory is None for a DataFrame.
    """
    directory = None
    if isinstance(dataset, pd.DataFrame):
        df = dataset.copy()
    else:
        directory = Path(dataset)
        if not directory.is_dir():
            raise ParameterError("dataset", str(dataset), "is not a directory (a sweep dataset is one)")
        df = load_dataset(directory)
    for column in ("run_id", "status"):
        if column not in df.columns:
            raise ParameterError("dataset", str(dataset) if directory else "DataFrame",
                                 f"has no {column!r} column: not a sweep dataset")
    if df.empty:
        raise ParameterError("dataset", str(directory) if directory else "DataFrame", "holds no runs")
    for column in (c for c in df.columns if c.startswith(PARAM) and df[c].dtype == object):
        # an array-valued parameter (e.g. arms[0].positions_deg[1]) as its text: a value to group by
        df[column] = df[column].map(lambda v: str(np.asarray(v).tolist()) if isinstance(v, (list, tuple, np.ndarray)) else v)
    columns = [c for c in df.columns if c.startswith(PARAM)]
    order = _spec_order(directory) if directory else []
    params = sorted(columns, key=lambda c: (order.index(c) if c in order else len(order), columns.index(c)))
    return df.sort_values("run_id", kind="stable").reset_index(drop=True), params, directory


def _spec_order(directory: Path) -> list[str]:
    """The ``param.<path>`` columns in the order of the spec's ``[[parameter]]`` tables."""
    try:
        spec = tomllib.loads((directory / "spec.toml").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    tables = spec.get("parameter", [])
    if not tables and isinstance(spec.get("spec_json"), str):  # a spec given as a dict, recorded as JSON
        try:
            tables = json.loads(spec["spec_json"]).get("parameter", [])
        except (ValueError, AttributeError):
            return []
    if not isinstance(tables, list):
        return []
    return [PARAM + t["path"] for t in tables if isinstance(t, dict) and isinstance(t.get("path"), str)]


def _strip(name: str, prefix: str) -> str:
    return name.removeprefix(prefix)


def _column(df: pd.DataFrame, name, prefix: str, field_name: str) -> str:
    if not isinstance(name, str) or not name:
        raise ParameterError(field_name, name, f"must be a {prefix.rstrip('.')} name (a non-empty str)")
    column = name if name.startswith(prefix) else prefix + name
    if column not in df.columns:
        known = sorted(_strip(c, prefix) for c in df.columns if c.startswith(prefix))
        kind = "metric" if prefix == METRIC else "swept parameter"
        raise ParameterError(field_name, name, f"is not a {kind} of the dataset; known: {known}")
    return column


def _ok(df: pd.DataFrame) -> pd.Series:
    return df["status"] == "ok"


# -------------------------------------------------------------------------------------- heat map


def heatmap_table(df: pd.DataFrame, spec: HeatMap) -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """The aggregated grid of a heat map.

    Args:
        df: Dataset rows (:func:`read_dataset`).
        spec: The map.

    Returns:
        ``(values, failed, agg)``: ``values`` (rows: y levels, columns: x levels) the aggregate of
        the metric over the ``ok`` runs of each cell (NaN where none has a finite value);
        ``failed`` the number of non-``ok`` runs per cell; ``agg`` the aggregate used.
    """
    metric = _column(df, spec.metric, METRIC, "heatmap.metric")
    x = _column(df, spec.x, PARAM, "heatmap.x")
    y = _column(df, spec.y, PARAM, "heatmap.y")
    if x == y:
        raise ParameterError("heatmap.y", spec.y, "is the same parameter as heatmap.x")
    agg = spec.agg if spec.agg is not None else worst_case(metric)
    if agg not in AGGREGATES:
        raise ParameterError("heatmap.agg", agg, f"must be one of {list(AGGREGATES)}")
    xs, ys = _levels(df[x]), _levels(df[y])
    frame = pd.DataFrame({"x": xs, "y": ys, "v": pd.to_numeric(df[metric], errors="coerce"), "ok": _ok(df)})
    x_levels, y_levels = _order(xs), _order(ys)
    values = (frame[frame["ok"]].groupby(["y", "x"], observed=True)["v"].agg(agg)
              .unstack("x").reindex(index=y_levels, columns=x_levels))
    failed = ((~frame["ok"]).groupby([frame["y"], frame["x"]], observed=True).sum()
              .unstack("x").reindex(index=y_levels, columns=x_levels).fillna(0).astype(int))
    values.index.name, values.columns.name = _strip(y, PARAM), _strip(x, PARAM)
    failed.index.name, failed.columns.name = values.index.name, values.columns.name
    return values.astype(float), failed, agg


def _levels(s: pd.Series) -> pd.Series:
    """A parameter's values as axis levels: as they are, or binned when numeric with many values."""
    numeric = pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s)
    if numeric and s.nunique() > MAX_LEVELS:
        return pd.cut(s, BINS)
    return s


def _order(s: pd.Series) -> list:
    if isinstance(s.dtype, pd.CategoricalDtype):
        return [c for c in s.cat.categories if (s == c).any()]
    return sorted(s.dropna().unique(), key=lambda v: (isinstance(v, str), v))


def plot_heatmap(values: pd.DataFrame, failed: pd.DataFrame, *, metric: str, agg: str, path: Path) -> Path:
    """Draw a heat map grid (:func:`heatmap_table`) as a PNG; returns the path."""
    fig = new_figure(1.2 + 0.9 * max(values.shape[1], 3), 1.4 + 0.6 * max(values.shape[0], 3))
    fig.set_layout_engine("tight")
    ax = fig.subplots()
    data = np.ma.masked_invalid(values.to_numpy(dtype=float))
    cmap = matplotlib.colormaps.get_cmap("RdYlGn" if default_sense(metric) == "max" else "RdYlGn_r").with_extremes(bad="lightgrey")
    image = ax.imshow(data, cmap=cmap, aspect="auto", origin="lower")
    fig.colorbar(image, ax=ax, label=f"{_strip(metric, METRIC)} ({agg})")
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            v, n_failed = values.iat[i, j], int(failed.iat[i, j])
            text = "" if math.isnan(v) else f"{v:.3g}"
            if n_failed:
                text += f"\n{n_failed} failed"
                if math.isnan(v):
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="xx",
                                           edgecolor="dimgrey", lw=0))
            ax.text(j, i, text, ha="center", va="center", fontsize=7)
    ax.set_xticks(range(values.shape[1]), [_label(c) for c in values.columns], rotation=30, ha="right")
    ax.set_yticks(range(values.shape[0]), [_label(c) for c in values.index])
    ax.set_xlabel(values.columns.name)
    ax.set_ylabel(values.index.name)
    ax.set_title(f"{_strip(metric, METRIC)}\n{agg} over the ok runs of each cell", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


def _label(v) -> str:
    return f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v)


# ---------------------------------------------------------------------------------------- Pareto


def non_dominated(points: np.ndarray) -> np.ndarray:
    """Mask of the points that no other point dominates, all objectives minimized.

    Args:
        points: Array of shape ``(n, m)``, finite.

    Returns:
        Bool array of shape ``(n,)``. Point a dominates b when ``a <= b`` in every column and
        ``a < b`` in one; equal points do not dominate each other, so ties are all kept.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2:
        raise ParameterError("points", p.shape, "must be a 2-D array (n points, m objectives)")
    keep = np.ones(len(p), dtype=bool)
    for start in range(0, len(p), 512):  # blocks of 512 x n comparisons bound the memory
        b = p[start:start + 512]
        no_worse = (p[None, :, :] <= b[:, None, :]).all(axis=2)
        better = (p[None, :, :] < b[:, None, :]).any(axis=2)
        keep[start:start + 512] = ~(no_worse & better).any(axis=1)
    return keep


def _objectives(df: pd.DataFrame, objectives) -> list[tuple[str, str]]:
    out = []
    if isinstance(objectives, str) or not isinstance(objectives, Sequence) or not 2 <= len(objectives) <= 3:
        raise ParameterError("pareto.objectives", objectives, "must be 2 or 3 metrics, each a name or (name, sense)")
    for i, obj in enumerate(objectives):
        name, sense = (obj, None) if isinstance(obj, str) else tuple(obj) if len(obj) == 2 else (obj, "?")
        column = _column(df, name, METRIC, f"pareto.objectives[{i}]")
        sense = default_sense(column) if sense is None else sense
        if sense not in ("min", "max"):
            raise ParameterError(f"pareto.objectives[{i}].sense", sense, "must be 'min' or 'max'")
        out.append((column, sense))
    if len({c for c, _ in out}) != len(out):
        raise ParameterError("pareto.objectives", objectives, "names a metric twice")
    return out


def pareto_table(df: pd.DataFrame, spec: Pareto, params: list[str]) -> tuple[pd.DataFrame, list, list[str]]:
    """Each design's worst-case metrics and whether it is on the Pareto front.

    Args:
        df: Dataset rows.
        spec: The objectives and design parameters.
        params: The dataset's parameter columns.

    Returns:
        ``(designs, objectives, design_columns)``: one row per design with the design columns, each
        objective's worst case over its ``ok`` runs, ``runs``, ``failed`` (non-``ok`` runs) and
        ``pareto`` (True on the front; False for a design with a failed run or a NaN metric).
    """
    objectives = _objectives(df, spec.objectives)
    if spec.design is None:
        design = [c for c in params if c.startswith(PARAM + "robot.")] or list(params)
    else:
        if isinstance(spec.design, str) or not spec.design:
            raise ParameterError("pareto.design", spec.design, "must be a non-empty list of parameter paths")
        design = [_column(df, d, PARAM, f"pareto.design[{i}]") for i, d in enumerate(spec.design)]
    if not design:
        raise ParameterError("pareto.design", spec.design, "is empty: the dataset has no swept parameter")
    ok = _ok(df)
    groups = df.groupby(design, dropna=False, sort=True)
    rows = groups.size().rename("runs").to_frame()
    rows["failed"] = (~ok).groupby([df[d] for d in design], dropna=False).sum()
    for column, sense in objectives:
        values = pd.to_numeric(df[column], errors="coerce").where(ok)
        rows[column] = values.groupby([df[d] for d in design], dropna=False).agg("max" if sense == "min" else "min")
    rows = rows.reset_index()
    finite = np.isfinite(rows[[c for c, _ in objectives]].to_numpy(dtype=float)).all(axis=1)
    eligible = finite & (rows["failed"].to_numpy() == 0)
    points = np.column_stack([rows[c].to_numpy(dtype=float) * (1 if s == "min" else -1) for c, s in objectives])
    front = np.zeros(len(rows), dtype=bool)
    if eligible.any():
        front[np.flatnonzero(eligible)] = non_dominated(points[eligible])
    rows["pareto"] = front
    return rows, objectives, design


def plot_pareto(designs: pd.DataFrame, objectives: list, path: Path) -> Path:
    """All designs and the front: one panel per pair of objectives; returns the PNG path."""
    pairs = [(0, 1)] if len(objectives) == 2 else [(0, 1), (0, 2), (1, 2)]
    fig = new_figure(4.6 * len(pairs), 4.2)
    fig.set_layout_engine("tight")
    axes = fig.subplots(1, len(pairs), squeeze=False)
    front = designs[designs["pareto"]]
    failed = designs[designs["failed"] > 0]
    rest = designs[~designs["pareto"] & (designs["failed"] == 0)]
    for ax, (i, j) in zip(axes[0], pairs):
        (ci, si), (cj, sj) = objectives[i], objectives[j]
        ax.scatter(rest[ci], rest[cj], s=18, color="lightgrey", edgecolor="grey", label="dominated")
        if len(failed):
            ax.scatter(failed[ci], failed[cj], s=24, marker="x", color="black", label="with failed runs (excluded)")
        ax.scatter(front[ci], front[cj], s=36, color="crimson", edgecolor="black", label="Pareto front", zorder=3)
        if len(objectives) == 2 and len(front) > 1:
            f = front.sort_values(ci)
            ax.step(f[ci], f[cj], where="post", color="crimson", lw=1)
        ax.set_xlabel(f"{_strip(ci, METRIC)} ({'minimize' if si == 'min' else 'maximize'})")
        ax.set_ylabel(f"{_strip(cj, METRIC)} ({'minimize' if sj == 'min' else 'maximize'})")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Pareto front: {int(designs['pareto'].sum())} of {len(designs)} designs (worst case over the other parameters)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


# ---------------------------------------------------------------------------------------- report


def summary_tables(df: pd.DataFrame, params: list[str]) -> dict[str, pd.DataFrame]:
    """The summary's tables.

    Returns:
        A dict of the tables by name,
        ``{"status": runs per status, "metrics": min / median / max / NaN count of each metric over
        the ok runs, "best": the best ok run per ranked metric (:func:`is_ranked`, by
        :func:`default_sense`) with its parameters}``.
    """
    counts = df["status"].value_counts()
    statuses = list(STATUSES) + sorted(set(counts.index) - set(STATUSES))
    status = pd.DataFrame({"status": statuses + ["total"],
                           "runs": [int(counts.get(s, 0)) for s in statuses] + [len(df)]})
    ok = df[_ok(df)]
    metric_rows, best_rows = [], []
    for column in [c for c in df.columns if c.startswith(METRIC)]:
        v = pd.to_numeric(ok[column], errors="coerce")
        finite = v[np.isfinite(v)]
        sense = default_sense(column) if is_ranked(column) else "-"
        metric_rows.append({"metric": _strip(column, METRIC), "sense": sense, "ok runs": len(v),
                            "NaN": int(len(v) - len(finite)),
                            "min": finite.min() if len(finite) else math.nan,
                            "median": finite.median() if len(finite) else math.nan,
                            "max": finite.max() if len(finite) else math.nan})
        if len(finite) and sense != "-":
            i = finite.idxmax() if sense == "max" else finite.idxmin()
            best_rows.append({"metric": _strip(column, METRIC), "sense": sense, "value": finite[i],
                              **{_strip(p, PARAM): ok.at[i, p] for p in params}, "run_id": ok.at[i, "run_id"]})
    return {"status": status, "metrics": pd.DataFrame(metric_rows), "best": pd.DataFrame(best_rows)}


def markdown_table(table: pd.DataFrame) -> str:
    """A DataFrame as a GitHub-flavoured Markdown table (numbers to 4 significant digits)."""
    if table.empty:
        return "(none)\n"
    header = "| " + " | ".join(_cell(c) for c in table.columns) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    lines = [header, rule]
    for row in table.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines) + "\n"


def _cell(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (float, np.floating)):
        return "NaN" if math.isnan(v) else f"{v:.4g}"
    return str(v).replace("|", "\\|").replace("\n", " ")


def _as_heatmaps(spec) -> list[HeatMap]:
    """One map (a HeatMap or ``(metric, x, y[, agg])``) or a list of them."""
    if isinstance(spec, HeatMap):
        return [spec]
    if isinstance(spec, (tuple, list)) and spec and all(isinstance(s, (HeatMap, tuple, list)) for s in spec):
        return [m for s in spec for m in _as_heatmaps(s)]
    if isinstance(spec, (tuple, list)) and len(spec) in (3, 4) and all(isinstance(s, (str, type(None))) for s in spec):
        return [HeatMap(*spec)]
    raise ParameterError("heatmap", spec, "must be (metric, param_x, param_y[, agg]), a HeatMap, or a list of them")


def _as_pareto(spec) -> Pareto:
    if isinstance(spec, Pareto):
        return spec
    if isinstance(spec, dict):
        unknown = set(spec) - {"objectives", "design"}
        if unknown:
            raise ParameterError("pareto", spec, f"has unknown keys {sorted(unknown)}; known: ['design', 'objectives']")
        return Pareto(tuple(spec.get("objectives", ())), spec.get("design"))
    if isinstance(spec, (tuple, list)):
        return Pareto(tuple(spec))
    raise ParameterError("pareto", spec, "must be 2 or 3 metrics (name or (name, sense)), a dict or a Pareto")


def default_heatmap(df: pd.DataFrame, params: list[str]) -> HeatMap | None:
    """The first stability metric present (else the first metric) over the first two parameters;
    None with fewer than two parameters or no metric."""
    metrics = [c for c in df.columns if c.startswith(METRIC)]
    if len(params) < 2 or not metrics:
        return None
    metric = next((METRIC + m for m in HEATMAP_DEFAULT_METRICS if METRIC + m in metrics), metrics[0])
    return HeatMap(metric, params[0], params[1])


def default_pareto(df: pd.DataFrame) -> Pareto | None:
    """:data:`PARETO_DEFAULT`'s metrics present (at least two), else the first three metrics of the
    dataset with their default senses; None with fewer than two metrics."""
    present = [(m, s) for m, s in PARETO_DEFAULT if METRIC + m in df.columns]
    if len(present) < 2:
        present = [(c, default_sense(c)) for c in df.columns if c.startswith(METRIC)][:3]
    return Pareto(tuple(present)) if len(present) >= 2 else None


def write_report(dataset, out_dir=None, *, heatmap=None, pareto=None) -> Path:
    """Write ``report.md`` with a heat map, a Pareto front and a summary of a sweep dataset.

    Args:
        dataset: A sweep dataset directory, or its DataFrame (then ``out_dir`` is required).
        out_dir: Where to write ``report.md`` and its PNG figures (created if absent); None: the
            dataset directory.
        heatmap: ``(metric, param_x, param_y)`` or ``(..., agg)`` or a :class:`HeatMap`, or a list
            of them; None: the first stability metric present over the first two swept parameters
            (no map with fewer than two parameters).
        pareto: 2 or 3 metrics, each a name or ``(name, "min" | "max")``, a
            ``{"objectives": [...], "design": [paths]}`` dict, or a :class:`Pareto`; None:
            comfort ``aw_z`` (min), tire-load variation ``dlc_rms`` (min) and stability
            ``min_stability_margin`` (max), those present.

    Returns:
        The path of ``report.md``.

    Raises:
        ParameterError: a missing dataset, a metric or parameter that the dataset does not have
            (named, with the known ones), a bad sense or aggregate.
    """
    df, params, directory = read_dataset(dataset)
    if out_dir is None:
        if directory is None:
            raise ParameterError("out_dir", None, "is required when the dataset is a DataFrame")
        out_dir = directory
    out = Path(out_dir)
    heats = _as_heatmaps(heatmap) if heatmap is not None else [m for m in [default_heatmap(df, params)] if m]
    front = _as_pareto(pareto) if pareto is not None else default_pareto(df)
    grids = [heatmap_table(df, heat) for heat in heats]  # every name checked before anything is written
    if front is not None:
        designs, objectives, design = pareto_table(df, front, params)
    out.mkdir(parents=True, exist_ok=True)

    n_ok = int(_ok(df).sum())
    title = directory.name if directory is not None else "sweep"
    swept = ", ".join(f"`{_strip(p, PARAM)}`" for p in params) or "none"
    tables = summary_tables(df, params)
    lines = [
        f"# Sweep report: {title}", "",
        f"{len(df)} runs, {n_ok} ok, {len(df) - n_ok} not ok (excluded from the maps and statistics). "
        f"Swept parameters: {swept}.", "",
        "## Runs by status", "", markdown_table(tables["status"]),
        "## Metrics over the ok runs", "", markdown_table(tables["metrics"]),
        "## Best run per metric", "",
        "The ok run with the largest value of a metric to maximize, the smallest of one to minimize.", "",
        markdown_table(tables["best"]),
        "## Heat maps", "",
    ]
    if not heats:
        lines += ["No heat map: it needs two swept parameters and a metric.", ""]
    for heat, grid in zip(heats, grids):
        lines += _heatmap_section(df, heat, params, grid, out)
    lines += ["## Pareto front", ""]
    if front is None:
        lines += ["No Pareto front: it needs two metrics.", ""]
    else:
        lines += _pareto_section(designs, objectives, design, params, out)
    path = out / "report.md"
    tmp = path.with_name(f".report.md.tmp-{os.getpid()}")
    tmp.write_text("\n".join(lines), encoding="utf-8")
    tmp.replace(path)  # a reader sees the old report or the new one, whole
    return path


def _grid_markdown(grid: pd.DataFrame) -> str:
    corner = f"{grid.index.name} \\ {grid.columns.name}"
    return markdown_table(grid.reset_index().rename(columns={grid.index.name: corner}))


def _heatmap_section(df, heat: HeatMap, params, table, out: Path) -> list[str]:
    values, failed, agg = table
    metric = _column(df, heat.metric, METRIC, "heatmap.metric")
    name, x, y = _strip(metric, METRIC), values.columns.name, values.index.name
    png = plot_heatmap(values, failed, metric=metric, agg=agg,
                       path=out / f"heatmap_{name}_{x}_{y}.png".replace(".", "-").replace("-png", ".png"))
    others = [f"`{_strip(p, PARAM)}`" for p in params if p not in (PARAM + x, PARAM + y)]
    how = f"each cell is the **{agg}** over the ok runs at that ({x}, {y})"
    if others:
        how += f", across {', '.join(others)}"
    lines = [f"`{name}` over `{x}` x `{y}`: {how}; a cell's failed runs are counted in it, hatched where "
             "all its runs failed.", "",
             f"![heat map]({png.name})", "",
             f"Values (rows: `{y}`, columns: `{x}`):", "", _grid_markdown(values)]
    if int(failed.to_numpy().sum()):
        lines += ["Failed runs per cell:", "", _grid_markdown(failed)]
    return lines


def _pareto_section(designs, objectives, design, params, out: Path) -> list[str]:
    png = plot_pareto(designs, objectives, out / "pareto.png")
    names = ", ".join(f"`{_strip(c, METRIC)}` ({'minimized' if s == 'min' else 'maximized'})" for c, s in objectives)
    others = [f"`{_strip(p, PARAM)}`" for p in params if p not in design]
    excluded = designs[designs["failed"] > 0]
    text = f"Objectives: {names}; a design is one value of {', '.join(f'`{_strip(d, PARAM)}`' for d in design)}"
    if others:
        text += f", its metrics the worst case over {', '.join(others)}"
    text += f". Non-dominated: {int(designs['pareto'].sum())} of {len(designs)} designs"
    if len(excluded):
        text += f"; {len(excluded)} with failed runs are left off the front"

    def shown(rows):
        return rows.drop(columns="pareto").rename(columns=lambda c: _strip(_strip(c, PARAM), METRIC))

    lines = [text + ".", "", f"![Pareto front]({png.name})", "", "Designs on the front:", "",
             markdown_table(shown(designs[designs["pareto"]]))]
    if len(excluded):
        lines += ["Designs with failed runs (not on the front):", "", markdown_table(shown(excluded))]
    return lines
