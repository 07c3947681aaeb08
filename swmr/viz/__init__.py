"""See it: the robot, the ground and a simulation in meshcat (the ``[viz]`` extra).

:class:`Viewer` puts the robot (its URDF visuals, loaded by Pinocchio's
``MeshcatVisualizer``), the ground (a heightmap as a surface on its own grid
points; any other :class:`~swmr.terrain.Terrain` as a band sampled from its height,
across the whole robot), optional force arrows and arm-tip trails in a meshcat scene, with the camera following the base (meshcat's orbit camera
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

Timeline: both pages (the offline one and the live one of the server) have a bar at the
bottom with a play/pause button, a scrubber and the simulated time of the frame shown
(``t = 1.234 s``), over meshcat's own animation player (:func:`swmr.viz.page.timeline_html`).

Tip trails (``trails=True``): a line per arm through its tip frame's world positions at the
animation frames: the recorded ``<arm>_tip_x/_y/_z`` columns (:func:`swmr.viz.scene.tip_trail`).

Force arrows (world frame): per wheel, the ground force on the wheel
(``tire_force_<W>``, positive up) drawn vertically from the ground point under
the wheel centre (with tire traction: the whole tire force ``tire_F{x,y,z}_<W>``
from the contact point ``contact_{x,y,z}_<W>``); per arm, the force that the base exerts on the arm's first
link (``<arm>_f1_*``), drawn from joint 1. Each family has one scale, in
[N] per [m] of arrow, stated in the page's legend (:attr:`ForceScales`).

Support polygon (when the result has the stability columns): its edges, thin grey bars
between the contact points of the wheels on the ground (tire force > 0), and the critical
edge (``stab_edge``, the least support-moment margin ``stab_margin``) as a thick bar coloured
from green (margin >= 1) to red (at or below 0, the onset of tip-over) in
:data:`~swmr.viz.scene.MARGIN_LEVELS` steps; nothing when fewer than three wheels touch.
Animated with the robot, in both modes.
"""

from swmr.errors import ViewerError
from swmr.viz.page import scene_html
from swmr.viz.scene import MARGIN_LEVELS, ForceScales, heightmap_from_result, heightmap_surface, terrain_strip, tip_trail
from swmr.viz.server import MeshcatServer
from swmr.viz.viewer import ARM_RGBA, BASE_RGBA, Viewer, ViewerMode

__all__ = [
    "ARM_RGBA",
    "BASE_RGBA",
    "MARGIN_LEVELS",
    "ForceScales",
    "MeshcatServer",
    "Viewer",
    "ViewerError",
    "ViewerMode",
    "heightmap_from_result",
    "heightmap_surface",
    "scene_html",
    "terrain_strip",
    "tip_trail",
]
