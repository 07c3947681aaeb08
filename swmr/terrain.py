"""Ground surfaces: height ``z = h(x, y)`` in the world frame and its normal.

Every terrain is vectorized: ``height(x, y)`` takes arrays of equal shape (or
scalars) in [m] and returns heights of that shape in [m]; ``gradient`` returns
``(dh/dx, dh/dy)`` [-]; ``normal`` returns unit normals, shape ``(..., 3)``.

- :class:`Flat`: a level plane.
- :class:`PaperTerrain`: the paper's Fig. 6, one profile per track (right: y < 0,
  left: y > 0), each flat, then a quintic rise, then a harmonic (cosine) wave.
- :class:`Heightmap`: a grid with bilinear interpolation, from arrays or a file.
- :class:`Bump`: one smooth bump across (part of) the path, to throw a wheel.

Every terrain also carries the tire-road friction coefficient ``mu`` [-] (default 0.8,
used by the tire traction model, :mod:`swmr.tire`): ``friction(x, y)`` returns it at
points, a constant, or on a :class:`Heightmap` optionally a grid of values.
"""

from __future__ import annotations

import bisect
import csv
import math
import struct
import zipfile
import zlib
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from swmr import limits, validate
from swmr.errors import ParameterError, SwmrError


MAX_MU = 5.0
"""Largest friction coefficient [-] a heightmap's grid may hold (no tire-road pair comes
near it; a larger value is taken as a mistake, e.g. heights put in the friction array)."""


class TerrainOutOfBounds(SwmrError, ValueError):
    """A query outside a heightmap's extent (swmr never extrapolates ground)."""


@runtime_checkable
class Terrain(Protocol):
    """What the simulation needs of a ground surface."""

    def height(self, x, y) -> np.ndarray:
        """Ground height at (x, y), [m], world frame."""

    def gradient(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Slopes (dh/dx, dh/dy) at (x, y), [-]."""

    def height_and_slope(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height and both slopes at once (the simulation's query, a few points)."""

    def normal(self, x, y) -> np.ndarray:
        """Upward unit normal at (x, y), shape ``(..., 3)``."""

    def friction(self, x, y) -> np.ndarray:
        """Tire-road friction coefficient mu at (x, y), [-], of the points' shape."""


DEFAULT_MU = 0.8
"""Default tire-road friction coefficient [-] (dry road, an ordinary value)."""


def _mu(value) -> float:
    """A terrain's constant friction coefficient: finite and > 0."""
    return validate.positive("mu", value, "[-]")


class _Surface:
    """Shared ``normal`` from ``gradient``, the simulation's combined query and a
    constant ``friction`` (``self.mu``)."""

    def friction(self, x, y) -> np.ndarray:
        """The constant ``mu`` [-] at points (x, y), of their broadcast shape."""
        return np.full(np.broadcast(np.asarray(x), np.asarray(y)).shape, float(self.mu))

    def height_and_slope(self, x, y):
        """``(height, dh/dx, dh/dy)`` at points (x, y), each of the points' shape."""
        hx, hy = self.gradient(x, y)
        return self.height(x, y), hx, hy

    def normal(self, x, y) -> np.ndarray:
        hx, hy = self.gradient(x, y)
        n = np.stack(np.broadcast_arrays(-np.asarray(hx, float), -np.asarray(hy, float), 1.0), axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


@dataclass(frozen=True)
class Flat(_Surface):
    """A level plane at ``level`` [m], friction coefficient ``mu`` [-]."""

    level: float = 0.0
    mu: float = DEFAULT_MU

    def __post_init__(self):
        object.__setattr__(self, "level", validate.finite("level", self.level, "[m]"))
        object.__setattr__(self, "mu", _mu(self.mu))

    def features(self) -> tuple[tuple[str, float], ...]:
        """Lengths along x [m] that a wheel must resolve, by field name: none."""
        return ()

    def height(self, x, y):
        return np.full(np.broadcast(np.asarray(x), np.asarray(y)).shape, float(self.level))

    def gradient(self, x, y):
        shape = np.broadcast(np.asarray(x), np.asarray(y)).shape
        return np.zeros(shape), np.zeros(shape)

    def height_and_slope(self, x, y):
        n = len(x)
        return np.full(n, float(self.level)), np.zeros(n), np.zeros(n)


def _smoothstep5(u):
    """10u^3 - 15u^4 + 6u^5 on [0, 1]: zero slope and curvature at both ends."""
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _smoothstep5_d(u):
    return 30.0 * u * u * (1.0 - u) ** 2


@dataclass(frozen=True)
class TrackProfile:
    """One track of the paper's terrain, a function of x only.

    ``h(x) = 0`` for ``x < flat_end``; a quintic in x rising to ``rise`` on
    ``[flat_end, flat_end + quintic_length]`` (C2 at both ends); then
    ``rise/2 * (1 + cos(2 pi (x - x_w) / wavelength))`` (a harmonic wave between
    0 and ``rise``, crest first). Peak-to-lowest is ``rise``.

    Attributes:
        rise: Peak-to-lowest height, [m]; the paper: 0.24 right, 0.16 left.
        flat_end: End of the flat segment, [m] (assumption).
        quintic_length: Length of the quintic segment, [m] (assumption).
        wavelength: Wavelength of the harmonic segment, [m] (assumption).
    """

    rise: float
    flat_end: float = 12.0
    quintic_length: float = 8.0
    wavelength: float = 16.0

    def __post_init__(self):
        for name in ("rise", "flat_end", "quintic_length", "wavelength"):
            object.__setattr__(self, name, validate.finite(name, getattr(self, name), "[m]"))
        for name in ("quintic_length", "wavelength"):
            if getattr(self, name) <= 0:
                raise ParameterError(name, getattr(self, name), "must be > 0 [m]")

    def features(self) -> tuple[tuple[str, float], ...]:
        """Lengths along x [m] that a wheel must resolve, by field name."""
        return (("quintic_length", self.quintic_length), ("wavelength", self.wavelength))

    def height(self, x):
        x = np.asarray(x, dtype=float)
        u = np.clip((x - self.flat_end) / self.quintic_length, 0.0, 1.0)
        wave_start = self.flat_end + self.quintic_length
        phase = 2.0 * np.pi * np.maximum(x - wave_start, 0.0) / self.wavelength
        return np.where(x < wave_start, self.rise * _smoothstep5(u), 0.5 * self.rise * (1.0 + np.cos(phase)))

    def scalar(self, x: float) -> tuple[float, float]:
        """Height and slope at one x, in plain floats (the simulation's fast path)."""
        if x <= self.flat_end:
            return 0.0, 0.0
        u = (x - self.flat_end) / self.quintic_length
        if u < 1.0:
            return (
                self.rise * u * u * u * (10.0 + u * (-15.0 + 6.0 * u)),
                self.rise * 30.0 * u * u * (1.0 - u) ** 2 / self.quintic_length,
            )
        k = 2.0 * math.pi / self.wavelength
        phase = k * (x - self.flat_end - self.quintic_length)
        return 0.5 * self.rise * (1.0 + math.cos(phase)), -0.5 * self.rise * k * math.sin(phase)

    def slope(self, x):
        x = np.asarray(x, dtype=float)
        u = np.clip((x - self.flat_end) / self.quintic_length, 0.0, 1.0)
        wave_start = self.flat_end + self.quintic_length
        k = 2.0 * np.pi / self.wavelength
        phase = k * np.maximum(x - wave_start, 0.0)
        return np.where(
            x < wave_start,
            self.rise * _smoothstep5_d(u) / self.quintic_length,
            -0.5 * self.rise * k * np.sin(phase),
        )


@dataclass(frozen=True)
class PaperTerrain(_Surface):
    """The paper's Fig. 6: a profile per track, blended smoothly across the middle.

    For ``y <= -blend/2`` the ground is ``right``, for ``y >= blend/2`` it is
    ``left``, with a quintic blend in y between (so the wheels at y = -+1.7 m
    each ride one profile). Segment lengths and wavelength are assumptions.

    Attributes:
        right: Profile under the right track (y < 0).
        left: Profile under the left track (y > 0).
        blend: Width of the blend between the tracks, [m] (assumption).
        mu: Tire-road friction coefficient [-] (the tire traction model only).
    """

    right: TrackProfile = field(default_factory=lambda: TrackProfile(rise=0.24))
    left: TrackProfile = field(default_factory=lambda: TrackProfile(rise=0.16))
    blend: float = 2.0
    mu: float = DEFAULT_MU

    def __post_init__(self):
        for side in ("right", "left"):
            if not isinstance(getattr(self, side), TrackProfile):
                raise ParameterError(side, getattr(self, side), "must be a TrackProfile")
        blend = validate.number("blend", self.blend, "[m]")
        if not (math.isfinite(blend) and blend > 0):
            raise ParameterError("blend", self.blend, "must be > 0 [m]")
        object.__setattr__(self, "blend", blend)
        object.__setattr__(self, "mu", _mu(self.mu))

    def features(self) -> tuple[tuple[str, float], ...]:
        """Lengths along x [m] that a wheel must resolve, by field name (``right.wavelength``, ...)."""
        return tuple((f"{side}.{name}", length) for side in ("right", "left") for name, length in getattr(self, side).features())

    def _weight(self, y):
        u = np.clip(np.asarray(y, dtype=float) / self.blend + 0.5, 0.0, 1.0)
        return _smoothstep5(u), _smoothstep5_d(u) / self.blend

    def height(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        w, _ = self._weight(y)
        return (1.0 - w) * self.right.height(x) + w * self.left.height(x)

    def gradient(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        w, dw = self._weight(y)
        hr, hl = self.right.height(x), self.left.height(x)
        return (1.0 - w) * self.right.slope(x) + w * self.left.slope(x), dw * (hl - hr)

    def height_and_slope(self, x, y):
        n = len(x)
        h, hx, hy = np.empty(n), np.empty(n), np.empty(n)
        right, left, blend = self.right.scalar, self.left.scalar, self.blend
        for i in range(n):
            xi = float(x[i])
            u = float(y[i]) / blend + 0.5
            if u <= 0.0:
                h[i], hx[i] = right(xi)
                hy[i] = 0.0
            elif u >= 1.0:
                h[i], hx[i] = left(xi)
                hy[i] = 0.0
            else:
                hr, sr = right(xi)
                hl, sl = left(xi)
                w = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
                h[i] = (1.0 - w) * hr + w * hl
                hx[i] = (1.0 - w) * sr + w * sl
                hy[i] = 30.0 * u * u * (1.0 - u) ** 2 / blend * (hl - hr)
        return h, hx, hy


@dataclass(frozen=True)
class Bump(_Surface):
    """A smooth bump ``height * sin^2(pi (x - start) / length)`` on a flat ground.

    Attributes:
        start: x where the bump begins, [m].
        length: Length of the bump along x, [m].
        bump_height: Height of its crest, [m].
        y_min, y_max: The bump spans only ``y_min <= y <= y_max`` [m] (default: all);
            the edges are sharp in y, so keep wheels away from them.
        mu: Tire-road friction coefficient [-] (the tire traction model only).
    """

    start: float = 5.0
    length: float = 1.0
    bump_height: float = 0.3
    y_min: float = -math.inf
    y_max: float = math.inf
    mu: float = DEFAULT_MU

    def __post_init__(self):
        for name in ("start", "length", "bump_height"):
            object.__setattr__(self, name, validate.finite(name, getattr(self, name), "[m]"))
        if self.length <= 0:
            raise ParameterError("length", self.length, "must be > 0 [m]")
        for name in ("y_min", "y_max"):  # +-inf allowed: no edge on that side
            value = validate.number(name, getattr(self, name), "[m]")
            if math.isnan(value):
                raise ParameterError(name, value, "must be a number or +-inf [m], not NaN")
            object.__setattr__(self, name, value)
        if not self.y_min < self.y_max:
            raise ParameterError(
                "y_min", self.y_min, f"must be < y_max = {self.y_max} [m] (the bump spans y_min <= y <= y_max)"
            )
        object.__setattr__(self, "mu", _mu(self.mu))

    def features(self) -> tuple[tuple[str, float], ...]:
        """Lengths along x [m] that a wheel must resolve, by field name."""
        return (("length", self.length),)

    def _inside(self, x, y):
        u = (x - self.start) / self.length
        return u, (u >= 0) & (u <= 1) & (y >= self.y_min) & (y <= self.y_max)

    def height(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        u, inside = self._inside(x, y)
        return np.where(inside, self.bump_height * np.sin(np.pi * u) ** 2, 0.0)

    def gradient(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        u, inside = self._inside(x, y)
        hx = self.bump_height * np.pi / self.length * np.sin(2 * np.pi * u)
        return np.where(inside, hx, 0.0), np.zeros(x.shape)

    def height_and_slope(self, x, y):
        """``(height, dh/dx, dh/dy)`` at points (x, y) (1-D), in plain floats (few points)."""
        n = len(x)
        h, hx, hy = np.zeros(n), np.zeros(n), np.zeros(n)
        for k in range(n):
            u = (float(x[k]) - self.start) / self.length
            if 0.0 <= u <= 1.0 and self.y_min <= float(y[k]) <= self.y_max:
                h[k] = self.bump_height * math.sin(math.pi * u) ** 2
                hx[k] = self.bump_height * math.pi / self.length * math.sin(2 * math.pi * u)
        return h, hx, hy


class Heightmap(_Surface):
    """A grid of heights with bilinear interpolation.

    Args:
        x: Strictly increasing grid coordinates along x, shape ``(nx,)``, [m].
        y: Strictly increasing grid coordinates along y, shape ``(ny,)``, [m].
        z: Heights, shape ``(nx, ny)``: ``z[i, j]`` at ``(x[i], y[j])``, [m].
        mu: Tire-road friction coefficient [-]: a number (everywhere), or a grid of
            z's shape, ``mu[i, j]`` at ``(x[i], y[j])``, each finite with
            ``0 < mu <= MAX_MU``, interpolated bilinearly like the heights (so regions of
            different friction blend over one cell: the tire force stays continuous).

    Raises:
        ParameterError: On NaN/inf, non-increasing axes or mismatched shapes.
        TerrainOutOfBounds: When queried outside ``[x[0], x[-1]] x [y[0], y[-1]]``.
    """

    def __init__(self, x, y, z, *, source: str = "heightmap", mu=DEFAULT_MU):
        self.source = source
        self.path: Path | None = None  # the file it was read from (set by load), e.g. to copy it beside a result
        if isinstance(z, np.ndarray) and z.size > limits.MAX_HEIGHTMAP_CELLS:
            raise ParameterError(f"{source}.z", z.shape, _too_many_cells(z.size))
        x = validate.float_array(f"{source}.x", x, "[m]")
        y = validate.float_array(f"{source}.y", y, "[m]")
        z = validate.float_array(f"{source}.z", z, "[m]")
        if z.size > limits.MAX_HEIGHTMAP_CELLS:
            raise ParameterError(f"{source}.z", z.shape, _too_many_cells(z.size))
        for name, axis in (("x", x), ("y", y)):
            if axis.ndim != 1 or axis.size < 2:
                raise ParameterError(f"{source}.{name}", axis.shape, "must be 1-D with at least 2 points")
            if not np.all(np.isfinite(axis)):
                bad = int(np.flatnonzero(~np.isfinite(axis))[0])
                raise ParameterError(f"{source}.{name}[{bad}]", axis[bad], "must be finite [m]")
            if np.any(np.diff(axis) <= 0):
                bad = int(np.flatnonzero(np.diff(axis) <= 0)[0]) + 1
                raise ParameterError(f"{source}.{name}[{bad}]", axis[bad], "must be strictly increasing [m]")
        if z.shape != (x.size, y.size):
            raise ParameterError(f"{source}.z", z.shape, f"must have shape (len(x), len(y)) = {(x.size, y.size)}")
        if not np.all(np.isfinite(z)):
            i, j = (int(k[0]) for k in np.nonzero(~np.isfinite(z)))
            raise ParameterError(f"{source}.z[{i}, {j}]", z[i, j], f"must be finite [m] (at x={x[i]}, y={y[j]})")
        self.x, self.y, self.z = x, y, z
        self._xl, self._yl = x.tolist(), y.tolist()  # the axes as floats, for height_and_slope's few points
        if validate.is_number(mu):
            self.mu = validate.positive(f"{source}.mu", mu, "[-]")
        else:
            grid = validate.float_array(f"{source}.mu", mu, "[-]")
            if grid.shape != z.shape:
                raise ParameterError(f"{source}.mu", grid.shape, f"must be a number or have z's shape {z.shape}")
            bad = ~(np.isfinite(grid) & (grid > 0.0) & (grid <= MAX_MU))
            if np.any(bad):
                i, j = (int(k[0]) for k in np.nonzero(bad))
                raise ParameterError(
                    f"{source}.mu[{i}, {j}]", grid[i, j], f"must be finite, > 0 and <= {MAX_MU} [-] (at x={x[i]}, y={y[j]})"
                )
            self.mu = grid

    def height_and_slope(self, x, y):
        """``(height, dh/dx, dh/dy)`` at points (x, y) (1-D): the same bilinear formulas as
        :meth:`height` and :meth:`gradient`, in plain floats for a few points (the tire's
        contact search queries one point at a time)."""
        n = len(x)
        if n > 16:
            return super().height_and_slope(x, y)
        xs, ys, z = self._xl, self._yl, self.z
        h, hx, hy = np.empty(n), np.empty(n), np.empty(n)
        for k in range(n):
            xk, yk = float(x[k]), float(y[k])
            if not (xs[0] <= xk <= xs[-1] and ys[0] <= yk <= ys[-1]):  # also NaN
                self._locate(x, y)  # raises TerrainOutOfBounds, naming the point
            i = min(bisect.bisect_right(xs, xk) - 1, len(xs) - 2)
            j = min(bisect.bisect_right(ys, yk) - 1, len(ys) - 2)
            dx, dy = xs[i + 1] - xs[i], ys[j + 1] - ys[j]
            u, w = (xk - xs[i]) / dx, (yk - ys[j]) / dy
            z00, z10, z01, z11 = z.item(i, j), z.item(i + 1, j), z.item(i, j + 1), z.item(i + 1, j + 1)
            h[k] = (1 - u) * (1 - w) * z00 + u * (1 - w) * z10 + (1 - u) * w * z01 + u * w * z11
            hx[k] = ((1 - w) * (z10 - z00) + w * (z11 - z01)) / dx
            hy[k] = ((1 - u) * (z01 - z00) + u * (z11 - z10)) / dy
        return h, hx, hy

    def friction(self, x, y) -> np.ndarray:
        """mu [-] at points (x, y): the constant, or the grid interpolated bilinearly.

        Raises:
            TerrainOutOfBounds: With a grid, for a point outside the extent.
        """
        if not isinstance(self.mu, np.ndarray):
            return super().friction(x, y)
        i, j, u, w, _, _ = self._locate(x, y)
        m = self.mu
        return (1 - u) * (1 - w) * m[i, j] + u * (1 - w) * m[i + 1, j] + (1 - u) * w * m[i, j + 1] + u * w * m[i + 1, j + 1]

    def features(self) -> tuple[tuple[str, float], ...]:
        """Lengths along x [m] that a wheel must resolve: none are checked. A grid finer than
        a step's travel is fine (bilinear interpolation is exact at any query point; a fine
        grid of a smooth surface is common); what the grid holds is not known from its spacing."""
        return ()

    @classmethod
    def load(cls, path: str | Path) -> "Heightmap":
        """Read a heightmap from a file.

        - ``.npz``: arrays ``x``, ``y``, ``z``, as written by ``numpy.savez(path, x=x, y=y, z=z)``,
          and optionally ``mu``, a friction grid of z's shape (see the class);
        - ``.npy``: one plain 2-D array laid out like a spreadsheet: ``a[1:, 0]`` is x,
          ``a[0, 1:]`` is y, ``a[1:, 1:]`` is z (``a[0, 0]`` is ignored);
        - ``.csv``: columns x, y, z, one row per grid point, a full grid.

        Nothing is unpickled: a data file cannot run code. The sizes are checked before
        anything is allocated (:mod:`swmr.limits`): the file's size with ``stat`` (a
        directory, FIFO or device is refused), the grid's shape from the ``.npy`` header
        or each ``.npz`` member's header, and the decompressed sizes and compression ratios
        of the ``.npz`` zip directory (a zip bomb is refused).

        Raises:
            ParameterError: On another suffix, a file numpy cannot read without
                pickle, missing arrays or columns, a size over a limit, or bad values
                (see the class).
            FileNotFoundError: If ``path`` does not exist.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".npz", ".npy", ".csv"):
            raise ParameterError(str(path), path.suffix or "(no suffix)", "must be a .csv, .npy or .npz file")
        what = f"a {suffix} heightmap"
        if suffix == ".csv":
            limits.regular_file_size(path, limits.MAX_CSV_BYTES, what, "swmr.limits.MAX_CSV_BYTES")
            return cls._from_csv(path)._read_from(path)
        limits.regular_file_size(path, limits.MAX_HEIGHTMAP_FILE_BYTES, what, "swmr.limits.MAX_HEIGHTMAP_FILE_BYTES")
        if suffix == ".npz":
            return cls._from_npz(path)._read_from(path)
        with path.open("rb") as fh:
            shape, dtype = _npy_header(fh, path.name, "npy")
            if len(shape) != 2 or min(shape) < 3 or dtype.kind not in "iuf":
                raise ParameterError(
                    path.name, (shape, str(dtype)),
                    "must be a numeric 2-D array: a[1:, 0] = x, a[0, 1:] = y, a[1:, 1:] = z",
                )
            cells = (shape[0] - 1) * (shape[1] - 1)
            if cells > limits.MAX_HEIGHTMAP_CELLS:
                raise ParameterError(path.name, shape, _too_many_cells(cells))
            fh.seek(0)
            try:
                grid = np.lib.format.read_array(fh, allow_pickle=False)
            except ValueError as err:  # e.g. truncated
                raise ParameterError(path.name, "npy", f"cannot be read ({err})") from None
        return cls(grid[1:, 0], grid[0, 1:], grid[1:, 1:], source=path.name)._read_from(path)

    def _read_from(self, path: Path) -> "Heightmap":
        self.path = path.resolve()
        return self

    @classmethod
    def _from_npz(cls, path: Path) -> "Heightmap":
        with path.open("rb") as fh:
            if fh.read(6) == b"\x93NUMPY":  # an .npy under the name .npz
                fh.seek(0)
                shape, _ = _npy_header(fh, path.name, "npz")
                raise ParameterError(path.name, shape, "is a single array, not an .npz archive of arrays x, y, z")
        _check_zip_members(path)
        try:
            with zipfile.ZipFile(path) as zf:
                infos = {info.filename: info for info in zf.infolist()}
                names = sorted(n[:-4] if n.endswith(".npy") else n for n in infos)
                missing = sorted({"x", "y", "z"} - set(names))
                if missing:
                    raise ParameterError(path.name, names, f"must hold arrays x, y, z (missing {missing})")
                keys = ("x", "y", "z", "mu") if "mu" in names else ("x", "y", "z")
                total = 0
                for name in keys:
                    info = infos.get(f"{name}.npy") or infos[name]
                    total += info.file_size
                    _check_member(path.name, info, total)
                    with zf.open(info) as member:
                        shape, dtype = _npy_header(member, path.name, "npz")
                    cells = math.prod(shape)
                    if dtype.kind not in "iuf":
                        raise ParameterError(path.name, "npz", f"cannot be read without pickle ({name} has dtype {dtype})")
                    if cells > limits.MAX_HEIGHTMAP_CELLS or cells * dtype.itemsize > info.file_size:
                        raise ParameterError(
                            f"{path.name}:{name}", shape,
                            _too_many_cells(cells) if cells > limits.MAX_HEIGHTMAP_CELLS
                            else f"needs {cells * dtype.itemsize} bytes but the member holds {info.file_size}",
                        )
                arrays = {}
                for name in keys:
                    with zf.open(infos.get(f"{name}.npy") or infos[name]) as member:
                        arrays[name] = np.lib.format.read_array(member, allow_pickle=False)
        except (ValueError, zipfile.BadZipFile, NotImplementedError, EOFError, OSError, zlib.error) as err:
            if isinstance(err, ParameterError):
                raise
            raise ParameterError(path.name, "npz", f"cannot be read without pickle ({err})") from None
        if "mu" not in arrays:
            return cls(arrays["x"], arrays["y"], arrays["z"], source=path.name)
        mu = arrays["mu"]
        return cls(arrays["x"], arrays["y"], arrays["z"], source=path.name, mu=float(mu) if mu.ndim == 0 else mu)

    @classmethod
    def _from_csv(cls, path: Path) -> "Heightmap":
        columns = (array("d"), array("d"), array("d"))  # 8 bytes a value, not a Python float each
        try:
            with path.open(newline="", encoding="utf-8") as fh:
                reader = csv.DictReader(fh)
                if reader.fieldnames is None or not {"x", "y", "z"} <= set(reader.fieldnames):
                    raise ParameterError(path.name, reader.fieldnames, "must have columns x, y, z")
                for line, row in enumerate(reader, start=2):
                    try:
                        values = (float(row["x"]), float(row["y"]), float(row["z"]))
                    except (TypeError, ValueError):
                        raise ParameterError(f"{path.name}:{line}", row, "must hold three numbers") from None
                    if not all(math.isfinite(v) for v in values):
                        raise ParameterError(f"{path.name}:{line}", row, "must be finite [m]")
                    for column, v in zip(columns, values):
                        column.append(v)
        except UnicodeDecodeError as err:
            raise ParameterError(path.name, "csv", f"is not UTF-8 text ({err})") from None
        except csv.Error as err:
            raise ParameterError(path.name, "csv", f"is not a valid CSV file ({err})") from None
        if not len(columns[0]):
            raise ParameterError(path.name, 0, "rows: must hold a grid of at least 2 x 2 points")
        data = np.column_stack([np.frombuffer(c, dtype=float) for c in columns])
        xs, ys = np.unique(data[:, 0]), np.unique(data[:, 1])
        if len(data) != xs.size * ys.size:
            raise ParameterError(path.name, len(data), f"rows must form a full {xs.size} x {ys.size} grid")
        z = np.full((xs.size, ys.size), np.nan)
        z[np.searchsorted(xs, data[:, 0]), np.searchsorted(ys, data[:, 1])] = data[:, 2]
        if np.isnan(z).any():
            raise ParameterError(path.name, "duplicate points", "rows must form a full grid")
        return cls(xs, ys, z, source=path.name)

    def _locate(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        out = (x < self.x[0]) | (x > self.x[-1]) | (y < self.y[0]) | (y > self.y[-1]) | ~np.isfinite(x + y)
        if np.any(out):
            k = np.flatnonzero(out.ravel())[0]
            raise TerrainOutOfBounds(
                f"({x.ravel()[k]:.6g}, {y.ravel()[k]:.6g}) m is outside the {self.source} extent "
                f"x in [{self.x[0]}, {self.x[-1]}], y in [{self.y[0]}, {self.y[-1]}]"
            )
        i = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, self.x.size - 2)
        j = np.clip(np.searchsorted(self.y, y, side="right") - 1, 0, self.y.size - 2)
        dx = self.x[i + 1] - self.x[i]
        dy = self.y[j + 1] - self.y[j]
        return i, j, (x - self.x[i]) / dx, (y - self.y[j]) / dy, dx, dy

    def height(self, x, y):
        i, j, u, w, _, _ = self._locate(x, y)
        z = self.z
        return (1 - u) * (1 - w) * z[i, j] + u * (1 - w) * z[i + 1, j] + (1 - u) * w * z[i, j + 1] + u * w * z[i + 1, j + 1]

    def gradient(self, x, y):
        i, j, u, w, dx, dy = self._locate(x, y)
        z = self.z
        hx = ((1 - w) * (z[i + 1, j] - z[i, j]) + w * (z[i + 1, j + 1] - z[i, j + 1])) / dx
        hy = ((1 - u) * (z[i, j + 1] - z[i, j]) + u * (z[i + 1, j + 1] - z[i + 1, j])) / dy
        return hx, hy


def _too_many_cells(cells: int) -> str:
    return (
        f"has {cells} grid cells, more than {limits.MAX_HEIGHTMAP_CELLS} (swmr.limits.MAX_HEIGHTMAP_CELLS: "
        f"{8 * limits.MAX_HEIGHTMAP_CELLS // 10**6} MB of heights at float64)"
    )


def _npy_header(fh, name: str, kind: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from the header of the ``.npy`` data at ``fh``'s position (nothing else read)."""
    try:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
        else:
            raise ValueError(f"unsupported .npy format version {version}")
    except (ValueError, EOFError, OSError) as err:
        raise ParameterError(name, kind, f"has no valid .npy header ({err})") from None
    if dtype.hasobject:
        raise ParameterError(name, kind, f"cannot be read without pickle (its dtype is {dtype})")
    return shape, dtype


def _check_zip_members(path: Path) -> None:
    """Refuse an archive whose end-of-central-directory record counts too many members,
    before :mod:`zipfile` reads the directory into memory."""
    size = path.stat().st_size
    with path.open("rb") as fh:
        fh.seek(max(0, size - (22 + 65535)))  # the record (22 bytes) and at most a 64 kB comment
        tail = fh.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) < at + 22:
        raise ParameterError(path.name, "npz", "is not an .npz archive (no zip directory: truncated, or not a zip file)")
    entries = struct.unpack("<H", tail[at + 10: at + 12])[0]
    if entries > limits.MAX_NPZ_MEMBERS:  # 0xFFFF: a ZIP64 directory, far more than a heightmap needs
        raise ParameterError(
            path.name, f"{entries} members" if entries != 0xFFFF else "ZIP64 directory",
            f"is not a heightmap: at most {limits.MAX_NPZ_MEMBERS} members (swmr.limits.MAX_NPZ_MEMBERS)",
        )


def _check_member(name: str, info: zipfile.ZipInfo, total: int) -> None:
    """Refuse a member whose decompressed size or compression ratio (from the zip directory)
    is over the limits, before it is decompressed."""
    where = f"{name}:{info.filename}"
    if info.file_size > limits.MAX_HEIGHTMAP_ARRAY_BYTES + 4096:  # + the .npy header
        raise ParameterError(
            where, f"{info.file_size} bytes decompressed",
            f"is larger than {limits.MAX_HEIGHTMAP_ARRAY_BYTES} bytes (swmr.limits.MAX_HEIGHTMAP_ARRAY_BYTES)",
        )
    if total > limits.MAX_HEIGHTMAP_FILE_BYTES:
        raise ParameterError(
            where, f"{total} bytes decompressed in all",
            f"is larger than {limits.MAX_HEIGHTMAP_FILE_BYTES} bytes (swmr.limits.MAX_HEIGHTMAP_FILE_BYTES)",
        )
    if info.file_size > limits.MAX_NPZ_COMPRESSION_RATIO * max(info.compress_size, 1):
        raise ParameterError(
            where, f"{info.file_size} bytes from {info.compress_size}",
            f"decompresses more than {limits.MAX_NPZ_COMPRESSION_RATIO}:1 (swmr.limits.MAX_NPZ_COMPRESSION_RATIO): "
            "a zip bomb, or a directory that lies",
        )


def __getattr__(name: str):
    """``swmr.terrain.ISO8608Road``: the random road of :mod:`swmr.iso8608` (a Heightmap, so
    imported lazily: that module imports this one)."""
    if name == "ISO8608Road":
        from swmr.iso8608 import ISO8608Road

        return ISO8608Road
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
