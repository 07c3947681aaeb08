"""The per-channel table of a whole-simulation comparison, as ``swmr verify sim`` prints it and
``report.md`` carries it: the same rows, cells and flags in both.

Each row names what its nRMS is relative to (the normalizer: the reference's variation about
its mean, or the floor when the reference moves less than that) and flags a channel whose
reference barely moves (:mod:`swmr.verify.near_zero`), whose nRMS is to be read as an absolute
difference instead.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pandas as pd

from swmr.verify.near_zero import NEAR_ZERO_FRACTION

NEAR_ZERO_FLAG = "near-zero signal: compare the absolute difference"
"""The note of a near-zero channel, followed by its largest absolute differences."""

MODEL_NAMES: dict[str, str] = {
    "A": "Pinocchio, swmr's multibody model",
    "B": "the paper's analytical model, eqs (21)-(28)",
    "C": "MuJoCo, same force laws",
}
"""What each model of ``swmr verify sim`` is, in a few words (docs/verification.md says more)."""


def _num(x: float) -> str:
    return f"{x}" if not np.isfinite(x) else f"{x:.3g}"  # nan, inf shown as such


def _why_near_zero(row) -> str:
    var, floor, peers = float(row["ref_variation_rms"]), float(row["floor"]), float(row.get("peer_scale", math.nan))
    if var < floor:
        return f"A varies by {var:.3g} {row['unit']}, below the floor"
    return f"A varies by less than {NEAR_ZERO_FRACTION:.0%} of its peers' {peers:.3g} {row['unit']}"


def normalizer_text(variation: float, floor: float) -> str:
    """What the nRMS of a channel divides by: ``RMS(A-mean) 0.0655`` or ``floor 1e-06`` [unit].

    Args:
        variation: RMS of the reference about its mean [unit].
        floor: The channel's floor [unit] (:data:`swmr.verify.compare.NRMS_FLOOR`).
    """
    if math.isnan(variation):
        return "nan"
    return f"RMS(A-mean) {variation:.3g}" if variation >= floor else f"floor {floor:.0e}"


def header_lines(table: pd.DataFrame) -> list[str]:
    """The lines above the table: the nRMS formula, the reference model, the normalizers and what
    near zero means; the same words on the console and in ``report.md``."""
    reference = str(table["reference"].iloc[0]) if len(table) else "A"
    floors = table.drop_duplicates("unit")[["unit", "floor"]] if len(table) else pd.DataFrame(columns=["unit", "floor"])
    floor_text = ", ".join(f"{f:.0e} {u}" for u, f in zip(floors["unit"], floors["floor"]))
    return [
        (f"nRMS = RMS(model - {reference}) / normalizer, on {reference}'s output times; reference model: "
         f"{reference} ({MODEL_NAMES.get(reference, reference)})."),
        (f"normalizer (per channel, column 'nRMS relative to'): RMS({reference} - mean({reference})) of the "
         f"channel, or the channel's floor when {reference} moves less than that ({floor_text})."),
        (f"near zero: {reference}'s variation is below the floor or below {NEAR_ZERO_FRACTION:.0%} of the largest "
         "among the channel's peers (the base angles; the four suspension forces; the four tire forces; an arm's "
         "force components; its couple components; its joint torques); the nRMS of such a channel measures the "
         "normalizer, not the agreement: compare the absolute difference."),
    ]


def channel_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row of text cells per channel, from a :func:`~swmr.verify.compare.compare_results` table.

    Args:
        table: With the columns of :func:`~swmr.verify.compare.compare_results`, including
            ``near_zero``.

    Returns:
        Columns ``channel``, ``unit``, ``nRMS relative to`` (:func:`normalizer_text`), then
        per compared model M (B, C, in that order when present) ``A-M max abs`` [unit] and
        ``A-M nRMS`` [-], then ``A-C tol``, ``A-C ok`` and ``note`` (:data:`NEAR_ZERO_FLAG`
        with the largest absolute differences, or empty).
    """
    present = set(table["model"])
    models = [m for m in ("B", "C") if m in present] + sorted(present - {"B", "C"})
    rows = []
    for ch, sub in table.groupby("channel", sort=False):
        first = sub.iloc[0]
        unit = first["unit"]
        row = {"channel": ch, "unit": unit,
               "nRMS relative to": normalizer_text(float(first["ref_variation_rms"]), float(first["floor"]))}
        diffs = []
        for m in models:
            r = sub[sub["model"] == m]
            if len(r):
                row[f"A-{m} max abs"] = _num(float(r["max_abs_diff"].iloc[0]))
                row[f"A-{m} nRMS"] = _num(float(r["nrms_diff"].iloc[0]))
                diffs.append(f"{m} {_num(float(r['max_abs_diff'].iloc[0]))}")
            else:
                row[f"A-{m} max abs"] = row[f"A-{m} nRMS"] = ""
        tol = float(first["tolerance"])
        rc = sub[sub["model"] == "C"]
        row["A-C tol"] = _num(tol) if np.isfinite(tol) else ""
        row["A-C ok"] = "" if not np.isfinite(tol) or rc.empty else (
            "yes" if float(rc["nrms_diff"].iloc[0]) < tol else "NO")
        near = bool(sub["near_zero"].any()) if "near_zero" in sub else False
        row["note"] = f"{NEAR_ZERO_FLAG} (max abs {', '.join(diffs)} {unit}; {_why_near_zero(first)})" if near else ""
        rows.append(row)
    return pd.DataFrame(rows)


def console_text(table: pd.DataFrame) -> str:
    """The header lines and the per-channel table, in fixed-width columns for a terminal."""
    cells = channel_table(table)
    widths = {c: max(len(c), *(len(str(x)) for x in cells[c])) if len(cells) else len(c) for c in cells.columns}
    left = {"channel", "nRMS relative to", "note", "unit", "A-C ok"}

    def line(values):
        parts = [str(v).ljust(widths[c]) if c in left else str(v).rjust(widths[c]) for c, v in zip(cells.columns, values)]
        return "  ".join(parts).rstrip()

    out = [wrapped for text in header_lines(table) for wrapped in textwrap.wrap(text, 110, subsequent_indent="  ")]
    out += ["", line(cells.columns)]
    out += [line(r) for r in cells.itertuples(index=False)]
    return "\n".join(out)


def markdown_text(table: pd.DataFrame) -> str:
    """The per-channel table as a Markdown table (the channel in backticks, a failing gate in
    bold), then the header lines as a paragraph."""
    cells = channel_table(table)
    out = ["| " + " | ".join(cells.columns) + " |", "|" + "---|" * len(cells.columns)]
    for r in cells.itertuples(index=False):
        values = dict(zip(cells.columns, r))
        values["channel"] = f"`{values['channel']}`"
        if values["A-C ok"] == "NO":
            values["A-C ok"] = "**NO**"
        out.append("| " + " | ".join(str(v) for v in values.values()) + " |")
    return "\n".join(out + [""] + [" ".join(header_lines(table))])
