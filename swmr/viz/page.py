"""The meshcat scene kept in memory, the self-contained HTML page that replays it, and the timeline.

meshcat's own ``static_html()`` replays a recorded animation *before* the
objects it animates, so nothing moves; this page replays the commands in
order, the animation last.

The timeline (:func:`timeline_html`, in the offline page and in the live page of
:class:`swmr.viz.server.MeshcatServer`) is a bar at the bottom of the page: a play/pause
button, a scrubber (a range input, ``id="swmr-scrubber"``) and a readout
(``id="swmr-time"``, e.g. ``t = 1.234 s``) of the simulated time of the frame shown. It
drives meshcat's own animation player (``viewer.animator``: the same clock as the time
slider in meshcat's controls panel) and reads how animation time maps to simulated
time from two properties of the scene node :data:`CLOCK_PATH`: ``swmr_t0``, the
simulated time of the first frame [s], and ``swmr_rate``, simulated seconds per second
of animation [-] (the playback speed), both set by :meth:`swmr.viz.Viewer.animation`.
"""

from __future__ import annotations

import base64
import html as html_lib
from pathlib import Path

from swmr.errors import ViewerError

CLOCK_PATH = "/swmr_clock"
"""The scene node whose properties ``swmr_t0`` [s] and ``swmr_rate`` [-] map animation time to simulated time."""


class SceneRecorder:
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


TIMELINE_STYLE = """
#swmr-timeline { position: absolute; left: 8px; right: 8px; bottom: 8px; display: none; align-items: center;
  gap: 8px; padding: 4px 8px; font: 13px sans-serif; color: #222; background: rgba(255, 255, 255, 0.8);
  border-radius: 4px; }
#swmr-scrubber { flex: 1; }
#swmr-time { min-width: 9em; font-variant-numeric: tabular-nums; }
"""

TIMELINE_SCRIPT = """
(function () {
  var bar = document.getElementById("swmr-timeline");
  var scrubber = document.getElementById("swmr-scrubber");
  var readout = document.getElementById("swmr-time");
  var button = document.getElementById("swmr-play");
  function clock() {  // animation time -> simulated time, from the scene node CLOCK_PATH
    var node = viewer.scene_tree.find(["swmr_clock"]).object;
    var t0 = Number(node.swmr_t0), rate = Number(node.swmr_rate);
    return {t0: isFinite(t0) ? t0 : 0.0, rate: rate > 0 ? rate : 1.0};
  }
  function simulated(tau) { var c = clock(); return c.t0 + c.rate * tau; }
  function show() {
    var a = viewer.animator, c = clock();
    if (a.duration > 0) {
      bar.style.display = "flex";
      scrubber.min = c.t0;
      scrubber.max = simulated(a.duration);
      scrubber.step = "any";
      if (document.activeElement !== scrubber || a.playing) scrubber.value = simulated(a.time);
      readout.textContent = "t = " + simulated(a.time).toFixed(3) + " s";
      button.textContent = a.playing ? "pause" : "play";
    }
  }
  scrubber.addEventListener("input", function () {
    var a = viewer.animator, c = clock();
    var tau = Math.max(0.0, Math.min(a.duration, (Number(scrubber.value) - c.t0) / c.rate));
    if (a.playing) a.pause();
    a.seek(tau);
    a.display_progress(tau);  // meshcat's own time slider follows
    show();
  });
  button.addEventListener("click", function () {
    var a = viewer.animator;
    if (a.playing) a.pause(); else a.play();
    show();
  });
  function tick() { show(); requestAnimationFrame(tick); }
  requestAnimationFrame(tick);
})();
"""


def timeline_html() -> str:
    """The timeline bar (style, elements, script) to put before ``</body>`` of a page that defines
    the meshcat viewer as the global ``viewer``: see the module's docstring."""
    return (f"<style>{TIMELINE_STYLE}</style>\n"
            '<div id="swmr-timeline"><button id="swmr-play" type="button">play</button>'
            '<input id="swmr-scrubber" type="range" min="0" max="1" step="any" value="0" '
            'aria-label="simulated time [s]">'
            '<span id="swmr-time">t = 0.000 s</span></div>\n'
            f"<script>{TIMELINE_SCRIPT}</script>\n")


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
{timeline_html()}
</body>
</html>
"""
