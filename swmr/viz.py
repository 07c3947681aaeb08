"""See it: the robot, the ground and a simulation in meshcat (the ``[viz]`` extra).

:class:`Viewer` puts the robot (its URDF visuals, loaded by Pinocchio's
``MeshcatVisualizer``), the terrain (a mesh strip under each wheel track,
sampled from the :class:`~swmr.terrain.Terrain`) and optional force arrows in
a meshcat scene, with the camera following the base (meshcat's orbit camera
always looks at the world origin, so the scene group ``/meshcat`` is shifted
by minus the base's horizontal position instead). It has two modes
(:class:`ViewerMode`):

- ``OFFLINE`` (default): no server, no sockets, no browser. Commands are kept
  in memory; :meth:`Viewer.html` gives a self-contained page (meshcat's viewer
  JavaScript inline, about 0.9 MB plus the scene) that renders offline, and
  :meth:`Viewer.play` adds the result as a meshcat animation to it. This is the
  mode for notebooks, tests and files.
- ``SERVER``: a meshcat server in a subprocess, bound to 127.0.0.1 only (both
  its ZeroMQ socket and its web server), for a live view at :attr:`Viewer.url`;
  :meth:`Viewer.play` then moves the robot in real time.

:meth:`Viewer.export_html` works in both modes and writes the page with the
recorded animation. Why not meshcat's own ``static_html()``: the server
replays a recorded animation *before* the objects it animates (the animation
sits at the root of its scene tree), so the browser binds it to placeholder
groups that the objects then replace, and nothing moves. The page written here
replays the same commands in order, the animation last, synchronously.

Force arrows (world frame): per wheel, the ground force on the wheel
(``tire_force_<W>``, positive up) drawn vertically from the ground point under
the wheel centre; per arm, the force that the base exerts on the arm's first
link (``<arm>_f1_*``), drawn from joint 1. Each family has one scale, in
[N] per [m] of arrow, stated in the page's legend (:attr:`ForceScales`).
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import enum
import html as html_lib
import io
import logging
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from swmr.errors import ParameterError, SwmrError
from swmr.model import Robot, build_robot
from swmr.params import WHEEL_NAMES, RobotParams
from swmr.terrain import Terrain

log = logging.getLogger(__name__)

BASE_RGBA = (0.85, 0.55, 0.10, 1.0)  # the URDF's "base" material (swmr.model)
ARM_RGBA = (0.20, 0.40, 0.80, 1.0)  # the URDF's "arm" material
TIRE_ARROW_RGB = (0.10, 0.70, 0.20)
ARM_ARROW_RGB = (0.85, 0.10, 0.45)
_GROUND_RGB = ((0.78, 0.76, 0.68), (0.62, 0.60, 0.53))  # stripes 1 m apart in x, to see the motion
CAMERA_OFFSET = (-10.0, -13.0, 6.0)  # [m] camera position from the base CM, world frame
FRAME_RATE = 30.0  # [1/s] at most this many animation frames per simulated second


class ViewerError(SwmrError, RuntimeError):
    """The meshcat server could not be started or reached."""


class ViewerMode(enum.Enum):
    """Where the meshcat commands go."""

    OFFLINE = "offline"  # kept in memory, written as a self-contained HTML page
    SERVER = "server"  # a local meshcat server (127.0.0.1) for a live browser view


# --- the meshcat server, on localhost only ------------------------------------------------------------

_SERVER_CODE = """
import tornado.web
_listen = tornado.web.Application.listen
def _listen_on_loopback(self, port, address=None, **kwargs):
    return _listen(self, port, address="127.0.0.1", **kwargs)
tornado.web.Application.listen = _listen_on_loopback
from meshcat.servers.zmqserver import ZMQWebSocketBridge
bridge = ZMQWebSocketBridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
bridge.run()
"""


class MeshcatServer:
    """A meshcat server subprocess whose sockets listen on 127.0.0.1 only.

    meshcat 0.3.2's own ``meshcat.Visualizer(zmq_url=None)`` binds its ZeroMQ
    socket to 127.0.0.1 but its web server (tornado's ``listen(port)``) to every
    interface; this one passes ``address="127.0.0.1"`` to the web server too.

    Attributes:
        zmq_url: ``tcp://127.0.0.1:<port>`` for ``meshcat.Visualizer(zmq_url=...)``.
        web_url: ``http://127.0.0.1:<port>/static/``, the page to open.
    """

    def __init__(self, *, timeout: float = 30.0):
        self._proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_CODE],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        atexit.register(self.close)
        urls = {}
        deadline = time.monotonic() + timeout
        while len(urls) < 2:
            line = self._proc.stdout.readline().decode("utf-8", "replace").strip()
            if not line and self._proc.poll() is not None:
                raise ViewerError(f"the meshcat server exited with code {self._proc.returncode} before it was ready")
            if "=" in line:
                key, value = line.split("=", 1)
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
            if time.monotonic() > deadline:
                self.close()
                raise ViewerError(f"the meshcat server gave no URLs within {timeout} s")
        self.zmq_url: str = urls["zmq_url"]
        self.web_url: str = urls["web_url"]

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self._proc.pid

    @property
    def running(self) -> bool:
        return self._proc.poll() is None

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._proc.stdout is not None:
            self._proc.stdout.close()


# --- the in-memory scene and its HTML page -------------------------------------------------------------


class _SceneRecorder:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene in memory.

    Holds, per scene-tree path, the last object, its properties and transform,
    as meshcat's server does, and the last animation apart, to replay it last.
    """

    web_url = None

    def __init__(self):
        from meshcat.servers.tree import SceneTree

        self._new_tree = SceneTree
        self.tree = SceneTree()
        self.animation: bytes | None = None

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        if kind == "set_animation":
            self.animation = packed
            return
        path = [p for p in data["path"].split("/") if p]
        if kind == "delete":
            if not path:
                self.tree = self._new_tree()
                self.animation = None
            else:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        else:
            raise ViewerError(f"meshcat command {kind!r} is not supported offline")

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene, in order, the animation last."""
        from meshcat.servers.tree import walk

        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        return scene_html(self.commands())

    def get_image(self):  # pragma: no cover - Pinocchio only checks that it exists
        raise ViewerError("no image offline: export the HTML and screenshot it in a browser")


def _viewer_js() -> str:
    import meshcat.servers.zmqserver as zs

    return (Path(zs.VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")


def scene_html(commands: list[bytes], *, title: str = "swmr", legend: str = "") -> str:
    """A self-contained page that replays meshcat ``commands`` (packed msgpack bytes) in order.

    Args:
        commands: As from meshcat's ``Command.lower()`` packed with umsgpack.
        title: The page title.
        legend: Optional text (plain, escaped here) shown in a box at the top left.
    """
    calls = "\n".join(f'swmrCommand("{base64.b64encode(c).decode("ascii")}");' for c in commands)
    box = ""
    if legend:
        lines = "<br>".join(html_lib.escape(line) for line in legend.splitlines())
        box = f'<div id="swmr-legend">{lines}</div>'
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{html_lib.escape(title)}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#swmr-legend {{ position: absolute; top: 8px; left: 8px; padding: 6px 8px; font: 12px sans-serif;
  color: #222; background: rgba(255, 255, 255, 0.8); border-radius: 4px; pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{box}
<script>
{_viewer_js()}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function swmrCommand(b64) {{
  var s = atob(b64);
  var bytes = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}}
{calls}
</script>
</body>
</html>
"""


# --- terrain mesh and arrows ----------------------------------------------------------------------------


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
    nx = xs.size
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    a = (i * ny + j).ravel()
    b, c, d = a + ny, a + ny + 1, a + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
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
        """Tire: a wheel's static share of the weight draws 1.5 m; arm: the largest |f1| of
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
            f"green arrows: ground force on each wheel (vertical), 1 m = {self.tire / 1e3:g} kN\n"
            f"pink arrows: force of the base on each arm's first link, at joint 1, 1 m = {self.arm / 1e3:g} kN"
        )


def _arrow_pose(origin: np.ndarray, vector: np.ndarray) -> tuple[np.ndarray, float]:
    """Placement (4 x 4, the y axis along ``vector``) and length [m] of an arrow."""
    length = float(np.linalg.norm(vector))
    T = np.eye(4)
    T[:3, 3] = origin
    if length > 1e-9:
        T[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), vector / length).matrix()
    return T, length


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


# --- the viewer ------------------------------------------------------------------------------------------


class Viewer:
    """The robot, the terrain and a simulation result in meshcat.

    Args:
        robot: A built :class:`~swmr.model.Robot`, or its parameters.
        terrain: The ground to draw under the wheel tracks; None draws none.
        mode: :attr:`ViewerMode.OFFLINE` (default: in memory, for HTML pages and notebooks)
            or :attr:`ViewerMode.SERVER` (a live meshcat server on 127.0.0.1).
        forces: Draw the force arrows when a result is shown.

    Use as a context manager, or call :meth:`close`, to stop a server.
    """

    def __init__(self, robot: Robot | RobotParams, terrain: Terrain | None = None, *,
                 mode: ViewerMode = ViewerMode.OFFLINE, forces: bool = True):
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot if isinstance(robot, Robot) else build_robot(robot)
        self.terrain = terrain
        self.mode = ViewerMode(mode)
        self.forces = forces
        self.scales: ForceScales | None = None
        self._terrain_x: tuple[float, float] | None = None
        self._arrows: list[str] = []
        self._legend = ""
        self.server: MeshcatServer | None = None
        if self.mode is ViewerMode.SERVER:
            self.server = MeshcatServer()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                self.vis = meshcat.Visualizer(zmq_url=self.server.zmq_url)
        else:
            self.vis = meshcat.Visualizer(window=_SceneRecorder())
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

    def _track_ys(self) -> list[tuple[float, float]]:
        wheel = self.robot.params.wheel
        half = 1.5 * wheel.width
        ys = sorted({round(float(p[1]), 9) for p in wheel.positions})
        return [(y - half, y + half) for y in ys]

    def draw_terrain(self, x_range: tuple[float, float], *, dx: float = 0.1) -> None:
        """Draw the ground under each wheel track over ``x_range`` [m] (world x)."""
        import meshcat.geometry as mg

        if self.terrain is None:
            return
        x_range = self._clip_to_terrain(x_range)
        self.vis["terrain"].delete()
        for k, y_range in enumerate(self._track_ys()):
            v, f, c = terrain_strip(self.terrain, x_range, y_range, dx=dx)
            self.vis[f"terrain/track{k}"].set_object(
                mg.TriangularMeshGeometry(v, f, color=c), mg.MeshLambertMaterial(vertexColors=True)
            )
        self._terrain_x = x_range

    def _clip_to_terrain(self, x_range):
        lo, hi = x_range
        xs = getattr(self.terrain, "x", None)  # a Heightmap has a finite extent
        if isinstance(xs, np.ndarray) and xs.size >= 2:
            lo, hi = max(lo, float(xs[0])), min(hi, float(xs[-1]))
        return lo, hi

    def _ensure_terrain(self, x_lo: float, x_hi: float, margin: float = 15.0) -> None:
        if self.terrain is None:
            return
        if self._terrain_x is None or x_lo - 5.0 < self._terrain_x[0] or x_hi + 5.0 > self._terrain_x[1]:
            self.draw_terrain((x_lo - margin, x_hi + margin))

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

    def _arrow_vectors(self, result, i: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Arrow origin and vector [m], world, per arrow name, at sample ``i``."""
        model, data = self.robot.model, self._viz.data
        pin.framesForwardKinematics(model, data, result.q[i])
        row = result.df.iloc[i]
        out = {}
        for w, ref in self.robot.wheels.items():
            name = f"tire_{w}"
            if name in self._arrows:
                p = data.oMf[ref.frame_id].translation.copy()
                p[2] = float(row[f"terrain_{w}"])
                out[name] = (p, np.array([0.0, 0.0, float(row[f"tire_force_{w}"]) / self.scales.tire]))
        for a, ref in self.robot.arms.items():
            name = f"{a}_f1"
            if name in self._arrows:
                f = np.array([float(row[f"{a}_f1_{c}"]) for c in "xyz"])
                out[name] = (data.oMf[ref.mount_frame_id].translation.copy(), f / self.scales.arm)
        return out

    def _place(self, target, q: np.ndarray, arrows=None, *, animated: bool = False) -> None:
        """Robot at ``q``, camera on the base, arrows; into ``target`` (the scene or an animation frame)."""
        self._viz.viewer = target
        try:
            self._viz.display(q)
        finally:
            self._viz.viewer = self.vis
        # meshcat's orbit camera always looks at the world origin: to follow the base, shift the
        # whole scene (the group /meshcat, robot + terrain + arrows) by minus its horizontal position
        target.set_transform(_translation((-q[0], -q[1], 0.0)))
        for name, (p, vec) in (arrows or {}).items():
            T, length = _arrow_pose(p, vec)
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

    def show(self, q: np.ndarray) -> None:
        """Place the robot at configuration ``q`` (Pinocchio's layout, ``(nq,)``), camera on the base."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.model.nq,):
            raise ParameterError("q", q.shape, f"must have shape ({self.robot.model.nq},)")
        self._ensure_terrain(float(q[0]), float(q[0]))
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
        x = result.q[:, 0]
        self._ensure_terrain(float(np.min(x)), float(np.max(x)))
        self._setup_arrows(result)

    def animation(self, result):
        """Record ``result`` as a meshcat ``Animation`` (robot, arrows, camera), about 30 frames/s."""
        from meshcat.animation import Animation

        self._prepare(result)
        idx, frame_dt = self._frames(result)
        anim = Animation(default_framerate=1.0 / frame_dt)
        for k, i in enumerate(idx):
            frame = anim.at_frame(self.vis, k)
            arrows = self._arrow_vectors(result, i) if self._arrows else None
            self._place(frame, result.q[i], arrows, animated=True)
        return anim

    def play(self, result, speed: float = 1.0, *, loop: bool = False) -> None:
        """Play ``result``.

        ``SERVER`` mode: move the robot in real time (times ``speed``), then hold the
        last pose; ``loop`` repeats until interrupted. ``OFFLINE`` mode: add the result
        to the scene as an animation, played by the page of :meth:`html` (looping if
        ``loop``).

        Args:
            result: A :class:`~swmr.result.Result` of this robot.
            speed: Playback speed, 1 = real time [-].
        """
        if not (speed > 0 and math.isfinite(speed)):
            raise ParameterError("speed", speed, "must be > 0")
        self._check_result(result)
        if self.mode is ViewerMode.OFFLINE:
            anim = self.animation(result)
            self.vis.set_animation(anim, play=True, repetitions=1_000_000 if loop else 1)
            return
        self._prepare(result)
        idx, frame_dt = self._frames(result)
        while True:
            t0 = time.monotonic()
            for k, i in enumerate(idx):
                arrows = self._arrow_vectors(result, i) if self._arrows else None
                self._place(self.vis, result.q[i], arrows)
                delay = t0 + (k + 1) * frame_dt / speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if not loop:
                break

    def _check_result(self, result) -> None:
        nq = self.robot.model.nq
        if result.q.ndim != 2 or result.q.shape[1] != nq:
            raise ParameterError("result.q", result.q.shape, f"must have {nq} columns (this robot's nq)")

    def html(self, *, title: str = "swmr") -> str:
        """The current scene (and animation, after :meth:`play`) as a self-contained page (``OFFLINE`` mode)."""
        if not isinstance(self.vis.window, _SceneRecorder):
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
        page = Viewer(self.robot, self.terrain, mode=ViewerMode.OFFLINE, forces=self.forces)
        page.play(result, loop=loop)
        title = f"swmr: {getattr(result, 'scenario_name', 'result')}"
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(page.html(title=title), encoding="utf-8")
        log.info("wrote %s (%.1f MB)", path, path.stat().st_size / 1e6)
        return path

    def display_inline(self, *, height: int = 450):
        """The scene as an IPython ``HTML`` object (an iframe with the page inline), for notebooks."""
        from IPython.display import HTML

        import warnings

        doc = html_lib.escape(self.html(), quote=True)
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
