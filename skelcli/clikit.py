"""The CLI's error handling: every failure one line on stderr (exit 2), tracebacks only with
--debug; click's help width without importing shutil. Used by ``cli`` alone."""
from __future__ import annotations

import os
import sys
import warnings

import click

from .errors import SkelcliError

class _Context(click.Context):
    """click's help width without importing shutil (which pulls in bz2/lzma/zlib and costs more
    than rendering `skelcli --help`): the same columns as shutil.get_terminal_size."""

    def make_formatter(self) -> click.HelpFormatter:
        from click import formatting

        width = self.terminal_width or formatting.FORCED_WIDTH
        if width is None:
            max_width = self.max_content_width or 80
            try:
                cols = int(os.environ.get("COLUMNS", "0"))
            except ValueError:
                cols = 0
            if cols <= 0:
                try:
                    cols = os.get_terminal_size(sys.__stdout__.fileno()).columns
                except (AttributeError, ValueError, OSError):
                    cols = 0
            width = max(min(cols or 80, max_width) - 2, 50)
        return self.formatter_class(width=width, max_width=self.max_content_width)


class _OneLine(click.ClickException):
    """A click error shown as one line, ``skelcli: error: <message> (see 'skelcli CMD --help')``,
    with click's exit code (2 for usage errors) instead of click's Usage:/Try:/Error: block."""

    def __init__(self, e: click.ClickException, command: list[str]):
        super().__init__(e.format_message())
        self.exit_code = e.exit_code
        self.line = _one_line(e, command)

    def show(self, file=None) -> None:
        click.echo(self.line, err=True)


def _one_line(e: click.ClickException, command: list[str]) -> str:
    from .errors import printable

    msg = " ".join(e.format_message().split()).rstrip(".")  # click's "Did you mean" is on a new line
    msg = msg.replace(". Did you mean", " (did you mean", 1) + ")" if ". Did you mean" in msg else msg
    if msg[:1].isupper() and msg[1:2].islower():  # "Missing argument" -> "missing argument", not "MODEL"
        msg = msg[0].lower() + msg[1:]
    if isinstance(e, click.UsageError):
        msg += f" (see '{' '.join(['skelcli', *command, '--help'])}')"
    return f"skelcli: error: {printable(msg)}"


def _command(e: click.ClickException, ctx: click.Context | None) -> list[str]:
    """The subcommand names of the failing command ([] for skelcli itself). Some parser errors
    carry no context: then the subcommand being parsed, which the group's context names."""
    c = getattr(e, "ctx", None)
    if c is None:
        return [ctx.invoked_subcommand] if ctx is not None and ctx.invoked_subcommand else []
    names = []
    while c.parent is not None:
        names.append(c.info_name)
        c = c.parent
    return names[::-1]


class Group(click.Group):
    """Turns every failure into one line on stderr (exit 2); tracebacks only with --debug.

    click's own errors become one line here, for every subcommand: those of the top-level options
    (make_context) and those of resolving, parsing and running a subcommand (invoke)."""

    context_class = _Context

    def make_context(self, *a, **k) -> click.Context:
        try:
            return super().make_context(*a, **k)
        except click.exceptions.NoArgsIsHelpError:  # bare `skelcli`: the help, as click shows it
            raise
        except click.ClickException as e:
            raise _OneLine(e, _command(e, None)) from None

    def invoke(self, ctx: click.Context):
        try:
            with warnings.catch_warnings():
                # numpy's floating-point warnings on absurd (finite) inputs are not for users: the
                # commands check their results and name the node where one overflows
                warnings.simplefilter("ignore", RuntimeWarning)
                return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.Abort, _OneLine):
            raise
        except click.ClickException as e:
            raise _OneLine(e, _command(e, ctx)) from None
        except SkelcliError as e:
            _fail(ctx, str(e))
        except BrokenPipeError:
            _quiet_pipe()
        except RecursionError:
            _fail(ctx, "input nested too deeply")
        except MemoryError:
            _fail(ctx, "out of memory (the request is too large for this machine)")
        except KeyboardInterrupt:
            sys.exit(130)
        except Exception as e:  # last resort: a bug in skelcli, never a traceback for users
            if _debug(ctx):
                raise
            _fail(ctx, f"internal error: {type(e).__name__}: {e} (rerun with --debug for a traceback)")


def _debug(ctx: click.Context) -> bool:
    root = ctx.find_root()
    return bool((root.params or {}).get("debug")) or os.environ.get("SKELCLI_DEBUG") == "1"


def _fail(ctx: click.Context, msg: str) -> None:
    if _debug(ctx):
        raise
    from .errors import printable

    click.echo(f"skelcli: error: {printable(msg)}", err=True)  # always one line
    ctx.exit(2)


def _quiet_pipe() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError:
        pass
    sys.exit(0)
