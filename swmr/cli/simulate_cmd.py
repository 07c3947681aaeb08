"""``swmr simulate``: run a scenario (default: the paper's) and write its results.

The results go into a result folder (:mod:`swmr.result_files`), complete or not at
all, streamed as the run goes (:class:`swmr.result_writer.ResultWriter`): memory
stays bounded whatever the duration. The folder is locked for the whole run (a second
run into the same ``--out`` is refused at once). Whatever ends the run -- its end, a
divergence, a failed plausibility check, Ctrl-C or SIGTERM -- the samples computed are
saved. If the folder cannot be written, they go to a rescue folder that is named
(``./swmr-rescued-<scenario>-<time>-<pid>-<hex>/``, else in the system's temporary folder) and the
exit status is 1. Exit status: 0 ok; 1 error, divergence, physically invalid or rescued;
130 / 143 after Ctrl-C / SIGTERM (the samples so far saved, status ``interrupted``).
"""

from __future__ import annotations

import os
import secrets
import signal
import sys
import tempfile
import time
from pathlib import Path

import click

from swmr.run_summary import stability_lines, summary_text  # noqa: F401 - stability_lines: importers of this module


def release_memory() -> None:
    """Hand freed memory back to the system (glibc ``malloc_trim``), so that the next phase of the
    command does not stack its peak on the previous one's."""
    import ctypes
    import gc

    gc.collect()
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


def rescue_folders(scenario_name: str) -> list[Path]:
    """Where the results go when the chosen folder cannot be written, in order.

    Named ``swmr-rescued-<scenario>-<UTC time>-<pid>-<6 hex>``: two runs rescued in the same
    second never share a folder.
    """
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    name = f"swmr-rescued-{scenario_name}-{stamp}-{os.getpid()}-{secrets.token_hex(3)}"
    return [Path.cwd() / name, Path(tempfile.gettempdir()) / name]


def _warn(line: str) -> None:
    """A line on stderr (a figure skipped, say)."""
    click.echo(line, err=True)


@click.command("simulate")
@click.argument("scenario_file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--duration", type=float, help="Simulated time [s] (default: the scenario's).")
@click.option("--dt", type=float, help="Integration step [s] (default: the scenario's).")
@click.option("--rtol", type=float, help="Choose the step for this relative error instead of --dt: the base's "
              "estimated error <= rtol x its longest side [m] and rtol [rad] (pilot runs, swmr.step_size.choose_step).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (default: results/<scenario>/); replaced as a whole.")
@click.option("--format", "fmt", type=click.Choice(["csv", "parquet"]), default="csv", show_default=True)
@click.option("--no-plot", is_flag=True, help="Do not write the PNG figures.")
@click.option("--view", is_flag=True, help="Play the result in the meshcat viewer at the end.")
@click.option("--trails", is_flag=True, help="With --view: draw the trail of each arm's tip.")
def simulate_cmd(scenario_file, duration, dt, rtol, out_dir, fmt, no_plot, view, trails):
    """Simulate SCENARIO_FILE (a TOML file; default: the paper's benchmark)."""
    if trails and not view:
        raise click.UsageError("--trails draws in the viewer: give --view with it")
    from swmr.errors import PhysicallyInvalid, ResultFileError, SimulationDiverged, SimulationInterrupted, SwmrError
    from swmr.maneuver import Scenario
    from swmr.result_writer import ResultWriter
    from swmr.scenario_file import load_scenario
    from swmr.simulate import StopRequest, simulate
    from swmr.terrain import Heightmap

    try:
        scenario = load_scenario(scenario_file) if scenario_file else Scenario.paper()
    except SwmrError as err:
        raise click.ClickException(str(err)) from None
    choice = None
    if rtol is not None:
        from swmr.step_size import choose_step

        if dt is not None:
            raise click.ClickException("--rtol chooses the step: give --dt or --rtol, not both")
        try:
            choice = choose_step(scenario.replace(duration=duration) if duration is not None else scenario, rtol)
        except SwmrError as err:
            raise click.ClickException(str(err)) from None
        dt = choice["dt"]
        tried = ", ".join(f"{1e3 * p['dt']:.4g} ms: {p['local_position_m']:.2g} m / {p['local_attitude_rad']:.2g} rad"
                          for p in choice["pilots"])
        click.echo(f"--rtol {rtol:g}: dt = {1e3 * dt:.4g} ms (tolerance {choice['tolerance_m']:.2g} m / "
                   f"{choice['tolerance_rad']:.2g} rad; pilots {tried})"
                   + ("" if choice["met"] else "; not met by the smallest step tried"), err=True)
    out_dir = out_dir or Path("results") / scenario.name
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise click.ClickException("--format parquet needs pyarrow: pip install 'swmr[parquet]'") from None

    with StopRequest((signal.SIGINT, signal.SIGTERM)) as stop:  # ends the run at the next step, then saves
        try:
            writer = ResultWriter(out_dir, params=scenario.robot, scenario_name=scenario.name, format=fmt,
                                  command=list(sys.argv), fallbacks=rescue_folders(scenario.name))
        except ResultFileError as err:
            raise click.ClickException(str(err)) from None
        if writer.failures:
            where, why = writer.failures[0]
            click.echo(f"warning: cannot write {where}/ ({why}); the results will go to {writer.destination}/",
                       err=True)
        ended = None
        try:
            info = simulate(scenario, duration=duration, dt=dt, progress=True if sys.stderr.isatty() else "lines",
                            sink=writer, stop=stop).info
        except (SimulationDiverged, PhysicallyInvalid, SimulationInterrupted) as err:
            ended, info = err, err.partial.info if err.partial is not None else None
        except SwmrError as err:
            writer.abort()
            raise click.ClickException(str(err)) from None
        except BaseException:
            writer.abort()
            raise
        if info is not None and choice is not None:
            info = {**info, "step_choice": choice}
        if info is None or not writer.samples:
            writer.abort()
            raise click.ClickException(f"{ended}; no samples to save")
        try:
            if scenario_file is not None:  # the scenario with its results
                try:
                    writer.add_copy("scenario.toml", scenario_file)
                except OSError as err:  # the source went away during the run: the samples are kept
                    click.echo(f"warning: {scenario_file} not copied into the result ({err.strerror or err})",
                               err=True)
            if isinstance(scenario.terrain, Heightmap):  # so that `swmr view` works anywhere
                writer.add_heightmap(scenario.terrain)
            writer.finish(info)  # the data files first: the figures then reuse the memory that took
            if not no_plot:
                from swmr.plots import write_run_figures  # matplotlib only when drawing

                table = writer.plot_table()
                release_memory()
                # best-effort: figures that fail are a warning, the data are saved
                failed = writer.add(lambda folder: write_run_figures(table, scenario, folder, info, note=_warn),
                                    optional=True)
                if failed is not None:
                    click.echo(f"warning: figures not written: {type(failed).__name__}: {failed}", err=True)
                del table
            summary = writer.summary(info)
            final = writer.commit(info)
        except ResultFileError as err:
            writer.abort()
            raise click.ClickException(f"{err}; the {writer.samples} samples are lost") from None
        except BaseException:
            writer.abort()
            raise

    click.echo(summary_text(summary, scenario.robot.arm_names, final))
    rescued = ""
    if writer.failures:
        where, why = writer.failures[0]
        rescued = f"could not save to {where}/ ({why}); saved in {final}/ instead"
    if isinstance(ended, SimulationInterrupted):
        click.echo(f"{ended}; saved in {final}/ (status interrupted)", err=True)
        if rescued:
            click.echo(f"Error: {rescued}", err=True)
        click.get_current_context().exit(128 + (stop.signum or signal.SIGINT))
    if stop.signum is not None:  # arrived after the last step: the complete run is saved, then we stop
        click.echo(f"{signal.Signals(stop.signum).name} received while saving; the complete run is saved in "
                   f"{final}/", err=True)
        click.get_current_context().exit(128 + stop.signum)
    if ended is not None:
        what = "before the divergence" if isinstance(ended, SimulationDiverged) else "up to the failed check"
        raise click.ClickException(f"{ended}; the {writer.samples} samples {what} are saved in {final}/"
                                   + (f"; {rescued}" if rescued else ""))
    if rescued:
        raise click.ClickException(rescued)
    if view:
        from swmr.cli.view_cmd import play_result  # provided by the viewer module
        from swmr.result import Result

        play_result(Result.load(final), scenario.terrain, trails=trails)
