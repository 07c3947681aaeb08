"""The ``swmr`` command line: ``swmr model | simulate | verify | view``.

Each sub-command lives in its own module of this package and is registered here.
"""

from __future__ import annotations

import logging

import click

from swmr.cli.model_cmd import model_cmd


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
@click.version_option(package_name="swmr")
def main(verbose: int) -> None:
    """Dynamics of suspended wheeled mobile robots with manipulator arms."""
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


main.add_command(model_cmd)


def _register_optional() -> None:
    """Sub-commands added by later modules; each registers itself if present."""
    import importlib

    for module, name in (
        ("swmr.cli.simulate_cmd", "simulate_cmd"),
        ("swmr.cli.verify_cmd", "verify_group"),
        ("swmr.cli.view_cmd", "view_cmd"),
    ):
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as err:
            if err.name != module:
                raise
            continue
        main.add_command(getattr(mod, name))


_register_optional()
