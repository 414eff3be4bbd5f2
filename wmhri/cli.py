"""The `wmhri` command: one Typer app; each pipeline stage lives in `stages/`."""

from __future__ import annotations

import importlib
import os
import sys
import traceback
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from wmhri.atomic import Transaction, sigterm_interrupts, transaction
from wmhri.errors import WmhriError

VERBOSE_ENV = "WMHRI_VERBOSE"


def _click_modules() -> list[Any]:
    """Click's exception modules: Typer >= 0.25 vendors its own copy of click."""
    found = []
    for name in ("typer._click.exceptions", "click.exceptions"):
        try:
            found.append(importlib.import_module(name))
        except ImportError:
            pass
    return found


_CLICK = _click_modules()
USAGE_ERRORS = tuple(m.UsageError for m in _CLICK)
CLICK_ERRORS = tuple(m.ClickException for m in _CLICK)
ABORTS = (typer.Abort, *(m.Abort for m in _CLICK if hasattr(m, "Abort")))


class WmhriGroup(TyperGroup):
    """Turns every expected failure into one `error: ...` line and an exit code."""

    def main(
        self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra: Any
    ) -> Any:
        sigterm_interrupts()  # a job killed by CI or a scheduler unwinds like Ctrl-C
        tx = None
        try:
            # a stage's outputs are replaced together when it succeeds, or none of them
            with transaction() as tx:
                code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
                if code not in (None, 0):
                    tx.discard()
        except USAGE_ERRORS as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # bare `wmhri`: show the help
                print(exc.format_message(), file=sys.stderr)
                sys.exit(2)
            return _fail(exc, f"{_usage_message(exc)} (see --help)", 2)
        except CLICK_ERRORS as exc:
            return _fail(exc, exc.format_message(), exc.exit_code)
        except ABORTS as exc:
            return _fail(exc, _interrupted(tx), 130)
        except WmhriError as exc:
            return _fail(exc, str(exc), exc.exit_code)
        except KeyboardInterrupt as exc:
            return _fail(exc, _interrupted(tx), 130)
        except OSError as exc:  # an output folder that is a file, a full disk, no permission
            name = exc.filename or ""
            return _fail(exc, f"{name}: {exc.strerror or exc}; check the path", 1)
        code = code if isinstance(code, int) else 0
        if code == 130:  # Typer turns Ctrl-C / SIGTERM into exit code 130
            print(f"error: {_interrupted(tx)}", file=sys.stderr)
        if standalone_mode:
            sys.exit(code)
        return code


def _usage_message(exc: Exception) -> str:
    """Click's message, less the "Value error, " that typer puts before a bad choice."""
    return exc.format_message().replace("Value error, ", "")


def _interrupted(tx: Transaction | None) -> str:
    if tx is not None and tx.committed:  # the signal came while the outputs were renamed
        return "interrupted as the stage finished; all its outputs were written"
    return "interrupted; no output was replaced"


def _fail(exc: BaseException, message: str, code: int):
    if os.environ.get(VERBOSE_ENV):
        traceback.print_exception(exc, file=sys.stderr)
    print(f"error: {message}", file=sys.stderr)
    sys.exit(code)


app = typer.Typer(
    cls=WmhriGroup,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,
    help="World models for a stochastic human-robot task: V, M and C stages.",
)


@app.callback()
def _root(
    verbose: Annotated[
        bool, typer.Option("--verbose", "-v", help="Show full tracebacks on errors.")
    ] = False,
) -> None:
    if verbose:
        os.environ[VERBOSE_ENV] = "1"


def _register() -> None:
    from stages import (
        check_params,
        collect,
        dream,
        evaluate,
        export,
        generate_images,
        inspect,
        iterate,
        recollect,
        report,
        train_controller,
        train_mdn,
        train_vae,
    )

    app.command("generate-images")(generate_images.command)
    app.command("train-vae")(train_vae.command)
    app.command("collect")(collect.command)
    app.command("recollect")(recollect.command)
    app.command("iterate")(iterate.command)
    app.command("train-mdn")(train_mdn.command)
    app.command("train-controller")(train_controller.command)
    app.command("dream")(dream.command)
    app.command("evaluate")(evaluate.command)
    app.command("report")(report.command)
    app.command("export")(export.command)
    app.command("inspect")(inspect.command)
    app.command("check-params")(check_params.command)


_register()


def main() -> None:
    """Console-script entry point."""
    app()
