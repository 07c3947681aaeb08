"""The meshcat viewer: scene, animation and HTML export without a window; the localhost server; swmr view."""

from __future__ import annotations

import base64
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import umsgpack
from click.testing import CliRunner

from swmr.errors import ParameterError
from swmr.maneuver import Scenario, SpeedProfile
from swmr.simulate import simulate
from swmr.terrain import PaperTerrain
from swmr.viz import (
    ForceScales,
    Viewer,
    ViewerError,
    ViewerMode,
    heightmap_from_result,
    terrain_strip,
)
from swmr.viz.scene import GROUND_MARGIN, MARGIN_LEVELS, margin_level, margin_rgb, support_segments

DURATION = 1.0  # [s] short runs: the viewer's behaviour does not depend on the length


@pytest.fixture(scope="module")
def scenario():
    """The paper's manoeuvre started at x = 8 m, so that 1 s reaches the quintic rise (x > 12 m)."""
    sc = Scenario.paper()
    return sc.replace(maneuver=dataclasses.replace(sc.maneuver, speed=SpeedProfile.constant(8.0, 8.0)))


@pytest.fixture(scope="module")
def result(scenario, paper_robot):
    return simulate(scenario, duration=DURATION, robot=paper_robot)


def _commands(page: str) -> list[dict]:
    """The meshcat commands replayed by a page written by swmr.viz, in order."""
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'swmrCommand\("([A-Za-z0-9+/=]*)"\);', page)]


def _track(anim_cmd: dict, path: str, prop: str) -> np.ndarray:
    for a in anim_cmd["animations"]:
        if a["path"] == path:
            for tr in a["clip"]["tracks"]:
                if tr["name"] == "." + prop:
                    return np.array([k["value"] for k in tr["keys"]])
    raise KeyError(f"no track {prop} at {path}")


def test_scene_holds_every_visual_and_the_ground_under_the_whole_robot(paper_robot, scenario):
    """show(q) puts every URDF visual of the robot in the scene, and one ground band that covers the
    whole robot: across y, beyond the outer tire edges (1.7 + 0.2 m) and the base's sides (1.5 m) by
    at least GROUND_MARGIN, and its vertices on the terrain."""
    viewer = Viewer(paper_robot, scenario.terrain)
    viewer.show(paper_robot.home_configuration((0.0, 0.0, 1.0)))
    objects = {c["path"] for c in _commands(viewer.html()) if c["type"] == "set_object"}
    names = {f"/meshcat/robot/visuals/{g}" for g in
             ("base_0", "wheel_FR_0", "wheel_FL_0", "wheel_BR_0", "wheel_BL_0",
              "armR_link1_0", "armR_link2_0", "armR_link3_0", "armL_link1_0", "armL_link2_0", "armL_link3_0")}
    assert names <= objects
    ground = next(c for c in _commands(viewer.html()) if c.get("path") == "/meshcat/terrain/ground")
    v = _vertices(ground)
    params = paper_robot.params
    outer = max(abs(p[1]) + params.wheel.width / 2 for p in params.wheel.positions)
    assert v[:, 1].min() <= -(outer + GROUND_MARGIN) and v[:, 1].max() >= outer + GROUND_MARGIN
    assert v[:, 1].min() <= -(params.base.size[1] / 2 + GROUND_MARGIN)
    np.testing.assert_allclose(v[:, 2], scenario.terrain.height(v[:, 0], v[:, 1]), atol=1e-6)  # float32 vertices
    assert not any(p.startswith("/meshcat/terrain/track") for p in objects)


def _vertices(set_object: dict) -> np.ndarray:
    """The (n, 3) vertex positions [m] of a meshcat set_object command's geometry (float32 as sent)."""
    ext = set_object["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    assert ext.type == 0x17  # meshcat's msgpack extension code of a Float32Array
    return np.frombuffer(ext.data, dtype="<f4").astype(np.float64).reshape(-1, 3)


def test_show_rejects_a_wrong_configuration(paper_robot):
    """A q of the wrong size is an error naming the expected shape, not a silent mis-drawing."""
    viewer = Viewer(paper_robot)
    with pytest.raises(ValueError, match=rf"\({paper_robot.model.nq},\)"):
        viewer.show(np.zeros(3))


def test_terrain_strip_samples_the_terrain():
    """The mesh vertices lie on the terrain (quintic rise of the paper's right track) and faces index them."""
    terrain = PaperTerrain()
    v, f, c = terrain_strip(terrain, (10.0, 22.0), (-2.3, -1.1), dx=0.1, ny=5)
    np.testing.assert_allclose(v[:, 2], terrain.height(v[:, 0], v[:, 1]), atol=1e-6)  # float32 in meshcat: here float64
    assert v[:, 2].max() > 0.2  # the rise (0.24 m) is in the range
    assert f.min() == 0 and f.max() == len(v) - 1 and f.shape[1] == 3
    assert c.shape == v.shape and len(np.unique(c, axis=0)) == 2  # the two stripe shades


def test_export_html_is_self_contained_with_the_animation_last(paper_robot, scenario, result, tmp_path):
    """The page loads nothing from elsewhere and replays the animation after the objects it animates."""
    path = Viewer(paper_robot, scenario.terrain).export_html(result, tmp_path / "run.html")
    page = path.read_text()
    assert re.search(r"<script[^>]+src=", page) is None and re.search(r"<link[^>]+href=", page) is None
    assert "MeshCat.Viewer" in page and 0.8e6 < len(page) < 5e6
    cmds = _commands(page)
    assert cmds[-1]["type"] == "set_animation" and all(c["type"] != "set_animation" for c in cmds[:-1])
    assert "1 m = 50 kN" in page  # the legend of the arrow scales


def test_animation_is_the_result(paper_robot, scenario, result, tmp_path):
    """The base visual's keyframes are the base poses of the result, and the scene shift keeps the
    base at the camera's target (the origin): a wrong sample, frame or stride fails this."""
    page = Viewer(paper_robot, scenario.terrain).export_html(result, tmp_path / "run.html").read_text()
    anim = _commands(page)[-1]
    pos = _track(anim, "/meshcat/robot/visuals/base_0", "position")
    fps = next(a["clip"]["fps"] for a in anim["animations"])
    stride = int(round(1.0 / (fps * np.median(np.diff(result.t)))))
    q = result.q[::stride]
    assert len(pos) == len(q) and 25 <= fps <= 35
    np.testing.assert_allclose(pos, q[:, :3], atol=1e-9)  # the base visual sits at the base CM
    quat = _track(anim, "/meshcat/robot/visuals/base_0", "quaternion")  # three.js order x, y, z, w
    np.testing.assert_allclose(np.abs(np.sum(quat * q[:, 3:7], axis=1)), 1.0, atol=1e-9)
    shift = _track(anim, "/meshcat", "position")
    np.testing.assert_allclose(shift[:, :2], -q[:, :2], atol=1e-9)


def test_force_arrows_are_scaled(paper_robot, scenario, result, tmp_path):
    """Tire arrows are tire_force / scale long, start at the ground under the wheel; arm arrows
    are |f1| / scale long."""
    page = Viewer(paper_robot, scenario.terrain).export_html(result, tmp_path / "run.html").read_text()
    anim = _commands(page)[-1]
    scales = ForceScales.for_result(result, paper_robot)
    stride = int(round(len(result.t) / len(_track(anim, "/meshcat/forces/tire_FR/shaft", "scale"))))
    df = result.df.iloc[::stride]
    length = _track(anim, "/meshcat/forces/tire_FR/shaft", "scale")[:, 1]
    np.testing.assert_allclose(length, df["tire_force_FR"] / scales.tire, rtol=1e-9)
    origin = _track(anim, "/meshcat/forces/tire_FR/shaft", "position")
    np.testing.assert_allclose(origin[:, 2], df["terrain_FR"], atol=1e-9)
    f1 = np.linalg.norm(df[["armL_f1_x", "armL_f1_y", "armL_f1_z"]].to_numpy(), axis=1)
    np.testing.assert_allclose(_track(anim, "/meshcat/forces/armL_f1/shaft", "scale")[:, 1], f1 / scales.arm, rtol=1e-9)
    assert scales.tire == 50e3  # 27.4 t x 9.81 / 4 / 1.5 m = 45 kN/m, rounded up to 50


def test_without_forces_there_are_no_arrows(paper_robot, scenario, result, tmp_path):
    """forces=False draws no arrow (the legend explains only the support polygon); with support=False
    too, neither the polygon nor a legend."""
    page = Viewer(paper_robot, scenario.terrain, forces=False).export_html(result, tmp_path / "a.html").read_text()
    assert all("/forces/" not in c.get("path", "") for c in _commands(page))
    assert "green arrows" not in page and "support polygon" in page
    page = Viewer(paper_robot, scenario.terrain, forces=False, support=False).export_html(
        result, tmp_path / "b.html").read_text()
    assert all("/forces/" not in c.get("path", "") and "/support/" not in c.get("path", "") for c in _commands(page))
    assert 'id="swmr-legend"' not in page


def test_margin_colours_run_from_red_at_zero_to_green():
    """A margin of 0 (onset) or below is red, 1 (CM midway) or above green, NaN has no colour; the
    levels in between are evenly spaced."""
    assert margin_level(0.0) == margin_level(-0.5) == 0 and margin_rgb(0) == (1.0, 0.0, 0.0)
    assert margin_level(1.0) == margin_level(3.0) == MARGIN_LEVELS - 1 and margin_rgb(MARGIN_LEVELS - 1) == (0.0, 0.8, 0.0)
    assert margin_level(float("nan")) is None
    assert margin_level(0.5) == (MARGIN_LEVELS - 1) // 2 and margin_rgb((MARGIN_LEVELS - 1) // 2) == (1.0, 0.8, 0.0)


@pytest.mark.slow
def test_support_polygon_follows_the_contacts_and_its_edge_the_margin(paper_robot, scenario, result, tmp_path):
    """The scene holds the polygon's four bars and one critical-edge bar per colour level, each of its
    colour; in every frame bar k runs from the contact point of polygon edge k's first wheel to the next
    one, and exactly the critical bar of the margin's colour level is shown, on stab_edge."""
    import pinocchio as pin

    from swmr.stability import support_polygon

    page = Viewer(paper_robot, scenario.terrain).export_html(result, tmp_path / "run.html").read_text()
    cmds = _commands(page)
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    for lv in range(MARGIN_LEVELS):
        obj = objects[f"/meshcat/support/critical/level{lv}/geom"]
        rgb = margin_rgb(lv)
        assert obj["object"]["materials"][0]["color"] == int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)
    assert {f"/meshcat/support/edge{i}/geom" for i in range(4)} <= set(objects)
    anim = cmds[-1]
    scale = {lv: _track(anim, f"/meshcat/support/critical/level{lv}", "scale") for lv in range(MARGIN_LEVELS)}
    stride = int(round(len(result.t) / len(scale[0])))
    data = paper_robot.model.createData()
    levels_seen = set()
    for f, i in enumerate(range(0, len(result.t), stride)):
        row = result.df.iloc[i]
        pin.framesForwardKinematics(paper_robot.model, data, result.q[i])
        points = np.array([[*data.oMf[paper_robot.wheels[w].frame_id].translation[:2], row[f"terrain_{w}"]]
                           for w in ("FR", "FL", "BR", "BL")])
        polygon = support_polygon(points, np.ones(4, bool))
        for k in range(4):
            origin = _track(anim, f"/meshcat/support/edge{k}", "position")[f]
            np.testing.assert_allclose(origin, polygon.points[k] + [0, 0, 0.02], atol=1e-9)  # 2 cm above the ground
            length = _track(anim, f"/meshcat/support/edge{k}", "scale")[f][1]
            np.testing.assert_allclose(length, np.linalg.norm(polygon.points[(k + 1) % 4] - polygon.points[k]), rtol=1e-9)
        shown = [lv for lv in range(MARGIN_LEVELS) if scale[lv][f][1] > 1e-3]
        assert shown == [margin_level(row["stab_margin"])], (i, shown, row["stab_margin"])
        e = polygon.edges.index(row["stab_edge"])
        origin = _track(anim, f"/meshcat/support/critical/level{shown[0]}", "position")[f]
        np.testing.assert_allclose(origin, polygon.points[e] + [0, 0, 0.02], atol=1e-9)
        levels_seen.add(shown[0])
    assert len(levels_seen) >= 2  # the margin changes colour in this run (quintic rise, arms at rest)


def test_support_polygon_is_hidden_without_three_contacts(paper_robot):
    """Fewer than three wheels on the ground: every bar is hidden (None), the polygon has no edges."""
    from swmr.stability import support_polygon

    pts = np.array([[2.0, -1.7, 0.0], [2.0, 1.7, 0.0], [-2.0, -1.7, 0.0], [-2.0, 1.7, 0.0]])
    segs = support_segments(support_polygon(pts, np.array([True, False, True, False])), float("nan"), "")
    assert len(segs) == 4 + MARGIN_LEVELS and all(v is None for v in segs.values())
    segs = support_segments(support_polygon(pts, np.array([True, True, True, False])), 0.3, "FL-BR")
    assert segs["edge3"] is None and [k for k in segs if k.startswith("critical") and segs[k]] == ["critical/level3"]


def test_heightmap_from_result_is_exact_under_the_wheels(paper_robot, scenario, result):
    """The terrain rebuilt from terrain_<W> gives back the recorded heights at the wheel centres,
    and the true terrain within the interpolation error between samples (8 cm apart)."""
    import pinocchio as pin

    hm = heightmap_from_result(result, paper_robot)
    data = paper_robot.model.createData()
    for i in range(0, len(result.t), 7):
        pin.framesForwardKinematics(paper_robot.model, data, result.q[i])
        for w, ref in paper_robot.wheels.items():
            x, y = data.oMf[ref.frame_id].translation[:2]
            y_track = paper_robot.params.wheel.position(w)[1]
            np.testing.assert_allclose(hm.height(x, y_track), result.df[f"terrain_{w}"].iloc[i], atol=1e-9)
            np.testing.assert_allclose(hm.height(x, y_track), scenario.terrain.height(x, y), atol=2e-3)
    assert float(result.df["terrain_FR"].max()) > 0.01  # the run does reach the rise


@pytest.mark.slow
def test_server_listens_on_loopback_only(paper_robot, scenario, result):
    """SERVER mode: the meshcat server's web and ZeroMQ sockets listen on 127.0.0.1 and nowhere
    else (read from /proc/net/tcp*); show and play run without any browser; close ends the server."""
    with Viewer(paper_robot, scenario.terrain, mode=ViewerMode.SERVER) as viewer:
        assert viewer.url.startswith("http://127.0.0.1:")
        ports = {int(viewer.url.split(":")[2].split("/")[0]), int(viewer.server.zmq_url.rsplit(":", 1)[1])}
        listening = _listening_sockets()
        for port in ports:
            assert listening.get(port) == {"127.0.0.1"}, (port, listening.get(port))
        viewer.show(result.q[0])
        viewer.play(result, speed=50.0)
        with pytest.raises(ViewerError):
            viewer.html()
        server = viewer.server
    assert not server.running


def _listening_sockets() -> dict[int, set[str]]:
    """Port -> local addresses of the sockets in state LISTEN (IPv4 and IPv6)."""
    out: dict[int, set[str]] = {}
    for name, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        if not Path(name).exists():
            continue
        for line in Path(name).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] != "0A":  # LISTEN
                continue
            addr, port = fields[1].split(":")
            if v6:
                host = f"ipv6:{addr}"  # any IPv6 listener on the port is a failure of the check
            else:
                host = ".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0))
            out.setdefault(int(port, 16), set()).add(host)
    return out


def test_swmr_view_writes_the_page(result, tmp_path):
    """`swmr view DIR --html OUT` writes the page; a custom scenario's terrain is rebuilt from the result."""
    from swmr.cli import main

    d = result.save(tmp_path / "paper")
    out = CliRunner().invoke(main, ["view", str(d), "--html", str(tmp_path / "p.html")])
    assert out.exit_code == 0, out.output
    assert "paper's terrain" in out.output and (tmp_path / "p.html").stat().st_size > 0.8e6
    result.scenario_name = "custom"
    d2 = result.save(tmp_path / "custom")
    result.scenario_name = "paper"
    out = CliRunner().invoke(main, ["view", str(d2), "--html", str(tmp_path / "c.html")])
    assert out.exit_code == 0, out.output
    assert "rebuilt from the recorded terrain_<W> columns" in out.output


@pytest.mark.slow
def test_swmr_view_plays_on_localhost(result, tmp_path):
    """`swmr view DIR --no-wait --once` serves on 127.0.0.1, prints the URL, plays and exits."""
    from swmr.cli import main

    d = result.save(tmp_path / "paper")
    out = CliRunner().invoke(main, ["view", str(d), "--no-wait", "--once", "--speed", "50"])
    assert out.exit_code == 0, out.output
    assert re.search(r"http://127\.0\.0\.1:\d+/static/", out.output)


def test_swmr_view_reports_a_missing_result(tmp_path):
    from swmr.cli import main

    out = CliRunner().invoke(main, ["view", str(tmp_path)])
    assert out.exit_code != 0 and "cannot read the result" in out.output


def test_swmr_simulate_view_plays_the_run(tmp_path, monkeypatch):
    """`swmr simulate --view` hands its result and terrain to play_result (run here without waiting
    for a browser and without holding the page)."""
    import swmr.cli.view_cmd as view_cmd
    from swmr.cli import main

    calls = []
    real = view_cmd.play_result

    def play(result, terrain, **kw):
        calls.append((result, terrain))
        real(result, terrain, wait=False, hold=False, speed=50.0)

    monkeypatch.setattr(view_cmd, "play_result", play)
    out = CliRunner().invoke(main, ["simulate", "--duration", "0.3", "--no-plot", "--view", "--out", str(tmp_path / "r")])
    assert out.exit_code == 0, out.output
    assert len(calls) == 1 and isinstance(calls[0][1], PaperTerrain) and len(calls[0][0]) == 31
    assert "http://127.0.0.1:" in out.output


def test_swmr_view_takes_the_terrain_of_a_scenario_file(result, tmp_path):
    """--scenario FILE.toml draws that file's terrain (here scenarios/paper.toml)."""
    from swmr.cli import main

    toml = Path(__file__).resolve().parent.parent / "scenarios" / "paper.toml"
    d = result.save(tmp_path / "paper")
    out = CliRunner().invoke(main, ["view", str(d), "--scenario", str(toml), "--html", str(tmp_path / "p.html")])
    assert out.exit_code == 0, out.output
    assert f"terrain of {toml}" in out.output


def _scene_transforms(viewer) -> dict[str, np.ndarray]:
    """Each scene node's 4x4 transform (meshcat's column-major matrix) from the viewer's page."""
    cmds = _commands(viewer.html())
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds if c["type"] == "set_transform"}


def test_tire_robot_wheels_turn_and_steer_in_the_viewer():
    """On tire traction each wheel shows a spoke (a box, URDF visual wheel_<W>_spoke, Pinocchio's
    wheel_<W>_1) and the wheel visuals follow the joints: turning the FR spin joint by 0.7 rad turns
    its spoke by Ry(0.7) about the wheel centre, steering FR by 0.3 rad turns its tyre by Rz(0.3);
    the other wheels stay where they were."""
    import pinocchio as pin

    import swmr
    from swmr import PAPER

    robot = swmr.build_robot(dataclasses.replace(PAPER, traction="tire"))
    assert "wheel_FR_spoke" in robot.urdf_xml
    viewer = Viewer(robot)
    q0 = robot.home_configuration((0.0, 0.0, 1.0))
    viewer.show(q0)
    objects = {c["path"]: c for c in _commands(viewer.html()) if c["type"] == "set_object"}
    for w in ("FR", "FL", "BR", "BL"):
        spoke = objects[f"/meshcat/robot/visuals/wheel_{w}_1"]
        assert spoke["object"]["geometries"][0]["type"] == "BoxGeometry"
    before = _scene_transforms(viewer)

    fr = robot.wheels["FR"]
    spun = q0.copy()
    spun[fr.spin.idx_q: fr.spin.idx_q + 2] = (np.cos(0.7), np.sin(0.7))  # continuous joint: (cos, sin)
    viewer.show(spun)
    after = _scene_transforms(viewer)
    spoke, tyre = "/meshcat/robot/visuals/wheel_FR_1", "/meshcat/robot/visuals/wheel_FR_0"
    centre = before[tyre][:3, 3]
    turn = pin.utils.rotate("y", 0.7)
    # rotations of unit matrices: round-off only
    np.testing.assert_allclose(after[spoke][:3, :3], turn @ before[spoke][:3, :3], atol=1e-12)
    np.testing.assert_allclose(after[spoke][:3, 3] - centre, turn @ (before[spoke][:3, 3] - centre), atol=1e-12)
    for other in ("FL", "BR", "BL"):
        path = f"/meshcat/robot/visuals/wheel_{other}_1"
        np.testing.assert_array_equal(after[path], before[path])

    steered = q0.copy()
    steered[fr.steer.idx_q] = 0.3
    viewer.show(steered)
    after = _scene_transforms(viewer)
    np.testing.assert_allclose(after[tyre][:3, :3], pin.utils.rotate("z", 0.3) @ before[tyre][:3, :3], atol=1e-12)
    np.testing.assert_allclose(after[tyre][:3, 3], centre, atol=1e-12)  # steered about the wheel centre


def test_tire_force_arrows_start_at_the_contact_point_with_the_world_force():
    """With tire traction the green arrow of each wheel is the whole ground force (tire_F{x,y,z}_W,
    slip forces included) drawn from the contact point (contact_{x,y,z}_W), at the legend's scale."""
    import swmr
    from swmr import PAPER
    from swmr.crosscheck.mujoco import simulate_mujoco
    from swmr.driver import DriverParams

    params = dataclasses.replace(PAPER, traction="tire")
    sc = Scenario.paper().replace(robot=params, duration=0.2)  # braking from 0.05 s: slip forces
    sc = sc.replace(maneuver=dataclasses.replace(sc.maneuver, driver=DriverParams(brake_time=0.05)))
    result = simulate_mujoco(sc)
    viewer = Viewer(swmr.build_robot(params), sc.terrain)
    viewer.load(result)
    i = len(result) - 1
    arrows = viewer._arrow_vectors(result, i)
    row = result.df.iloc[i]
    for w in ("FR", "FL", "BR", "BL"):
        p, vec = arrows[f"tire_{w}"]
        np.testing.assert_array_equal(p, [row[f"contact_{c}_{w}"] for c in "xyz"])
        np.testing.assert_allclose(vec * viewer.scales.tire, [row[f"tire_F{c}_{w}"] for c in "xyz"], rtol=1e-15)
    assert row["tire_Fx_FR"] < -1e4  # [N]: the locked wheels brake, the arrow leans back


def _set_object(page: str, path: str) -> dict:
    return next(c for c in _commands(page) if c["type"] == "set_object" and c["path"] == path)


def _check_surface_on_grid(hm, obj: dict, x_covered: tuple[float, float], y_covered: tuple[float, float]) -> None:
    """Every vertex of the surface sent to meshcat is a grid point of ``hm`` at its height z[i, j], and
    every grid point of the covered rectangle is a vertex (no subsampling on these grids)."""
    v = _vertices(obj)
    i = np.searchsorted(hm.x, v[:, 0] - 1e-4)  # float32 vertices: x within ~2e-6 m of a grid line
    j = np.searchsorted(hm.y, v[:, 1] - 1e-4)
    # float32 has a 24-bit mantissa: at |x| < 64 m the rounding is below 4e-6 m, at |z| < 1 m below 6e-8 m
    np.testing.assert_allclose(v[:, 0], hm.x[i], atol=4e-6)
    np.testing.assert_allclose(v[:, 1], hm.y[j], atol=4e-6)
    np.testing.assert_allclose(v[:, 2], hm.z[i, j], atol=1e-7)
    inside_x = np.flatnonzero((hm.x >= x_covered[0]) & (hm.x <= x_covered[1]))
    inside_y = np.flatnonzero((hm.y >= y_covered[0]) & (hm.y <= y_covered[1]))
    drawn = set(zip(i.tolist(), j.tolist()))
    assert {(a, b) for a in inside_x.tolist() for b in inside_y.tolist()} <= drawn
    assert len(drawn) == len(v)  # each grid point once
    faces = np.frombuffer(obj["object"]["geometries"][0]["data"]["index"]["array"].data, dtype="<u4")
    assert faces.max() == len(v) - 1 and faces.size % 3 == 0


def test_a_heightmap_is_drawn_as_its_grid_surface(paper_robot, result, tmp_path):
    """A Heightmap terrain is one triangulated surface (not strips under the tracks) whose vertices are
    its grid points at its heights, over the area driven (the base's x range +- 5 m at least) and across
    the whole robot (the grid's full width here, 2 x 3 m: wider than the 3.8 m between the outer tire
    edges). The grid is uneven in x and random in z, so a resampled or shifted surface fails."""
    from swmr.terrain import Heightmap

    rng = np.random.default_rng(7)
    x = np.cumsum(rng.uniform(0.15, 0.45, 200)) - 10.0  # about -10 .. 50 m
    y = np.linspace(-3.0, 3.0, 25)
    hm = Heightmap(x, y, rng.normal(0.0, 0.05, (x.size, y.size)))
    page = Viewer(paper_robot, hm).export_html(result, tmp_path / "hm.html").read_text()
    assert not any(c.get("path", "").startswith("/meshcat/terrain/") and c["path"] != "/meshcat/terrain/heightmap"
                   for c in _commands(page) if c["type"] == "set_object")
    base_x = result.q[:, 0]
    _check_surface_on_grid(hm, _set_object(page, "/meshcat/terrain/heightmap"),
                           (base_x.min() - 5.0, base_x.max() + 5.0), (y[0], y[-1]))


@pytest.mark.slow
def test_a_2d_iso8608_road_is_drawn_as_its_grid_surface(paper_robot, result, tmp_path):
    """ISO8608Road(surface="2d") (a Heightmap, 1 s to generate) is drawn on its grid points as well."""
    from swmr.iso8608 import ISO8608Road

    road = ISO8608Road("C", length=60.0, surface="2d", seed=3)
    page = Viewer(paper_robot, road, forces=False).export_html(result, tmp_path / "road.html").read_text()
    base_x = result.q[:, 0]
    _check_surface_on_grid(road, _set_object(page, "/meshcat/terrain/heightmap"),
                           (base_x.min() - 5.0, base_x.max() + 5.0), (road.y[0], road.y[-1]))


def test_tip_trails_are_the_tip_frames_forward_kinematics(paper_robot, scenario, result, tmp_path):
    """trails=True draws one line per arm whose points are Pinocchio's placement of the arm's tip frame
    (forwardKinematics + updateFramePlacement) at the animation's samples; without it, no trail."""
    import pinocchio as pin

    page = Viewer(paper_robot, scenario.terrain, trails=True).export_html(result, tmp_path / "t.html").read_text()
    anim = _commands(page)[-1]
    fps = next(a["clip"]["fps"] for a in anim["animations"])
    stride = int(round(1.0 / (fps * np.median(np.diff(result.t)))))
    model, data = paper_robot.model, paper_robot.model.createData()
    for arm in ("armR", "armL"):
        frame = model.getFrameId(f"{arm}_tip")
        expected = []
        for q in result.q[::stride]:
            pin.forwardKinematics(model, data, q)
            expected.append(pin.updateFramePlacement(model, data, frame).translation.copy())
        points = _vertices(_set_object(page, f"/meshcat/trails/{arm}"))
        assert points.shape == (len(expected), 3)
        np.testing.assert_allclose(points, expected, atol=4e-6)  # float32 at |x| < 64 m
        assert np.ptp(points[:, 0]) > 5.0  # the tip travels with the base (8 m/s for 1 s)
    assert "the trail of each arm" in page  # the legend
    plain = Viewer(paper_robot, scenario.terrain).export_html(result, tmp_path / "p.html").read_text()
    assert all("/trails/" not in c.get("path", "") for c in _commands(plain))


def test_a_tip_trail_is_the_recorded_tip_columns_else_the_recorders_kinematics(paper_robot, result):
    """tip_trail takes the table's <arm>_tip_x/_y/_z where it has them (shifted columns come back
    shifted: they are read, not recomputed) and, without a table or without those columns, computes
    what the recorder records (the same numbers, to rounding: 1e-12 m)."""
    from swmr.viz.scene import tip_trail

    rows = np.arange(0, len(result.t), 50)
    qs, table = result.q[rows], result.df.iloc[rows]
    columns = [f"armR_tip_{c}" for c in "xyz"]
    shifted = table.copy()
    shifted[columns] += 1.0
    np.testing.assert_array_equal(tip_trail(paper_robot, qs, "armR", shifted), table[columns].to_numpy() + 1.0)
    computed = tip_trail(paper_robot, qs, "armR")
    np.testing.assert_allclose(computed, table[columns].to_numpy(), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(tip_trail(paper_robot, qs, "armR", table.drop(columns=columns)), computed)
    with pytest.raises(ParameterError, match="one row per configuration"):
        tip_trail(paper_robot, qs, "armR", table.iloc[:-1])


def test_a_trail_leaves_out_the_rows_that_are_not_finite(paper_robot, scenario, result, tmp_path):
    """A diverged run's NaN row (here the first and the last sample's tip columns) is left out of the
    trail: meshcat gets only finite points, the others unchanged."""
    df = result.df.copy()
    nan_rows = [0, len(df) - 1]
    for arm in ("armR", "armL"):
        for c in "xyz":
            df.loc[nan_rows, f"{arm}_tip_{c}"] = np.nan
    broken = dataclasses.replace(result, df=df)
    page = Viewer(paper_robot, scenario.terrain, trails=True).export_html(broken, tmp_path / "t.html").read_text()
    anim = _commands(page)[-1]
    fps = next(a["clip"]["fps"] for a in anim["animations"])
    stride = int(round(1.0 / (fps * np.median(np.diff(result.t)))))
    for arm in ("armR", "armL"):
        recorded = df[[f"{arm}_tip_{c}" for c in "xyz"]].to_numpy()[::stride]
        expected = recorded[np.all(np.isfinite(recorded), axis=1)]
        points = _vertices(_set_object(page, f"/meshcat/trails/{arm}"))
        assert len(expected) == len(recorded) - 1  # row 0 is an animation frame and is gone
        assert np.all(np.isfinite(points))
        np.testing.assert_allclose(points, expected, atol=4e-6)  # float32 at |x| < 64 m


def test_the_page_has_the_timeline_and_its_clock(paper_robot, scenario, result, tmp_path):
    """The offline page has the scrubber and the readout, and the clock node maps animation time to the
    result's time: the first frame at t[0], 1 simulated second per second at speed 1."""
    page = Viewer(paper_robot, scenario.terrain).export_html(result, tmp_path / "run.html").read_text()
    assert 'id="swmr-scrubber"' in page and 'id="swmr-time"' in page
    props = {c["property"]: c["value"] for c in _commands(page)
             if c["type"] == "set_property" and c["path"] == "/swmr_clock"}
    assert props == {"swmr_t0": float(result.t[0]), "swmr_rate": 1.0}


def test_swmr_view_draws_the_trails(result, tmp_path):
    """`swmr view DIR --html OUT --trails` writes a page with one tip trail per arm; without it none."""
    from swmr.cli import main

    d = result.save(tmp_path / "paper")
    out = CliRunner().invoke(main, ["view", str(d), "--html", str(tmp_path / "t.html"), "--trails"])
    assert out.exit_code == 0, out.output
    paths = {c.get("path") for c in _commands((tmp_path / "t.html").read_text())}
    assert {"/meshcat/trails/armR", "/meshcat/trails/armL"} <= paths


def test_the_package_re_exports_the_viewer():
    """`from swmr.viz import Viewer` is the class of swmr.viz.viewer; every name of swmr.viz.__all__
    exists; no module of the viewer imports a private name (``_x``) of another module."""
    import ast

    import swmr.viz
    import swmr.viz.viewer

    assert swmr.viz.Viewer is swmr.viz.viewer.Viewer and swmr.viz.ViewerMode is swmr.viz.viewer.ViewerMode
    assert all(hasattr(swmr.viz, name) for name in swmr.viz.__all__)
    root = Path(swmr.viz.__file__).parent
    for path in [*root.glob("*.py"), root.parent / "cli" / "view_cmd.py"]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"{path.name} imports {private} from {node.module}"
