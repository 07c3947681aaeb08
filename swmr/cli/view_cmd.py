"""``swmr view``: play a saved result in the browser, or write it as an HTML page.

The terrain: a result folder (``robot.json``, ``state.npz``, ``timeseries.csv``,
``summary.json``) does not store its terrain. ``swmr view`` takes, in order:

1. the terrain of ``--scenario FILE.toml`` when given;
2. the heightmap of ``RESULT_DIR/heightmap.npz``: ``swmr simulate`` saves there the grid
   of a heightmap terrain, so the folder works wherever it is moved (the relative path in
   its copy of the scenario file would not);
3. the terrain of ``RESULT_DIR/scenario.toml`` (``swmr simulate FILE.toml`` keeps a copy there);
4. the paper's terrain when ``summary.json`` names the scenario ``paper``;
5. else a heightmap rebuilt from the recorded ground height under each wheel
   (the ``terrain_<W>`` columns, :func:`swmr.viz.heightmap_from_result`):
   exact under the wheels, interpolated between and across the tracks.
"""

from __future__ import annotations

import time
from pathlib import Path

import click


def result_terrain(result, scenario_file: Path | None = None, result_dir: Path | None = None):
    """The terrain to draw under ``result`` and a few words on where it came from.

    ``result_dir`` must have been read by :meth:`swmr.result.Result.load` (which checked its files).
    """
    from swmr.result_writer import HEIGHTMAP

    if scenario_file is None and result_dir is not None and (Path(result_dir) / HEIGHTMAP).is_file():
        from swmr.terrain import Heightmap

        path = Path(result_dir) / HEIGHTMAP
        return Heightmap.load(path), f"the heightmap saved with the result ({path})"
    if scenario_file is None and result_dir is not None and (Path(result_dir) / "scenario.toml").exists():
        scenario_file = Path(result_dir) / "scenario.toml"
    if scenario_file is not None:
        from swmr.scenario_file import load_terrain

        return load_terrain(scenario_file), f"terrain of {scenario_file}"
    if result.scenario_name == "paper":
        from swmr.terrain import PaperTerrain

        return PaperTerrain(), "the paper's terrain (summary.json: scenario 'paper')"
    from swmr.viz import heightmap_from_result

    return heightmap_from_result(result), "rebuilt from the recorded terrain_<W> columns"


def play_result(result, terrain, *, speed: float = 1.0, wait: bool = True, loop: bool = False,
                hold: bool = True, forces: bool = True, trails: bool = False) -> None:
    """Play ``result`` on a meshcat server bound to 127.0.0.1; prints its URL.

    Args:
        result: A :class:`~swmr.result.Result`.
        terrain: The ground to draw (or None).
        speed: Playback speed, 1 = real time.
        wait: Wait for a browser to open the page before playing.
        loop: Play again and again (until Ctrl-C).
        hold: After playing, keep the server (and the page) alive until Ctrl-C.
        forces: Draw the force arrows.
        trails: Draw the trail of each arm's tip.
    """
    from swmr.viz import Viewer, ViewerMode

    with Viewer(result.params, terrain, mode=ViewerMode.SERVER, forces=forces, trails=trails) as viewer:
        click.echo(f"meshcat viewer: {viewer.url}  (on 127.0.0.1 only; Ctrl-C to stop)")
        try:
            viewer.load(result)
            viewer.show(result.q[0])
            if viewer.scales is not None:
                click.echo(viewer.scales.legend())
            if wait:
                click.echo("waiting for a browser to open the page ...")
                viewer.wait_for_browser()
            viewer.play(result, speed=speed, loop=loop)
            if hold:
                click.echo("played; the page stays up until Ctrl-C")
                while True:
                    time.sleep(1.0)
        except KeyboardInterrupt:
            pass


@click.command("view")
@click.argument("result_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--html", "html_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write a self-contained HTML page with the animation instead of serving it.")
@click.option("--scenario", "scenario_file", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="TOML scenario whose terrain to draw (default: see swmr.cli.view_cmd).")
@click.option("--speed", type=click.FloatRange(min=0.0, min_open=True), default=1.0, show_default=True,
              help="Playback speed (1 = real time).")
@click.option("--no-forces", is_flag=True, help="Do not draw the force arrows.")
@click.option("--trails", is_flag=True, help="Draw the trail of each arm's tip over the run.")
@click.option("--no-wait", is_flag=True, help="Play at once, without waiting for a browser.")
@click.option("--once", is_flag=True, help="Exit after playing once (default: keep the page up until Ctrl-C).")
@click.option("--loop", is_flag=True, help="Play again and again until Ctrl-C.")
def view_cmd(result_dir: Path, html_path: Path | None, scenario_file: Path | None, speed: float,
             no_forces: bool, trails: bool, no_wait: bool, once: bool, loop: bool) -> None:
    """Play the result saved in RESULT_DIR (by `swmr simulate`) in the browser, or write --html."""
    from swmr.errors import SwmrError
    from swmr.result import Result
    from swmr.viz import Viewer

    try:
        result = Result.load(result_dir)
    except (SwmrError, FileNotFoundError, KeyError) as err:
        raise click.ClickException(f"cannot read the result in {result_dir}: {err}") from None
    try:
        terrain, where = result_terrain(result, scenario_file, result_dir)
    except (SwmrError, FileNotFoundError, KeyError) as err:
        source = scenario_file if scenario_file is not None else "the terrain saved with it"
        raise click.ClickException(f"cannot read the terrain for {result_dir} from {source}: {err}") from None
    click.echo(f"{result_dir}: scenario {result.scenario_name}, {len(result)} samples, "
               f"{result.t[-1] - result.t[0]:.2f} s; terrain: {where}")
    if html_path is not None:
        path = Viewer(result.params, terrain, forces=not no_forces, trails=trails).export_html(result, html_path)
        click.echo(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB); open it in a browser, no server needed")
        return
    play_result(result, terrain, speed=speed, wait=not no_wait, loop=loop, hold=not (once or loop),
                forces=not no_forces, trails=trails)
