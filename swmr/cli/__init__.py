"""The ``swmr`` command line: ``swmr model | simulate | verify | view``.

Each sub-command lives in its own module of this package (heavy imports inside the
command, so ``swmr --help`` stays quick) and is registered here.
"""

from __future__ import annotations

import logging

import click

from swmr.cli import model_cmd, simulate_cmd, verify_cmd, view_cmd  # the modules (not shadowed)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
@click.version_option(package_name="swmr")
def main(verbose: int) -> None:
    """Dynamics of suspended wheeled mobile robots with manipulator arms."""
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


for command in (model_cmd.model_cmd, simulate_cmd.simulate_cmd, verify_cmd.verify_group, view_cmd.view_cmd):
    main.add_command(command)
