"""The click machinery every command shares: one-line errors (``Group``), the context settings
(help options, click's help width up to 100 columns), and the options and selections several
commands parse the same way. ``cli`` declares the commands."""

from __future__ import annotations

import os
import sys
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import click

from .errors import SkelcliError, UsageError

if TYPE_CHECKING:
    from .model.animation import Clip
    from .model.loader import Asset, Skeleton

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class OneLine(click.ClickException):
    """A click error shown as one line, ``skelcli: error: <message> (see 'skelcli CMD --help')``,
    with click's exit code (2 for usage errors) instead of click's Usage:/Try:/Error: block."""

    def __init__(self, e: click.ClickException, command: list[str]):
        super().__init__(e.format_message())
        self.exit_code = e.exit_code  # type: ignore[misc]  # click types it per class; it is the wrapped error's
        self.line = _one_line(e, command)

    def show(self, file=None) -> None:
        click.echo(self.line, err=True)


def _one_line(e: click.ClickException, command: list[str]) -> str:
    from .errors import printable

    msg = " ".join(e.format_message().split()).rstrip(
        "."
    )  # click's "Did you mean" is on a new line
    msg = (
        msg.replace(". Did you mean", " (did you mean", 1) + ")" if ". Did you mean" in msg else msg
    )
    if (
        msg[:1].isupper() and msg[1:2].islower()
    ):  # "Missing argument" -> "missing argument", not "MODEL"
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

    def make_context(self, *a, **k) -> click.Context:
        try:
            return super().make_context(*a, **k)
        except click.exceptions.NoArgsIsHelpError:  # bare `skelcli`: the help, as click shows it
            raise
        except click.ClickException as e:
            raise OneLine(e, _command(e, None)) from None

    def invoke(self, ctx: click.Context):
        try:
            with warnings.catch_warnings():
                # numpy's floating-point warnings on absurd (finite) inputs are not for users: the
                # commands check their results and name the node where one overflows
                warnings.simplefilter("ignore", RuntimeWarning)
                return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.Abort, OneLine):
            raise
        except click.ClickException as e:
            raise OneLine(e, _command(e, ctx)) from None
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
            _fail(
                ctx, f"internal error: {type(e).__name__}: {e} (rerun with --debug for a traceback)"
            )


def _debug(ctx: click.Context) -> bool:
    root = ctx.find_root()
    return bool((root.params or {}).get("debug")) or os.environ.get("SKELCLI_DEBUG") == "1"


def _fail(ctx: click.Context, msg: str) -> None:
    # called from an except block: under --debug the exception being handled goes on, traceback kept
    handled = sys.exc_info()[1]
    if handled is not None and _debug(ctx):
        raise handled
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


def open_asset(model: str, allow_outside: bool):
    from .model.loader import load

    return load(model, allow_outside=allow_outside)


def index_or_name(value: str | None) -> int | str | None:
    """A --skin or --animation value: an index when it is all digits (``"2"``, ``"-1"``), else
    the name."""
    return (
        None
        if value is None
        else (int(value) if value.lstrip("-").isascii() and value.lstrip("-").isdigit() else value)
    )


skin_option = click.option("--skin", "skin", metavar="S", help="Skin index or name.")
scene_option = click.option(
    "--scene", is_flag=True, help="The whole scene graph instead of a skin."
)
map_option = click.option(
    "--map",
    "map_file",
    type=click.Path(dir_okay=False),
    metavar="MAP.json",
    help="Humanoid map (as `skelcli humanoid -o` writes it) replacing or completing the file's.",
)
outside_option = click.option(
    "--allow-outside",
    is_flag=True,
    help="Allow buffer files outside the asset's folder (never network).",
)


def parse_times(values: tuple[str, ...]) -> list[float]:
    out = []
    for v in values:
        for part in v.split(","):
            part = part.strip()
            try:
                t = float(part)
            except ValueError:
                raise click.BadParameter(f"{part!r} is not a number", param_hint="--time") from None
            if t != t or t in (float("inf"), float("-inf")):
                raise click.BadParameter(f"{part!r} is not a finite time", param_hint="--time")
            out.append(t)
    return out


FORMAT_OF_SUFFIX = {".npy": "npy", ".json": "json", ".csv": "csv"}


def output_format(fmt: str | None, output: str) -> str:
    """--format, else the -o file's extension (.npy, .json, .csv), else table."""
    suffix = os.path.splitext(output)[1].lower() if output != "-" else ""
    implied = FORMAT_OF_SUFFIX.get(suffix)
    if fmt is None:
        return implied or "table"
    if implied and implied != fmt:
        raise click.UsageError(f"--format {fmt} conflicts with -o {output} (a {suffix} file)")
    return fmt


time_option = click.option(
    "--time",
    "-t",
    "times",
    multiple=True,
    metavar="T",
    help="Time in seconds; repeatable or a comma list.",
)


def selection(model, pose_path, skin, scene, animation, times, fps):
    """The options fk, render and pose share, checked: (model, pose file or None, skin), the
    model and skin taken from the pose file where the command line gives none."""
    from .model.pose import read_pose

    if skin is not None and scene:
        raise click.UsageError("--skin and --scene exclude each other")
    if times and fps:
        raise click.UsageError("--time and --fps exclude each other")
    if (times or fps) and animation is None:
        raise click.UsageError("--time/--fps need --animation")
    pose_file = read_pose(pose_path) if pose_path else None
    if model is None:
        if pose_file is None or pose_file.model is None:
            raise UsageError('give a MODEL, or a --pose file with a "model" entry')
        model = pose_file.model
    skin = index_or_name(skin)
    if skin is None and not scene and pose_file is not None:
        skin = pose_file.skin
    return model, pose_file, skin


@dataclass(frozen=True)
class Posed:
    """What render and pose draw: the asset, one of its hierarchies, the clip and times asked
    for, the pose file's frames, and the files the output must not overwrite."""

    asset: Asset
    skeleton: Skeleton
    clip: Clip | None
    times: list[float] | None
    pose: list | None
    protect: tuple[str, ...]


def posed(
    model, pose_path, skin, scene, animation, times, fps, allow_outside, *, max_frames=None
) -> Posed:
    """The selection of render and pose, loaded and checked (see :class:`Posed`)."""
    from .model.loader import hierarchies

    model, pose_file, skin = selection(model, pose_path, skin, scene, animation, times, fps)
    asset = open_asset(model, allow_outside)
    sk = hierarchies(asset, skin, scene)[0]
    clip = asset.animation(index_or_name(animation)) if animation is not None else None
    t = parse_times(times) if times else None
    if fps and clip is not None:  # selection() refuses --fps without --animation
        from .model.sampling import clip_times

        t = clip_times(clip, fps, max_frames).tolist()
    pose = pose_file.resolve(sk.hierarchy) if pose_file else None
    protect = (model, pose_path or "", *map(str, getattr(asset, "input_files", ())))
    return Posed(asset, sk, clip, t, pose, protect)
