"""Terrain queries in numba: every built-in kind of :mod:`swmr.terrain` as plain arrays.

A terrain is packed once (:func:`pack_terrain`) into a :class:`PackedTerrain`: a kind code, a
float parameter vector and, for a heightmap, its grid. The kernels :func:`height_slope` and
:func:`friction_at` then answer one point at a time with the same formulas, in the same
floating-point order, as the terrain's own ``height_and_slope`` and ``friction`` (the scalar
paths that :mod:`swmr.dynamics` uses), so that the two agree to rounding.

Only the exact built-in classes are packed (``type(t) is Flat``, ...): a subclass, or a user's
own terrain object, may answer differently, and gets ``None`` (the Python path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from swmr.iso8608 import ISO8608Road
from swmr.terrain import Bump, Flat, Heightmap, PaperTerrain

FLAT, PAPER, BUMP, HEIGHTMAP = 0, 1, 2, 3
"""Kind codes of the packed terrains."""

OUT_OF_BOUNDS = 1
"""Status of a query outside a heightmap's extent (or at a NaN point)."""


@dataclass(frozen=True)
class PackedTerrain:
    """A built-in terrain as arrays for the kernels.

    Attributes:
        kind: :data:`FLAT`, :data:`PAPER`, :data:`BUMP` or :data:`HEIGHTMAP`.
        p: Float parameters, by kind (see :func:`pack_terrain`).
        gx, gy: Heightmap grid axes ``(nx,)``, ``(ny,)`` [m] (length-2 dummies otherwise).
        gz: Heights ``(nx, ny)`` [m].
        gmu: Friction grid ``(nx, ny)`` [-], or a 2 x 2 dummy when mu is a constant (``p[0]``).
        source: The terrain itself (for error messages naming its extent).
    """

    kind: int
    p: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    gz: np.ndarray
    gmu: np.ndarray
    source: object


def pack_terrain(terrain) -> PackedTerrain | None:
    """``terrain`` as a :class:`PackedTerrain`, or None if it is not a built-in kind.

    Parameter vectors ``p``: ``p[0]`` is always the constant friction coefficient mu [-] (NaN
    for a heightmap with a friction grid); then Flat: ``[level]``; PaperTerrain: ``[blend]``
    and per track, right then left, ``[flat_end, quintic_length, rise, wavelength]``; Bump:
    ``[start, length, bump_height, y_min, y_max]`` [m].
    """
    dummy_axis, dummy_grid = np.array([0.0, 1.0]), np.zeros((2, 2))
    kind = type(terrain)
    if kind is Flat:
        p = [terrain.mu, terrain.level]
        code = FLAT
    elif kind is PaperTerrain:
        p = [terrain.mu, terrain.blend]
        for track in (terrain.right, terrain.left):
            p += [track.flat_end, track.quintic_length, track.rise, track.wavelength]
        code = PAPER
    elif kind is Bump:
        p = [terrain.mu, terrain.start, terrain.length, terrain.bump_height, terrain.y_min, terrain.y_max]
        code = BUMP
    elif kind is Heightmap or kind is ISO8608Road:  # a random road is its grid (swmr.iso8608)
        grid = isinstance(terrain.mu, np.ndarray)
        return PackedTerrain(
            HEIGHTMAP, np.array([math.nan if grid else float(terrain.mu)]),
            np.ascontiguousarray(terrain.x, dtype=float), np.ascontiguousarray(terrain.y, dtype=float),
            np.ascontiguousarray(terrain.z, dtype=float),
            np.ascontiguousarray(terrain.mu, dtype=float) if grid else dummy_grid, terrain,
        )
    else:
        return None
    return PackedTerrain(code, np.array(p, dtype=float), dummy_axis, dummy_axis, dummy_grid, dummy_grid, terrain)


@numba.njit(cache=True)
def _track(p, o, x):
    """Height and slope of a :class:`swmr.terrain.TrackProfile` at ``x`` (its ``scalar``);
    the track's parameters start at ``p[o]``."""
    flat_end, quintic_length, rise, wavelength = p[o], p[o + 1], p[o + 2], p[o + 3]
    if x <= flat_end:
        return 0.0, 0.0
    u = (x - flat_end) / quintic_length
    if u < 1.0:
        return (rise * u * u * u * (10.0 + u * (-15.0 + 6.0 * u)),
                rise * 30.0 * u * u * (1.0 - u) ** 2 / quintic_length)
    k = 2.0 * math.pi / wavelength
    phase = k * (x - flat_end - quintic_length)
    return 0.5 * rise * (1.0 + math.cos(phase)), -0.5 * rise * k * math.sin(phase)


@numba.njit(cache=True)
def _cell(axis, value):
    """Index i of the grid cell ``[axis[i], axis[i+1]]`` holding ``value`` (the last cell at the end)."""
    i = np.searchsorted(axis, value, side="right") - 1
    return min(i, axis.size - 2)


@numba.njit(cache=True)
def height_slope(kind, p, gx, gy, gz, x, y):
    """``(height [m], dh/dx, dh/dy, status)`` of the packed terrain at (x, y) [m].

    ``status`` is 0, or :data:`OUT_OF_BOUNDS` off a heightmap (the height is then NaN).
    """
    if kind == FLAT:
        return p[1], 0.0, 0.0, 0
    if kind == PAPER:
        blend = p[1]
        u = y / blend + 0.5
        if u <= 0.0:
            h, hx = _track(p, 2, x)
            return h, hx, 0.0, 0
        if u >= 1.0:
            h, hx = _track(p, 6, x)
            return h, hx, 0.0, 0
        hr, sr = _track(p, 2, x)
        hl, sl = _track(p, 6, x)
        w = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        return ((1.0 - w) * hr + w * hl, (1.0 - w) * sr + w * sl,
                30.0 * u * u * (1.0 - u) ** 2 / blend * (hl - hr), 0)
    if kind == BUMP:
        start, length, bump_height, y_min, y_max = p[1], p[2], p[3], p[4], p[5]
        u = (x - start) / length
        if 0.0 <= u <= 1.0 and y_min <= y <= y_max:
            return (bump_height * math.sin(math.pi * u) ** 2,
                    bump_height * math.pi / length * math.sin(2 * math.pi * u), 0.0, 0)
        return 0.0, 0.0, 0.0, 0
    # heightmap: bilinear
    if not (gx[0] <= x <= gx[-1] and gy[0] <= y <= gy[-1]):  # also NaN
        return math.nan, math.nan, math.nan, OUT_OF_BOUNDS
    i, j = _cell(gx, x), _cell(gy, y)
    dx, dy = gx[i + 1] - gx[i], gy[j + 1] - gy[j]
    u, w = (x - gx[i]) / dx, (y - gy[j]) / dy
    z00, z10, z01, z11 = gz[i, j], gz[i + 1, j], gz[i, j + 1], gz[i + 1, j + 1]
    h = (1 - u) * (1 - w) * z00 + u * (1 - w) * z10 + (1 - u) * w * z01 + u * w * z11
    hx = ((1 - w) * (z10 - z00) + w * (z11 - z01)) / dx
    hy = ((1 - u) * (z01 - z00) + u * (z11 - z10)) / dy
    return h, hx, hy, 0


@numba.njit(cache=True)
def friction_at(kind, p, gx, gy, gmu, x, y):
    """``(mu [-], status)`` of the packed terrain at (x, y) [m]: the constant ``p[0]``, or a
    heightmap's friction grid interpolated bilinearly (status :data:`OUT_OF_BOUNDS` off it)."""
    if kind != HEIGHTMAP or not math.isnan(p[0]):
        return p[0], 0
    if not (gx[0] <= x <= gx[-1] and gy[0] <= y <= gy[-1]):
        return math.nan, OUT_OF_BOUNDS
    i, j = _cell(gx, x), _cell(gy, y)
    u, w = (x - gx[i]) / (gx[i + 1] - gx[i]), (y - gy[j]) / (gy[j + 1] - gy[j])
    m = gmu
    return (1 - u) * (1 - w) * m[i, j] + u * (1 - w) * m[i + 1, j] + (1 - u) * w * m[i, j + 1] + u * w * m[i + 1, j + 1], 0


def out_of_bounds_error(packed: PackedTerrain, x: float, y: float):
    """The terrain's own error for a query at (x, y) [m] off its extent (``TerrainOutOfBounds``)."""
    try:
        packed.source.height_and_slope(np.array([x]), np.array([y]))
    except Exception as err:  # noqa: BLE001 - the terrain's own error, whatever it is
        return err
    return RuntimeError(f"the compiled terrain query at ({x}, {y}) m failed where the terrain's own did not")
