"""The command line: thin click wrappers over the library, one module per command.

Each module defines its command with ``click.command``; this group collects them. The console
script is :func:`main`.

May import: every other skelcli package (this is the top layer).
"""

from __future__ import annotations

import os
import sys

import click

from .. import __version__
from ..clikit import CONTEXT, Group, color_param
from ..model import kernels
from .check import check, rules
from .diff import diff
from .export import export
from .fix import fix
from .fk import fk
from .humanoid import humanoid
from .info import info
from .motion import motion
from .pose import pose
from .render import render
from .retarget import retarget
from .tree import tree


@click.group(cls=Group, context_settings=CONTEXT)
@click.version_option(
    __version__,
    "-V",
    "--version",
    prog_name="skelcli",
    message=f"%(prog)s %(version)s ({kernels.description})",
)
@click.option(
    "--debug", is_flag=True, envvar="SKELCLI_DEBUG", help="Show Python tracebacks on errors."
)
def cli(debug: bool) -> None:
    """Inspect the skeletons inside glTF 2.0 assets.

    \b
    Examples:
      skelcli tree model.glb                  joint hierarchy of every skin
      skelcli fk model.glb --format json      world matrices of skin 0
      skelcli fk --pose pose.json             FK of a pose file
    """


cli.params.append(color_param())
for _command in (
    tree,
    fk,
    check,
    rules,
    render,
    info,
    pose,
    fix,
    diff,
    humanoid,
    retarget,
    export,
    motion,
):
    cli.add_command(_command)

# numpy's OpenBLAS starts a thread per core when it loads, and they spin: on 2 cores that is
# ≈ 50 ms of start-up and 100 ms of CPU taken from the --jobs workers, for a tool whose
# matrices are 3×3 and 4×4 (LAPACK per matrix, FK in C): BLAS threads never pay. A setting
# of the user's own wins.
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


def run() -> int | str | None:
    """The command line of this process (``sys.argv``); the exit code, as SystemExit carries it."""
    for var in BLAS_THREADS:
        os.environ.setdefault(var, "1")
    try:
        cli(prog_name="skelcli")
    except SystemExit as e:
        return e.code
    return 0


def main() -> None:
    """The console script: :func:`run`, then ``sys.exit`` with its code."""
    sys.exit(run())


__all__ = ["BLAS_THREADS", "cli", "main", "run"]
