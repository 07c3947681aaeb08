"""``swmr verify``: check swmr's models against each other."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from swmr.errors import ParameterError, SwmrError

_READ_ERRORS = (SwmrError, OSError, ValueError, KeyError)
"""What reading a scenario file or a saved result can raise: bad values (SwmrError,
ValueError, e.g. broken JSON), missing files (OSError), missing arrays (KeyError)."""


def _report(table, tolerance: float) -> bool:
    """Print the per-joint error table and the worst case; True when every row is finite and
    within ``tolerance`` (the verdict is over all rows: a NaN or inf fails, and is named)."""
    import pandas as pd

    from swmr.verify import non_finite_rows, summarize, verdict

    summary = summarize(table)
    with pd.option_context("display.max_rows", None, "display.width", 160, "display.float_format", "{:.3e}".format):
        click.echo(summary.to_string(index=False))
    ok, worst = verdict(table, tolerance)
    unit = {"f": "N", "n": "N m", "tau": "N m or N"}[worst["quantity"]]
    where = (f"sample {worst['sample']}, arm {worst['arm']}, joint {worst['joint']} ({worst['joint_name']}), "
             f"{worst['quantity']}_{worst['component']}")
    n_bad = int(non_finite_rows(table).sum())
    click.echo(
        f"\n{'first non-finite case' if n_bad else 'worst case'}: {where}: closed form "
        f"{worst['closed_form']:.17g} vs Pinocchio {worst['pinocchio']:.17g} [{unit}], "
        f"abs err {worst['abs_err']:.3e}, rel err {worst['rel_err']:.3e} (tolerance {tolerance:.1e})"
    )
    if n_bad:
        click.echo(f"FAILED: {n_bad} of {len(table)} rows are not finite (NaN or inf), the first at {where}")
    else:
        click.echo("OK" if ok else "FAILED: above tolerance")
    return ok


class _ProgressLines:
    """Prints ``model B (...): running ... done in 4.2 s`` to stderr, one line per model, as
    :func:`swmr.verify.compare.run_verification` reports the start and end of each."""

    def __init__(self) -> None:
        self.open = False

    def __call__(self, label: str, seconds: float | None) -> None:
        if seconds is None:
            click.echo(f"{label}: running ...", nl=False, err=True)
            self.open = True
        else:
            click.echo(f" done in {seconds:.1f} s", err=True)
            self.open = False

    def close(self) -> None:
        """End a line left open by a model that raised (so the error starts on its own line)."""
        if self.open:
            click.echo(" failed", err=True)
            self.open = False


def _tolerance(ctx, param, value):
    import math

    if value is not None and not (math.isfinite(value) and value >= 0.0):
        raise click.BadParameter(f"{value} must be a finite number >= 0", ctx=ctx, param=param)
    return value


@click.group("verify")
def verify_group() -> None:
    """Check the models against each other."""


@verify_group.command("wrench")
@click.option("--states", "n_states", type=click.IntRange(min=1), default=200, show_default=True,
              help="Number of random states (ignored with --trajectory).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the random states.")
@click.option("--trajectory", "result_dir", type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Check every sample of a saved simulation result instead.")
@click.option("--tolerance", type=float, default=None, callback=_tolerance,
              help="Largest accepted relative error [-] (default swmr.verify.TOLERANCE = 1e-9).")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the full error table (one row per sample, arm, joint, component).")
def wrench_cmd(n_states: int, seed: int, result_dir: Path | None, tolerance: float | None, csv_path: Path | None):
    """Closed-form joint wrenches and torques (paper eqs 18-20) vs Pinocchio's RNEA.

    Random states of the paper robot (any base orientation, end-effector wrenches), or
    every sample of a saved result. Exits with status 1 above the tolerance.
    """
    from swmr import PAPER, build_robot
    from swmr.verify import TOLERANCE, check_random_states, check_trajectory

    tol = TOLERANCE if tolerance is None else tolerance
    if result_dir is not None:
        from swmr.result import Result  # the simulation's module, imported only when needed

        try:
            result = Result.load(result_dir)
        except _READ_ERRORS as err:
            raise click.ClickException(f"cannot read a saved result in {result_dir}: {err}") from None
        robot = build_robot(result.params)
        click.echo(f"{robot.params.name}: {len(result.t)} samples of {result_dir}", err=True)
        try:  # a complex, misshapen or non-finite state is refused before anything is computed
            table = check_trajectory(robot, result.q, result.v, result.a)
        except ParameterError as err:
            raise click.ClickException(f"cannot check the state in {result_dir}: {err}") from None
    else:
        robot = build_robot(PAPER)
        click.echo(f"{robot.params.name}: {n_states} random states, seed {seed}", err=True)
        table = check_random_states(robot, n_states, seed)
    if csv_path is not None:
        try:
            table.to_csv(csv_path, index=False, float_format="%.17g")
        except OSError as err:  # a missing folder, no permission, a full disk
            raise click.ClickException(f"cannot write the error table (--csv) to {csv_path}: {err}") from None
    if not _report(table, tol):
        sys.exit(1)


@verify_group.command("sim")
@click.argument("scenario_file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output directory (default: verification/<scenario name>).")
@click.option("--duration", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="Simulated time [s] (default: the scenario's).")
def sim_cmd(scenario_file: Path | None, out_dir: Path | None, duration: float | None):
    """The whole simulation three ways: A (Pinocchio), B (the paper's analytical model), C (MuJoCo).

    C has the same force laws as A in a second engine (an independent integrator and
    multibody code, not independent physics). Runs SCENARIO_FILE (default: the paper's
    manoeuvre) with a progress line per model on stderr, prints the per-channel table
    (each nRMS's normalizer; near-zero channels flagged), writes overlay figures,
    comparison.csv and report.md, and exits with status 1 if A and C differ by more
    than 1% normalized RMS on base z, roll, pitch and the suspension forces, or 2% on
    the interaction wrenches.
    """
    from swmr.maneuver import Scenario
    from swmr.verify.channel_table import console_text
    from swmr.verify.compare import check_tolerances, run_verification

    if scenario_file is not None:
        from swmr.scenario_file import load_scenario

        try:
            scenario = load_scenario(scenario_file)
        except _READ_ERRORS as err:
            raise click.ClickException(f"cannot read the scenario {scenario_file}: {err}") from None
    else:
        scenario = Scenario.paper()
    out_dir = out_dir if out_dir is not None else Path("verification") / scenario.name
    from swmr.params import ArmParams

    paper_like = scenario.robot.traction == "paper" and all(isinstance(a, ArmParams) for a in scenario.robot.arms)
    models = "A, B and C" if paper_like else "A and C (model B has the paper's traction and swmr's own arms only)"
    click.echo(f"{scenario.name}: running {models} for {duration or scenario.duration:g} s ...", err=True)
    progress = _ProgressLines()
    try:
        table, verdict = run_verification(scenario, out_dir, duration=duration, progress=progress)
    except SwmrError as err:  # e.g. a model diverged, or the terrain is too short for the run
        progress.close()
        raise click.ClickException(str(err)) from None
    click.echo(console_text(table))
    _, bad = check_tolerances(table, model="C")
    for _, row in bad.iterrows():
        click.echo(f"A vs C: {row['channel']} nRMS {row['nrms_diff']:.3e} not below {row['tolerance']:.0e}")
    click.echo(f"report: {out_dir / 'report.md'}")
    click.echo(f"deciding channel: {verdict.reason}")
    click.echo("OK: A and C agree" if verdict else "FAILED: A and C disagree beyond the tolerance"
               if verdict.channel != "state" and "not finite" not in verdict.reason
               else "FAILED: a non-finite value (NaN or inf)")
    if not verdict:
        sys.exit(1)
