"""``swmr sweep SPEC.toml``: a design study (:mod:`swmr.sweep`); ``swmr sweep report DATASET``: its maps."""

from __future__ import annotations

from pathlib import Path

import click


class SweepGroup(click.Group):
    """``swmr sweep SPEC.toml ...`` is ``swmr sweep run SPEC.toml ...``; ``swmr sweep report DATASET``
    the report."""

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


@click.group("sweep", cls=SweepGroup, context_settings={"help_option_names": ["-h", "--help"]})
def sweep_group() -> None:
    """Run the sweep SPEC.toml (``swmr sweep SPEC.toml``), or report on a dataset (``swmr sweep report DATASET``)."""


@sweep_group.command("run")
@click.argument("spec", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="The dataset folder (default: sweeps/<spec name>). A sweep started again on it runs only what is missing.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Start a Dask distributed.LocalCluster of N worker processes (default: local worker processes).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on the existing Dask cluster at ADDRESS (e.g. tcp://host:8786).")
@click.option("--processes", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: the CPUs); not with --workers or --scheduler.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="A progress bar on stderr.")
def sweep_run(spec: Path, out: Path | None, workers: int | None, scheduler: str | None, processes: int | None,
              progress: bool) -> None:
    """Run the sweep SPEC.toml into its dataset (one Parquet row file per run)."""
    from swmr import sweep

    if processes is not None and (workers is not None or scheduler is not None):
        raise click.UsageError("--processes is for the local default, not with --workers or --scheduler")
    if workers is not None and scheduler is not None:
        raise click.UsageError("give --workers (a new LocalCluster) or --scheduler (an existing cluster), not both")
    parsed = sweep.Spec.load(spec)
    out = out if out is not None else sweep.default_out(parsed)
    df = sweep.run(parsed, out=out, workers=workers, scheduler=scheduler, processes=processes, progress=progress)
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    parts = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    click.echo(f"{out}: {len(df)} runs ({parts or 'none'})")


@sweep_group.command("report")
@click.argument("dataset", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder of report.md and its figures (default: the report's own default).")
def sweep_report_cmd(dataset: Path, out_dir: Path | None) -> None:
    """Write the report of the sweep DATASET: heat map, Pareto front, summary table (report.md)."""
    try:
        from swmr.sweep_report import write_report
    except ImportError as err:
        raise click.ClickException(f"swmr sweep report needs swmr.sweep_report.write_report, which is missing ({err})") from None
    path = write_report(dataset, out_dir)
    click.echo(str(path))
