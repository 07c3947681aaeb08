"""Which compared channels barely move in the reference, so that their nRMS means little.

The normalized RMS difference of :func:`swmr.verify.compare.compare_results` divides by
how much the reference moves, ``max(RMS(x_ref - mean(x_ref)), floor)``. For a channel that
hardly moves, that quotient is large for a difference that is tiny in absolute terms: model
B's base yaw on the paper manoeuvre varies by 2.4e-4 rad (RMS) while roll and pitch vary by
8.8e-3 and 3.2e-2 rad, so B's 6e-4 rad of yaw difference reads as an nRMS of ~90%. Such a
channel is flagged, and is to be judged by its absolute difference.

A channel is *near zero* when the reference's variation (RMS about its mean, [unit]) is

- below the channel's floor (:data:`swmr.verify.compare.NRMS_FLOOR`: the channel does not
  move at the physical resolution, nRMS is then taken against the floor), or
- below :data:`NEAR_ZERO_FRACTION` times the largest variation among its *peers*: the other
  components of the same physical quantity in the same unit (the three base angles; the four
  suspension forces; the four tire forces; an arm's three interaction-force components; its
  three interaction-couple components; its joint torques). Base height and base travel are
  each their own peer set (height is not a component of the forward travel).

Why 1% of the peers: the A-C gate accepts nRMS differences of 1% on the dominant channels,
i.e. an RMS difference of up to 1% of the peers' variation. On a channel that varies by less
than 1% of its peers, that same accepted difference is more than its whole variation (nRMS
above 1), so the channel's nRMS measures the normalizer, not the agreement.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

NEAR_ZERO_FRACTION = 0.01
"""A channel whose reference variation is below this fraction of its peers' largest is near
zero [-]; equal to the 1% A-C gate on the dominant channels (see the module docstring)."""

BASE_ANGLES = ("base_roll", "base_pitch", "base_yaw")
"""The base channels that are peers of one another: the three angles [rad]."""


def peer_set(channel: str, group: str, unit: str) -> tuple[str, str]:
    """The peer set of a channel: ``(name, unit)``, shared by channels that are components of
    one physical quantity.

    Args:
        channel: Column name, e.g. ``base_yaw``, ``armR_f1_y``.
        group: Its group in :func:`swmr.verify.compare.channel_list`, e.g. ``base motion``.
        unit: Its unit, e.g. ``rad``; channels of different units are never peers.
    """
    if channel in BASE_ANGLES:
        return ("base angles", unit)
    if group == "base motion":
        return (channel, unit)  # base_z, base_x: each alone
    return (group, unit)  # wheels' forces, an arm's force or couple components, its torques


def near_zero_columns(table: pd.DataFrame) -> pd.DataFrame:
    """``peer_scale`` and ``near_zero`` for each row of a comparison table.

    Args:
        table: Rows with ``channel``, ``group``, ``unit``, ``model``, ``ref_variation_rms``
            [unit] and ``floor`` [unit] (as :func:`~swmr.verify.compare.compare_results`
            builds them).

    Returns:
        A frame on ``table``'s index: ``peer_scale`` [unit] (the largest reference variation
        in the channel's peer set; NaN if one of them is NaN) and ``near_zero`` (bool: the
        reference variation is below the floor or below :data:`NEAR_ZERO_FRACTION` times
        ``peer_scale``; False when the variation is not finite).
    """
    if table.empty:
        return pd.DataFrame({"peer_scale": pd.Series(dtype=float), "near_zero": pd.Series(dtype=bool)})
    keys = [peer_set(c, g, u) for c, g, u in zip(table["channel"], table["group"], table["unit"])]
    var = table["ref_variation_rms"].to_numpy(dtype=float)
    floor = table["floor"].to_numpy(dtype=float)
    scale_of: dict[tuple, float] = {}
    for key, v in zip(keys, var):  # numpy's max: a NaN variation makes its peer scale NaN
        scale_of[key] = float(np.max([scale_of.get(key, v), v]))
    peer_scale = np.array([scale_of[k] for k in keys])
    with np.errstate(invalid="ignore"):
        near = np.isfinite(var) & ((var < floor) | (var < NEAR_ZERO_FRACTION * peer_scale))
    return pd.DataFrame({"peer_scale": peer_scale, "near_zero": near}, index=table.index)
