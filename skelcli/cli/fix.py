"""`skelcli fix`: the click command over the library."""

from __future__ import annotations

import sys

import click

from ..clikit import (
    CONTEXT,
    outside_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@click.option(
    "--select", multiple=True, metavar="CODES", help="Only these repairs (rule codes, prefixes)."
)
@click.option("--ignore", multiple=True, metavar="CODES", help="Skip these repairs.")
@click.option("--dry-run", is_flag=True, help="Say what would be fixed; write nothing.")
@click.option(
    "--diff", "show_diff", is_flag=True, help="Print every change, per repair; write nothing."
)
@click.option("-o", "--output", metavar="OUT", help="Write the fixed file here (GLB stays GLB).")
@click.option("--in-place", is_flag=True, help="Overwrite MODEL (the only way to).")
@click.option(
    "--recompute-ibm",
    is_flag=True,
    help="SK305: inverse bind matrices = inverse(rest world) (written where the skin has none).",
)
@click.option(
    "--rest-from-bind", is_flag=True, help="SK305: joint rest TRS from the bind pose of the IBMs."
)
@outside_option
def fix(
    model,
    select,
    ignore,
    dry_run,
    show_diff,
    output,
    in_place,
    recompute_ibm,
    rest_from_bind,
    allow_outside,
):
    """Repair what `skelcli check` flags as fixable, keeping every other byte.

    Repairs: SK206 rest rotations and SK601 rotation keys normalised, SK608/SK610 rotation
    keys made sign-continuous, SK503 skin weights normalised, SK308 unused repeated joints removed;
    SK305 with --recompute-ibm or --rest-from-bind. Exit codes: 0 done (or nothing to fix),
    1 some repair refused, 2 errors.

    \b
    Examples:
      skelcli fix model.glb --diff
      skelcli fix model.gltf -o fixed.gltf
      skelcli fix model.glb --select SK601,SK608 --in-place
      skelcli fix model.glb --recompute-ibm -o rebound.glb
    """
    from ..commands.fix.write import run_fix

    if dry_run and show_diff:
        raise click.UsageError("--dry-run and --diff exclude each other")
    code = run_fix(
        model,
        select=select,
        ignore=ignore,
        dry_run=dry_run,
        diff=show_diff,
        output=output,
        in_place=in_place,
        recompute_ibm=recompute_ibm,
        rest_from_bind=rest_from_bind,
        allow_outside=allow_outside,
        out=sys.stdout,
    )
    click.get_current_context().exit(code)
