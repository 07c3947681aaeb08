"""The :class:`Viewer`: the robot, the ground and a simulation in meshcat (see :mod:`swmr.viz`)."""

import contextlib
import enum
import io
import logging
import math
import os
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from swmr.errors import ParameterError, ViewerError
from swmr.model import Robot, build_robot
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.terrain import Heightmap, Terrain
from swmr.viz.page import CLOCK_PATH, SceneRecorder, scene_html
from swmr.viz.scene import (
    MARGIN_LEVELS,
    ForceScales,
    arrow_pose,
    ground_halfwidth,
    heightmap_surface,
    margin_rgb,
    support_segments,
    terrain_strip,
    tip_trail,
)
from swmr.viz.server import MeshcatServer

log = logging.getLogger(__name__)

BASE_RGBA = (0.85, 0.55, 0.10, 1.0)  # the URDF's "base" material (swmr.model)
ARM_RGBA = (0.20, 0.40, 0.80, 1.0)  # the URDF's "arm" material
TIRE_ARROW_RGB = (0.10, 0.70, 0.20)
ARM_ARROW_RGB = (0.85, 0.10, 0.45)
SUPPORT_RGB = (0.35, 0.35, 0.35)  # the support polygon's edges
SUPPORT_RADIUS, CRITICAL_RADIUS = 0.03, 0.07  # [m] of the polygon's bars and of the critical edge's
CAMERA_OFFSET = (-10.0, -13.0, 6.0)  # [m] camera position from the base CM, world frame
FRAME_RATE = 30.0  # [1/s] at most this many animation frames per simulated second
TRAIL_RGB = ((0.55, 0.10, 0.75), (0.05, 0.60, 0.70), (0.80, 0.35, 0.05), (0.30, 0.30, 0.30))  # per arm, in turn
GROUND_DY = 0.2  # [m] lateral sample spacing of the ground band (terrains other than a heightmap)


class ViewerMode(enum.Enum):
    """Where the meshcat commands go."""

    OFFLINE = "offline"  # kept in memory, written as a self-contained HTML page
    SERVER = "server"  # a local meshcat server (127.0.0.1) for a live browser view


class Viewer:
    """The robot, the terrain and a simulation result in meshcat.

    The ground: a :class:`~swmr.terrain.Heightmap` (an ISO 8608 road included) is drawn as a
    triangulated surface on its own grid points over the area driven; any other terrain as a
    band sampled from its height, across the whole robot (its reach plus a margin,
    :func:`~swmr.viz.scene.ground_halfwidth`, either side of the base's path).

    Args:
        robot: A built :class:`~swmr.model.Robot`, or its parameters.
        terrain: The ground to draw under the robot; None draws none.
        mode: :attr:`ViewerMode.OFFLINE` (default: in memory, for HTML pages and notebooks)
            or :attr:`ViewerMode.SERVER` (a live meshcat server on 127.0.0.1).
        forces: Draw the force arrows when a result is shown.
        support: Draw the support polygon and its critical edge when a result with the stability
            columns is shown.
        trails: Draw the trail of each arm's tip (a line through its world positions at the
            animation frames, by forward kinematics of the recorded ``q``) when a result is shown.

    Use as a context manager, or call :meth:`close`, to stop a server.
    """

    def __init__(self, robot: Robot | RobotParams, terrain: Terrain | None = None, *,
                 mode: ViewerMode = ViewerMode.OFFLINE, forces: bool = True, support: bool = True,
                 trails: bool = False):
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot if isinstance(robot, Robot) else build_robot(robot)
        self.terrain = terrain
        self.mode = ViewerMode(mode)
        self.forces = forces
        self.support = support
        self.trails = trails
        self.scales: ForceScales | None = None
        self._terrain_area: tuple[float, float, float, float] | None = None  # x0, x1, y0, y1 [m] drawn
        self._arrows: list[str] = []
        self._support = False  # the result has the stability columns: the polygon is drawn
        self._legend = ""
        self.server: MeshcatServer | None = None
        if self.mode is ViewerMode.SERVER:
            self.server = MeshcatServer()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                self.vis = meshcat.Visualizer(zmq_url=self.server.zmq_url)
        else:
            self.vis = meshcat.Visualizer(window=SceneRecorder())
        visual_model = pin.buildGeomFromUrdfString(self.robot.model, self.robot.urdf_xml, pin.GeometryType.VISUAL)
        self._viz = MeshcatVisualizer(self.robot.model, None, visual_model)
        self._viz.initViewer(viewer=self.vis)
        self._viz.loadViewerModel(rootNodeName="robot")
        self._camera_offset(CAMERA_OFFSET)
        if terrain is not None:  # the terrain is the ground: meshcat's grid at z = 0 would cut through it
            self.vis["/Grid"].set_property("visible", False)

    # -- life cycle

    @property
    def url(self) -> str | None:
        """The page of the live view (``SERVER`` mode), else None."""
        return self.server.web_url if self.server is not None else None

    def close(self) -> None:
        """Stop the meshcat server, if any."""
        if self.server is not None:
            with contextlib.suppress(Exception):
                self.vis.window.zmq_socket.close(linger=0)
            self.server.close()

    def __enter__(self) -> "Viewer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- scene

    def _camera_offset(self, offset) -> None:
        ox, oy, oz = offset
        # the camera sits in meshcat's y-up frame "rotated" (x, y, z) -> world (x, -z, y)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [ox, oz, -oy])

    def draw_terrain(self, x_range: tuple[float, float], y_range: tuple[float, float] | None = None, *,
                     dx: float = 0.1) -> None:
        """Draw the ground over ``x_range`` x ``y_range`` [m] (world; ``y_range`` None: the robot's
        width either side of y = 0, :func:`~swmr.viz.scene.ground_halfwidth`).

        A :class:`~swmr.terrain.Heightmap` is drawn on its own grid points (node ``terrain/heightmap``,
        clipped to its grid), any other terrain as a band sampled every ``dx`` along x and
        :data:`GROUND_DY` across (node ``terrain/ground``).
        """
        import meshcat.geometry as mg

        if self.terrain is None:
            return
        if y_range is None:
            half = ground_halfwidth(self.robot)
            y_range = (-half, half)
        x_range, y_range = self._clip_to_terrain(x_range, y_range)
        self.vis["terrain"].delete()
        if isinstance(self.terrain, Heightmap):
            v, f, c = heightmap_surface(self.terrain, x_range, y_range)
            name = "terrain/heightmap"
        else:
            ny = max(2, int(math.ceil((y_range[1] - y_range[0]) / GROUND_DY)) + 1)
            v, f, c = terrain_strip(self.terrain, x_range, y_range, dx=dx, ny=ny)
            name = "terrain/ground"
        self.vis[name].set_object(mg.TriangularMeshGeometry(v, f, color=c), mg.MeshLambertMaterial(vertexColors=True))
        self._terrain_area = (*x_range, *y_range)

    def _clip_to_terrain(self, x_range, y_range):
        (x0, x1), (y0, y1) = x_range, y_range
        if isinstance(self.terrain, Heightmap):  # a finite extent
            xs, ys = self.terrain.x, self.terrain.y
            x0, x1 = max(x0, float(xs[0])), min(x1, float(xs[-1]))
            y0, y1 = max(y0, float(ys[0])), min(y1, float(ys[-1]))
        return (x0, x1), (y0, y1)

    def _ensure_terrain(self, x_lo: float, x_hi: float, y_lo: float, y_hi: float, margin: float = 15.0) -> None:
        """Draw the ground anew unless what is drawn covers the base positions x in [x_lo, x_hi], y in
        [y_lo, y_hi] [m] with 5 m to spare along x and the robot's width across."""
        if self.terrain is None:
            return
        half = ground_halfwidth(self.robot)
        (nx0, nx1), (ny0, ny1) = self._clip_to_terrain((x_lo - 5.0, x_hi + 5.0), (y_lo - half, y_hi + half))
        have = self._terrain_area
        if have is None or nx0 < have[0] or nx1 > have[1] or ny0 < have[2] or ny1 > have[3]:
            self.draw_terrain((x_lo - margin, x_hi + margin), (y_lo - half, y_hi + half))

    def _setup_arrows(self, result) -> None:
        import meshcat.geometry as mg

        self.vis["forces"].delete()
        self._arrows = []
        if not self.forces:
            self._legend = ""
            return
        self.scales = ForceScales.for_result(result, self.robot)
        self._legend = self.scales.legend()
        specs = [(f"tire_{w}", TIRE_ARROW_RGB, 0.06) for w in WHEEL_NAMES if f"tire_force_{w}" in result.df]
        specs += [(f"{a}_f1", ARM_ARROW_RGB, 0.06) for a in self.robot.arms if f"{a}_f1_x" in result.df]
        for name, rgb, r in specs:
            color = int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)
            material = mg.MeshLambertMaterial(color=color)
            # unit shaft along y from 0 to 1, scaled along y by the length; head at the tip
            self.vis[f"forces/{name}/shaft/geom"].set_object(mg.Cylinder(1.0, r), material)
            self.vis[f"forces/{name}/shaft/geom"].set_transform(_translation((0.0, 0.5, 0.0)))
            self.vis[f"forces/{name}/head/geom"].set_object(
                mg.Cylinder(0.3, radiusTop=0.0, radiusBottom=2.5 * r), material
            )
            self.vis[f"forces/{name}/head/geom"].set_transform(_translation((0.0, 0.15, 0.0)))
            self._arrows.append(name)

    def _setup_support(self, result) -> None:
        import meshcat.geometry as mg

        self.vis["support"].delete()
        self._support = self.support and all(c in result.df for c in ("stab_margin", "stab_edge"))
        if not self._support:
            return
        bars = [(f"edge{i}", SUPPORT_RGB, SUPPORT_RADIUS) for i in range(4)]
        bars += [(f"critical/level{lv}", margin_rgb(lv), CRITICAL_RADIUS) for lv in range(MARGIN_LEVELS)]
        for name, rgb, r in bars:
            color = int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)
            # a unit bar along y from 0 to 1, scaled along y by the edge's length (as the arrow shafts)
            self.vis[f"support/{name}/geom"].set_object(mg.Cylinder(1.0, r), mg.MeshLambertMaterial(color=color))
            self.vis[f"support/{name}/geom"].set_transform(_translation((0.0, 0.5, 0.0)))
        line = ("grey bars: support polygon (wheels with load); thick bar: the edge of least support-moment "
                "margin, green (margin >= 1) to red (0: onset of tip-over)")
        self._legend = f"{self._legend}\n{line}" if self._legend else line

    def _support_segments(self, result, i: int) -> dict:
        """The support polygon's bars at sample ``i`` (:func:`swmr.viz.scene.support_segments`)."""
        from swmr.stability import support_polygon

        model, data = self.robot.model, self._viz.data
        pin.framesForwardKinematics(model, data, result.q[i])
        row = result.df.iloc[i]
        points = np.array([[*data.oMf[self.robot.wheels[w].frame_id].translation[:2], float(row[f"terrain_{w}"])]
                           for w in WHEEL_NAMES])
        loaded = np.array([float(row[f"tire_force_{w}"]) > 0.0 for w in WHEEL_NAMES])
        polygon = support_polygon(points, loaded)
        return support_segments(polygon, float(row["stab_margin"]), str(row["stab_edge"]))

    def _arrow_vectors(self, result, i: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Arrow origin and vector [m], world, per arrow name, at sample ``i``."""
        model, data = self.robot.model, self._viz.data
        pin.framesForwardKinematics(model, data, result.q[i])
        row = result.df.iloc[i]
        out = {}
        for w, ref in self.robot.wheels.items():
            name = f"tire_{w}"
            if name in self._arrows:
                if f"tire_Fx_{w}" in row:  # tire traction: the world force at the contact point
                    p = np.array([float(row[f"contact_{c}_{w}"]) for c in "xyz"])
                    f = np.array([float(row[f"tire_F{c}_{w}"]) for c in "xyz"])
                    out[name] = (p, f / self.scales.tire)
                    continue
                p = data.oMf[ref.frame_id].translation.copy()
                p[2] = float(row[f"terrain_{w}"])
                out[name] = (p, np.array([0.0, 0.0, float(row[f"tire_force_{w}"]) / self.scales.tire]))
        for a, ref in self.robot.arms.items():
            name = f"{a}_f1"
            if name in self._arrows:
                f = np.array([float(row[f"{a}_f1_{c}"]) for c in "xyz"])
                out[name] = (data.oMf[ref.mount_frame_id].translation.copy(), f / self.scales.arm)
        return out

    def _place(self, target, q: np.ndarray, arrows=None, *, animated: bool = False, support=None) -> None:
        """Robot at ``q``, camera on the base, arrows, support polygon; into ``target`` (the scene or an
        animation frame)."""
        self._viz.viewer = target
        try:
            self._viz.display(q)
        finally:
            self._viz.viewer = self.vis
        # meshcat's orbit camera always looks at the world origin: to follow the base, shift the
        # whole scene (the group /meshcat, robot + terrain + arrows) by minus its horizontal position
        target.set_transform(_translation((-q[0], -q[1], 0.0)))
        for name, (p, vec) in (arrows or {}).items():
            T, length = arrow_pose(p, vec)
            shown = length > 1e-3
            L = length if shown else 1e-6
            head = T.copy()
            head[:3, 3] = p + (vec if shown else 0.0)
            if animated:
                target[f"forces/{name}/shaft"].set_transform(T)
                target[f"forces/{name}/shaft"].set_property("scale", "vector3", [1.0, L, 1.0])
                target[f"forces/{name}/head"].set_transform(head)
                s = 1.0 if shown else 1e-6
                target[f"forces/{name}/head"].set_property("scale", "vector3", [s, s, s])
            else:
                target[f"forces/{name}/shaft"].set_transform(T @ np.diag([1.0, L, 1.0, 1.0]))
                s = 1.0 if shown else 1e-6
                target[f"forces/{name}/head"].set_transform(head @ np.diag([s, s, s, 1.0]))
        for name, seg in (support or {}).items():
            T, length = arrow_pose(*seg) if seg is not None else (np.eye(4), 0.0)
            scale = [1.0, length, 1.0] if seg is not None and length > 1e-6 else [1e-6, 1e-6, 1e-6]
            if animated:
                target[f"support/{name}"].set_transform(T)
                target[f"support/{name}"].set_property("scale", "vector3", scale)
            else:
                target[f"support/{name}"].set_transform(T @ np.diag([*scale, 1.0]))

    def show(self, q: np.ndarray) -> None:
        """Place the robot at configuration ``q`` (Pinocchio's layout, ``(nq,)``), camera on the base."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.model.nq,):
            raise ParameterError("q", q.shape, f"must have shape ({self.robot.model.nq},)")
        self._ensure_terrain(float(q[0]), float(q[0]), float(q[1]), float(q[1]))
        self._place(self.vis, q)

    def _frames(self, result) -> tuple[np.ndarray, float]:
        """Sample indices of the animation frames and the time between them [s]."""
        if len(result.t) == 0:
            raise ParameterError("result", "0 samples", "must hold at least one sample")
        if len(result.t) == 1:
            return np.array([0]), 1.0 / FRAME_RATE
        dt = float(np.median(np.diff(result.t)))
        stride = max(1, int(round(1.0 / (FRAME_RATE * dt))))
        idx = np.arange(0, len(result.t), stride)
        return idx, stride * dt

    def wait_for_browser(self) -> None:
        """Block until a browser has opened :attr:`url` (``SERVER`` mode)."""
        if self.server is None:
            raise ViewerError("wait_for_browser() needs ViewerMode.SERVER")
        self.vis.wait()

    def load(self, result) -> None:
        """Draw the terrain over the x range of ``result`` and set up its force arrows."""
        self._check_result(result)
        self._prepare(result)

    def _prepare(self, result) -> None:
        x, y = result.q[:, 0], result.q[:, 1]
        self._ensure_terrain(float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y)))
        self._setup_arrows(result)
        self._setup_support(result)
        self._setup_trails(result)

    def _setup_trails(self, result) -> None:
        """The line through each arm's tip positions at the animation frames (world, under ``/meshcat``
        so that it shifts with the scene as the camera follows the base): the recorded
        ``<arm>_tip_x/_y/_z`` columns (:func:`~swmr.viz.scene.tip_trail`), the rows that are not
        finite (a diverged run's last sample) left out."""
        import meshcat.geometry as mg

        self.vis["trails"].delete()
        if not self.trails:
            return
        idx, _ = self._frames(result)
        for k, arm in enumerate(self.robot.arms):
            points = tip_trail(self.robot, result.q[idx], arm, result.df.iloc[idx])
            points = points[np.all(np.isfinite(points), axis=1)]
            if not len(points):
                continue
            rgb = TRAIL_RGB[k % len(TRAIL_RGB)]
            color = int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)
            self.vis[f"trails/{arm}"].set_object(
                mg.Line(mg.PointsGeometry(points.T), mg.LineBasicMaterial(color=color, linewidth=2)))
        line = "lines: the trail of each arm's tip over the run"
        self._legend = f"{self._legend}\n{line}" if self._legend else line

    def animation(self, result, speed: float = 1.0):
        """Record ``result`` as a meshcat ``Animation`` (robot, arrows, camera), about 30 frames per
        simulated second, played at ``speed`` times real time; sets the clock of the timeline
        (:data:`~swmr.viz.page.CLOCK_PATH`: the first frame's simulated time ``swmr_t0`` [s] and
        ``swmr_rate`` = ``speed``, simulated seconds per second of animation)."""
        from meshcat.animation import Animation

        self._prepare(result)
        idx, frame_dt = self._frames(result)
        self.vis[CLOCK_PATH].set_property("swmr_t0", float(result.t[0]))
        self.vis[CLOCK_PATH].set_property("swmr_rate", float(speed))
        anim = Animation(default_framerate=speed / frame_dt)
        for k, i in enumerate(idx):
            frame = anim.at_frame(self.vis, k)
            arrows = self._arrow_vectors(result, i) if self._arrows else None
            support = self._support_segments(result, i) if self._support else None
            self._place(frame, result.q[i], arrows, animated=True, support=support)
        return anim

    def play(self, result, speed: float = 1.0, *, loop: bool = False) -> None:
        """Play ``result``.

        Both modes send the result to meshcat as an animation (:meth:`animation`), which the
        page's timeline (a scrubber and the simulated-time readout) and meshcat's own controls
        play, pause and scrub. ``SERVER`` mode: the browser plays it in real time (times
        ``speed``) and holds the last pose; this call returns when it has played once (never with
        ``loop``: until interrupted). ``OFFLINE`` mode: the animation goes into the page of
        :meth:`html` (looping if ``loop``); returns at once.

        Args:
            result: A :class:`~swmr.result.Result` of this robot.
            speed: Playback speed, 1 = real time [-].
        """
        if not (speed > 0 and math.isfinite(speed)):
            raise ParameterError("speed", speed, "must be > 0")
        self._check_result(result)
        anim = self.animation(result, speed)
        self.vis.set_animation(anim, play=True, repetitions=1_000_000 if loop else 1)
        if self.mode is ViewerMode.OFFLINE:
            return
        idx, frame_dt = self._frames(result)
        played = (len(idx) - 1) * frame_dt / speed  # [s] of wall-clock time for one pass
        while loop:
            time.sleep(1.0)
        time.sleep(played)

    def _check_result(self, result) -> None:
        nq = self.robot.model.nq
        if result.q.ndim != 2 or result.q.shape[1] != nq:
            raise ParameterError("result.q", result.q.shape, f"must have {nq} columns (this robot's nq)")

    def html(self, *, title: str = "swmr") -> str:
        """The current scene (and animation, after :meth:`play`) as a self-contained page (``OFFLINE`` mode)."""
        if not isinstance(self.vis.window, SceneRecorder):
            raise ViewerError("html() needs ViewerMode.OFFLINE; use export_html() in SERVER mode")
        return scene_html(self.vis.window.commands(), title=title, legend=self._legend)

    def export_html(self, result, path: str | os.PathLike, *, loop: bool = True) -> Path:
        """Write ``result`` as a self-contained HTML page with its animation (offline viewable).

        Args:
            result: A :class:`~swmr.result.Result` of this robot.
            path: The file to write (its folder is created).
            loop: Repeat the animation.

        Returns:
            The path written.
        """
        self._check_result(result)
        page = Viewer(self.robot, self.terrain, mode=ViewerMode.OFFLINE, forces=self.forces, support=self.support,
                      trails=self.trails)
        page.play(result, loop=loop)
        title = f"swmr: {getattr(result, 'scenario_name', 'result')}"
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(page.html(title=title), encoding="utf-8")
        log.info("wrote %s (%.1f MB)", path, path.stat().st_size / 1e6)
        return path

    def display_inline(self, *, height: int = 450):
        """The scene as an IPython ``HTML`` object (an iframe with the page inline), for notebooks."""
        import html
        import warnings

        from IPython.display import HTML

        doc = html.escape(self.html(), quote=True)
        with warnings.catch_warnings():  # IPython suggests IFrame, which needs a URL: this page has none
            warnings.simplefilter("ignore", UserWarning)
            return HTML(
                f'<iframe srcdoc="{doc}" style="width: 100%; height: {int(height)}px; border: none"></iframe>'
            )

    def _repr_html_(self) -> str:
        return self.display_inline()._repr_html_() if self.mode is ViewerMode.OFFLINE else f"<a href='{self.url}'>{self.url}</a>"


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


