"""Figures (matplotlib, PNG): the terrain (paper Fig. 6) and the responses.

Each ``*_figure`` function builds a :class:`matplotlib.figure.Figure` from data and returns it,
so that a caller (or a test) can read what it drew; each ``plot_*`` function writes such figures
as PNG files, with units on the axes, and returns the paths written. The figures are drawn on
their own Agg canvas (:class:`matplotlib.backends.backend_agg.FigureCanvasAgg`), never through
pyplot: importing swmr leaves the user's matplotlib backend (a notebook's, say) as it was, and
works without a display.

Legends sit outside the axes, to their right, so that they never hide a curve.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from swmr.checks import intervals
from swmr.params import WHEEL_NAMES, is_prismatic

WRENCH_FRAME = "world frame, at joint 1"
"""The frame of the interaction wrench columns ``<arm>_f1_*``, ``<arm>_n1_*`` (README, data contract)."""

_LIFT_RGB = {"FR": "tab:red", "FL": "tab:orange", "BR": "tab:purple", "BL": "tab:brown"}


def new_figure(width: float, height: float) -> Figure:
    """A figure of ``width`` x ``height`` [inch] on its own Agg canvas, laid out by matplotlib's
    constrained layout (which leaves room for the legends outside the axes)."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: Path, dpi: int = 100) -> Path:
    """Write ``fig`` to the PNG file ``path``; returns the path."""
    fig.savefig(path, dpi=dpi)
    return Path(path)


def _legend_outside(ax) -> None:
    """The axes' legend to the right of the axes, outside them: it hides no curve."""
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)


def _panel(ax, t, series: Mapping[str, np.ndarray], ylabel: str, title: str) -> None:
    for label, y in series.items():
        ax.plot(t, np.asarray(y, dtype=float), label=label, lw=1.2)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    if len(series) > 1:
        _legend_outside(ax)


# --- terrain --------------------------------------------------------------------------------------


def terrain_figure(terrain, wheel_y: dict[str, float], x_range: tuple[float, float]) -> Figure:
    """Ground height under each track along x (the paper's Fig. 6).

    Args:
        terrain: A :class:`swmr.terrain.Terrain`.
        wheel_y: Lateral position of each track, e.g. ``{"right": -1.7, "left": 1.7}`` [m].
        x_range: x interval to draw, [m].
    """
    x = np.linspace(*x_range, 2000)
    fig = new_figure(8, 2.6 * len(wheel_y))
    axes = np.atleast_1d(fig.subplots(len(wheel_y), 1, sharex=True))
    for ax, (label, y) in zip(axes, wheel_y.items()):
        h = terrain.height(x, np.full_like(x, y))
        ax.plot(x, 100 * h, color="saddlebrown")
        ax.fill_between(x, 100 * h, 100 * h.min() - 2, color="burlywood", alpha=0.5)
        ax.set_ylabel("height [cm]")
        ax.set_title(f"{label} track (y = {y:+.2f} m): peak-to-lowest {100 * (h.max() - h.min()):.1f} cm")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("X [m]")
    return fig


def plot_terrain(terrain, wheel_y: dict[str, float], x_range: tuple[float, float], path: Path) -> Path:
    """Write :func:`terrain_figure` to the PNG file ``path``."""
    return save_figure(terrain_figure(terrain, wheel_y, x_range), path, dpi=110)


# --- responses ------------------------------------------------------------------------------------


def _arm_names(df) -> list[str]:
    return sorted({c.split("_f1_")[0] for c in df.columns if "_f1_" in c})


def _n_joints(df, arm: str) -> int:
    n = 0
    while f"{arm}_q{n + 1}" in df.columns:
        n += 1
    return n


def response_figures(df, arm_names: Sequence[str] | None = None,
                     joint_labels: Mapping[str, Sequence[str]] | None = None,
                     prismatic: Mapping[str, Sequence[bool]] | None = None) -> dict[str, Figure]:
    """The response figures of a data-contract table, by PNG file name.

    ``base_motion.png`` (heave, roll, pitch, speed), ``wheel_forces.png`` (suspension and tire
    forces) and, with arms, ``arms.png`` (joint angles [deg] and torques [kN m]; a prismatic joint's
    value [m] and force [kN], so marked in its legend entry; legends
    ``<arm> <joint label>``) and ``interaction_wrench.png`` (f_1 [kN], n_1 [kN m] of each arm, in
    the frame of the columns: :data:`WRENCH_FRAME`).

    Args:
        df: A data-contract table (:class:`pandas.DataFrame`).
        arm_names: The arms to draw; default those with wrench columns in ``df``.
        joint_labels: Per arm, the role of each joint (:attr:`swmr.params.ArmParams.labels`);
            an arm not given is labelled ``joint1`` ...
        prismatic: Per arm, which joints are prismatic (:func:`swmr.params.is_prismatic` of each joint
            type): their values are drawn in m and their forces in kN, with ``[m]`` / ``[kN]`` in the
            legend; an arm not given has revolute joints only (deg, kN m).
    """
    t = df["t"].to_numpy(dtype=float)
    arm_names = list(arm_names) if arm_names is not None else _arm_names(df)
    joint_labels = dict(joint_labels or {})
    figs: dict[str, Figure] = {}

    fig = new_figure(8, 9)
    ax = fig.subplots(4, 1, sharex=True)
    _panel(ax[0], t, {"base_z": df["base_z"]}, "[m]", "base CM height")
    _panel(ax[1], t, {"roll": np.degrees(df["base_roll"])}, "[deg]", "roll")
    _panel(ax[2], t, {"pitch": np.degrees(df["base_pitch"])}, "[deg]", "pitch")
    _panel(ax[3], t, {"vx": df["base_vx"]}, "[m/s]", "forward speed")
    ax[-1].set_xlabel("t [s]")
    figs["base_motion.png"] = fig

    fig = new_figure(8, 6)
    ax = fig.subplots(2, 1, sharex=True)
    _panel(ax[0], t, {w: df[f"susp_force_{w}"] / 1e3 for w in WHEEL_NAMES}, "[kN]", "suspension force on the base")
    _panel(ax[1], t, {w: df[f"tire_force_{w}"] / 1e3 for w in WHEEL_NAMES}, "[kN]", "tire force")
    ax[-1].set_xlabel("t [s]")
    figs["wheel_forces.png"] = fig

    if arm_names:
        fig = new_figure(6 * len(arm_names), 6)
        ax = fig.subplots(2, len(arm_names), sharex=True, squeeze=False)
        for k, arm in enumerate(arm_names):
            n = _n_joints(df, arm)
            labels = list(joint_labels.get(arm) or [f"joint{j + 1}" for j in range(n)])
            if len(labels) != n:
                raise ValueError(f"joint_labels[{arm!r}] has {len(labels)} labels for the {n} joints of the table")
            slides = tuple((prismatic or {}).get(arm) or (False,) * n)
            if len(slides) != n:
                raise ValueError(f"prismatic[{arm!r}] has {len(slides)} entries for the {n} joints of the table")
            q = {f"{arm} {labels[j]}" + (" [m]" if slides[j] else ""):
                 df[f"{arm}_q{j + 1}"] if slides[j] else np.degrees(df[f"{arm}_q{j + 1}"]) for j in range(n)}
            tau = {f"{arm} {labels[j]}" + (" [kN]" if slides[j] else ""): df[f"{arm}_tau{j + 1}"] / 1e3
                   for j in range(n)}
            mixed = any(slides)
            _panel(ax[0, k], t, q, "[deg], slides [m]" if mixed else "[deg]",
                   f"{arm} joint values" if mixed else f"{arm} joint angles")
            _panel(ax[1, k], t, tau, "[kN m], slides [kN]" if mixed else "[kN m]",
                   f"{arm} joint torques and forces" if mixed else f"{arm} joint torques")
            ax[1, k].set_xlabel("t [s]")
        figs["arms.png"] = fig

        fig = new_figure(6 * len(arm_names), 6)
        fig.suptitle(f"interaction wrench of the base on each arm's link 1 ({WRENCH_FRAME})", fontsize=11)
        ax = fig.subplots(2, len(arm_names), sharex=True, squeeze=False)
        for k, arm in enumerate(arm_names):
            _panel(ax[0, k], t, {f"f1_{c}": df[f"{arm}_f1_{c}"] / 1e3 for c in "xyz"}, "[kN]",
                   f"{arm}: force of the base on link 1 ({WRENCH_FRAME})")
            _panel(ax[1, k], t, {f"n1_{c}": df[f"{arm}_n1_{c}"] / 1e3 for c in "xyz"}, "[kN m]",
                   f"{arm}: moment about joint 1 ({WRENCH_FRAME})")
            ax[1, k].set_xlabel("t [s]")
        figs["interaction_wrench.png"] = fig
    return figs


def plot_responses(df, out_dir: Path, arm_names: Sequence[str] | None = None,
                   joint_labels: Mapping[str, Sequence[str]] | None = None,
                   prismatic: Mapping[str, Sequence[bool]] | None = None) -> list[Path]:
    """Write :func:`response_figures` into ``out_dir`` (created if needed); returns the PNG paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figs = response_figures(df, arm_names, joint_labels, prismatic)
    return [save_figure(fig, out_dir / name) for name, fig in figs.items()]


# --- wheels: suspension travel, height against the terrain, contact -------------------------------


def contact_flags(df) -> dict[str, np.ndarray]:
    """Per wheel, whether it touches the ground at each sample: the column ``contact_W`` (1.0 in
    contact) where the table has it, else ``tire_force_W > 0`` (the tire force is exactly 0 in the
    air). A row where that column is not finite (a diverged run's last row) is neither: see
    :func:`known_rows`."""
    out = {}
    for w in WHEEL_NAMES:
        if f"contact_{w}" in df.columns:
            out[w] = df[f"contact_{w}"].to_numpy(dtype=float) > 0.5
        else:
            out[w] = df[f"tire_force_{w}"].to_numpy(dtype=float) > 0.0
    return out


def known_rows(df) -> dict[str, np.ndarray]:
    """Per wheel, the rows whose contact is known: ``contact_W`` (else ``tire_force_W``) finite.
    A diverged run's last row is NaN: neither in contact nor in the air."""
    column = {w: f"contact_{w}" if f"contact_{w}" in df.columns else f"tire_force_{w}" for w in WHEEL_NAMES}
    return {w: np.isfinite(df[c].to_numpy(dtype=float)) for w, c in column.items()}


def lift_off_intervals(df) -> dict[str, list[list[float]]]:
    """Per wheel, ``[t_start, t_end]`` [s] of each run of samples with zero tire force in the table
    ``df``, as the ``wheel_lift_off`` check times them (:func:`swmr.checks.intervals`): from the first
    sample in the air to the first back on the ground (or the last sample)."""
    t = df["t"].to_numpy(dtype=float)
    return {w: intervals(t, df[f"tire_force_{w}"].to_numpy(dtype=float) == 0.0) for w in WHEEL_NAMES}


def suspension_travel_figure(df, stroke: float | None = None) -> Figure:
    """Suspension travel ``susp_travel_W`` [m] of each wheel against time, one panel per wheel
    (``suspension_travel.png``).

    The travel is along the base z axis, positive up (compression), 0 at the design position
    (README, conventions). With ``stroke`` [m] (:meth:`swmr.params.RobotParams.suspension_stroke`)
    the titles give it, and the bump stops ``+-stroke`` are drawn (dashed) once the travel exceeds
    half of it on any wheel (drawn always, they would flatten a travel of a few cm on a 0.5 m
    stroke). The panels share their y axis, so that the wheels compare at a glance.
    """
    t = df["t"].to_numpy(dtype=float)
    travel = {w: df[f"susp_travel_{w}"].to_numpy(dtype=float) for w in WHEEL_NAMES}
    peaks = {w: float(np.nanmax(np.abs(s))) if np.any(np.isfinite(s)) else 0.0 for w, s in travel.items()}
    fig = new_figure(8, 8)
    axes = fig.subplots(len(WHEEL_NAMES), 1, sharex=True, sharey=True)
    for ax, w in zip(axes, WHEEL_NAMES):
        ax.plot(t, travel[w], lw=1.2, label=f"susp_travel_{w}")
        title = f"{w} suspension travel (positive up, compression): peak |s| {peaks[w]:.3g} m"
        if stroke is not None:
            title += f", stroke {stroke:.3g} m"
            if max(peaks.values()) > 0.5 * stroke:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * stroke, color="k", ls="--", lw=0.8)
        ax.axhline(0.0, color="grey", lw=0.6)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("[m]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return fig


def plot_suspension_travel(df, path: Path, stroke: float | None = None) -> Path:
    """Write :func:`suspension_travel_figure` to the PNG file ``path``."""
    return save_figure(suspension_travel_figure(df, stroke), path)


CONTACT_RGB = "tab:green"
"""Shading of the intervals in contact, in :func:`wheel_height_figure`."""
LIFT_OFF_RGB = "tab:red"
"""Shading of the lift-off intervals, in :func:`wheel_height_figure`."""


def wheel_height_figure(df, wheel_radius: float | None = None) -> Figure:
    """Each wheel's height against the terrain under it, one panel per wheel
    (``wheel_height.png``): ``wheel_z_W`` (wheel centre) and ``terrain_W`` [m], and with
    ``wheel_radius`` [m] the wheel's lowest point ``wheel_z_W - wheel_radius`` (dashed; below the
    terrain by the tire's deflection while in contact).

    The intervals in contact (:func:`contact_flags`) are shaded green, those in the air (lift-off)
    red, each from its first sample to the first sample of the next (the checks' rule,
    :func:`swmr.checks.intervals`); the shading patches have the gid ``contact W`` and
    ``lift-off W``. Rows whose contact is not known
    (:func:`known_rows`: a diverged run's NaN last row) are shaded neither way.
    """
    t = df["t"].to_numpy(dtype=float)
    flags = contact_flags(df)
    known = known_rows(df)
    fig = new_figure(9, 9)
    axes = fig.subplots(len(WHEEL_NAMES), 1, sharex=True)
    for ax, w in zip(axes, WHEEL_NAMES):
        z = df[f"wheel_z_{w}"].to_numpy(dtype=float)
        ax.plot(t, z, lw=1.2, color="tab:blue", label=f"wheel_z_{w} (centre)")
        if wheel_radius is not None:
            ax.plot(t, z - wheel_radius, lw=1.0, ls="--", color="tab:blue", label="wheel bottom")
        ax.plot(t, df[f"terrain_{w}"].to_numpy(dtype=float), lw=1.2, color="saddlebrown", label=f"terrain_{w}")
        air = intervals(t, known[w] & ~flags[w])
        for k, (t0, t1) in enumerate(intervals(t, known[w] & flags[w])):
            ax.axvspan(t0, t1, color=CONTACT_RGB, alpha=0.12, lw=0, label="in contact" if k == 0 else None,
                       gid=f"contact {w}")
        for k, (t0, t1) in enumerate(air):
            ax.axvspan(t0, t1, color=LIFT_OFF_RGB, alpha=0.3, lw=0, label="lift-off" if k == 0 else None,
                       gid=f"lift-off {w}")
        in_air = sum(t1 - t0 for t0, t1 in air)
        ax.set_title(f"{w} wheel height and terrain: {len(air)} lift-off(s), {in_air:.3g} s in the air", fontsize=10)
        ax.set_ylabel("z [m]")
        ax.grid(alpha=0.3)
        _legend_outside(ax)
    axes[-1].set_xlabel("t [s]")
    return fig


def plot_wheel_height(df, path: Path, wheel_radius: float | None = None) -> Path:
    """Write :func:`wheel_height_figure` to the PNG file ``path``."""
    return save_figure(wheel_height_figure(df, wheel_radius), path)


# --- stability ------------------------------------------------------------------------------------


def stability_figure(df, lift_off: dict[str, list[list[float]]] | None = None) -> Figure:
    """The tip-over stability measures against time (``stability.png``).

    Panels: the support-moment margin ``stab_margin`` [-] (its minimum marked with its edge), the
    force-angle measure ``stab_fa`` [rad N m], the moment-height measure ``stab_mhs`` [rad/s^2]
    and the wheels in contact. Each measure is positive when stable, 0 (the dashed line) at the
    onset of tip-over; gaps are samples where it is undefined (fewer than three wheels on the
    ground). The lift-off intervals are shaded, one colour per wheel.

    Args:
        df: A data-contract table with the stability columns.
        lift_off: Per wheel, ``[t_start, t_end]`` [s] in the air (the ``wheel_lift_off`` check's
            ``intervals``); default: from the table's zero tire forces (:func:`lift_off_intervals`).
    """
    t = df["t"].to_numpy(dtype=float)
    lift_off = lift_off if lift_off is not None else lift_off_intervals(df)
    fig = new_figure(8, 10)
    ax = fig.subplots(4, 1, sharex=True)
    margin = df["stab_margin"].to_numpy(dtype=float)
    _panel(ax[0], t, {"stab_margin": margin}, "[-]", "support-moment margin (1: CM midway, 0: onset of tip-over)")
    if np.any(~np.isnan(margin)):
        k = int(np.nanargmin(margin))
        ax[0].plot([t[k]], [margin[k]], "v", color="k")
        ax[0].annotate(f"min {margin[k]:.3g} at t = {t[k]:.3g} s, edge {df['stab_edge'].iloc[k]}", (t[k], margin[k]),
                       textcoords="offset points", xytext=(6, 6), fontsize=8)
    _panel(ax[1], t, {"stab_fa": df["stab_fa"].to_numpy(dtype=float)}, "[rad N m]", "force-angle measure")
    _panel(ax[2], t, {"stab_mhs": df["stab_mhs"].to_numpy(dtype=float)}, "[rad/s$^2$]", "moment-height measure")
    ax[3].step(t, df["wheels_in_contact"].to_numpy(dtype=float), where="post", lw=1.2)
    ax[3].set_ylim(-0.2, 4.5)
    ax[3].set_ylabel("[-]")
    ax[3].set_title("wheels in contact (tire force > 0)", fontsize=10)
    ax[3].grid(alpha=0.3)
    for a in ax[:3]:
        a.axhline(0.0, color="k", ls="--", lw=0.8)
    for w, ivs in lift_off.items():
        for k, (t0, t1) in enumerate(ivs):
            for a in ax:
                a.axvspan(t0, max(t1, t0 + 1e-9), color=_LIFT_RGB.get(w, "grey"), alpha=0.2, lw=0,
                          label=f"{w} in the air" if (k == 0 and a is ax[3]) else None)
    if any(lift_off.values()):
        _legend_outside(ax[3])
    ax[-1].set_xlabel("t [s]")
    return fig


def plot_stability(df, path: Path, lift_off: dict[str, list[list[float]]] | None = None) -> Path:
    """Write :func:`stability_figure` to the PNG file ``path``."""
    return save_figure(stability_figure(df, lift_off), path)


# --- the figures of a run -------------------------------------------------------------------------


def _check_intervals(info: Mapping, name: str) -> dict | None:
    """The ``intervals`` of the check ``name`` in a run's ``info`` (its ``checks`` list), or None."""
    return next((c.get("intervals") for c in info.get("checks", []) if c.get("name") == name), None)


def write_run_figures(table, scenario, folder: Path, info: Mapping | None = None,
                      note: Callable[[str], None] | None = None) -> list[Path]:
    """Write the PNG figures of a run (those of ``swmr simulate``) into ``folder``; returns the paths.

    The response figures (:func:`plot_responses`, joints by :attr:`swmr.params.ArmParams.labels`),
    ``stability.png``, ``suspension_travel.png``, ``wheel_height.png`` and ``terrain.png`` (the
    ground under the front wheels' tracks, 5 m beyond the run's base x at either end).

    Args:
        table: The run's data-contract table (:meth:`swmr.result_writer.ResultWriter.plot_table`).
        scenario: The run's :class:`swmr.maneuver.Scenario` (its robot and terrain).
        folder: Where the PNG files go (created if needed).
        info: The run's facts (``Result.info``): the ``wheel_lift_off`` check's intervals are
            shaded in ``stability.png``; None: from the table's zero tire forces.
        note: Called with one line when a figure is skipped (a heightmap smaller than the plotted
            range, say); default: :func:`warnings.warn`.
    """
    from swmr.errors import SwmrError

    params, folder = scenario.robot, Path(folder)
    paths = plot_responses(table, folder, params.arm_names, {a.name: a.labels for a in params.arms},
                           {a.name: tuple(map(is_prismatic, a.joint_types)) for a in params.arms})
    paths.append(plot_stability(table, folder / "stability.png", _check_intervals(info or {}, "wheel_lift_off")))
    paths.append(plot_suspension_travel(table, folder / "suspension_travel.png", params.suspension_stroke))
    paths.append(plot_wheel_height(table, folder / "wheel_height.png", params.wheel.radius))
    ys = {w: params.wheel.position(w)[1] for w in ("FR", "FL")}
    base_x = table["base_x"].to_numpy(dtype=float)
    base_x = base_x[np.isfinite(base_x)]  # a diverged run's last row is NaN
    x0, x1 = float(base_x[0]) - 5, float(base_x[-1]) + 5
    try:
        paths.append(plot_terrain(scenario.terrain, {"right": ys["FR"], "left": ys["FL"]}, (x0, x1),
                                  folder / "terrain.png"))
    except SwmrError as err:  # e.g. a heightmap smaller than the plotted range
        (note or warnings.warn)(f"terrain figure skipped: {err}")
    return paths
