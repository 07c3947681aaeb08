"""Ground surfaces: height ``z = h(x, y)`` in the world frame and its normal.

Every terrain is vectorized: ``height(x, y)`` takes arrays of equal shape (or
scalars) in [m] and returns heights of that shape in [m]; ``gradient`` returns
``(dh/dx, dh/dy)`` [-]; ``normal`` returns unit normals, shape ``(..., 3)``.

- :class:`Flat`: a level plane.
- :class:`PaperTerrain`: the paper's Fig. 6, one profile per track (right: y < 0,
  left: y > 0), each flat, then a quintic rise, then a harmonic (cosine) wave.
- :class:`Heightmap`: a grid with bilinear interpolation, from arrays or a file.
- :class:`Bump`: one smooth bump across (part of) the path, to throw a wheel.
"""

from __future__ import annotations

import csv
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from swmr.errors import ParameterError, SwmrError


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


class _Surface:
    """Shared ``normal`` from ``gradient``, and the simulation's combined query."""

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
    """A level plane at ``level`` [m]."""

    level: float = 0.0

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
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ParameterError(name, value, "must be finite [m]")
        for name in ("quintic_length", "wavelength"):
            if getattr(self, name) <= 0:
                raise ParameterError(name, getattr(self, name), "must be > 0 [m]")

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
    """

    right: TrackProfile = field(default_factory=lambda: TrackProfile(rise=0.24))
    left: TrackProfile = field(default_factory=lambda: TrackProfile(rise=0.16))
    blend: float = 2.0

    def __post_init__(self):
        if not (math.isfinite(self.blend) and self.blend > 0):
            raise ParameterError("blend", self.blend, "must be > 0 [m]")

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
    """

    start: float = 5.0
    length: float = 1.0
    bump_height: float = 0.3
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self):
        for name in ("start", "length", "bump_height"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(name, getattr(self, name), "must be finite [m]")
        if self.length <= 0:
            raise ParameterError("length", self.length, "must be > 0 [m]")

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


class Heightmap(_Surface):
    """A grid of heights with bilinear interpolation.

    Args:
        x: Strictly increasing grid coordinates along x, shape ``(nx,)``, [m].
        y: Strictly increasing grid coordinates along y, shape ``(ny,)``, [m].
        z: Heights, shape ``(nx, ny)``: ``z[i, j]`` at ``(x[i], y[j])``, [m].

    Raises:
        ParameterError: On NaN/inf, non-increasing axes or mismatched shapes.
        TerrainOutOfBounds: When queried outside ``[x[0], x[-1]] x [y[0], y[-1]]``.
    """

    def __init__(self, x, y, z, *, source: str = "heightmap"):
        self.source = source
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        z = np.asarray(z, dtype=float)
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

    @classmethod
    def load(cls, path: str | Path) -> "Heightmap":
        """Read a heightmap from a file.

        - ``.npz``: arrays ``x``, ``y``, ``z``, as written by ``numpy.savez(path, x=x, y=y, z=z)``;
        - ``.npy``: one plain 2-D array laid out like a spreadsheet: ``a[1:, 0]`` is x,
          ``a[0, 1:]`` is y, ``a[1:, 1:]`` is z (``a[0, 0]`` is ignored);
        - ``.csv``: columns x, y, z, one row per grid point, a full grid.

        Nothing is unpickled: a data file cannot run code.

        Raises:
            ParameterError: On another suffix, a file numpy cannot read without
                pickle, missing arrays or columns, or bad values (see the class).
            FileNotFoundError: If ``path`` does not exist.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".npz":
            return cls._from_npz(path)
        if suffix == ".npy":
            try:
                grid = np.load(path, allow_pickle=False)
            except ValueError as err:  # e.g. a pickled object
                raise ParameterError(path.name, "npy", f"cannot be read without pickle ({err})") from None
            if grid.ndim != 2 or min(grid.shape) < 3 or not np.issubdtype(grid.dtype, np.number):
                raise ParameterError(
                    path.name, (grid.shape, str(grid.dtype)),
                    "must be a numeric 2-D array: a[1:, 0] = x, a[0, 1:] = y, a[1:, 1:] = z",
                )
            return cls(grid[1:, 0], grid[0, 1:], grid[1:, 1:], source=path.name)
        if suffix == ".csv":
            return cls._from_csv(path)
        raise ParameterError(str(path), path.suffix, "must be a .csv, .npy or .npz file")

    @classmethod
    def _from_npz(cls, path: Path) -> "Heightmap":
        try:
            data = np.load(path, allow_pickle=False)
            arrays = None
            if hasattr(data, "files"):  # an archive, not a single array
                with data:
                    arrays = {name: data[name] for name in data.files}
        except (ValueError, zipfile.BadZipFile) as err:  # e.g. pickled content
            raise ParameterError(path.name, "npz", f"cannot be read without pickle ({err})") from None
        if arrays is None:
            raise ParameterError(path.name, data.shape, "is a single array, not an .npz archive of arrays x, y, z")
        missing = sorted({"x", "y", "z"} - set(arrays))
        if missing:
            raise ParameterError(path.name, sorted(arrays), f"must hold arrays x, y, z (missing {missing})")
        return cls(arrays["x"], arrays["y"], arrays["z"], source=path.name)

    @classmethod
    def _from_csv(cls, path: Path) -> "Heightmap":
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames is None or not {"x", "y", "z"} <= set(reader.fieldnames):
                raise ParameterError(path.name, reader.fieldnames, "must have columns x, y, z")
            rows = []
            for line, row in enumerate(reader, start=2):
                try:
                    rows.append((float(row["x"]), float(row["y"]), float(row["z"])))
                except (TypeError, ValueError):
                    raise ParameterError(f"{path.name}:{line}", row, "must hold three numbers") from None
                if not all(math.isfinite(v) for v in rows[-1]):
                    raise ParameterError(f"{path.name}:{line}", row, "must be finite [m]")
        data = np.array(rows)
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
