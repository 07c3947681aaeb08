"""What the viewer draws besides the robot: the ground meshes (a band under the whole robot, or a
heightmap's own grid as a surface), force-arrow scales and poses, the arms' tip trails, and the
ground rebuilt from a saved result."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from swmr.channels import tip_poses
from swmr.errors import ParameterError
from swmr.model import Robot, build_robot
from swmr.terrain import Heightmap, Terrain

_GROUND_RGB = ((0.78, 0.76, 0.68), (0.62, 0.60, 0.53))  # stripes 1 m apart in x, to see the motion

GROUND_MARGIN = 1.0
"""[m] the ground band reaches this far beyond the robot's horizontal reach on each side."""
MAX_SURFACE_VERTICES = 250_000
"""A heightmap surface keeps every grid point up to this many vertices (about 9 MB of page); a denser
grid is drawn on every k-th line along x and y (still on grid points)."""


def ground_halfwidth(robot: Robot) -> float:
    """Half the width [m] of the ground band under the robot: the robot's horizontal reach from the
    base CM plus :data:`GROUND_MARGIN`, so that the band covers the whole robot at any heading.

    The reach is the largest horizontal distance from the base CM of a base-box corner, a wheel's
    outer edge (centre + half the tire width across) or any frame of the robot at home (the arms'
    joints and tips).
    """
    params = robot.params
    sx, sy, _ = params.base.size
    reach = math.hypot(sx / 2.0, sy / 2.0)
    half_tire = params.wheel.width / 2.0
    for p in params.wheel.positions:
        reach = max(reach, math.hypot(p[0], abs(p[1]) + half_tire))
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.home_configuration())
    for placement in data.oMf:
        reach = max(reach, float(np.hypot(*placement.translation[:2])))
    return reach + GROUND_MARGIN


def heightmap_surface(heightmap: Heightmap, x_range: tuple[float, float], y_range: tuple[float, float], *,
                      max_vertices: int = MAX_SURFACE_VERTICES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A heightmap's own grid as a triangle mesh over a rectangle: vertices at its grid points.

    Every grid point with ``x`` in ``x_range`` and ``y`` in ``y_range`` [m] (and the grid lines just
    outside them, so that the surface covers the whole rectangle where the grid does) is a vertex at
    its height ``z[i, j]``; each grid cell is two triangles. Above ``max_vertices`` points, every k-th
    grid line is kept (the same k along x and y, the last line always).

    Returns:
        ``(vertices (n, 3) [m] world, faces (m, 3) vertex indices, colours (n, 3) RGB in [0, 1])``,
        coloured in 1 m stripes along x as :func:`terrain_strip`.

    Raises:
        ParameterError: When the rectangle does not overlap the grid.
    """
    (x0, x1), (y0, y1) = x_range, y_range
    xs, ys = heightmap.x, heightmap.y
    if not (x1 > x0 and y1 > y0) or x1 < xs[0] or x0 > xs[-1] or y1 < ys[0] or y0 > ys[-1]:
        raise ParameterError("heightmap surface", (x_range, y_range),
                             f"must be a rectangle overlapping the grid x in [{xs[0]}, {xs[-1]}], y in [{ys[0]}, {ys[-1]}]")

    def lines(axis, lo, hi):
        first = max(0, int(np.searchsorted(axis, lo, side="right")) - 1)
        last = min(axis.size - 1, int(np.searchsorted(axis, hi, side="left")))
        return first, last

    (i0, i1), (j0, j1) = lines(xs, x0, x1), lines(ys, y0, y1)
    n = (i1 - i0 + 1) * (j1 - j0 + 1)
    step = max(1, int(math.ceil(math.sqrt(n / max_vertices))))
    ii = np.unique(np.append(np.arange(i0, i1 + 1, step), i1))
    jj = np.unique(np.append(np.arange(j0, j1 + 1, step), j1))
    X, Y = np.meshgrid(xs[ii], ys[jj], indexing="ij")
    Z = heightmap.z[np.ix_(ii, jj)]
    vertices = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    faces = _grid_faces(ii.size, jj.size)
    colors = np.asarray(_GROUND_RGB)[(np.floor(X) % 2).astype(int).reshape(-1)]
    return vertices, faces, colors


def _grid_faces(nx: int, ny: int) -> np.ndarray:
    """Two triangles per cell of an ``nx`` by ``ny`` grid of vertices numbered ``i * ny + j``."""
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    a = (i * ny + j).ravel()
    b, c, d = a + ny, a + ny + 1, a + 1
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def tip_trail(robot: Robot, qs: np.ndarray, arm: str, table=None) -> np.ndarray:
    """The world positions [m], shape ``(len(qs), 3)``, of an arm's tip frame (``<arm>_tip``, or a
    URDF arm's tip link: :attr:`swmr.model.ArmRef.tip_frame_id`) at the configurations ``qs``.

    Args:
        robot: The robot.
        qs: Configurations ``(n, nq)``.
        arm: The arm's name.
        table: The result table's rows of those samples (a DataFrame of ``n`` rows, e.g.
            ``result.df.iloc[rows]``) or None. Its recorded ``<arm>_tip_x``, ``_y``, ``_z`` columns are
            the positions when it has them; otherwise they are computed as the recorder does
            (:func:`swmr.channels.tip_poses` on ``qs``). A row that is not finite (a diverged run's
            last sample) is NaN.
    """
    if arm not in robot.arms:
        raise ParameterError("arm", arm, f"must be one of the robot's arms {list(robot.arms)}")
    columns = [f"{arm}_tip_{c}" for c in "xyz"]
    if table is not None and all(c in table.columns for c in columns):
        if len(table) != len(qs):
            raise ParameterError("table", len(table), f"must have one row per configuration ({len(qs)})")
        return table[columns].to_numpy(dtype=float)
    return tip_poses(robot, np.asarray(qs, dtype=float))[arm][0]


def terrain_strip(terrain: Terrain, x_range: tuple[float, float], y_range: tuple[float, float], *,
                  dx: float = 0.1, ny: int = 7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A triangle mesh of the ground over a rectangle, sampled from ``terrain.height``.

    Args:
        terrain: The ground.
        x_range: ``(x0, x1)`` [m], world.
        y_range: ``(y0, y1)`` [m], world.
        dx: Sample spacing along x [m].
        ny: Samples across y.

    Returns:
        ``(vertices (n, 3) [m] world, faces (m, 3) vertex indices, colours (n, 3) RGB in [0, 1])``;
        the colour alternates in 1 m stripes along x, so motion over flat ground shows.
    """
    (x0, x1), (y0, y1) = x_range, y_range
    if not (x1 > x0 and y1 > y0 and dx > 0 and ny >= 2):
        raise ParameterError("terrain mesh", (x_range, y_range, dx, ny), "needs x1 > x0, y1 > y0, dx > 0, ny >= 2")
    xs = np.linspace(x0, x1, max(2, int(math.ceil((x1 - x0) / dx)) + 1))
    ys = np.linspace(y0, y1, ny)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = np.asarray(terrain.height(X, Y), dtype=float)
    vertices = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    faces = _grid_faces(xs.size, ny)
    stripe = (np.floor(X) % 2).astype(int).reshape(-1)
    colors = np.asarray(_GROUND_RGB)[stripe]
    return vertices, faces, colors


def _nice(x: float) -> float:
    """``x`` rounded up to 1, 2 or 5 times a power of ten."""
    if not (x > 0 and math.isfinite(x)):
        return 1.0
    p = 10.0 ** math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if x <= m * p * (1 + 1e-9):
            return m * p
    return 10.0 * p


@dataclass(frozen=True)
class ForceScales:
    """How long the force arrows are.

    Attributes:
        tire: Newtons per metre of a tire-force arrow, [N/m].
        arm: Newtons per metre of an arm interaction-force arrow, [N/m].
    """

    tire: float
    arm: float

    @classmethod
    def for_result(cls, result, robot: Robot) -> "ForceScales":
        """Tire: a wheel's static share of the weight draws 1.5 m; arm: the largest ``|f1|`` of
        the result draws 3 m; both rounded up to 1, 2 or 5 x 10^k N/m."""
        weight = robot.total_mass * robot.params.gravity
        peak = 0.0
        for arm in robot.arms:
            cols = [f"{arm}_f1_{c}" for c in "xyz"]
            if all(c in result.df for c in cols):
                peak = max(peak, float(np.max(np.linalg.norm(result.df[cols].to_numpy(), axis=1))))
        return cls(tire=_nice(weight / 4 / 1.5), arm=_nice(peak / 3.0) if peak > 0 else 1e4)

    def legend(self) -> str:
        return (
            f"green arrows: ground force on each wheel (at its contact point), 1 m = {self.tire / 1e3:g} kN\n"
            f"pink arrows: force of the base on each arm's first link, at joint 1, 1 m = {self.arm / 1e3:g} kN"
        )


def arrow_pose(origin: np.ndarray, vector: np.ndarray) -> tuple[np.ndarray, float]:
    """Placement (4 x 4, the y axis along ``vector``) and length [m] of an arrow."""
    length = float(np.linalg.norm(vector))
    T = np.eye(4)
    T[:3, 3] = origin
    if length > 1e-9:
        T[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), vector / length).matrix()
    return T, length


MARGIN_GREEN = 1.0
"""A support-moment margin at or above this [-] is drawn green (1: the CM midway between the edge and
the opposite one, as at rest on level ground); 0, the onset of tip-over, and below is red."""
MARGIN_LEVELS = 11
"""The critical edge is drawn in one of this many colours, from red (margin <= 0) to green (>= MARGIN_GREEN)."""


def margin_level(margin: float) -> int | None:
    """The colour level (0 red ... MARGIN_LEVELS - 1 green) of a support-moment margin [-]; None for
    NaN (fewer than three wheels on the ground: no polygon, no critical edge)."""
    if not math.isfinite(margin):
        return None if math.isnan(margin) else (MARGIN_LEVELS - 1 if margin > 0 else 0)
    u = min(max(margin / MARGIN_GREEN, 0.0), 1.0)
    return int(round(u * (MARGIN_LEVELS - 1)))


def margin_rgb(level: int) -> tuple[float, float, float]:
    """RGB in [0, 1] of a colour level: red (0), through yellow, to green (MARGIN_LEVELS - 1)."""
    u = level / (MARGIN_LEVELS - 1)
    return (min(1.0, 2.0 * (1.0 - u)), 0.8 * min(1.0, 2.0 * u), 0.0)


def support_segments(polygon, margin: float, edge: str, lift: float = 0.02) -> dict[str, tuple | None]:
    """What the viewer draws of a support polygon: segment name -> ``(origin, vector)`` [m] world, or
    None (hidden).

    ``edge0`` ... ``edge3``: the polygon's edges in order (hidden beyond its number of edges);
    ``critical/level<L>``: the critical edge ``edge`` in colour level L = :func:`margin_level` of
    ``margin``, the other levels hidden (all hidden when the margin is undefined). Drawn ``lift``
    [m] above the contact points, so that the ground mesh does not hide them.

    Args:
        polygon: A :class:`swmr.stability.SupportPolygon`.
        margin: The support-moment margin [-] (``stab_margin``).
        edge: Its edge (``stab_edge``), e.g. ``"BR-FR"``; ``""`` when undefined.
    """
    up = np.array([0.0, 0.0, lift])
    k = len(polygon.edges)
    ends = {name: (polygon.points[i] + up, polygon.points[(i + 1) % k] - polygon.points[i])
            for i, name in enumerate(polygon.edges)}
    out: dict[str, tuple | None] = {f"edge{i}": ends[polygon.edges[i]] if i < k else None for i in range(4)}
    level = margin_level(margin) if edge in ends else None
    for lv in range(MARGIN_LEVELS):
        out[f"critical/level{lv}"] = ends[edge] if lv == level else None
    return out


def heightmap_from_result(result, robot: Robot | None = None, *, margin: float = 20.0):
    """The ground a saved result drove over, rebuilt from its ``terrain_<W>`` columns.

    A result does not store its terrain; its table holds the ground height under
    each wheel centre at every sample. This puts each sample at the wheel
    centre's world x (forward kinematics of ``result.q``) and builds a
    :class:`~swmr.terrain.Heightmap`: along each track (the wheels of one side
    share a y), the recorded heights sorted by x, linearly interpolated; across
    each track constant over +-1 m (less if the tracks are closer); between the
    tracks linear; before the first and after the last sample constant over
    ``margin`` [m]. Exact under the wheel centres, an approximation elsewhere.

    Args:
        result: A :class:`~swmr.result.Result` with the ``terrain_<W>`` columns.
        robot: Its robot (built from ``result.params`` when None).
        margin: Flat extension before and after the recorded x range, [m].
    """
    from swmr.terrain import Heightmap

    robot = robot if robot is not None else build_robot(result.params)
    model, data = robot.model, robot.model.createData()
    xy = {w: np.empty((len(result.t), 2)) for w in robot.wheels}
    for i, q in enumerate(result.q):
        pin.framesForwardKinematics(model, data, q)
        for w, ref in robot.wheels.items():
            xy[w][i] = data.oMf[ref.frame_id].translation[:2]
    tracks: dict[float, list[str]] = {}
    for w in robot.wheels:
        if f"terrain_{w}" not in result.df:
            raise ParameterError("result.df", f"terrain_{w}", "is missing: cannot rebuild the terrain")
        y = round(float(robot.params.wheel.position(w)[1]), 6)
        tracks.setdefault(y, []).append(w)
    x_all = np.concatenate([xy[w][:, 0] for w in robot.wheels])
    grid_x = np.unique(np.concatenate([x_all, [x_all.min() - margin, x_all.max() + margin]]))
    profiles = []
    for y, wheels in sorted(tracks.items()):
        x = np.concatenate([xy[w][:, 0] for w in wheels])
        z = np.concatenate([result.df[f"terrain_{w}"].to_numpy(float) for w in wheels])
        order = np.argsort(x, kind="stable")
        profiles.append((y, np.interp(grid_x, x[order], z[order])))
    ys = [y for y, _ in profiles]
    half = 1.0 if len(ys) < 2 else min(1.0, 0.45 * float(np.min(np.diff(ys))))
    grid_y, columns = [], []
    for y, z in profiles:
        grid_y += [y - half, y + half]
        columns += [z, z]
    return Heightmap(grid_x, np.array(grid_y), np.stack(columns, axis=1), source="recorded terrain_<W> columns")
