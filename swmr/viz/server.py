"""A meshcat server subprocess that listens on 127.0.0.1 only and dies with its parent.

Its page (``/static/``) is meshcat's own with swmr's timeline bar added (a scrubber and the
simulated-time readout, :func:`swmr.viz.page.timeline_html`), and a browser that connects
late (or reloads) gets the recorded animation after the objects it animates.
"""

from __future__ import annotations

import atexit
import ctypes
import ctypes.util
import os
import signal
import subprocess
import sys
import time

from swmr.errors import ViewerError
from swmr.viz.page import timeline_html

_SERVER_CODE = """
import os, sys, threading
def _exit_when_parent_goes():
    # the parent holds the write end of our stdin: EOF means it closed it or died (any OS, any signal)
    while sys.stdin.buffer.read(65536):
        pass
    os._exit(0)
threading.Thread(target=_exit_when_parent_goes, daemon=True).start()
import tornado.web
_listen = tornado.web.Application.listen
def _listen_on_loopback(self, port, address=None, **kwargs):
    return _listen(self, port, address="127.0.0.1", **kwargs)
tornado.web.Application.listen = _listen_on_loopback
from meshcat.servers import zmqserver
from meshcat.servers.tree import walk
with open(os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML), encoding="utf-8") as f:
    _PAGE = f.read().replace("</body>", TIMELINE + "</body>", 1)
class LivePage(tornado.web.RequestHandler):
    def get(self):
        self.set_header("Cache-Control", "no-store")
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.write(_PAGE)
class Bridge(zmqserver.ZMQWebSocketBridge):
    def make_app(self):  # meshcat's routes, with the page (with the timeline) first
        return tornado.web.Application([
            (r"/static/(?:" + zmqserver.VIEWER_HTML.replace(".", "[.]") + ")?", LivePage),
            (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache,
             {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}),
            (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
        ])
    def send_scene(self, websocket):  # as meshcat's, but the animations after every object they animate
        nodes = list(walk(self.tree))
        for node in nodes:
            for data in ([node.object] if node.object is not None else []) + list(node.properties) + (
                    [node.transform] if node.transform is not None else []):
                websocket.write_message(data, binary=True)
        for node in nodes:
            if node.animation is not None:
                websocket.write_message(node.animation, binary=True)
bridge = Bridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
bridge.run()
"""

_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _die_with_parent(parent_pid: int):
    """A ``preexec_fn``: on Linux, ask the kernel to SIGKILL the child when its parent dies.

    ``PR_SET_PDEATHSIG`` fires when the *thread* that forked the child ends, so a server
    started from a short-lived thread dies with that thread; the stdin watch of the
    server code covers every other OS. If the parent died before the call
    (``getppid()`` changed), the child exits at once.
    """

    if not sys.platform.startswith("linux"):
        return None
    prctl = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True).prctl  # loaded before the fork

    def preexec() -> None:
        prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died between fork and prctl
            os._exit(1)

    return preexec


class MeshcatServer:
    """A meshcat server subprocess whose sockets listen on 127.0.0.1 only.

    meshcat 0.3.2's own ``meshcat.Visualizer(zmq_url=None)`` binds its ZeroMQ
    socket to 127.0.0.1 but its web server (tornado's ``listen(port)``) to every
    interface; this one passes ``address="127.0.0.1"`` to the web server too.

    The server dies with the process that started it, however that one ends (a
    SIGKILL included): on Linux by ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, everywhere by
    exiting when its stdin, a pipe from the parent, reaches end of file.

    Attributes:
        zmq_url: ``tcp://127.0.0.1:<port>`` for ``meshcat.Visualizer(zmq_url=...)``.
        web_url: ``http://127.0.0.1:<port>/static/``, the page to open.
    """

    def __init__(self, *, timeout: float = 30.0):
        self._proc = subprocess.Popen(
            [sys.executable, "-u", "-c", f"TIMELINE = {timeline_html()!r}\n" + _SERVER_CODE],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # a Ctrl-C in the terminal reaches swmr, which closes the server
            preexec_fn=_die_with_parent(os.getpid()),  # noqa: PLW1509 (only prctl and getppid in the child)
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
        if self._proc.stdin is not None and not self._proc.stdin.closed:
            self._proc.stdin.close()  # the server exits on the end of its stdin
        try:
            self._proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._proc.stdout is not None:
            self._proc.stdout.close()
