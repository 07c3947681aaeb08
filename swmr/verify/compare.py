"""Compare whole simulations: model A (Pinocchio), B (the paper's analytical model), C (MuJoCo).

:func:`compare_results` aligns two or three :class:`~swmr.result.Result` on the
reference's sample times (linear interpolation of the others, inside the common
time span) and reports per channel the largest absolute difference and the
normalized RMS difference::

    nrms = RMS(x_other - x_ref) / max(RMS(x_ref - mean(x_ref)), floor)

i.e. the difference measured against how much the signal moves (a constant
offset of a force that hardly varies counts fully). The floor (:data:`NRMS_FLOOR`,
per unit) stands in for a signal that does not move: a constant-zero roll that
differs by 8e-18 rad is 8e-12 of the 1e-6 rad floor, not 1.9e+15 of nothing.
:func:`run_verification` runs A, B and C on a scenario, writes overlay figures
in the style of the paper's Figs. 8 and 9 and ``report.md``, and checks A
against C with :data:`TOLERANCES` (:func:`sim_verdict`).

Verdicts are over every row of every result: a NaN or inf in any compared
channel or in any state (``q``, ``v``, ``a``, ``t``) fails the verification
and is named (model, channel or state entry, time). Nothing is reduced with a
NaN-skipping function (pandas' ``max``, ``idxmax``).
"""

from __future__ import annotations

import fnmatch
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import pandas as pd

from swmr.params import WHEEL_NAMES, is_prismatic
from swmr.verify.channel_table import MODEL_NAMES, markdown_text
from swmr.verify.near_zero import near_zero_columns

log = logging.getLogger(__name__)

TOLERANCES: dict[str, float] = {
    "base_z": 0.01,
    "base_roll": 0.01,
    "base_pitch": 0.01,
    "susp_force_*": 0.01,
    "*_f1_*": 0.02,
    "*_n1_*": 0.02,
}
"""Largest accepted normalized RMS difference [-] between A and C, by channel pattern
(issue 5): 1% on base height, roll, pitch and the suspension forces, 2% on the
interaction wrenches."""

NRMS_FLOOR: dict[str, float] = {"m": 1e-6, "m/s": 1e-6, "rad": 1e-6, "N": 1e-3, "N m": 1e-3}
"""Smallest variation [unit] that the normalized RMS difference divides by, per channel unit:
1 um, 1 um/s, 1 urad, 1 mN, 1 mN m. The paper robot's base moves by centimetres and
milliradians and its forces are ~1e4-1e5 N, so a channel that moves at all moves far more
than its floor (the floor changes nothing there); one that does not move (a roll held at
zero by symmetry) is judged by its difference against these physical resolutions instead of
against zero, so that round-off (1e-17 rad) is not an error of 1e15. A unit not listed has
no floor."""

_BASE = [("base_z", "m"), ("base_roll", "rad"), ("base_pitch", "rad"), ("base_yaw", "rad"), ("base_x", "m")]


def shortened_paper_scenario(duration: float = 3.0, *, lift: tuple[float, float] = (0.5, 2.5),
                             terrain_scale: float = 1.0, dt: float | None = None):
    """The paper's manoeuvre, shortened so that the terrain and the arms both act within ``duration``.

    Args:
        duration: Simulated time, [s]; the front wheels reach the quintic rise at ~1.2 s.
        lift: Start and end of the arms' lift (30 deg shoulder, 40 deg elbow), [s].
        terrain_scale: Factor on both tracks' peak-to-lowest height (paper: 0.24 / 0.16 m).
        dt: Integration step, [s]; default the scenario's (5 ms).
    """
    import dataclasses

    from swmr.maneuver import QuinticTrajectory, Scenario
    from swmr.terrain import PaperTerrain

    sc = Scenario.paper()
    arms = {n: QuinticTrajectory(times=lift, positions=tr.positions) for n, tr in sc.maneuver.arms.items()}
    t = sc.terrain
    terrain = PaperTerrain(
        right=dataclasses.replace(t.right, rise=t.right.rise * terrain_scale),
        left=dataclasses.replace(t.left, rise=t.left.rise * terrain_scale),
        blend=t.blend,
    )
    changes = {"dt": dt} if dt is not None else {}
    return sc.replace(
        name="paper_short", duration=duration, terrain=terrain,
        maneuver=dataclasses.replace(sc.maneuver, arms=arms), **changes,
    )


def channel_list(arm_names, n_joints, prismatic=None) -> list[tuple[str, str, str]]:
    """The compared channels as ``(column, group, unit)``.

    Args:
        arm_names: The arms, in params order.
        n_joints: Their joint counts.
        prismatic: Per arm, which joints are prismatic (:func:`swmr.params.is_prismatic` of each: their
            effort is a force, unit N); None: all revolute (N m).
    """
    out = [(c, "base motion", u) for c, u in _BASE]
    out += [(f"susp_force_{w}", "suspension forces", "N") for w in WHEEL_NAMES]
    out += [(f"tire_force_{w}", "tire forces", "N") for w in WHEEL_NAMES]
    prismatic = list(prismatic) if prismatic is not None else [(False,) * n for n in n_joints]
    for arm, n, slides in zip(arm_names, n_joints, prismatic):
        out += [(f"{arm}_f1_{c}", f"{arm} interaction wrench", "N") for c in "xyz"]
        out += [(f"{arm}_n1_{c}", f"{arm} interaction wrench", "N m") for c in "xyz"]
        out += [(f"{arm}_tau{j}", f"{arm} joint torques", "N" if slides[j - 1] else "N m") for j in range(1, n + 1)]
    return out


def tolerance_of(channel: str) -> float | None:
    """The A-C tolerance of ``channel`` from :data:`TOLERANCES`, or None if not gated."""
    for pattern, tol in TOLERANCES.items():
        if fnmatch.fnmatchcase(channel, pattern):
            return tol
    return None


def align(results: Mapping[str, "Result"], *, reference: str | None = None) -> dict[str, pd.DataFrame]:  # noqa: F821
    """The results' tables on the reference's sample times within the common time span.

    Args:
        results: ``{name: Result}``, two or three of them.
        reference: Name of the reference (default: the first).

    Returns:
        ``{name: DataFrame}``, same ``t`` column in all, other tables linearly interpolated.
    """
    if len(results) < 2:
        raise ValueError(f"need at least two results to compare, got {len(results)}")
    names = list(results)
    reference = reference or names[0]
    t_ref = results[reference].df["t"].to_numpy()
    lo = max(float(r.df["t"].iloc[0]) for r in results.values())
    hi = min(float(r.df["t"].iloc[-1]) for r in results.values())
    keep = (t_ref >= lo - 1e-12) & (t_ref <= hi + 1e-12)
    t = t_ref[keep]
    out = {}
    for name, res in results.items():
        df = res.df
        tt = df["t"].to_numpy()
        if len(tt) == len(t_ref) and np.allclose(tt, t_ref, rtol=0, atol=1e-9):
            out[name] = df[keep].reset_index(drop=True)
            continue
        cols = {"t": t}
        for c in df.columns:
            if c != "t" and np.issubdtype(df[c].dtype, np.number):
                cols[c] = np.interp(t, tt, df[c].to_numpy())
        out[name] = pd.DataFrame(cols)
    return out


def compare_results(results: Mapping[str, "Result"], *, reference: str | None = None) -> pd.DataFrame:  # noqa: F821
    """Per channel and model: max abs difference and normalized RMS difference to the reference.

    Args:
        results: ``{name: Result}`` (e.g. ``{"A": a, "B": b, "C": c}``).
        reference: Name of the reference (default: the first).

    Returns:
        One row per (channel, other model): ``channel, group, unit, reference, model,
        max_abs_diff`` [unit], ``nrms_diff`` [-], ``ref_variation_rms`` [unit]
        (RMS of the reference about its mean), ``floor`` [unit] (:data:`NRMS_FLOOR`),
        ``scale`` [unit] (what nRMS divides by: the larger of the two), ``non_finite_t``
        [s] (first time, over all rows of both results, where the channel is NaN or
        inf; NaN if never), ``tolerance`` (A-C gate or NaN), ``peer_scale`` [unit] and
        ``near_zero`` (bool: the reference barely moves, its nRMS means little;
        :mod:`swmr.verify.near_zero`).
    """
    names = list(results)
    reference = reference or names[0]
    tables = align(results, reference=reference)
    params = results[reference].params
    slides = [tuple(map(is_prismatic, a.joint_types)) for a in params.arms]
    chans = channel_list(params.arm_names, [a.n_joints for a in params.arms], slides)
    rows = []
    ref = tables[reference]
    for other in names:
        if other == reference:
            continue
        df = tables[other]
        for col, group, unit in chans:
            if col not in ref or col not in df:
                continue
            x, y = ref[col].to_numpy(dtype=float), df[col].to_numpy(dtype=float)
            d = y - x
            var = float(np.sqrt(np.mean((x - x.mean()) ** 2)))  # numpy: a NaN anywhere gives NaN
            rms = float(np.sqrt(np.mean(d * d)))
            floor = NRMS_FLOOR.get(unit, 0.0)
            scale = max(var, floor) if not math.isnan(var) else math.nan
            tol = tolerance_of(col)
            rows.append({
                "channel": col, "group": group, "unit": unit, "reference": reference, "model": other,
                "max_abs_diff": float(np.max(np.abs(d))) if len(d) else math.nan,
                "nrms_diff": rms / scale if scale > 0 else (0.0 if rms == 0 else (math.nan if math.isnan(rms) else math.inf)),
                "ref_variation_rms": var,
                "floor": floor,
                "scale": scale,
                "non_finite_t": _first_non_finite_t(results, (reference, other), col),
                "tolerance": tol if tol is not None else np.nan,
            })  # fmt: skip
    table = pd.DataFrame(rows)
    return pd.concat([table, near_zero_columns(table)], axis=1)


def _first_non_finite_t(results, names, col) -> float:
    """First time [s] (of all rows, not only the aligned ones) where ``col`` is NaN or inf in
    one of the results ``names``; NaN if none is."""
    first = math.nan
    for name in names:
        df = results[name].df
        x = df[col].to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            t = float(df["t"].to_numpy(dtype=float)[bad[0]])
            first = t if math.isnan(first) else min(first, t)
    return first


def non_finite_states(results: Mapping[str, "Result"]) -> list[str]:  # noqa: F821
    """One line per result whose ``t``, ``q``, ``v`` or ``a`` holds a NaN or inf, naming the
    model, the entry (sample, index, joint) and the time; empty when all are finite."""
    from swmr.model import build_robot
    from swmr.verify.wrench import entry_joint_name

    out = []
    models = {}
    for name, res in results.items():
        t = np.asarray(res.t, dtype=float)
        bad_t = np.flatnonzero(~np.isfinite(t))
        if bad_t.size:
            out.append(f"model {name}: t[{bad_t[0]}] = {t[bad_t[0]]}")
            continue
        for arr_name in ("q", "v", "a"):
            x = np.asarray(getattr(res, arr_name), dtype=float)
            x = x.reshape(x.shape[0], -1) if x.ndim >= 1 and x.size else x.reshape(-1, 1)
            bad = np.argwhere(~np.isfinite(x))
            if not bad.size:
                continue
            k, i = (int(b) for b in bad[0])
            key = id(res.params)
            if key not in models:
                models[key] = build_robot(res.params).model
            joint = entry_joint_name(models[key], i, velocity=arr_name != "q")
            when = f"t = {t[k]:.6g} s" if k < len(t) else "no time"
            out.append(f"model {name}: state {arr_name}[{k}, {i}] ({joint}) = {x[k, i]} at {when} "
                       f"(sample {k}; {len(bad)} non-finite entries in {arr_name})")
    return out


@dataclass(frozen=True)
class Verdict:
    """The outcome of a verification, and the channel that decided it.

    True in a boolean context when passed (``table, passed = run_verification(...)``).

    Attributes:
        passed: Whether the gate passed.
        reason: One line: what decided the verdict, with the numbers.
        model: The model of the deciding row (e.g. ``C``), or None.
        channel: The deciding channel (or state entry), or None.
        value: Its normalized RMS difference [-] (NaN when non-finite), or None.
        tolerance: Its tolerance [-], or None.
    """

    passed: bool
    reason: str
    model: str | None = None
    channel: str | None = None
    value: float | None = None
    tolerance: float | None = None

    def __bool__(self) -> bool:
        return self.passed


def sim_verdict(table: pd.DataFrame, *, model: str = "C", states: list[str] | tuple = ()) -> Verdict:
    """The verdict of a :func:`compare_results` table: A vs ``model`` under :data:`TOLERANCES`.

    It fails on, in this order: a non-finite state (``states``, from :func:`non_finite_states`);
    a compared channel of any model that is NaN or inf somewhere (the first in time); a gated
    channel of ``model`` whose nRMS is not below its tolerance (the one furthest above). When
    it passes, the deciding channel is the gated one closest to its tolerance (largest
    nRMS / tolerance).

    Raises:
        ValueError: If the table has no gated rows for ``model`` (nothing to decide on).
    """
    if len(states):
        return Verdict(False, f"non-finite state: {states[0]}" + (f" (and {len(states) - 1} more)" if len(states) > 1 else ""),
                       channel="state")  # fmt: skip
    nf = table["non_finite_t"].to_numpy(dtype=float) if "non_finite_t" in table else np.full(len(table), np.nan)
    values = table[["max_abs_diff", "nrms_diff"]].to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isnan(nf) | ~np.isfinite(values).all(axis=1))
    if bad.size:
        order = bad[np.argsort(np.where(np.isnan(nf[bad]), np.inf, nf[bad]), kind="stable")]
        row = table.iloc[int(order[0])]
        when = f"at t = {nf[order[0]]:.6g} s" if not math.isnan(nf[order[0]]) else "(its nRMS is not finite)"
        return Verdict(False, f"A vs {row['model']}: {row['channel']} is not finite {when}; "
                              f"nRMS {row['nrms_diff']}", row["model"], row["channel"], float(row["nrms_diff"]),
                       None if math.isnan(row["tolerance"]) else float(row["tolerance"]))  # fmt: skip
    gated = table[(table["model"] == model) & table["tolerance"].notna()]
    if gated.empty:
        raise ValueError(f"no gated channels for model {model!r} in the table")
    ratio = gated["nrms_diff"].to_numpy(dtype=float) / gated["tolerance"].to_numpy(dtype=float)
    row = gated.iloc[int(np.argmax(ratio))]
    passed = bool(np.all(gated["nrms_diff"].to_numpy(dtype=float) < gated["tolerance"].to_numpy(dtype=float)))
    var, floor, unit = row["ref_variation_rms"], row.get("floor", 0.0), row["unit"]
    basis = (f"RMS difference over the reference's variation {var:.3g} {unit}" if var >= floor
             else f"RMS difference over the floor {floor:.3g} {unit} (the reference varies by only {var:.3g} {unit})")
    why = "above its tolerance" if not passed else "the gated channel closest to its tolerance"
    return Verdict(passed, f"A vs {model}: {row['channel']} nRMS {row['nrms_diff']:.3e} ({basis}) vs tolerance "
                           f"{row['tolerance']:.0e}: {why}", model, row["channel"], float(row["nrms_diff"]),
                   float(row["tolerance"]))  # fmt: skip


def check_tolerances(table: pd.DataFrame, *, model: str = "C") -> tuple[bool, pd.DataFrame]:
    """Gate the rows of ``model`` against their tolerance.

    Returns:
        ``(passed, failures)``: True when every gated channel has ``nrms_diff <
        tolerance`` (a NaN fails); the failing rows. :func:`sim_verdict` adds the
        non-finite checks and names the deciding channel.
    """
    rows = table[(table["model"] == model) & table["tolerance"].notna()]
    if rows.empty:
        raise ValueError(f"no gated channels for model {model!r} in the table")
    bad = rows[~(rows["nrms_diff"] < rows["tolerance"])]
    return bad.empty, bad


# --- figures and report ----------------------------------------------------------------------

_STYLE = {"A": ("-", 1.6, "A: Pinocchio"), "B": ("--", 1.3, "B: analytical (paper)"), "C": (":", 2.0, "C: MuJoCo")}
_SCALE = {"N": (1e-3, "kN"), "N m": (1e-3, "kN m"), "rad": (np.degrees(1.0), "deg"), "m": (1.0, "m")}


def _figure(tables, chans, title, path):
    from swmr.plots import new_figure, save_figure  # its own canvas: the user's pyplot backend is left alone

    n = len(chans)
    ncol = 2 if n > 3 else 1
    nrow = (n + ncol - 1) // ncol
    fig = new_figure(6.5 * ncol, 2.3 * nrow + 0.6)
    axes = fig.subplots(nrow, ncol, sharex=True, squeeze=False)
    for ax, (col, _, unit) in zip(axes.flat, chans):
        scale, shown = _SCALE.get(unit, (1.0, unit))
        for name, df in tables.items():
            ls, lw, label = _STYLE.get(name, ("-", 1.0, name))
            ax.plot(df["t"], scale * df[col], ls, lw=lw, label=label)
        ax.set_ylabel(f"{col} [{shown}]", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title)
    return save_figure(fig, path, dpi=100)


def plot_overlays(results: Mapping[str, "Result"], out_dir: Path) -> list[Path]:  # noqa: F821
    """One PNG per group of channels, all models on the same axes (paper Figs. 8, 9 style)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = align(results)
    params = next(iter(results.values())).params
    slides = [tuple(map(is_prismatic, a.joint_types)) for a in params.arms]
    chans = channel_list(params.arm_names, [a.n_joints for a in params.arms], slides)
    groups: dict[str, list] = {}
    for ch in chans:
        groups.setdefault(ch[1], []).append(ch)
    base = [c for c in groups.pop("base motion") if c[0] != "base_x"]
    base.append(("base_vx", "base motion", "m/s"))
    groups = {"base motion": base, **groups}
    paths = []
    for group, items in groups.items():
        path = out_dir / (group.replace(" ", "_") + ".png")
        paths.append(_figure(tables, items, group, path))
    return paths


def report_markdown(table: pd.DataFrame, figures: list[Path], *, scenario_name: str, passed,
                    notes: str = "") -> str:
    """The text of ``report.md``: the per-channel table first (the same cells and flags as the
    console's, :func:`swmr.verify.channel_table.markdown_text`), then the verdict and the figures."""
    lines = [f"# Verification of `{scenario_name}`: A (Pinocchio), B (paper's analytical model), C (MuJoCo)", ""]
    lines += [
        markdown_text(table),
        "",
        "max abs: the largest absolute difference, in the channel's unit.",
        "",
        f"**A vs C: {'PASSED' if passed else 'FAILED'}** (nRMS < 1% on base z, roll, pitch and the "
        "suspension forces; < 2% on the interaction wrenches).",
        "",
    ]
    if isinstance(passed, Verdict):
        lines += [f"Decided by: {passed.reason}.", ""]
    if notes:
        lines += [notes, ""]
    lines += ["## Figures", ""]
    lines += [f"- `{Path(f).name}`" for f in figures]
    lines.append("")
    for f in figures:
        name = Path(f).name
        lines += [f"### {Path(f).stem.replace('_', ' ')}", "", f"![{name}]({name})", ""]
    return "\n".join(lines)


def model_label(name: str) -> str:
    """How a model is named in progress lines: ``model C (MuJoCo, same force laws)``."""
    return f"model {name} ({MODEL_NAMES[name]})" if name in MODEL_NAMES else f"model {name}"


def run_verification(scenario, out_dir, *, duration: float | None = None,
                     progress: Callable[[str, float | None], None] | None = None) -> tuple[pd.DataFrame, Verdict]:
    """Run A, B and C on ``scenario`` (B only with the paper's traction), write figures,
    ``comparison.csv`` and ``report.md``.

    Args:
        scenario: A :class:`~swmr.maneuver.Scenario`.
        out_dir: Directory to write into (created).
        duration: Overrides ``scenario.duration``, [s].
        progress: Called as ``progress(label, None)`` when a model starts and
            ``progress(label, seconds)`` when it is done (wall time [s]), in the order A, B, C;
            ``label`` is :func:`model_label`'s. ``swmr verify sim`` prints them to stderr.

    Returns:
        ``(table, verdict)``: the :func:`compare_results` table (reference A) and the
        :class:`Verdict` (true when A and C agree within :data:`TOLERANCES` and every
        state and channel is finite; it names the deciding channel).
    """
    import time

    from swmr.analytical import simulate_analytical
    from swmr.crosscheck.mujoco import simulate_mujoco
    from swmr.params import ArmParams
    from swmr.simulate import simulate

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if duration is not None:
        scenario = scenario.replace(duration=duration)
    runs = {"A": simulate}
    if scenario.robot.traction == "paper" and all(isinstance(arm, ArmParams) for arm in scenario.robot.arms):
        runs["B"] = simulate_analytical  # model B is the paper's: its traction and swmr's own arms only
    runs["C"] = simulate_mujoco
    results = {}
    for name, run in runs.items():
        label = model_label(name)
        log.info("%s: running", label)
        if progress is not None:
            progress(label, None)
        start = time.perf_counter()
        results[name] = run(scenario)
        seconds = time.perf_counter() - start
        log.info("%s: done in %.1f s", label, seconds)
        if progress is not None:
            progress(label, seconds)
    c = results["C"]
    table = compare_results(results)
    passed = sim_verdict(table, model="C", states=non_finite_states(results))
    table.to_csv(out_dir / "comparison.csv", index=False, float_format="%.6g")
    figures = plot_overlays(results, out_dir)
    walls = ", ".join(f"{k} {r.info['wall_time']:.1f} s" for k, r in results.items())
    notes = (
        f"Run: {scenario.duration:g} s at dt = {scenario.dt:g} s (all models), output every "
        f"{scenario.output_dt:g} s. C's arm tracking error: {c.info['max_tracking_error']:.2e} rad. "
        f"Wall time: {walls}. What was compared and why A and B differ: docs/verification.md."
        + ("" if "B" in results else " Model B (the paper's analytical model: its traction and swmr's own arms "
                                      "only) is not run.")
    )
    (out_dir / "report.md").write_text(
        report_markdown(table, figures, scenario_name=scenario.name, passed=passed, notes=notes)
    )
    return table, passed
