"""A real browser: headless Chromium loads the exported page from a localhost server and draws it.

Skipped only when /usr/bin/chromium is absent and the environment variable CI
is not set; under CI it must run (``.ci/run`` installs Debian's ``chromium``).
Screenshots go to pytest's tmp dir, never into the repository.
"""

from __future__ import annotations

import dataclasses
import functools
import http.server
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from swmr.maneuver import Scenario, SpeedProfile
from swmr.simulate import simulate
from swmr.viz import Viewer, scene_html

pytestmark = pytest.mark.slow  # the whole file: browser or subprocess tests (pytest -m 'not slow' skips it)

CHROMIUM = Path("/usr/bin/chromium")
WINDOW = (800, 600)

if not CHROMIUM.exists():
    if os.environ.get("CI"):
        raise RuntimeError("CI is set but /usr/bin/chromium is missing: install Debian's chromium package")
    pytest.skip("no /usr/bin/chromium (and CI not set)", allow_module_level=True)

# Reports JavaScript errors that would not say "Uncaught" (console.error, failed loads) on the console.
_ERROR_HOOK = """<script>
window.addEventListener("error", function (e) { console.log("SWMR_JS_ERROR " + (e.message || e.type)); }, true);
window.addEventListener("unhandledrejection", function (e) { console.log("SWMR_JS_ERROR rejection " + e.reason); });
(function () { var err = console.error; console.error = function () {
  console.log("SWMR_JS_ERROR " + Array.prototype.join.call(arguments, " ")); err.apply(console, arguments); }; })();
</script>"""


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A folder served by python's http.server on 127.0.0.1 at a free port; yields (folder, base URL)."""
    root = tmp_path_factory.mktemp("site")
    handler = functools.partial(_QuietHandler, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield root, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()
    thread.join(timeout=5)


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # keep pytest's output clean
        pass


def _with_error_hook(page: str) -> str:
    return page.replace("<head>", "<head>\n" + _ERROR_HOOK, 1)


def screenshot(url: str, png: Path, profile: Path, *, budget_ms: int = 6000) -> tuple[np.ndarray, list[str]]:
    """Headless Chromium's screenshot of ``url`` (RGB array, ``(h, w, 3)``) and its console lines."""
    args = [
        str(CHROMIUM), "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
        f"--user-data-dir={profile}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
        f"--virtual-time-budget={budget_ms}", "--enable-logging=stderr", "--v=0", f"--screenshot={png}", url,
    ]  # fmt: skip
    proc = subprocess.run(args, capture_output=True, text=True, timeout=180)
    assert png.exists(), f"chromium wrote no screenshot (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    from PIL import Image

    image = np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0
    console = [line for line in proc.stderr.splitlines() if ":CONSOLE" in line]
    return image, console


def js_errors(console: list[str]) -> list[str]:
    return [line for line in console if "Uncaught" in line or "SWMR_JS_ERROR" in line or "Error" in line]


def orange_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the base's hue: rgb (0.85, 0.55, 0.10) under any lighting (g/r ~ 0.65, little blue)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.25) & (g > 0.45 * r) & (g < 0.85 * r) & (b < 0.35 * r)


def blue_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the arms' hue: rgb (0.20, 0.40, 0.80) (r/b ~ 0.25, g/b ~ 0.5); the sky's blue is paler (r/b > 0.5)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b > 0.25) & (r < 0.4 * b) & (g > 0.3 * b) & (g < 0.7 * b)


@pytest.fixture(scope="module")
def shots(site, tmp_path_factory, paper_robot):
    """Screenshots of the exported page (a 1.5 s run of the paper manoeuvre) and of an empty scene."""
    root, base = site
    work = tmp_path_factory.mktemp("chromium")
    sc = Scenario.paper()
    sc = sc.replace(maneuver=dataclasses.replace(sc.maneuver, speed=SpeedProfile.constant(8.0, 8.0)))
    result = simulate(sc, duration=1.5, robot=paper_robot)
    page = Viewer(paper_robot, sc.terrain).export_html(result, work / "run.html", loop=False)
    (root / "run.html").write_text(_with_error_hook(page.read_text()))
    (root / "empty.html").write_text(_with_error_hook(scene_html([])))
    scene, scene_console = screenshot(f"{base}/run.html", work / "run.png", work / "profile-run")
    empty, empty_console = screenshot(f"{base}/empty.html", work / "empty.png", work / "profile-empty")
    return scene, scene_console, empty, empty_console


def test_the_canvas_draws_the_scene(shots):
    """A meaningful share of the pixels differs from an empty meshcat scene (its sky is a gradient with
    a grid, so compare with it rather than with a flat colour)."""
    scene, _, empty, _ = shots
    assert scene.shape == empty.shape == (WINDOW[1], WINDOW[0], 3)
    changed = np.max(np.abs(scene - empty), axis=-1) > 0.08
    assert changed.mean() > 0.03, f"only {changed.mean():.2%} of the pixels differ from the empty scene"


def test_the_robot_colours_appear(shots):
    """The orange base and the blue arms are on screen: pixels of their hues among those that differ
    from the empty scene (the sky's gradient passes through blues, so only changed pixels count)."""
    scene, _, empty, _ = shots
    n = scene.shape[0] * scene.shape[1]
    changed = np.max(np.abs(scene - empty), axis=-1) > 0.08
    orange, blue = (orange_mask(scene) & changed).sum(), (blue_mask(scene) & changed).sum()
    assert orange_mask(empty).sum() < 1e-4 * n  # the empty scene has (next to) no orange
    assert orange > 5e-3 * n, f"{orange} orange pixels of {n}"  # measured ~1 % for the base
    assert blue > 5e-4 * n, f"{blue} arm-blue pixels of {n}"


def test_the_page_logs_no_javascript_error(shots):
    """Neither page writes an uncaught exception or a console error."""
    _, scene_console, _, empty_console = shots
    assert js_errors(scene_console) == [] and js_errors(empty_console) == []


def test_the_error_check_sees_errors(site, tmp_path):
    """The console scan does catch an uncaught exception and a console.error (so the test above can fail)."""
    root, base = site
    (root / "bad.html").write_text(_with_error_hook(
        "<html><head></head><body><script>console.error('broken'); notDefined();</script></body></html>"))
    _, console = screenshot(f"{base}/bad.html", tmp_path / "bad.png", tmp_path / "profile", budget_ms=1000)
    errors = js_errors(console)
    assert any("Uncaught" in e for e in errors) and any("broken" in e for e in errors), console


def test_the_robot_moves(site, tmp_path, paper_robot):
    """Two screenshots of one exported 3 s animation at different times (both before its end) differ:
    the ground passes under the robot and the arms lift."""
    root, base = site
    sc = Scenario.paper()
    result = simulate(sc.replace(maneuver=dataclasses.replace(sc.maneuver, speed=SpeedProfile.constant(8.0, 8.0))),
                      duration=3.0, robot=paper_robot)
    Viewer(paper_robot, sc.terrain).export_html(result, root / "moving.html", loop=False)
    early, _ = screenshot(f"{base}/moving.html", tmp_path / "a.png", tmp_path / "pa", budget_ms=800)
    late, _ = screenshot(f"{base}/moving.html", tmp_path / "b.png", tmp_path / "pb", budget_ms=2600)
    moved = (np.max(np.abs(early - late), axis=-1) > 0.08).mean()
    assert moved > 0.01, f"only {moved:.2%} of the pixels changed between t = 0.8 s and 2.6 s"  # measured 3-5 %


def test_the_ur5_meshes_are_drawn(site, tmp_path):
    """A UR5 from example-robot-data on the paper's base, drawn from its own mesh files: the page with
    it differs from the same robot without arms in one small patch where the arm stands (force arrows
    off, so that only the arm can differ), and logs no JavaScript error."""
    from swmr.params import PAPER
    from swmr.urdf_arm import ArmSpec

    root, base = site
    ur5 = ArmSpec.from_urdf("package://ur_description/urdf/ur5_robot.urdf", root="base_link", tip="tool0",
                            mount=(0.0, 0.0, 0.5), name="ur5", home=(0.0, -1.2, 1.0, 0.0, 0.0, 0.0))
    pages = {}
    for name, params in (("ur5", dataclasses.replace(PAPER, arms=(ur5,))), ("bare", dataclasses.replace(PAPER, arms=()))):
        sc = Scenario.paper().replace(robot=params, maneuver=Scenario.paper().maneuver.__class__(
            speed=SpeedProfile.constant(0.0)))
        result = simulate(sc, duration=0.1)
        viewer = Viewer(params, sc.terrain, forces=False, support=False)  # no arrow hides the arm
        page = viewer.export_html(result, tmp_path / f"{name}.html", loop=False)
        (root / f"{name}.html").write_text(_with_error_hook(page.read_text()))
        pages[name] = screenshot(f"{base}/{name}.html", tmp_path / f"{name}.png", tmp_path / f"profile-{name}")
    (with_arm, console), (bare, _) = pages["ur5"], pages["bare"]
    changed = np.max(np.abs(with_arm - bare), axis=-1) > 0.08
    n = changed.size
    # the UR5 (1 m tall; its visuals are mesh files only) seen from the viewer's camera, which frames
    # the 6 m base: measured 83 changed pixels, all where the arm stands on the base's top face
    assert changed.sum() >= 40, f"only {changed.sum()} pixels of {n} show the UR5"
    rows, cols = np.nonzero(changed)
    assert np.ptp(rows) < 0.15 * changed.shape[0] and np.ptp(cols) < 0.15 * changed.shape[1]  # one small object
    assert js_errors(console) == []
    assert any(g.meshPath.endswith((".dae", ".stl", ".obj")) for g in
               Viewer(dataclasses.replace(PAPER, arms=(ur5,)))._viz.visual_model.geometryObjects)


class DevTools:
    """Headless Chromium on a page, driven over the DevTools protocol in real time (through
    ``--remote-debugging-pipe``: JSON messages ending in NUL on file descriptors 3 and 4, no socket):
    ``--virtual-time-budget`` runs timers but only a few animation frames, so it cannot show an
    animation playing. Use as a context manager; :meth:`evaluate` returns a JavaScript value."""

    def __init__(self, url: str, profile: Path):
        self.url, self.profile = url, profile
        self.next_id, self.buffer = 0, b""

    def __enter__(self) -> "DevTools":
        import time

        to_r, self.to_w = os.pipe()
        self.from_r, from_w = os.pipe()
        args = ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
                "--remote-debugging-pipe", f"--user-data-dir={self.profile}",
                f"--window-size={WINDOW[0]},{WINDOW[1]}", self.url]  # fmt: skip
        # a small Python exec puts our pipe ends on the descriptors 3 (commands in) and 4 (replies out)
        # (dash's redirections take one-digit descriptors only), then becomes chromium
        exec_on_3_4 = ("import os, sys; os.dup2(int(sys.argv[1]), 3); os.dup2(int(sys.argv[2]), 4); "
                       "os.execv(sys.argv[3], sys.argv[3:])")
        self.proc = subprocess.Popen([sys.executable, "-c", exec_on_3_4, str(to_r), str(from_w), str(CHROMIUM), *args], pass_fds=(to_r, from_w),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_r)
        os.close(from_w)
        deadline = time.monotonic() + 60
        while True:
            pages = [t for t in self.call("Target.getTargets")["targetInfos"] if t["type"] == "page"]
            if pages:
                break
            assert time.monotonic() < deadline, "chromium opened no page"
            time.sleep(0.1)
        self.session = self.call("Target.attachToTarget", targetId=pages[0]["targetId"], flatten=True)["sessionId"]
        return self

    def call(self, method: str, session: str | None = None, **params) -> dict:
        import json

        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        os.write(self.to_w, json.dumps(message).encode() + b"\0")
        while True:
            while b"\0" not in self.buffer:
                chunk = os.read(self.from_r, 1 << 16)
                assert chunk, "chromium closed the DevTools pipe"
                self.buffer += chunk
            raw, self.buffer = self.buffer.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self.next_id:
                assert "error" not in reply, reply
                return reply["result"]

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", self.session, expression=expression, returnByValue=True)
        assert "exceptionDetails" not in result, result
        return result["result"].get("value")

    def __exit__(self, *exc) -> None:
        os.close(self.to_w)  # chromium exits when its command pipe closes; terminate in case it does not
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self.from_r)


_READ = """(function () {
  var s = document.getElementById("swmr-scrubber"), r = document.getElementById("swmr-time");
  return {scrubber: !!s && getComputedStyle(s.parentElement).display !== "none",
          value: s ? Number(s.value) : null, readout: r ? r.textContent : null, playing: viewer.animator.playing};
})()"""
_SCRUB = """(function () {
  var s = document.getElementById("swmr-scrubber");
  s.value = "0.25"; s.dispatchEvent(new Event("input", {bubbles: true}));
  return true;
})()"""


def _readout_seconds(state: dict) -> float:
    import re

    m = re.fullmatch(r"t = (-?[0-9]+\.[0-9]{3}) s", state["readout"] or "")
    assert m, state
    return float(m.group(1))


def test_the_timeline_shows_the_simulated_time_and_scrubs(site, tmp_path, paper_robot):
    """The exported page shows a scrubber and a time readout (``t = 1.234 s``); the readout grows as the
    animation plays (read twice, 1 s apart in real time, while the 3 s run plays), and moving the
    scrubber to 0.25 s shows t = 0.250 s, pauses there and stays (read again 0.5 s later)."""
    import time

    root, base = site
    sc = Scenario.paper()
    result = simulate(sc.replace(maneuver=dataclasses.replace(sc.maneuver, speed=SpeedProfile.constant(8.0, 8.0))),
                      duration=3.0, robot=paper_robot)
    Viewer(paper_robot, sc.terrain).export_html(result, root / "timeline.html", loop=True)
    with DevTools(f"{base}/timeline.html", tmp_path / "profile") as page:
        deadline = time.monotonic() + 60
        while not (page.evaluate("typeof viewer !== 'undefined' && viewer.animator.duration > 0") or False):
            assert time.monotonic() < deadline, "the animation never loaded"
            time.sleep(0.2)
        first = page.evaluate(_READ)
        time.sleep(1.0)
        second = page.evaluate(_READ)
        assert first["scrubber"] and second["scrubber"] and first["playing"], (first, second)
        t1, t2 = _readout_seconds(first), _readout_seconds(second)
        # real-time playback: about 1 s apart (less if swiftshader skips frames; looping wraps at 3 s)
        assert 0.3 < (t2 - t1) % 3.0 < 1.7, (first, second)
        print(f"readout {t1:.3f} s, 1 s later {t2:.3f} s")
        assert page.evaluate(_SCRUB)
        scrubbed = page.evaluate(_READ)
        time.sleep(0.5)
        later = page.evaluate(_READ)
    assert _readout_seconds(scrubbed) == 0.25 and scrubbed["value"] == 0.25 and not scrubbed["playing"], scrubbed
    assert _readout_seconds(later) == 0.25, later  # paused where the scrubber put it
