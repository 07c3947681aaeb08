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
