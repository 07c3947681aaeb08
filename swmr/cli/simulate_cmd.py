"""``swmr simulate``: run a scenario (default: the paper's) and write its results."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import click


def _summary_text(result, out_dir: Path) -> str:
    s = result.summary()
    ch = s["channels"]
    info = result.info
    lines = [
        f"scenario {s['scenario']}: {s['duration']:.2f} s simulated in {info['steps']} steps of "
        f"{1e3 * info['dt']:.3g} ms",
        f"wall time {info['wall_time']:.2f} s, {info['us_per_step']:.0f} us/step, "
        f"real-time factor {info['real_time_factor']:.1f}",
        "",
        f"{'channel':<22}{'min':>12}{'max':>12}{'rms':>12}",
    ]

    def row(name, col, scale=1.0, unit=""):
        c = ch[col]
        lines.append(f"{name:<22}{c['min'] * scale:>12.4g}{c['max'] * scale:>12.4g}{c['rms'] * scale:>12.4g}  {unit}")

    row("base z", "base_z", 1.0, "m")
    row("roll", "base_roll", 57.29577951308232, "deg")
    row("pitch", "base_pitch", 57.29577951308232, "deg")
    row("forward speed", "base_vx", 1.0, "m/s")
    for w in ("FR", "FL", "BR", "BL"):
        row(f"suspension {w}", f"susp_force_{w}", 1e-3, "kN")
    for w in ("FR", "FL", "BR", "BL"):
        row(f"tire {w}", f"tire_force_{w}", 1e-3, "kN")
    for arm in result.params.arm_names:
        row(f"{arm} f1_z", f"{arm}_f1_z", 1e-3, "kN")
        row(f"{arm} n1_y", f"{arm}_n1_y", 1e-3, "kN m")
    lines.append("")
    lines.append(f"results in {out_dir}/")
    return "\n".join(lines)


@click.command("simulate")
@click.argument("scenario_file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--duration", type=float, help="Simulated time [s] (default: the scenario's).")
@click.option("--dt", type=float, help="Integration step [s] (default: the scenario's).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (default: results/<scenario>/).")
@click.option("--format", "fmt", type=click.Choice(["csv", "parquet"]), default="csv", show_default=True)
@click.option("--no-plot", is_flag=True, help="Do not write the PNG figures.")
@click.option("--view", is_flag=True, help="Play the result in the meshcat viewer at the end.")
def simulate_cmd(scenario_file, duration, dt, out_dir, fmt, no_plot, view):
    """Simulate SCENARIO_FILE (a TOML file; default: the paper's benchmark)."""
    from swmr.errors import SimulationDiverged, SwmrError
    from swmr.maneuver import Scenario
    from swmr.scenario_file import load_scenario
    from swmr.simulate import simulate

    try:
        scenario = load_scenario(scenario_file) if scenario_file else Scenario.paper()
    except SwmrError as err:
        raise click.ClickException(str(err)) from None
    out_dir = out_dir or Path("results") / scenario.name
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise click.ClickException("--format parquet needs pyarrow: pip install 'swmr[parquet]'") from None
    try:
        result = simulate(scenario, duration=duration, dt=dt, progress=sys.stderr.isatty())
    except SimulationDiverged as err:
        if err.partial is not None and len(err.partial):
            err.partial.save(out_dir, format=fmt)
            if scenario_file is not None:
                shutil.copyfile(scenario_file, out_dir / "scenario.toml")
            click.echo(f"saved the {len(err.partial)} samples before the divergence in {out_dir}/", err=True)
        raise click.ClickException(str(err)) from None
    except SwmrError as err:
        raise click.ClickException(str(err)) from None
    result.save(out_dir, format=fmt)
    if scenario_file is not None:  # keep the scenario with its results (swmr view reads its terrain)
        shutil.copyfile(scenario_file, out_dir / "scenario.toml")
    if not no_plot:
        from swmr.plots import plot_responses, plot_terrain

        plot_responses(result.df, out_dir, result.params.arm_names)
        ys = {w: result.params.wheel.position(w)[1] for w in ("FR", "FL")}
        x0, x1 = float(result.df["base_x"].iloc[0]) - 5, float(result.df["base_x"].iloc[-1]) + 5
        try:
            plot_terrain(scenario.terrain, {"right": ys["FR"], "left": ys["FL"]}, (x0, x1), out_dir / "terrain.png")
        except SwmrError as err:  # e.g. a heightmap smaller than the plotted range
            click.echo(f"terrain figure skipped: {err}", err=True)
    click.echo(_summary_text(result, out_dir))
    if view:
        from swmr.cli.view_cmd import play_result  # provided by the viewer module

        play_result(result, scenario.terrain)
