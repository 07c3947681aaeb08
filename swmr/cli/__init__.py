"""The ``swmr`` command line: ``swmr model | simulate | verify | view | stability``.

Each sub-command lives in its own module of this package (heavy imports inside the
command, so ``swmr --help`` stays quick) and is registered here.

Every failure ends in one line on stderr and a non-zero exit, for every command
(:class:`SwmrGroup` wraps them all, present and future):

- a usage error (a missing file, a bad option): click's own message, exit 2;
- a :class:`click.ClickException` raised by a command (which names the file):
  ``Error: <message>``, exit 1;
- a :class:`~swmr.errors.SwmrError` that a command let through: ``Error: <its message>``, exit 1;
- an :class:`OSError` (a directory where a file belongs, no permission, a full disk):
  ``Error: cannot use <file>: <why>`` (or the error's own message if it names no file), exit 1;
- anything else (a bug, or ``MemoryError`` / ``RecursionError``):
  ``Error: internal error: <type>: <message> (run with --debug for the traceback)``, exit 1.

Messages are joined into one line and cut to :data:`MAX_MESSAGE` characters.
``swmr --debug <command>`` prints the traceback before that line. ``KeyboardInterrupt``
is left to the commands (``simulate`` saves its samples) and to click ("Aborted!").
"""

from __future__ import annotations

import logging
import traceback

import click

from swmr.cli import (  # the modules (not shadowed)
    model_cmd,
    simulate_cmd,
    stability_cmd,
    sweep_cmd,
    verify_cmd,
    view_cmd,
)

MAX_MESSAGE = 2000
"""Longest error message printed [characters]; a value echoed in full (a 2 MB list) is cut."""

DEBUG_HINT = "run with --debug for the traceback"


def one_line(message: str) -> str:
    """``message`` with every run of white space (newlines too) made one space, cut to :data:`MAX_MESSAGE`."""
    text = " ".join(str(message).split())
    if len(text) > MAX_MESSAGE:
        text = f"{text[:MAX_MESSAGE]} ... ({len(text) - MAX_MESSAGE} more characters)"
    return text


def error_message(err: BaseException) -> tuple[str, bool]:
    """The one-line message for an exception that escaped a command, and whether it is internal."""
    from swmr.errors import SwmrError

    if isinstance(err, SwmrError):
        return one_line(str(err)), False
    if isinstance(err, OSError):  # the file system said no: a user's file or folder, not a bug
        if err.filename is None:
            return one_line(str(err) or type(err).__name__), False
        files = f"{err.filename} and {err.filename2}" if err.filename2 is not None else f"{err.filename}"
        return one_line(f"cannot use {files}: {err.strerror or type(err).__name__}"), False
    detail = str(err) or "(no message)"
    return one_line(f"internal error: {type(err).__name__}: {detail}") + f" ({DEBUG_HINT})", True


class SwmrGroup(click.Group):
    """A click group whose sub-commands end every failure in one ``Error:`` line (see the module)."""

    def invoke(self, ctx: click.Context):
        debug = bool(ctx.params.get("debug"))
        try:
            return super().invoke(ctx)
        except click.exceptions.Exit:
            raise
        except click.ClickException as err:  # the commands' own errors, and click's usage errors
            cause = err.__cause__ or err.__context__  # what a command re-raised "from None"
            if debug and cause is not None:
                traceback.print_exception(cause)
            err.message = one_line(err.message)
            raise
        except (click.Abort, KeyboardInterrupt, SystemExit):
            raise
        except Exception as err:  # noqa: BLE001 (the catch-all of the CLI; MemoryError and RecursionError too)
            if debug:
                traceback.print_exc()
            message, _ = error_message(err)
            raise click.ClickException(message) from None


@click.group(cls=SwmrGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
@click.option("--debug", is_flag=True, help="Print the traceback of an error, before its one-line message.")
@click.version_option(package_name="swmr")
def main(verbose: int, debug: bool) -> None:
    """Dynamics of suspended wheeled mobile robots with manipulator arms."""
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


for command in (model_cmd.model_cmd, simulate_cmd.simulate_cmd, stability_cmd.stability_group, verify_cmd.verify_group,
                view_cmd.view_cmd):
    main.add_command(command)
main.add_command(sweep_cmd.sweep_group)
