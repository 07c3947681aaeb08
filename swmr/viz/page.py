"""The meshcat scene kept in memory, and the self-contained HTML page that replays it.

meshcat's own ``static_html()`` replays a recorded animation *before* the
objects it animates, so nothing moves; this page replays the commands in
order, the animation last.
"""

from __future__ import annotations

import base64
import html as html_lib
from pathlib import Path

from swmr.errors import ViewerError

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
